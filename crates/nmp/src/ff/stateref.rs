//! State trajectory generation by stable inversion and time-axis reversal (2.23)-(2.34).
//!
//! With the controllable canonical form (2.4) the desired state is
//! `x_d = [x1, ρ x1, …, ρ^{n-1} x1]` with `x1 = r / B(ρ)` (2.26), `B(0) = 1`. The filter
//! `1/B(s)` is split (2.29) into a stable part `F^st = P/B_s` and an unstable part
//! `F^ust = Q/B_u` by solving the Bezout identity `P B_u + Q B_s = 1` (a Sylvester system,
//! solved in a scaled variable), which handles real, complex and repeated zeros alike without
//! partial fractions. Each part is realized as `w' = A w + b r`, `y = c w`:
//!
//! - the stable part runs forward from rest before the motion (2.31)-(2.32);
//! - the unstable part is the bounded (anti-causal) solution of the same equation, obtained by
//!   integrating backward in time (2.33) from its exact steady state `-A⁻¹ b r_end` after the
//!   motion, where the reference is constant. Backward, `e^{-A h}` is a contraction.
//!
//! Both integrations are exact and O(N): on each step the reference is one polynomial piece,
//! whose derivative chain `z = [r, r', …, r^{(d)}]` obeys `z' = J z` exactly, so the augmented
//! system `[[A, b e₁ᵀ], [0, J]]` is discretized once by a matrix exponential. No convolution.
//! Derivatives of `x1` follow from the Markov parameters:
//! `x1^{(i)} = Σ_parts c A^i w + Σ_{j<i} c A^{i-1-j} b r^{(j)}`.

use super::error::FfError;
use crate::linalg::dot;
use crate::lti::{Continuous, Domain, Ss, Tf};
use crate::poly::Poly;
use crate::traj::PiecewisePolynomial;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// One part (stable or unstable) of `1/B(s)`.
#[derive(Debug, Clone)]
struct Part {
    a: DMatrix<f64>,
    b: DVector<f64>,
    /// `c A^i`, `i = 0..=max_derivative`.
    c_pows: Vec<Vec<f64>>,
    /// `c A^k b`, `k = 0..max_derivative`.
    markov: Vec<f64>,
    anti_causal: bool,
}

/// The stable inversion of `1/B(s)` for the state trajectory.
#[derive(Debug, Clone)]
pub struct StableInverse {
    parts: Vec<Part>,
    /// `B_norm = beta · B_s · B_u` with monic factors.
    beta: f64,
    max_derivative: usize,
    zeros: Vec<Complex64>,
}

/// Values of `x1, x1', …` on a uniform time grid `t_k = t0 + k h`. From `rest_from` on, the
/// trajectory rests exactly at `[r_end, 0, …, 0]` and is not stored point by point.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeGrid {
    /// First grid time.
    pub t0: f64,
    /// Grid step.
    pub h: f64,
    /// Number of derivatives per point (`x1` … `x1^{(stride-1)}`).
    pub stride: usize,
    /// Point-major values of the points before `rest_from`.
    pub data: Vec<f64>,
    /// Number of grid points.
    pub points: usize,
    /// First point from which the trajectory rests.
    pub rest_from: usize,
    /// The resting value.
    pub rest: Vec<f64>,
}

impl DerivativeGrid {
    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.points
    }
    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.points == 0
    }
    /// The values at point `k`.
    pub fn at(&self, k: usize) -> &[f64] {
        if k < self.rest_from {
            &self.data[k * self.stride..(k + 1) * self.stride]
        } else {
            &self.rest
        }
    }
    /// Time of point `k`.
    pub fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.h
    }
}

/// Relative tolerance for a zero to count as lying on the imaginary axis.
pub const IMAGINARY_AXIS_TOLERANCE: f64 = 1e-9;

impl StableInverse {
    /// The stable inversion of `1/B(s)` where `B` is the numerator of `plant` normalized to
    /// `B(0) = 1` (2.2), providing derivatives of `x1` up to order `max_derivative - 1`.
    pub fn new(plant: &Tf<Continuous>, max_derivative: usize) -> Result<Self, FfError> {
        let zeros = plant.num().roots()?;
        Self::with_zeros(plant, &zeros, max_derivative)
    }

