//! The starts of one structure: its poles by vector fitting and by Sanathanan-Koerner
//! iterations, its numerator by linear least squares.

use super::shape::Shape;
use crate::ident::data::FitData;
use crate::poly::Poly;
use dsmc::FrequencyResponse;
use dsmc::system_identification::frequency_response::levy::{
    SanathananKoernerOptions, sanathanan_koerner_weighted,
};
use dsmc::system_identification::frequency_response::vector_fitting::{
    VectorFittingOptions, identify_weighted,
};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// The starts of one structure (`sn`: the lines' `jω/ω₀`): the poles by vector fitting and by Sanathanan-Koerner
/// iterations (unstable ones reflected) of the rational part, each with the numerator by least
/// squares.
#[allow(clippy::too_many_arguments)]
pub(super) fn starts(
    data: &FitData,
    sn: &[Complex64],
    weights: &[f64],
    n: usize,
    m: usize,
    q: usize,
    tau0: f64,
    free_delay: bool,
    w0: f64,
) -> Vec<(Shape, Vec<f64>)> {
    // rational part in the normalized variable: R = G s̃^q e^{sτ}
    let r: Vec<Complex64> = data
        .response
        .iter()
        .zip(sn)
        .map(|(g, s)| g * s.powi(q as i32) * (s * (tau0 * w0)).exp())
        .collect();
    let w: Vec<f64> = weights.iter().zip(&r).map(|(w, r)| w / r.norm()).collect();
    let samples: Vec<FrequencyResponse<f64>> = sn
        .iter()
        .zip(&r)
        .map(|(s, r)| FrequencyResponse {
            omega: s.im,
            value: nalgebra::Complex::new(r.re, r.im),
        })
        .collect();
    let stable = |p: &Complex64| Complex64::new(-p.re.abs().max(1e-6 * p.norm().max(1e-6)), p.im);
    let mut pole_sets: Vec<Vec<Complex64>> = Vec::new();
    if n == 0 {
        pole_sets.push(Vec::new());
    } else {
        if let Ok(vf) = identify_weighted(
            &samples,
            &w,
            n,
            &VectorFittingOptions {
                max_iter: 30,
                fit_d: true,
                ..VectorFittingOptions::default()
            },
        ) {
            pole_sets.push(
                vf.poles
                    .iter()
                    .map(|p| stable(&Complex64::new(p.re, p.im)))
                    .collect(),
            );
        }
        if let Ok(sk) = sanathanan_koerner_weighted(
            &samples,
            &w,
            n,
            m.min(n),
            &SanathananKoernerOptions::default(),
        ) && let Ok(roots) = Poly::from_descending(&sk.transfer_function.denominator.0).roots()
            && roots.len() == n
        {
            pole_sets.push(roots.iter().map(stable).collect());
        }
    }
    pole_sets
        .into_iter()
        .filter_map(|poles| numerator_start(sn, &r, &w, &poles, n, m, q, tau0, free_delay, w0))
        .collect()
}

/// The parameters of a start with the poles `poles` (normalized) and the numerator of degree `m`
/// by weighted least squares.
#[allow(clippy::too_many_arguments)]
fn numerator_start(
    sn: &[Complex64],
    r: &[Complex64],
    w: &[f64],
    poles: &[Complex64],
    n: usize,
    m: usize,
    q: usize,
    tau0: f64,
    free_delay: bool,
    w0: f64,
) -> Option<(Shape, Vec<f64>)> {
    let rows = 2 * r.len();
    let mut a = DMatrix::<f64>::zeros(rows, m + 1);
    let mut b = DVector::<f64>::zeros(rows);
    for (k, (s, rk)) in sn.iter().zip(r).enumerate() {
        let den: Complex64 = poles.iter().map(|p| s - p).product();
        for j in 0..=m {
            let v = s.powi(j as i32) / den * w[k];
            a[(2 * k, j)] = v.re;
            a[(2 * k + 1, j)] = v.im;
        }
        b[2 * k] = rk.re * w[k];
        b[2 * k + 1] = rk.im * w[k];
    }
    let coeffs = a.svd(true, true).solve(&b, 1e-14).ok()?;
    if coeffs[m] == 0.0 || !coeffs.iter().all(|c| c.is_finite()) {
        return None;
    }
    let num = Poly::new(coeffs.iter().copied().collect());
    let zeros = if m == 0 {
        Vec::new()
    } else {
        num.roots().ok()?
    };
    let split = |v: &[Complex64]| -> (Vec<f64>, Vec<(f64, f64)>) {
        let mut reals = Vec::new();
        let mut pairs = Vec::new();
        for z in v {
            if z.im.abs() <= 1e-9 * z.norm().max(1e-300) {
                reals.push(z.re);
            } else if z.im > 0.0 {
                let w = z.norm();
                pairs.push((w, -z.re / w));
            }
        }
        (reals, pairs)
    };
    let (rp, pp) = split(poles);
    let (rz, zp) = split(&zeros);
    if rp.len() + 2 * pp.len() != n || rz.len() + 2 * zp.len() != m {
        return None;
    }
    let shape = Shape {
        real_poles: rp.len(),
        pole_pairs: pp.len(),
        real_zeros: rz.len(),
        zero_pairs: zp.len(),
        integrators: q,
        free_delay,
    };
    let mut th = vec![coeffs[m]];
    th.extend(rp.iter().map(|p| (-p).max(1e-9).ln()));
    for (w, z) in &pp {
        th.push(w.ln());
        th.push(z.max(1e-6).ln());
    }
    th.extend(rz.iter().copied());
    for (w, z) in &zp {
        th.push(w.ln());
        th.push(*z);
    }
    if free_delay {
        th.push((tau0 * w0).max(0.0).sqrt());
    }
    Some((shape, th))
}
