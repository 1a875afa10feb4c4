//! The rules of a plausible model, and the roots as the record lists them.

use super::model::Root;
use super::options::MIN_ROOT_SEPARATION;
use num_complex::Complex64;
use std::f64::consts::TAU;

/// The roots of a model, poles first, each by frequency.
pub(super) fn roots_of(
    zeros: &[Complex64],
    poles: &[Complex64],
    band: (f64, f64),
    measured: (f64, f64),
) -> Vec<Root> {
    let mut out = Vec::new();
    for (is_pole, v) in [(true, poles), (false, zeros)] {
        let mut these: Vec<Root> = v
            .iter()
            .filter(|z| z.im >= 0.0)
            .map(|z| {
                let hz = z.norm() / TAU;
                let real = z.im == 0.0;
                let kind = match (is_pole, real, z.norm() == 0.0) {
                    (true, _, true) => "integrator",
                    (true, true, _) => "real_pole",
                    (true, false, _) => "complex_pole",
                    (false, true, _) => "real_zero",
                    (false, false, _) => "complex_zero",
                };
                Root {
                    kind,
                    hz,
                    zeta: if hz == 0.0 { 0.0 } else { -z.re / z.norm() },
                    s: [z.re, z.im],
                    in_band: hz == 0.0 || (band.0..=band.1).contains(&hz),
                    measured: (measured.0..=measured.1).contains(&hz),
                }
            })
            .collect();
        these.sort_by(|a, b| a.hz.total_cmp(&b.hz));
        out.extend(these);
    }
    out
}

/// Why a model is implausible, or `None`: a root other than an integrator outside `band`
/// \[Hz\], a pole and a zero (or two poles) within [`MIN_ROOT_SEPARATION`] of each other
/// relative to the larger modulus.
pub(super) fn implausible(
    zeros: &[Complex64],
    poles: &[Complex64],
    band: (f64, f64),
) -> Option<String> {
    let free: Vec<Complex64> = poles.iter().copied().filter(|p| p.norm() > 0.0).collect();
    for (what, v) in [("pole", &free), ("zero", &zeros.to_vec())] {
        if let Some(z) = v
            .iter()
            .find(|z| !(band.0..=band.1).contains(&(z.norm() / TAU)))
        {
            return Some(format!(
                "a {what} at {} lies outside the band {}-{} Hz",
                root_text(*z),
                sig(band.0),
                sig(band.1)
            ));
        }
    }
    let close =
        |a: Complex64, b: Complex64| (a - b).norm() < MIN_ROOT_SEPARATION * a.norm().max(b.norm());
    for (i, p) in free.iter().enumerate() {
        if let Some(z) = zeros.iter().find(|z| close(*p, **z)) {
            return Some(format!(
                "the pole at {} and the zero at {} are within {:.0} % of each other",
                root_text(*p),
                root_text(*z),
                100.0 * MIN_ROOT_SEPARATION
            ));
        }
        if let Some(o) = free[i + 1..]
            .iter()
            .find(|o| close(*p, **o) && (o.im != -p.im || p.im == 0.0))
        {
            return Some(format!(
                "the poles at {} and {} are within {:.0} % of each other",
                root_text(*p),
                root_text(*o),
                100.0 * MIN_ROOT_SEPARATION
            ));
        }
    }
    None
}

/// Why the roots below the lowest line `f_lo` \[Hz\] are more than a rigid body's, or `None`:
/// any zero or complex pole there, or more real poles than `viscous` (the real poles that stand
/// for the integrators the model has fewer of than the lowest lines show).
pub(super) fn below_the_lines(
    zeros: &[Complex64],
    poles: &[Complex64],
    f_lo: f64,
    viscous: usize,
) -> Option<String> {
    let below = |z: &&Complex64| z.norm() > 0.0 && z.norm() / TAU < f_lo;
    if let Some(z) = zeros.iter().find(below) {
        return Some(format!(
            "a zero at {} lies below the lowest line ({} Hz), where the data show only the rigid body",
            root_text(*z),
            sig(f_lo)
        ));
    }
    if let Some(p) = poles.iter().filter(below).find(|p| p.im != 0.0) {
        return Some(format!(
            "a complex pole at {} lies below the lowest line ({} Hz), where the data show only the rigid body",
            root_text(*p),
            sig(f_lo)
        ));
    }
    let real = poles.iter().filter(below).count();
    (real > viscous).then(|| {
        format!(
            "{real} real pole(s) lie below the lowest line ({} Hz), where the rigid body has {viscous}",
            sig(f_lo)
        )
    })
}

/// The roots of a model above the highest line `f_hi` \[Hz\], each as text (a pair once): a
/// pole or zero the lines do not measure, which the physical tie-break passes over.
pub(super) fn beyond_the_highest_line(
    zeros: &[Complex64],
    poles: &[Complex64],
    f_hi: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    for (what, v) in [("pole", poles), ("zero", zeros)] {
        for z in v.iter().filter(|z| z.im >= 0.0 && z.norm() / TAU > f_hi) {
            let kind = if z.im == 0.0 { "real" } else { "complex" };
            out.push(format!("a {kind} {what} at {}", root_text(*z)));
        }
    }
    out
}

