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

use super::{Feedforward, FfError, Method, Problem, nominal_output};
use crate::lti::{Discrete, Domain, Ss, Tf, c2d_zoh_zpk};
use crate::poly::Poly;
use nalgebra::DVector;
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
    let dz = c2d_zoh_zpk(p.plant.zpk(), p.ts)?;
    let n = dz.poles().len();
    let (st, ust): (Vec<Complex64>, Vec<Complex64>) = dz
        .zeros()
        .iter()
        .partition(|z| z.norm() < 1.0 - UNIT_CIRCLE_MARGIN);
    let (ns, nu) = (st.len(), ust.len());
    let a = Poly::from_roots(dz.poles())?;
    let bst = Poly::from_roots(&st)?;
    let bust = Poly::from_roots(&ust)?;
    let bf = Poly::new(bust.coeffs().iter().rev().copied().collect());
    let b1 = bust.eval(1.0);
    let k = dz.gain();
    let (num, den_core, q, preview) = match method {
        Method::Npzi => (a.clone(), bst.scale(k * b1), n - ns, n - ns),
        Method::Zpetc => (&a * &bf, bst.scale(k * b1 * b1), n + nu - ns, n - ns),
        Method::Zmetc => (a.clone(), (&bst * &bf).scale(k), n - ns - nu, n - ns - nu),
        Method::Tsa => {
            // (3.1): 1/B^ust ≈ Σ_{k ≤ m_T} α_k z^k / (B^ust(1) Σ α_k), the truncated Taylor
            // series about z = 0 (an FIR in the future samples), m_T from the budget
            let q = n - ns;
            let total = p.finite_preactuation_frames() * n;
            let m_t = total.saturating_sub(q);
            let alpha = inverse_series(&bust, m_t + 1);
            let sum: f64 = alpha.iter().sum();
            let fir = Poly::new(alpha);
            (&a * &fir, bst.scale(k * b1 * sum), q + m_t, q + m_t)
        }
        _ => {
            return Err(FfError::Internal(format!(
                "{} is not a single-rate inverse",
                method.name()
            )));
        }
    };
    let den = &den_core * &Poly::monomial(q);
    let filter = Tf::with_domain(num, den, Discrete::new(p.ts)?)?;
    debug_assert!(filter.domain().ts().is_some());
    let ss = Ss::from_tf(&filter)?;
    // u[k] = F r[k + preview], from rest; k from -preview to the end of the window
    let k0 = -(preview as i64);
    let k1 = p.sample_ceil(p.t_stop);
    let len = (k1 - k0) as usize;
    let mut x = DVector::zeros(ss.order());
    let mut u = Vec::with_capacity(len);
    for i in 0..len {
        let k = k0 + i as i64;
        let rk = p.reference.eval((k + preview as i64) as f64 * p.ts, 0);
        u.push((ss.c() * &x)[0] + ss.d() * rk);
        x = ss.a() * &x + ss.b() * rk;
    }
    let y_nominal = nominal_output(p.plant, p.ts, &u)?;
    Ok(Feedforward {
        method,
        ts: p.ts,
        k0,
        u,
        u_final: p.final_input(),
        y_nominal,
        frame_samples: 1,
        preactuation_time: preview as f64 * p.ts,
        preview_samples: preview,
        lifted_condition_number: None,
        lifted_condition_number_balanced: None,
        shift: None,
        notes: vec![format!(
            "{ns} stable and {nu} unstable discrete zeros; q = {q}, preview {preview} samples"
        )],
    })
}
