//! Multirate feedforward in modal form (Chapter 6).
//!
//! The plant is split into second-order modes (6.12)-(6.13) by partial fractions of its ZPK
//! form (complex pairs stay together; real poles are paired from the slowest up; an odd one is
//! a first-order mode), each realized in its own controllable canonical form (6.15). The PPTC
//! state trajectory in CCF coordinates is mapped to modal coordinates by `x_mf = T x_ccf`
//! (6.19). Two routes to `T` are computed and the one with the smaller residual of
//! `A_mf T = T A_ccf`, `T b_ccf = b_mf` is kept: the closed form `T = U_c W / b0`
//! (6.16)-(6.18) (our CCF (2.4) carries `b0` in `b_c`), and a least-squares solution of the
//! same linear conditions (Kronecker form, SVD). The selected mode (default: the one with the
//! slowest pole) then gets the two-sample multirate feedforward (6.26)-(6.29), whose lifted
//! input matrix is 2×2 and well conditioned whatever the plant order.
//!
//! The two-sample scheme makes the *selected mode* exact every two samples; the other modes
//! follow the same input only approximately. `pptc-modal` therefore checks the full output of
//! the design model at every frame and refuses ([`FfError::InexactModalFrames`]) when it misses
//! the reference by more than [`MODAL_FRAME_TOLERANCE`] of the move.
//!
//! Known limitation: the full-order lift is built from the CCF of the transfer function, whose
//! coefficients lose the plant for orders above about 10 at fast sampling (`test10`-`test16`
//! at 400 µs are refused as numerically singular). The plant itself is not that ill-posed: in
//! modal (diagonal) coordinates with equilibrated rows, `test16`'s 16-sample lift at 400 µs has a
//! condition number of about 5e9, and a 32-sample (minimum-norm) frame about 2e3
//! (`scripts/reachability_conditioning.py`). A full-order lift on a realization built from the
//! ZPK form, with the state trajectory mapped into it, is the route to exact PPTC there.

use super::error::{FfError, MODAL_FRAME_TOLERANCE};
use super::feedforward::{Diagnostics, Feedforward, nominal_output};
use super::lifted::LiftedPlant;
use super::method::Method;
use super::problem::{DEFAULT_TRUNCATION, Problem};
use super::stateref::StableInverse;
use crate::lti::LtiError;
use crate::lti::c2d::zoh_matrices;
use crate::poly::Poly;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;

/// One mode `(b1 s + b0) / (s² + a1 s + a0)` (or `b0 / (s + a0)` for a first-order one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// Numerator `s` coefficient (0 for first-order modes).
    pub b1: f64,
    /// Numerator constant.
    pub b0: f64,
    /// Denominator `s` coefficient (second order) or the pole's negative (first order).
    pub a1: f64,
    /// Denominator constant (second order; 0 for first order).
    pub a0: f64,
    /// Order (1 or 2).
    pub order: usize,
    /// Slowest pole modulus of the mode [rad/s].
    pub speed: f64,
}

impl Mode {
    /// `(A, b, c)` of (6.15).
    pub fn realization(&self) -> (DMatrix<f64>, DVector<f64>, Vec<f64>) {
        if self.order == 1 {
            return (
                DMatrix::from_element(1, 1, -self.a1),
                DVector::from_element(1, self.b0),
                vec![1.0],
            );
        }
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -self.a0, -self.a1]);
        if self.b0 != 0.0 {
            (
                a,
                DVector::from_vec(vec![0.0, self.b0]),
                vec![1.0, self.b1 / self.b0],
            )
        } else {
            (a, DVector::from_vec(vec![0.0, 1.0]), vec![0.0, self.b1])
        }
    }
}

