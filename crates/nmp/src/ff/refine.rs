//! One step of iterative refinement of PPTC's modal-lift table (2.38), its residuals in
//! double-double arithmetic: where the block-modal output cancels, the frames met to the last
//! digit on the double-precision model.
//!
//! The block-modal output is a sum over the blocks, `y = Σ_B c_B z_B`, and where the relative
//! degree is high its partial fractions cancel above the slowest pole: on an all-pole plant of
//! order 9 (two integrators, modes at 1.05, 4.75 and 831 Hz, a real pole at 5.3 rad/s)
//! `Σ_B |N_B/d_B| / |P|` at `jω` is 2.5e6 at 100 rad/s and 2.7e8 at 215 rad/s. Every rounding
//! of a block's state (of its target, of the solve, of the model's coefficients) reaches the
//! output amplified that much: tables exact on the double-precision model to 5e-10 of the move
//! missed the plant by 5e-9, and the same check could not tell.
//!
//! What the output of the plant is at a frame does not need `c` to be accurate: the state of
//! block `B` is `[w_B, w_B', …]` with `w_B = u/d_B(ρ)` (the blocks' denominators, products of
//! the real factors of the poles), so if the plant's state at frame `i` is the desired one,
//! `z_i = z_d[i]` with `z_d = R_B(ρ) x1 / b0` (2.23)-(2.34), its output is the desired output
//! exactly, and otherwise it misses by `c (z_i - z_d[i])`, a product of `c` with a small
//! difference. Both `z_i` and `z_d[i]` are computed here in double-double (about 32 digits):
//! the ZOH of each block (2.35) from its denominator multiplied out in double-double, lifted
//! to the frame, stepped under the table; the target through the other blocks' factors as
//! the state map of the block-modal lift (`modal_lift`, which refines through this file) does. The residual of each
//! frame, its target less the state the table's earlier frames (already corrected) and its own
//! inputs bring, is rounded to double and solved by the lift's own factorization for the
//! minimum-norm correction (the same backward-stable solve as the design, on a right-hand
//! side as small as the design's misses). What is left is the table's own rounding, which the
//! next frame corrects again.

pub(crate) use crate::linalg::dd::{Dd, DdMat};
use nalgebra::{DMatrix, DVector};

/// The coefficients (ascending, monic) of a product of real factors `s + a1` / `s² + a1 s +
/// a0`, multiplied out in double-double.
pub(crate) fn factor_product(factors: &[crate::lti::block_modal::Factor]) -> Vec<Dd> {
    let mut p = vec![Dd::new(1.0)];
    for f in factors {
        let q: Vec<Dd> = if f.order == 2 {
            vec![Dd::new(f.a0), Dd::new(f.a1), Dd::new(1.0)]
        } else {
            vec![Dd::new(f.a1), Dd::new(1.0)]
        };
        let mut out = vec![Dd::ZERO; p.len() + q.len() - 1];
        for (i, a) in p.iter().enumerate() {
            for (j, b) in q.iter().enumerate() {
                out[i + j] = out[i + j].add(a.mul(*b));
            }
        }
        p = out;
    }
    p
}

/// A real factor applied as a differential operator to a vector of derivatives, in
/// double-double (as [`crate::lti::block_modal::Factor::apply`]).
pub(crate) fn apply_factor(f: &crate::lti::block_modal::Factor, d: &[Dd]) -> Vec<Dd> {
    if f.order == 2 {
        (0..d.len().saturating_sub(2))
            .map(|k| d[k + 2].add(d[k + 1].mul_f64(f.a1)).add(d[k].mul_f64(f.a0)))
            .collect()
    } else {
        (0..d.len().saturating_sub(1))
            .map(|k| d[k + 1].add(d[k].mul_f64(f.a1)))
            .collect()
    }
}

/// One block of the double-double lifted model: rows `at..at + k` of the state.
#[derive(Debug, Clone)]
pub(crate) struct DdBlock {
    pub(crate) at: usize,
    /// `Φ_B^N` (`k × k`).
    pub(crate) a_lift: DdMat,
    /// `B_{N,B} = [Φ_B^{N-1}Γ_B … Γ_B]` (`k × N`).
    pub(crate) b_lift: DdMat,
}

/// The block-modal model lifted to frames of `N` samples, in double-double, block by block.
#[derive(Debug, Clone)]
pub(crate) struct DdLift {
    pub(crate) n: usize,
    pub(crate) frame: usize,
    pub(crate) blocks: Vec<DdBlock>,
}

