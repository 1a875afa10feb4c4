//! Single-rate approximate inverses (Section 2.3.1, Table 2.1).
//!
//! The discrete plant `P[z] = K B^st[z] B^ust[z] / A[z]` (2.8) (monic factors; zeros on or
//! outside the unit circle in `B^ust`) is inverted as `C_ff = z^{-q} A / (K B^st B̃^ust)` (2.10):
//!
//! | method | `B̃^ust` | `q` | preview | `Y/R` with the preview |
//! |---|---|---|---|---|
//! | NPZI (2.11) | `B^ust(1)` | `n - n_s` | `q` | `B^ust[z] / B^ust(1)` |
//! | ZPETC (2.12)-(2.13) | `B^ust(1)² / B_f^ust[z]` | `n + n_u - n_s` | `q - n_u` | `z^{-n_u} B^ust B_f^ust / B^ust(1)²`, zero phase |
//! | ZMETC (2.15) | `B_f^ust[z]` | `n - n_s - n_u` | `q` | `B^ust / B_f^ust`, unit magnitude |
//!
//! with `B_f^ust[z] = z^{n_u} B^ust(1/z)` the coefficient-reversed polynomial (2.13). The ZPETC
//! preview is `q - n_u`: with `B_f^ust` as printed in (2.13), the `z^{n_u}` it carries would
//! otherwise make the previewed response lead by `n_u` samples instead of having zero phase
//! (2.14). Every filter is applied to the previewed reference `r[k + preview]` from rest.
//!
//! TSA (3.1) replaces `1/B^ust` by its Taylor series about `z = 0` truncated at `m_T` terms,
//! `Σ α_k z^k / (B^ust(1) Σ α_k)` (unit static gain), a non-causal FIR that needs `m_T` more
//! samples of preview: `m_T` follows from the preactuation budget, `q + m_T` samples in all.

use super::error::FfError;
use super::feedforward::{Diagnostics, Feedforward, nominal_output};
use super::method::Method;
use super::problem::Problem;
use crate::lti::sos::to_sections;
use crate::lti::{Discrete, Zpk, c2d_zoh_zpk};
use crate::poly::Poly;
use nmp_rt::Biquad;
use num_complex::Complex64;

/// The first `count` Taylor coefficients about `z = 0` of `1/b(z)` (`b(0) ≠ 0`).
fn inverse_series(b: &Poly, count: usize) -> Vec<f64> {
    let b0 = b.coeff(0);
    let mut a: Vec<f64> = Vec::with_capacity(count);
    for k in 0..count {
        let mut v = if k == 0 { 1.0 } else { 0.0 };
        for j in 1..=k.min(b.degree()) {
            v -= b.coeff(j) * a[k - j];
        }
        a.push(v / b0);
    }
    a
}

/// Zeros with `|z| ≥ 1 - UNIT_CIRCLE_MARGIN` count as unstable (not invertible).
pub const UNIT_CIRCLE_MARGIN: f64 = 1e-9;