/// The modal decomposition (6.12)-(6.13) of a strictly proper plant given by its ZPK form.
pub fn modes(zeros: &[Complex64], poles: &[Complex64], gain: f64) -> Result<Vec<Mode>, FfError> {
    let num = Poly::from_roots(zeros)?.scale(gain);
    let den = Poly::from_roots(poles)?;
    if num.degree() >= den.degree() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper {
            what: "the modal form",
        }));
    }
    let dden = den.derivative();
    let residue = |p: Complex64| num.eval_complex(p) / dden.eval_complex(p);
    let mut complex: Vec<Complex64> = poles.iter().copied().filter(|p| p.im > 0.0).collect();
    let mut reals: Vec<f64> = poles.iter().filter(|p| p.im == 0.0).map(|p| p.re).collect();
    reals.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    complex.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut out = Vec::new();
    for p in complex {
        let r = residue(p);
        // r/(s-p) + r̄/(s-p̄) = (2 Re r s - 2 Re(r p̄)) / (s² - 2 Re p s + |p|²)
        out.push(Mode {
            b1: 2.0 * r.re,
            b0: -2.0 * (r * p.conj()).re,
            a1: -2.0 * p.re,
            a0: p.norm_sqr(),
            order: 2,
            speed: p.norm(),
        });
    }
    let mut i = 0;
    while i < reals.len() {
        if i + 1 < reals.len() {
            let (p1, p2) = (reals[i], reals[i + 1]);
            let (b1, b0) = if p1 == p2 {
                // double pole: r1/(s-p) + r2/(s-p)² with q = den/(s-p)²
                let sq = Poly::from_descending(&[1.0, -p1]).powi(2);
                let (q, _) = den.div_rem(&sq)?;
                let (n0, q0) = (num.eval(p1), q.eval(p1));
                let r2 = n0 / q0;
                let r1 =
                    (num.derivative().eval(p1) * q0 - n0 * q.derivative().eval(p1)) / (q0 * q0);
                (r1, r2 - r1 * p1)
            } else {
                let r1 = residue(Complex64::new(p1, 0.0)).re;
                let r2 = residue(Complex64::new(p2, 0.0)).re;
                (r1 + r2, -(r1 * p2 + r2 * p1))
            };
            out.push(Mode {
                b1,
                b0,
                a1: -(p1 + p2),
                a0: p1 * p2,
                order: 2,
                speed: p1.abs().min(p2.abs()),
            });
            i += 2;
        } else {
            let p1 = reals[i];
            out.push(Mode {
                b1: 0.0,
                b0: residue(Complex64::new(p1, 0.0)).re,
                a1: -p1,
                a0: 0.0,
                order: 1,
                speed: p1.abs(),
            });
            i += 1;
        }
    }
    // modes from the slowest (the one the feedforward selects by default) to the fastest
    out.sort_by(|a, b| a.speed.total_cmp(&b.speed));
    Ok(out)
}

/// The block-diagonal realization `(A_mf, b_mf, c_mf)` of (6.12)-(6.15): one block per mode.
pub fn block_diagonal(modes: &[Mode]) -> (DMatrix<f64>, DVector<f64>, Vec<f64>) {
    let n: usize = modes.iter().map(|m| m.order).sum();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    let mut c = vec![0.0; n];
    let mut at = 0;
    for m in modes {
        let (am, bm, cm) = m.realization();
        let k = m.order;
        a.view_mut((at, at), (k, k)).copy_from(&am);
        b.rows_mut(at, k).copy_from(&bm);
        c[at..at + k].copy_from_slice(&cm);
        at += k;
    }
    (a, b, c)
}

/// The modal realization and the transformation from our CCF (2.4).
#[derive(Debug, Clone)]
pub struct ModalForm {
    /// The modes, slowest first.
    pub modes: Vec<Mode>,
    /// Block-diagonal `A_mf`.
    pub a: DMatrix<f64>,
    /// `b_mf`.
    pub b: DVector<f64>,
    /// `c_mf`.
    pub c: Vec<f64>,
    /// `x_mf = T x_ccf`.
    pub t: DMatrix<f64>,
    /// Which route gave `T` (`"UcW"` or `"least-squares"`) and its relative residual.
    pub route: &'static str,
    /// Relative residual of `A_mf T = T A_ccf`, `T b_ccf = b_mf`.
    pub residual: f64,
    /// Residual of the other route.
    pub other_residual: f64,
}

fn residual(
    a_mf: &DMatrix<f64>,
    b_mf: &DVector<f64>,
    a_c: &DMatrix<f64>,
    b_c: &DVector<f64>,
    t: &DMatrix<f64>,
) -> f64 {
    let r1 = (a_mf * t - t * a_c).norm() / (a_mf.norm() * t.norm()).max(f64::MIN_POSITIVE);
    let r2 = (t * b_c - b_mf).norm() / b_mf.norm().max(f64::MIN_POSITIVE);
    if r1.is_finite() && r2.is_finite() {
        r1 + r2
    } else {
        f64::INFINITY
    }
}

