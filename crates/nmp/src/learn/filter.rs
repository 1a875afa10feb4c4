//! The zero-phase low-pass on the measured error (`error_filter_hz`).

/// The zero-phase low-pass `Q` on the measured error: a second-order Butterworth section
/// (bilinear, prewarped to the cutoff) run forwards, then backwards over the trial, each pass
/// starting at rest at the trial's first (last) value, so that an error that does not end at
/// zero is not cut at the trial's end. `|Q| = |H|²`, no phase.
#[derive(Debug, Clone, Copy)]
pub(super) struct ErrorFilter {
    section: nmp_rt::Biquad,
}

impl ErrorFilter {
    pub(super) fn new(hz: f64, ts: f64) -> Self {
        let k = (std::f64::consts::PI * hz * ts).tan();
        let (k2, r2) = (k * k, std::f64::consts::SQRT_2 * k);
        let norm = 1.0 / (1.0 + r2 + k2);
        let b0 = k2 * norm;
        ErrorFilter {
            section: nmp_rt::Biquad::new(
                b0,
                2.0 * b0,
                b0,
                2.0 * (k2 - 1.0) * norm,
                (1.0 - r2 + k2) * norm,
            ),
        }
    }

    /// One pass from rest at the first value (unit DC gain: the output there is the value).
    fn pass(&self, x: impl Iterator<Item = f64>, first: f64, out: &mut Vec<f64>) {
        let mut section = self.section;
        section.set_rest(first, first);
        out.extend(x.map(|v| section.step(v)));
    }

    pub(super) fn zero_phase(&self, e: &[f64]) -> Vec<f64> {
        let mut fwd = Vec::with_capacity(e.len());
        self.pass(
            e.iter().copied(),
            e.first().copied().unwrap_or(0.0),
            &mut fwd,
        );
        let mut back = Vec::with_capacity(e.len());
        let last = fwd.last().copied().unwrap_or(0.0);
        self.pass(fwd.iter().rev().copied(), last, &mut back);
        back.reverse();
        back
    }

    /// `|H(e^{jω})|²` at `ω` radians per sample.
    pub(super) fn zero_phase_gain(&self, w: f64) -> f64 {
        let z1 = num_complex::Complex64::from_polar(1.0, -w);
        let z2 = z1 * z1;
        let [b0, b1, b2, a1, a2] = self.section.coefficients();
        let h = (b0 + b1 * z1 + b2 * z2) / (1.0 + a1 * z1 + a2 * z2);
        h.norm_sqr()
    }
}