    /// As [`StableInverse::new`] with the zeros of `B` given (from a ZPK model, which keeps
    /// repeated zeros exact; recomputed from coefficients, a `k`-fold zero is only known to
    /// about `ε^{1/k}`).
    pub fn with_zeros(
        plant: &Tf<Continuous>,
        zeros: &[Complex64],
        max_derivative: usize,
    ) -> Result<Self, FfError> {
        let num = plant.num();
        let b0 = num.coeff(0);
        if b0 == 0.0 {
            return Err(FfError::Lti(crate::lti::LtiError::CcfZeroAtOrigin));
        }
        let bn = num.scale(1.0 / b0);
        let zeros = zeros.to_vec();
        for z in &zeros {
            if Continuous.is_marginal(*z, IMAGINARY_AXIS_TOLERANCE) {
                return Err(FfError::ZeroOnImaginaryAxis { re: z.re, im: z.im });
            }
        }
        let m = zeros.len();
        let beta = bn.leading();
        let mut parts = Vec::new();
        if m > 0 {
            let stable: Vec<Complex64> = zeros.iter().copied().filter(|z| z.re < 0.0).collect();
            let unstable: Vec<Complex64> = zeros.iter().copied().filter(|z| z.re > 0.0).collect();
            let sigma = crate::lti::ss::geometric_radius(&zeros);
            let scaled =
                |v: &[Complex64]| -> Vec<Complex64> { v.iter().map(|z| z / sigma).collect() };
            let bs = Poly::from_roots(&scaled(&stable))?;
            let bu = Poly::from_roots(&scaled(&unstable))?;
            let (p, q) = bezout(&bs, &bu)?;
            let ns = stable.len() as i32;
            let nu = unstable.len() as i32;
            let mi = m as i32;
            // undo the scaling s = σ ŝ
            let bs_s = bs.scale_variable(1.0 / sigma).scale(sigma.powi(ns));
            let bu_s = bu.scale_variable(1.0 / sigma).scale(sigma.powi(nu));
            if ns > 0 {
                let p_s = p.scale_variable(1.0 / sigma).scale(sigma.powi(ns - mi));
                parts.push(Part::new(&Tf::new(p_s, bs_s)?, false, max_derivative)?);
            }
            if nu > 0 {
                let q_s = q.scale_variable(1.0 / sigma).scale(sigma.powi(nu - mi));
                parts.push(Part::new(&Tf::new(q_s, bu_s)?, true, max_derivative)?);
            }
        }
        Ok(StableInverse {
            parts,
            beta,
            max_derivative,
            zeros,
        })
    }

    /// Zeros of `B(s)`.
    pub fn zeros(&self) -> &[Complex64] {
        &self.zeros
    }

    /// The slowest decay rate of the anti-causal part, `min Re ζ` over unstable zeros (the
    /// preactuation decays as `e^{σ t}` for `t → -∞`); `None` without unstable zeros.
    pub fn preactuation_rate(&self) -> Option<f64> {
        self.zeros
            .iter()
            .filter(|z| z.re > 0.0)
            .map(|z| z.re)
            .min_by(|a, b| a.total_cmp(b))
    }

    /// The slowest decay of the causal part after the motion, `min |Re ζ|` over stable zeros.
    pub fn postactuation_rate(&self) -> Option<f64> {
        self.zeros
            .iter()
            .filter(|z| z.re < 0.0)
            .map(|z| -z.re)
            .min_by(|a, b| a.total_cmp(b))
    }