impl ModalForm {
    /// The modal form of `p`'s plant.
    pub fn new(p: &Problem) -> Result<Self, FfError> {
        let zpk = p.plant().zpk();
        let modes = modes(zpk.zeros(), zpk.poles(), zpk.gain())?;
        let (a, b, c) = block_diagonal(&modes);
        let n = b.len();
        let ccf = crate::lti::Ss::controllable_canonical(p.tf())?;
        let (ac, bc) = (ccf.a().clone(), ccf.b().clone());
        let b0 = bc[n - 1];
        // route 1: T = U_c W / b0 (6.16)-(6.18)
        let den = p.tf().den().monic();
        let mut uc = DMatrix::zeros(n, n);
        let mut col = b.clone();
        for j in 0..n {
            uc.set_column(j, &col);
            col = &a * &col;
        }
        let w = DMatrix::from_fn(n, n, |i, j| {
            let k = i + j + 1;
            if k < n {
                den.coeff(k)
            } else if k == n {
                1.0
            } else {
                0.0
            }
        });
        let t1 = &uc * &w / b0;
        // route 2: least squares of (I ⊗ A_mf - A_ccfᵀ ⊗ I) vec T = 0 and T b_ccf = b_mf
        let rows = n * n + n;
        let mut k = DMatrix::zeros(rows, n * n);
        let mut rhs = DVector::zeros(rows);
        let scale_a = a.norm().max(ac.norm()).max(f64::MIN_POSITIVE);
        for col_j in 0..n {
            for row_i in 0..n {
                let eq = col_j * n + row_i; // entry (i, j) of A_mf T - T A_c
                for l in 0..n {
                    k[(eq, l + col_j * n)] += a[(row_i, l)] / scale_a; // A_mf[i,l] T[l,j]
                    k[(eq, row_i + l * n)] -= ac[(l, col_j)] / scale_a; // T[i,l] A_c[l,j]
                }
            }
        }
        let sb = bc.norm().max(f64::MIN_POSITIVE);
        for row_i in 0..n {
            for l in 0..n {
                k[(n * n + row_i, row_i + l * n)] = bc[l] / sb;
            }
            rhs[n * n + row_i] = b[row_i] / sb;
        }
        let t2 = k
            .svd(true, true)
            .solve(&rhs, 1e-15)
            .map(|v| DMatrix::from_column_slice(n, n, v.as_slice()))
            .unwrap_or_else(|_| DMatrix::from_element(n, n, f64::NAN));
        let r1 = residual(&a, &b, &ac, &bc, &t1);
        let r2 = residual(&a, &b, &ac, &bc, &t2);
        let (t, route, res, other) = if r1 <= r2 {
            (t1, "UcW", r1, r2)
        } else {
            (t2, "least-squares", r2, r1)
        };
        Ok(ModalForm {
            modes,
            a,
            b,
            c,
            t,
            route,
            residual: res,
            other_residual: other,
        })
    }
}

/// The two-sample lifted model of one mode (6.24)-(6.27).
#[derive(Debug, Clone)]
pub struct ModeLift {
    /// `A_s²`.
    pub a: DMatrix<f64>,
    /// `[A_s b_s, b_s]`.
    pub b: DMatrix<f64>,
    /// Condition number of `b` (Table 6.2).
    pub condition: f64,
}

/// The two-sample lift of a mode at `ts` (first-order modes use one-sample frames).
pub fn lift_mode(m: &Mode, ts: f64) -> ModeLift {
    let (a, b, _) = m.realization();
    let (phi, gamma) = zoh_matrices(&a, &b, ts);
    let k = m.order;
    let (al, bl) = if k == 2 {
        let mut bl = DMatrix::zeros(2, 2);
        bl.set_column(0, &(&phi * &gamma));
        bl.set_column(1, &gamma);
        (&phi * &phi, bl)
    } else {
        (
            phi.clone(),
            DMatrix::from_column_slice(1, 1, gamma.as_slice()),
        )
    };
    let sv = bl.singular_values();
    let condition = sv.max() / sv.min();
    ModeLift {
        a: al,
        b: bl,
        condition,
    }
}