/// Designs NPZI, ZPETC or ZMETC.
pub fn design(method: Method, p: &Problem) -> Result<Feedforward, FfError> {
    // on a plant with an input delay, the sampled delayed model (poles at the origin for the
    // whole samples, a zero more for a fraction)
    let dz = if p.plant().delay() > 0.0 {
        crate::lti::c2d_zoh_zpk_delayed(p.plant().zpk(), p.ts(), p.plant().delay())?
    } else {
        c2d_zoh_zpk(p.plant().zpk(), p.ts())?
    };
    let n = dz.poles().len();
    let (st, ust): (Vec<Complex64>, Vec<Complex64>) = dz
        .zeros()
        .iter()
        .partition(|z| z.norm() < 1.0 - UNIT_CIRCLE_MARGIN);
    let (ns, nu) = (st.len(), ust.len());
    let bust = Poly::from_roots(&ust)?;
    let b1 = bust.eval(1.0);
    let k = dz.gain();
    // the roots of B_f^ust = z^{n_u} B^ust(1/z) = Π(-u) Π(z - 1/u)
    let inv_ust: Vec<Complex64> = ust.iter().map(|u| 1.0 / u).collect();
    let prod_neg_u = ust
        .iter()
        .fold(Complex64::new(1.0, 0.0), |acc, u| acc * (-u))
        .re;
    // C_ff = z^{-q} A / (K B^st B̃^ust) as zeros, poles and gain (and TSA's FIR), run as a cascade
    // of sections from its roots: the transfer function's coefficients would lose the plant's
    // poles clustered at z = 1 at high order (a 12th-order stage at 400 µs: ZPETC's filter,
    // run from them, diverged to 1e9 m)
    let origin = |q: usize| vec![Complex64::new(0.0, 0.0); q];
    let (zeros, mut poles, gain, q, preview, fir): (
        Vec<Complex64>,
        Vec<Complex64>,
        f64,
        usize,
        usize,
        Vec<f64>,
    ) = match method {
        Method::Npzi => (
            dz.poles().to_vec(),
            st.clone(),
            1.0 / (k * b1),
            n - ns,
            n - ns,
            vec![],
        ),
        Method::Zpetc => {
            let mut z = dz.poles().to_vec();
            z.extend(&inv_ust);
            (
                z,
                st.clone(),
                prod_neg_u / (k * b1 * b1),
                n + nu - ns,
                n - ns,
                vec![],
            )
        }
        Method::Zmetc => {
            let mut pl = st.clone();
            pl.extend(&inv_ust);
            (
                dz.poles().to_vec(),
                pl,
                1.0 / (k * prod_neg_u),
                n - ns - nu,
                n - ns - nu,
                vec![],
            )
        }
        Method::Tsa => {
            // (3.1): 1/B^ust ≈ Σ_{k ≤ m_T} α_k z^k / (B^ust(1) Σ α_k), the truncated Taylor
            // series about z = 0 (an FIR in the future samples), m_T from the budget
            let q = n - ns;
            let total = p.finite_preactuation_frames() * n;
            let m_t = total.saturating_sub(q);
            let alpha = inverse_series(&bust, m_t + 1);
            let sum: f64 = alpha.iter().sum();
            (
                dz.poles().to_vec(),
                st.clone(),
                1.0 / (k * b1 * sum),
                q,
                q + m_t,
                alpha,
            )
        }
        _ => {
            return Err(FfError::Internal(format!(
                "{} is not a single-rate inverse",
                method.name()
            )));
        }
    };
    poles.extend(origin(q));
    let filter = Zpk::with_domain(zeros, poles, gain, Discrete::new(p.ts())?)?;
    let mut sections: Vec<Biquad> = to_sections(&filter)?
        .iter()
        .map(|s| Biquad::from_array(*s))
        .collect();
    // u[k] = F r[k + preview], from rest; k from -preview to the end of the window; TSA's FIR
    // (taps α_j at delays m_T - j) first
    let k0 = -(preview as i64);
    let k1 = p.sample_ceil(p.t_stop());
    let len = (k1 - k0) as usize;
    let m_t = fir.len().saturating_sub(1);
    let mut past: std::collections::VecDeque<f64> =
        std::collections::VecDeque::from(vec![0.0; m_t + 1]);
    let mut u = Vec::with_capacity(len);
    for i in 0..len {
        let k = k0 + i as i64;
        let rk = p.reference().eval((k + preview as i64) as f64 * p.ts(), 0);
        let w = if fir.is_empty() {
            rk
        } else {
            past.pop_back();
            past.push_front(rk);
            // past[d] = r̃[k - d]; tap α_j at delay m_T - j
            fir.iter().enumerate().map(|(j, a)| a * past[m_t - j]).sum()
        };
        u.push(nmp_rt::cascade_step(&mut sections, w));
    }
    let y_nominal = nominal_output(p.plant(), p.ts(), &u)?;
    let notes = vec![format!(
        "{ns} stable and {nu} unstable discrete zeros; q = {q}, preview {preview} samples"
    )];
    Feedforward::new(
        method,
        p.ts(),
        k0,
        u,
        p.final_input(),
        y_nominal,
        Diagnostics::single_rate(preview as f64 * p.ts(), preview).with_notes(notes),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plants::from_spec;
    use crate::traj::default_step;

    /// ZPETC's previewed response is the zero-phase FIR `B^ust B_f^ust / B^ust(1)²` (2.14) of
    /// the reference, centred: checked from the discrete zeros alone, independently of the
    /// cascade the design runs.
    #[test]
    fn zpetc_response_is_the_zero_phase_fir_of_its_unstable_zeros() {
        for spec in ["stage-case8", "stage-case5", "stage-case2"] {
            let plant = from_spec(spec).unwrap();
            let r = default_step();
            let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
            let ff = design(Method::Zpetc, &p).unwrap();
            let dz = c2d_zoh_zpk(plant.zpk(), p.ts()).unwrap();
            let ust: Vec<Complex64> = dz
                .zeros()
                .iter()
                .copied()
                .filter(|z| z.norm() >= 1.0 - UNIT_CIRCLE_MARGIN)
                .collect();
            let nu = ust.len();
            let bust = Poly::from_roots(&ust).unwrap();
            let b1 = bust.eval(1.0);
            let mut fir = vec![0.0; 2 * nu + 1];
            for i in 0..=nu {
                for j in 0..=nu {
                    // B_f^ust has B^ust's coefficients reversed
                    fir[i + j] += bust.coeff(i) * bust.coeff(nu - j) / (b1 * b1);
                }
            }
            let h = r.final_value();
            let mut worst: f64 = 0.0;
            for (i, y) in ff.y_nominal.iter().enumerate() {
                let k = ff.k0 + i as i64;
                let want: f64 = fir
                    .iter()
                    .enumerate()
                    .map(|(m, c)| c * r.eval((k + m as i64 - nu as i64) as f64 * p.ts(), 0))
                    .sum();
                worst = worst.max((y - want).abs());
            }
            assert!(worst <= 1e-9 * h, "{spec}: {worst:e}");
            assert_eq!(ff.preview_samples as f64 * p.ts(), ff.preactuation_time);
        }
    }

    #[test]
    fn every_inverse_ends_at_the_final_value() {
        let plant = from_spec("stage-case8").unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        for m in [Method::Npzi, Method::Zpetc, Method::Zmetc] {
            let ff = design(m, &p).unwrap();
            let last = *ff.y_nominal.last().unwrap();
            assert!(
                (last - r.final_value()).abs() <= 1e-9 * r.final_value(),
                "{m:?}: {last:e}"
            );
        }
    }
}