    /// `x1, x1', …, x1^{(count-1)}` (`count ≤ max_derivative`) on `t_k = t0 + k h`,
    /// `k = 0..len`, for the reference `r`. Requires `t0 ≤ r.start()`.
    pub fn evaluate(
        &self,
        r: &PiecewisePolynomial,
        t0: f64,
        h: f64,
        len: usize,
        count: usize,
    ) -> Result<DerivativeGrid, FfError> {
        if count > self.max_derivative {
            return Err(FfError::Internal(format!(
                "asked for {count} derivatives of x1, prepared for {}",
                self.max_derivative
            )));
        }
        if !(h > 0.0 && h.is_finite()) || len == 0 {
            return Err(FfError::Internal("empty or invalid grid".into()));
        }
        if t0 > r.start() {
            return Err(FfError::Internal(format!(
                "grid starts at {t0} s, after the motion ({} s)",
                r.start()
            )));
        }
        let end = r.end();
        let snap = 1e-9 * h;
        let d = r.degree() + 1;
        let k_end = (0..len)
            .find(|&k| t0 + k as f64 * h >= end - snap)
            .unwrap_or(len);
        // integrate each part; it rests exactly from some index on
        let integrated: Vec<(Vec<f64>, usize)> = self
            .parts
            .iter()
            .map(|part| part.integrate(r, t0, h, len, d))
            .collect();
        let rest_from = integrated.iter().map(|(_, k)| *k).fold(k_end, usize::max);
        let mut data = vec![0.0; rest_from * count];
        // reference derivatives before the end of the motion (zero before it starts)
        let mut rd = vec![0.0; k_end * count];
        for k in 0..k_end {
            let t = t0 + k as f64 * h;
            if t >= r.start() {
                r.derivatives_on(r.piece_at(t), t, &mut rd[k * count..(k + 1) * count]);
            }
        }
        for (part, (ws, part_rest)) in self.parts.iter().zip(&integrated) {
            let p = part.a.nrows();
            for k in 0..rest_from.min(*part_rest) {
                let w = &ws[k * p..(k + 1) * p];
                let out = &mut data[k * count..(k + 1) * count];
                if k >= k_end {
                    // deviation form after the motion: x1^(i) = [i = 0] r_end + c A^i ε / β
                    // (the parts' static outputs sum to β r_end since B(0) = 1; r_end is added
                    // exactly below)
                    if w.iter().any(|v| *v != 0.0) {
                        for (i, o) in out.iter_mut().enumerate() {
                            *o += dot(&part.c_pows[i], w);
                        }
                    }
                    continue;
                }
                for (i, o) in out.iter_mut().enumerate() {
                    let mut v = dot(&part.c_pows[i], w);
                    for j in 0..i {
                        v += part.markov[i - 1 - j] * rd[k * count + j];
                    }
                    *o += v;
                }
            }
        }
        if self.parts.is_empty() {
            // no zeros: x1 = r itself
            for k in 0..rest_from {
                let t = t0 + k as f64 * h;
                r.derivatives_on(r.piece_at(t), t, &mut data[k * count..(k + 1) * count]);
            }
        } else {
            let inv_beta = 1.0 / self.beta;
            for v in data.iter_mut() {
                *v *= inv_beta;
            }
            for k in k_end..rest_from {
                data[k * count] += r.final_value();
            }
        }
        let mut rest = vec![0.0; count];
        if count > 0 {
            rest[0] = r.final_value();
        }
        Ok(DerivativeGrid {
            t0,
            h,
            stride: count,
            data,
            points: len,
            rest_from,
            rest,
        })
    }
}

impl Part {
    fn new(tf: &Tf<Continuous>, anti_causal: bool, max_derivative: usize) -> Result<Self, FfError> {
        let ss = Ss::from_tf(tf)?;
        let a = ss.a().clone();
        let b = ss.b().clone();
        let mut c_pows = Vec::with_capacity(max_derivative + 1);
        let mut row = ss.c().clone();
        for _ in 0..=max_derivative {
            c_pows.push(row.iter().copied().collect::<Vec<f64>>());
            row = &row * &a;
        }
        let markov = c_pows
            .iter()
            .map(|c| c.iter().zip(b.iter()).map(|(x, y)| x * y).sum())
            .collect();
        Ok(Part {
            a,
            b,
            c_pows,
            markov,
            anti_causal,
        })
    }

    /// `(Φ, Ψ)` with `w(t + τ) = Φ w(t) + Ψ z(t)` for a polynomial input of `d` coefficients.
    fn transition(&self, tau: f64, d: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let p = self.a.nrows();
        let mut m = DMatrix::zeros(p + d, p + d);
        m.view_mut((0, 0), (p, p)).copy_from(&self.a);
        m.view_mut((0, p), (p, 1)).copy_from(&self.b);
        for i in 0..d.saturating_sub(1) {
            m[(p + i, p + i + 1)] = 1.0;
        }
        let e = (m * tau).exp();
        (
            e.view((0, 0), (p, p)).into_owned(),
            e.view((0, p), (p, d)).into_owned(),
        )
    }