/// MRFF on the selected mode (default the slowest) of the PPTC trajectory (`mrff-modal`,
/// `pptc-modal`), or on the plant approximated by that mode alone (`mrff-2nd-approx`).
pub fn design(p: &Problem, method: Method) -> Result<Feedforward, FfError> {
    let tf = p.tf();
    let n = tf.order();
    p.reference().check_smooth(n, n)?;
    let mf = ModalForm::new(p)?;
    let sel = p.settings().modal_mode;
    if sel >= mf.modes.len() {
        return Err(FfError::InvalidArgument(format!(
            "modal_mode = {sel}: the modal form has {} modes (0 is the slowest)",
            mf.modes.len()
        )));
    }
    let mode = mf.modes[sel];
    let k = mode.order;
    let lift = lift_mode(&mode, p.ts());
    let frame = k; // samples per frame
    let h = frame as f64 * p.ts();
    // the selected mode's offset in x_mf
    let offset: usize = mf.modes[..sel].iter().map(|m| m.order).sum();
    let i_stop = ((p.t_stop() / h) - 1e-9).ceil().max(1.0) as i64;
    let (states, i0, notes): (Vec<Vec<f64>>, i64, Vec<String>) = if method == Method::Mrff2ndApprox
    {
        // (6.41): the mode alone as the plant, its own state trajectory x = [x1, x1']
        let (am, bm, cm) = mode.realization();
        let num = Poly::new(cm.iter().map(|c| c * bm[k - 1]).collect());
        let den = if k == 2 {
            Poly::new(vec![mode.a0, mode.a1, 1.0])
        } else {
            Poly::new(vec![mode.a1, 1.0])
        };
        let _ = am;
        let approx = crate::lti::Tf::new(num, den)?;
        let inv = StableInverse::new(&approx, k)?;
        let grid = inv.evaluate(p.reference(), 0.0, h, (i_stop + 1) as usize, k)?;
        // in the mode's CCF (6.15): x = [x1, x1'] scaled by b0 as in (2.4)
        let st = (0..grid.len()).map(|i| grid.at(i).to_vec()).collect();
        (
            st,
            0,
            vec!["the plant approximated by its slowest mode alone (6.41)".into()],
        )
    } else {
        let inv = StableInverse::with_zeros(tf, p.plant().zpk().zeros(), n)?;
        let pre = match (p.preactuation(), inv.preactuation_rate()) {
            (Some(t), _) => t,
            (None, Some(sigma)) => (10.0 / DEFAULT_TRUNCATION).ln() / sigma,
            (None, None) => 0.0,
        };
        let i0 = -((pre / h) - 1e-9).ceil() as i64;
        let len = (i_stop - i0 + 1) as usize;
        let grid = inv.evaluate(p.reference(), i0 as f64 * h, h, len, n)?;
        let st = (0..grid.len())
            .map(|i| {
                let x = DVector::from_column_slice(grid.at(i));
                let xm = &mf.t * x;
                xm.rows(offset, k).iter().copied().collect()
            })
            .collect();
        (
            st,
            i0,
            vec![format!(
                "mode {} of {} selected ((b1 s + b0)/(s² + a1 s + a0) = ({:.4e} s + {:.4e})/(s² + {:.4e} s + {:.4e})); T by {} (residual {:.1e}, other route {:.1e})",
                sel + 1,
                mf.modes.len(),
                mode.b1,
                mode.b0,
                mode.a1,
                mode.a0,
                mf.route,
                mf.residual,
                mf.other_residual
            )],
        )
    };
    let lu = lift.b.clone().full_piv_lu();
    let mut u = Vec::with_capacity((states.len() - 1) * frame);
    for w in states.windows(2) {
        let from = DVector::from_column_slice(&w[0]);
        let to = DVector::from_column_slice(&w[1]);
        let rhs = to - &lift.a * from;
        let sol = lu.solve(&rhs).ok_or_else(|| {
            FfError::Internal(format!(
                "{}: the lifted input matrix (condition {:.3e}) could not be solved",
                method.name(),
                lift.condition
            ))
        })?;
        u.extend(sol.iter());
    }
    let y_nominal = nominal_output(p.plant(), p.ts(), &u)?;
    if method == Method::PptcModal {
        check_frames(p, &y_nominal, i0 * frame as i64, frame)?;
    }
    let diagnostics = Diagnostics {
        lifted_condition_number: Some(lift.condition),
        ..Diagnostics::frames(frame, (-i0).max(0) as f64 * h, frame).with_notes(notes)
    };
    Feedforward::new(
        method,
        p.ts(),
        i0 * frame as i64,
        u,
        p.final_input(),
        y_nominal,
        diagnostics,
    )
}