impl DdLift {
    /// `z ← Φ^N z + B_N u` (the frame's `N` inputs).
    pub(crate) fn step(&self, z: &[Dd], u: &[f64]) -> Vec<Dd> {
        let mut out = vec![Dd::ZERO; self.n];
        for b in &self.blocks {
            let k = b.a_lift.n;
            let zb = &z[b.at..b.at + k];
            let free = b.a_lift.mul_vec(zb);
            for (i, o) in out[b.at..b.at + k].iter_mut().enumerate() {
                let row = &b.b_lift.v[i * self.frame..(i + 1) * self.frame];
                *o = row
                    .iter()
                    .zip(u)
                    .fold(free[i], |acc, (g, uj)| acc.add(g.mul_f64(*uj)));
            }
        }
        out
    }
}

/// The double-double ZOH of one balanced block `[A_B T, b_B T; 0, 0]`: `A_B` the companion
/// matrix of `den` (ascending, monic) balanced by `d` (`z = D z̃`), `b_B = e_k / d_k`.
pub(crate) fn block_zoh(den: &[Dd], d: &[f64], ts: f64) -> (DdMat, Vec<Dd>) {
    let k = den.len() - 1;
    let mut m = DdMat::zeros(k + 1, k + 1);
    for i in 0..k.saturating_sub(1) {
        // ż_i = z_{i+1}: in the balanced coordinates z̃_i' = (d_{i+1}/d_i) z̃_{i+1}
        m.set(i, i + 1, Dd::new(d[i + 1] / d[i] * ts));
    }
    for j in 0..k {
        m.set(k - 1, j, den[j].neg().mul_f64(d[j] / d[k - 1] * ts));
    }
    m.set(k - 1, k, Dd::new(ts / d[k - 1]));
    let e = m.expm();
    let mut phi = DdMat::zeros(k, k);
    for i in 0..k {
        for j in 0..k {
            phi.set(i, j, e.at(i, j));
        }
    }
    let gamma = (0..k).map(|i| e.at(i, k)).collect();
    (phi, gamma)
}

/// The lift of a block's ZOH `(Φ_B, Γ_B)` to frames of `frame` samples.
pub(crate) fn lift_block(at: usize, phi: &DdMat, gamma: &[Dd], frame: usize) -> DdBlock {
    let k = phi.n;
    let mut b_lift = DdMat::zeros(k, frame);
    let mut col = gamma.to_vec();
    for j in (0..frame).rev() {
        for (i, v) in col.iter().enumerate() {
            b_lift.set(i, j, *v);
        }
        if j > 0 {
            col = phi.mul_vec(&col);
        }
    }
    DdBlock {
        at,
        a_lift: phi.pow(frame),
        b_lift,
    }
}

/// The double-precision frame recursion `(Φ^N, B_N, z0, u, offset) ↦ c z_i` at the frame
/// boundaries of `z ← Φ^N z + B_N (u_i - offset)` that [`frame_misses`] steps the resting
/// tail's deviation with.
pub(crate) type TailOutputs<'a> =
    dyn Fn(&DMatrix<f64>, &DMatrix<f64>, DVector<f64>, &[f64], f64) -> Vec<f64> + 'a;

/// The largest miss of the plant's output against the desired trajectory's, `|c (z_i -
/// z_d[i])|`, over every frame boundary of the table `u` (whole frames) and the one after it,
/// on the double-double model from the first target (`target(i)` the desired state at frame
/// `i`), stepped in double-double up to frame `settled`. From there the desired output is the
/// final value, `c z_d[i] = c z_eq` with `z_eq` the rest state that the inputs `u_eq` hold, and
/// the miss is `c δ_i` with `δ = z - z_eq`, which obeys `δ ← Φ^N δ + B_N (u_i - u_eq)`
/// exactly: small, it is stepped in double (`tail_outputs`, `modal_lift`'s frame
/// recursion, blocks of frames where the inputs repeat), its rounding relative to itself.
/// Infinite where an output is not finite.
#[allow(clippy::too_many_arguments)]
pub(crate) fn frame_misses(
    lift: &DdLift,
    target: &dyn Fn(usize) -> Vec<Dd>,
    settled: usize,
    z_eq: &[Dd],
    u_eq: f64,
    u: &[f64],
    c: &[f64],
    tail_outputs: &TailOutputs<'_>,
) -> f64 {
    let nf = lift.frame;
    let frames = u.len() / nf;
    let settled = settled.min(frames);
    let miss = |z: &[Dd], t: &[Dd]| -> f64 {
        z.iter()
            .zip(t)
            .zip(c)
            .map(|((a, b), c)| c * a.sub(*b).to_f64())
            .sum::<f64>()
            .abs()
    };
    let worst = |w: f64, m: f64| {
        if m.is_nan() || w.is_nan() {
            f64::NAN
        } else {
            w.max(m)
        }
    };
    let mut z = target(0);
    let mut w = if settled == 0 { miss(&z, z_eq) } else { 0.0 };
    for i in 0..settled {
        z = lift.step(&z, &u[i * nf..(i + 1) * nf]);
        let m = if i + 1 < settled {
            miss(&z, &target(i + 1))
        } else {
            miss(&z, z_eq)
        };
        w = worst(w, m);
    }
    if settled < frames {
        let n = lift.n;
        let (mut a, mut b) = (DMatrix::zeros(n, n), DMatrix::zeros(n, nf));
        for blk in &lift.blocks {
            let k = blk.a_lift.n;
            for i in 0..k {
                for j in 0..k {
                    a[(blk.at + i, blk.at + j)] = blk.a_lift.at(i, j).to_f64();
                }
                for j in 0..nf {
                    b[(blk.at + i, j)] = blk.b_lift.at(i, j).to_f64();
                }
            }
        }
        let d = DVector::from_iterator(n, z.iter().zip(z_eq).map(|(a, b)| a.sub(*b).to_f64()));
        // its first output is frame `settled`'s, already counted
        for m in tail_outputs(&a, &b, d, &u[settled * nf..frames * nf], u_eq) {
            w = worst(w, m.abs());
        }
    }
    if w.is_finite() { w } else { f64::INFINITY }
}

