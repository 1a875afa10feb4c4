//! The integrators the lowest lines show ([`estimate_integrators`]).

use crate::ident::data::FitData;
use num_complex::Complex64;
use serde::Serialize;

/// The integrators the low-frequency lines show (`Integrators::Auto`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntegratorEstimate {
    /// The slope of `log |G|` against `log f` over the lowest lines (`-q` for `q` integrators).
    pub slope: f64,
    /// Their mean phase \[°\], in (-180, 180].
    pub phase_deg: f64,
    /// The lines used (from the lowest up to 1.8 times its frequency, at least 4).
    pub lines: usize,
    /// The count decided: the slope rounded, checked against the phase (`q` integrators turn the
    /// phase by `-90 q`°, up to the sign of the gain).
    pub integrators: usize,
}

/// Decides the integrators from the lowest lines: the slope of `log |G|` rounded (clamped to
/// 0..=4), then moved by one where the phase, taken modulo 180° (the gain's sign is free),
/// disagrees by more than 45° and the neighbour count agrees with it.
pub fn estimate_integrators(data: &FitData) -> IntegratorEstimate {
    let f0 = data.hz[0];
    let k = data
        .hz
        .iter()
        .take_while(|&&f| f <= 1.8 * f0)
        .count()
        .max(4)
        .min(data.hz.len());
    let x: Vec<f64> = data.hz[..k].iter().map(|f| f.ln()).collect();
    let y: Vec<f64> = data.response[..k].iter().map(|g| g.norm().ln()).collect();
    let (mx, my) = (
        x.iter().sum::<f64>() / k as f64,
        y.iter().sum::<f64>() / k as f64,
    );
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    // the mean direction of the lowest lines' responses
    let mean: Complex64 = data.response[..k].iter().map(|g| g / g.norm()).sum();
    let phase_deg = mean.arg().to_degrees();
    // the distance of the phase from -90 q modulo 180
    let off = |q: usize| {
        let d = (phase_deg + 90.0 * q as f64).rem_euclid(180.0);
        d.min(180.0 - d)
    };
    let mut q = (-slope).round().clamp(0.0, 4.0) as usize;
    if off(q) > 45.0 {
        let near = [q.wrapping_sub(1), q + 1]
            .into_iter()
            .filter(|&c| c <= 4 && (c as f64 + slope).abs() < 1.0 && off(c) <= 45.0)
            .min_by(|&a, &b| off(a).total_cmp(&off(b)));
        if let Some(c) = near {
            q = c;
        }
    }
    IntegratorEstimate {
        slope,
        phase_deg,
        lines: k,
        integrators: q,
    }
}