/// `pptc-modal` promises PPTC's exactness at the frames: the full output of the design model
/// is checked at every frame against the reference, and the design refused with the measured
/// error and the full-order lift's condition number when it exceeds
/// [`MODAL_FRAME_TOLERANCE`] of the move. The modal scheme makes the *selected mode*
/// exact every frame (Table 6.1); the other modes follow only approximately, which is
/// negligible on `ch6` but not on high-order plants with strong flexible modes.
fn check_frames(p: &Problem, y: &[f64], k0: i64, frame: usize) -> Result<(), FfError> {
    let height = p.move_height();
    let error = y
        .iter()
        .enumerate()
        .step_by(frame)
        .map(|(i, yi)| (p.reference().eval((k0 + i as i64) as f64 * p.ts(), 0) - yi).abs())
        .fold(0.0, f64::max);
    if error <= MODAL_FRAME_TOLERANCE * height {
        return Ok(());
    }
    let ccf_condition = match LiftedPlant::new(p.tf(), p.ts()) {
        Ok(l) => Some(l.condition_number()),
        Err(_) => None,
    };
    Err(FfError::InexactModalFrames {
        error,
        height,
        ccf_condition,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plants::from_spec;
    use crate::traj::default_step;

    #[test]
    fn ch6_modes_and_lift_match_6_34_to_6_40_and_table_6_2() {
        let plant = from_spec("ch6").unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let mf = ModalForm::new(&p).unwrap();
        let (m1, m2) = (mf.modes[0], mf.modes[1]);
        // (6.34): 2.427/(s² + 2.101 s), (6.35): 1.105/(s² + 10.89 s + 3.665e4)
        assert!((m1.b0 - 2.427).abs() < 0.005 * 2.427, "{m1:?}");
        assert!((m1.a1 - 2.101).abs() < 1e-9 && m1.a0.abs() < 1e-9);
        assert!(m1.b1.abs() < 0.01 * m1.b0, "{m1:?}");
        assert!((m2.b0 - 1.105).abs() < 0.005 * 1.105, "{m2:?}");
        assert!((m2.a1 - 10.89).abs() < 1e-9 && (m2.a0 - 3.665e4).abs() < 1e-6);
        assert!(mf.residual < 1e-9, "{}", mf.residual);
        // c_ccf = c_mf T (6.20)
        let ccf = crate::lti::Ss::controllable_canonical(plant.tf()).unwrap();
        let cmf = nalgebra::RowDVector::from_row_slice(&mf.c);
        let back = &cmf * &mf.t;
        for j in 0..4 {
            assert!(
                (back[j] - ccf.c()[j]).abs() <= 1e-6 * ccf.c()[0].abs().max(ccf.c()[j].abs()),
                "{j}: {} vs {}",
                back[j],
                ccf.c()[j]
            );
        }
        // (6.40) and Table 6.2
        let l = lift_mode(&m1, 400e-6);
        let want_a = [1.00, 7.99e-4, 0.0, 0.998];
        let want_b = [5.82e-7, 1.94e-7, 9.69e-4, 9.70e-4];
        for (i, (x, y)) in [l.a[(0, 0)], l.a[(0, 1)], l.a[(1, 0)], l.a[(1, 1)]]
            .iter()
            .zip(want_a)
            .enumerate()
        {
            assert!(
                (x - y).abs() <= 0.005 * y.abs().max(1e-12) + 1e-12,
                "A[{i}] {x} vs {y}"
            );
        }
        for (i, (x, y)) in [l.b[(0, 0)], l.b[(0, 1)], l.b[(1, 0)], l.b[(1, 1)]]
            .iter()
            .zip(want_b)
            .enumerate()
        {
            assert!((x - y).abs() <= 0.005 * y.abs(), "B[{i}] {x} vs {y}");
        }
        assert!(
            (l.condition - 5.00e3).abs() <= 0.02 * 5.00e3,
            "{}",
            l.condition
        );
        let ccf_cond = crate::ff::LiftedPlant::new(plant.tf(), 400e-6)
            .unwrap()
            .condition_number();
        assert!((ccf_cond - 1.36e11).abs() <= 0.02 * 1.36e11, "{ccf_cond:e}");
    }
}