/// The outcome of a refinement: the corrected table, and at every frame boundary of the
/// table (and the one after it) the plant's output less the desired trajectory's,
/// `c (z_i - z_d[i])`.
#[derive(Debug, Clone)]
pub(crate) struct Refined {
    pub(crate) u: Vec<f64>,
    pub(crate) output_miss: Vec<f64>,
}

/// The refinement of the module documentation: `targets` the desired states at the frames
/// (`frames + 1` of them), `u` the table to correct (whole frames), `solve` the lift's
/// minimum-norm solve of `B_N Δu = r`, `c` the output row.
pub(crate) fn refine(
    lift: &DdLift,
    targets: &[Vec<Dd>],
    u: &[f64],
    c: &[f64],
    solve: impl Fn(&DVector<f64>) -> Option<DVector<f64>>,
) -> Option<Refined> {
    let nf = lift.frame;
    let frames = u.len() / nf;
    if targets.len() < frames + 1 {
        return None;
    }
    let umax = crate::linalg::max_abs(u, 0.0);
    let mut out = u.to_vec();
    let mut z = targets[0].clone();
    let mut miss = Vec::with_capacity(frames + 1);
    let output_miss = |z: &[Dd], t: &[Dd]| -> f64 {
        z.iter()
            .zip(t)
            .zip(c)
            .map(|((a, b), c)| c * a.sub(*b).to_f64())
            .sum()
    };
    miss.push(0.0);
    for i in 0..frames {
        let chunk = &mut out[i * nf..(i + 1) * nf];
        let reached = lift.step(&z, chunk);
        let rhs = DVector::from_iterator(
            lift.n,
            targets[i + 1]
                .iter()
                .zip(&reached)
                .map(|(t, r)| t.sub(*r).to_f64()),
        );
        if rhs.iter().any(|v| *v != 0.0) {
            let du = solve(&rhs)?;
            // corrections below a thousandth of the table's last digit change nothing a
            // double can hold (and would leave a resting input of zero not quite zero)
            if du.iter().any(|d| d.abs() > 1e-3 * f64::EPSILON * umax) {
                for (v, d) in chunk.iter_mut().zip(du.iter()) {
                    *v += d;
                }
                z = lift.step(&z, chunk);
            } else {
                z = reached;
            }
        } else {
            z = reached;
        }
        miss.push(output_miss(&z, &targets[i + 1]));
    }
    if out.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(Refined {
        u: out,
        output_miss: miss,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_double_keeps_what_double_loses() {
        let a = Dd::new(1.0).add(Dd::new(1e-20));
        assert_eq!(a.sub(Dd::new(1.0)).to_f64(), 1e-20);
        let third = Dd::new(1.0).div_f64(3.0);
        let back = third.mul_f64(3.0).sub(Dd::new(1.0)).to_f64();
        assert!(back.abs() < 1e-31, "{back:e}");
    }

    #[test]
    fn expm_of_a_rotation() {
        let w = 0.7;
        let mut m = DdMat::zeros(2, 2);
        m.set(0, 1, Dd::new(w));
        m.set(1, 0, Dd::new(-w));
        let e = m.expm();
        assert!((e.at(0, 0).to_f64() - w.cos()).abs() < 1e-16);
        assert!((e.at(0, 1).to_f64() - w.sin()).abs() < 1e-16);
    }
}