    /// The part's state at every grid point before the end of the motion, and its deviation
    /// `ε = w - w_ss` from the final steady state `w_ss = -A⁻¹ b r_end` at and after it
    /// (propagated as `ε ← Φ ε`, so that the derivatives of `x1`, which vanish there, are not
    /// formed as differences of large terms). Once `ε` falls below `1e-17` of the largest
    /// state seen it is set to zero and the part rests exactly; returns the states up to that
    /// point (point-major, `p` values per grid point) and its index.
    fn integrate(
        &self,
        r: &PiecewisePolynomial,
        t0: f64,
        h: f64,
        len: usize,
        d: usize,
    ) -> (Vec<f64>, usize) {
        let p = self.a.nrows();
        let w_ss = match self.a.clone().lu().solve(&(&self.b * r.final_value())) {
            Some(v) => -v,
            None => DVector::zeros(p),
        };
        let end = r.end();
        let sign = if self.anti_causal { -1.0 } else { 1.0 };
        let (phi, psi) = self.transition(sign * h, d);
        let psi0 = psi.column(0).into_owned();
        let snap = 1e-9 * h;
        let mut z = DVector::zeros(d);
        let mut tmp = DVector::zeros(p);
        // one step from `from` to `to` (|to - from| ≤ h), split at the knots inside
        let mut step = |w: &mut DVector<f64>, from: f64, to: f64| {
            let (lo, hi) = if from < to { (from, to) } else { (to, from) };
            let inside = r.knots().iter().any(|k| *k > lo + snap && *k < hi - snap);
            let full = ((to - from).abs() - h).abs() <= snap;
            if !inside && full {
                match r.piece_at(0.5 * (from + to)) {
                    // constant reference (rest before, final value after): only z[0] ≠ 0
                    None => {
                        let r0 = if from.min(to) >= end - snap {
                            r.final_value()
                        } else {
                            0.0
                        };
                        tmp.gemv(1.0, &phi, w, 0.0);
                        tmp.axpy(r0, &psi0, 1.0);
                    }
                    Some(piece) => {
                        r.derivatives_on(Some(piece), from, z.as_mut_slice());
                        tmp.gemv(1.0, &phi, w, 0.0);
                        tmp.gemv(1.0, &psi, &z, 1.0);
                    }
                }
                std::mem::swap(w, &mut tmp);
                return;
            }
            let mut cuts: Vec<f64> = r
                .knots()
                .iter()
                .copied()
                .filter(|k| *k > lo + snap && *k < hi - snap)
                .collect();
            if from > to {
                cuts.reverse();
            }
            let mut t = from;
            for next in cuts.into_iter().chain(std::iter::once(to)) {
                let piece = r.piece_at(0.5 * (t + next));
                r.derivatives_on(piece, t, z.as_mut_slice());
                let (f, g) = self.transition(next - t, d);
                tmp.gemv(1.0, &f, w, 0.0);
                tmp.gemv(1.0, &g, &z, 1.0);
                std::mem::swap(w, &mut tmp);
                t = next;
            }
        };
        let k_end = (0..len)
            .find(|&k| t0 + k as f64 * h >= end - snap)
            .unwrap_or(len);
        if !self.anti_causal {
            // rest before the motion; the grid starts at or before it
            let mut out = Vec::with_capacity(k_end * p + p);
            let mut w = DVector::zeros(p);
            let mut deviation = false;
            let mut next = DVector::zeros(p);
            let mut scale: f64 = 0.0;
            for k in 0..len {
                let t = t0 + k as f64 * h;
                if k > 0 {
                    if deviation {
                        next.gemv(1.0, &phi, &w, 0.0);
                        std::mem::swap(&mut w, &mut next);
                    } else {
                        step(&mut w, t - h, t);
                    }
                }
                scale = scale.max(w.amax());
                if !deviation && t >= end - snap {
                    w -= &w_ss;
                    deviation = true;
                }
                if deviation && w.amax() <= 1e-17 * scale {
                    return (out, k);
                }
                out.extend_from_slice(w.as_slice());
            }
            (out, len)
        } else {
            // bounded solution: constant steady state after the motion (ε = 0 there),
            // integrated backward from the end of the motion through the grid points before it
            let mut out = vec![0.0; k_end * p];
            let mut w = w_ss;
            let mut t_cur = end;
            for k in (0..k_end).rev() {
                let t = t0 + k as f64 * h;
                while t_cur - t > snap {
                    let to = (t_cur - h).max(t);
                    step(&mut w, t_cur, to);
                    t_cur = to;
                }
                out[k * p..(k + 1) * p].copy_from_slice(w.as_slice());
            }
            (out, k_end)
        }
    }
}