/// Unstable zeros beyond the highest line that a delay stands in for ([`delay_like`]).
pub(super) struct DelayLike {
    /// The zeros (a pair once) as text.
    pub(super) zeros: String,
    /// How many (a pair is two).
    pub(super) count: usize,
    /// Whether they are one complex pair.
    pub(super) pair: bool,
    /// The delay \[s\] whose phase is nearest to their all-pass phase on the lines.
    pub(super) tau: f64,
    /// The median over the lines of `|e^{j(φ(ω) + ωτ)} - 1|`, `φ` the all-pass phase.
    pub(super) deviation: f64,
}

/// The unstable zeros of `zeros` above the highest of the lines `hz` \[Hz\], where on the lines
/// a delay explains them: an unstable zero is its stable mirror times the all-pass `(s -
/// z)/(s + z̄)`, whose phase `φ(ω) = -2 (atan((ω - Im z)/Re z) + atan(Im z/Re z))` falls from 0;
/// where a delay `τ` (least squares, `φ ≈ -ωτ`) reproduces their summed phase on the lines
/// within `tolerance` (the median of `|e^{j(φ + ωτ)} - 1|`, the relative error the delay leaves,
/// against the fit's own median relative error), they are a delay's phase imitated by zeros,
/// and `Some`. `None` where there are none, or where a delay does not explain them.
pub(super) fn delay_like(zeros: &[Complex64], hz: &[f64], tolerance: f64) -> Option<DelayLike> {
    let f_hi = *hz.last()?;
    let unstable: Vec<Complex64> = zeros
        .iter()
        .copied()
        .filter(|z| z.re > 0.0 && z.norm() / TAU > f_hi)
        .collect();
    if unstable.is_empty() {
        return None;
    }
    let w: Vec<f64> = hz.iter().map(|f| TAU * f).collect();
    let phase: Vec<f64> = w
        .iter()
        .map(|&w| {
            unstable
                .iter()
                .map(|z| -2.0 * (((w - z.im) / z.re).atan() + (z.im / z.re).atan()))
                .sum::<f64>()
        })
        .collect();
    let tau = -phase.iter().zip(&w).map(|(p, w)| p * w).sum::<f64>()
        / w.iter().map(|w| w * w).sum::<f64>();
    let left: Vec<f64> = phase
        .iter()
        .zip(&w)
        .map(|(p, w)| 2.0 * ((p + w * tau) / 2.0).sin().abs())
        .collect();
    let deviation = crate::stats::median(&left);
    (deviation <= tolerance).then(|| DelayLike {
        zeros: unstable
            .iter()
            .filter(|z| z.im >= 0.0)
            .map(|z| root_text(*z))
            .collect::<Vec<_>>()
            .join(", "),
        count: unstable.len(),
        pair: unstable.len() == 2 && unstable[0].im != 0.0,
        tau,
        deviation,
    })
}

impl DelayLike {
    /// `an unstable zero pair at … beyond the highest line (… Hz), whose phase on the lines is a
    /// delay's of … µs (…)`.
    pub(super) fn text(&self, f_hi: f64) -> String {
        let what = match self.count {
            1 => "an unstable real zero",
            2 if self.pair => "an unstable zero pair",
            _ => "unstable zeros",
        };
        format!(
            "{what} at {} beyond the highest line ({} Hz), whose phase on the lines is a delay's of {} µs (a median relative deviation of {})",
            self.zeros,
            sig(f_hi),
            sig(1e6 * self.tau),
            sig(self.deviation)
        )
    }
}

/// A number to four significant digits.
pub(super) fn sig(x: f64) -> String {
    format!("{}", format!("{x:.4e}").parse::<f64>().unwrap_or(x))
}

/// A root as `f Hz (re±im j rad/s)`.
pub(super) fn root_text(z: Complex64) -> String {
    let hz = z.norm() / TAU;
    if z.im == 0.0 {
        format!("{} Hz ({} rad/s)", sig(hz), sig(z.re))
    } else {
        format!("{} Hz ({}±{}j rad/s)", sig(hz), sig(z.re), sig(z.im.abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The load side's unstable pair at 397 Hz under `--delay 0` is a delay's phase on the
    /// rig's lines (11-250 Hz); an unstable zero inside the lines, or a lightly damped pair
    /// just beyond them, is not.
    #[test]
    fn unstable_zeros_beyond_the_lines_that_a_delay_explains() {
        let hz: Vec<f64> = (11..=250).map(f64::from).collect();
        let pair = [
            Complex64::new(1375.5, 2081.0),
            Complex64::new(1375.5, -2081.0),
        ];
        let d = delay_like(&pair, &hz, 0.069).expect("a delay's phase");
        assert!((d.tau - 1.01e-3).abs() < 2e-5, "{}", d.tau);
        assert!(d.deviation < 0.069, "{}", d.deviation);
        assert!(d.text(250.0).starts_with("an unstable zero pair at 397"));
        assert!(delay_like(&[Complex64::new(TAU * 30.0, 0.0)], &hz, 0.1).is_none());
        let w = TAU * 260.0;
        let light = [
            Complex64::new(0.05 * w, w * 0.9987),
            Complex64::new(0.05 * w, -w * 0.9987),
        ];
        assert!(delay_like(&light, &hz, 0.05).is_none());
    }
}