/// Solves `P B_u + Q B_s = 1` with `deg P < deg B_s`, `deg Q < deg B_u`.
fn bezout(bs: &Poly, bu: &Poly) -> Result<(Poly, Poly), FfError> {
    let ns = if bs.degree() == 0 { 0 } else { bs.degree() };
    let nu = if bu.degree() == 0 { 0 } else { bu.degree() };
    let n = ns + nu;
    if ns == 0 {
        return Ok((Poly::zero(), Poly::constant(1.0 / bs.coeff(0))));
    }
    if nu == 0 {
        return Ok((Poly::constant(1.0 / bu.coeff(0)), Poly::zero()));
    }
    let mut m = DMatrix::<f64>::zeros(n, n);
    for i in 0..ns {
        for (j, &c) in bu.coeffs().iter().enumerate() {
            if i + j < n {
                m[(i + j, i)] += c;
            }
        }
    }
    for i in 0..nu {
        for (j, &c) in bs.coeffs().iter().enumerate() {
            if i + j < n {
                m[(i + j, ns + i)] += c;
            }
        }
    }
    let mut rhs = DVector::zeros(n);
    rhs[0] = 1.0;
    let sol = m
        .full_piv_lu()
        .solve(&rhs)
        .ok_or_else(|| FfError::Internal("stable and unstable zeros share a factor".into()))?;
    let p = Poly::new(sol.iter().take(ns).copied().collect());
    let q = Poly::new(sol.iter().skip(ns).copied().collect());
    Ok((p, q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traj::default_step;

    /// `B(ρ) x1 = r` must hold at every grid point, including preactuation and postactuation.
    fn check_identity(num: &[f64], tol: f64) {
        let den = Poly::from_descending(&[1.0, 1.0]).powi(num.len() + 2);
        let tf = Tf::new(Poly::from_descending(num), den).unwrap();
        let n = tf.order();
        let inv = StableInverse::new(&tf, n + 1).unwrap();
        let r = default_step();
        let grid = inv.evaluate(&r, -0.2, 1e-3, 501, n + 1).unwrap();
        let bn = tf.num().scale(1.0 / tf.num().coeff(0));
        let scale = r.final_value();
        let mut worst: f64 = 0.0;
        for k in 0..grid.len() {
            let x = grid.at(k);
            let lhs: f64 = (0..=bn.degree()).map(|i| bn.coeff(i) * x[i]).sum();
            let t = grid.time(k);
            let e = (lhs - r.eval(t, 0)).abs();
            if e > worst && std::env::var("SHOWK").is_ok() {
                eprintln!("k {k} t {t} e {e:e} x {:?}", x);
            }
            worst = worst.max(e);
        }
        assert!(worst <= tol * scale, "{num:?}: {worst:e}");
    }

    #[test]
    fn x1_satisfies_b_of_rho_for_all_zero_placements() {
        check_identity(&[1.0], 1e-14); // no zeros
        check_identity(&[1.0, 140.0], 1e-12); // stable real
        check_identity(&[-1.0, 140.0], 1e-12); // unstable real
        check_identity(&[1.0, -390.0, 35000.0], 1e-11); // two unstable real (case 8)
        check_identity(&[1.0, -28.0, 11000.0], 1e-11); // complex unstable (case 7)
        check_identity(&[1.0, 16.0, 12000.0], 1e-11); // complex stable (case 3)
        check_identity(&[-1.0, 20.0, 36000.0], 1e-11); // mixed (case 5 like)
        check_identity(&[1.0, -400.0, 40000.0], 1e-10); // repeated unstable zero at 200
        check_identity(&[1.0, 400.0, 40000.0], 1e-10); // repeated stable zero
    }

    #[test]
    fn preactuation_decays_at_the_unstable_zero() {
        let tf = Tf::new(
            Poly::from_descending(&[-1.0, 140.0]),
            Poly::from_descending(&[1.0, 1.0]).powi(3),
        )
        .unwrap();
        let inv = StableInverse::new(&tf, 3).unwrap();
        assert_eq!(inv.preactuation_rate(), Some(140.0));
        let r = default_step();
        let g = inv.evaluate(&r, -0.1, 1e-3, 101, 1).unwrap();
        // x1 ~ e^{140 t} before the motion
        let a = g.at(50)[0]; // t = -0.05
        let b = g.at(60)[0]; // t = -0.04
        assert!(
            ((b / a).ln() / 0.01 - 140.0).abs() < 1e-6,
            "{}",
            (b / a).ln() / 0.01
        );
    }

    #[test]
    fn imaginary_axis_zeros_are_refused() {
        let tf = Tf::new(
            Poly::from_descending(&[1.0, 0.0, 100.0]),
            Poly::from_descending(&[1.0, 1.0]).powi(3),
        )
        .unwrap();
        assert!(matches!(
            StableInverse::new(&tf, 3),
            Err(FfError::ZeroOnImaginaryAxis { .. })
        ));
    }
}
