//! References: piecewise polynomials with exact derivatives of any order, the polynomial step
//! used throughout the dissertation, spec strings and TOML files.
//!
//! Convention: `r(t) = 0` before the first knot (the start of the motion, `t = 0` by default)
//! and `r(t)` is held at its final value after the last knot.

pub mod bspline;
mod file;
mod spec;

pub use file::reference_from_toml_str;
pub use spec::{DEFAULT_STEP_SPEC, default_step, from_spec, step_spec_for_order};

use crate::poly::Poly;

/// Errors of the trajectory module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajError {
    /// A malformed or out-of-range parameter.
    #[error("reference '{spec}': {message}")]
    BadSpec {
        /// The spec or field.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// The pieces are not consistent (knots, continuity).
    #[error("{0}")]
    Invalid(String),
    /// A value or derivative of the reference is beyond double precision.
    #[error("{0}")]
    Overflow(String),
    /// Not smooth enough for the plant.
    #[error(
        "the reference has {have} continuous derivatives, but an order-{order} plant needs {need} (r must be n-1 times differentiable, (2.28)); {}",
        smoother_reference(*suggest)
    )]
    NotSmoothEnough {
        /// Continuous derivatives of the reference.
        have: usize,
        /// Needed.
        need: usize,
        /// Plant order.
        order: usize,
        /// A step degree that would do.
        suggest: usize,
    },
    /// A file could not be read.
    #[error("reference file '{path}': {message}")]
    File {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// A piecewise-polynomial reference. Piece `i` covers `[knots[i], knots[i+1]]` and is a
/// polynomial in the local time `τ = t - knots[i]`. Zero before `knots[0]`, constant after the
/// last knot (at the last piece's end value).
///
/// Evaluation uses three Taylor expansions of each piece, about its left end (in `τ`) on the
/// first eighth, about its right end (in `σ = L - τ`) on the last and about its midpoint in
/// between, with their derivative polynomials precomputed. A single monomial form in `τ` loses ten digits near the far end of
/// the degree-15 step (`r(T) - h ≈ 2e-11 h`: alternating coefficients up to 1.5e5); a centred
/// form is accurate in value but leaves rounding (`~1e-9` in the 4th derivative) where the
/// derivatives must vanish, which shows as a free response of the plant. The end expansions are
/// exact at both ends (the step's right expansion is `h - p(σ)` by symmetry) and the centred
/// one keeps the middle accurate: for the step it is computed in closed form, its coefficients
/// (`C 4^{-k}/2 · C(k,j)/(2j+1)`) stay small at every degree. Where the expansions hand over,
/// every derivative of the step agrees between them to 2.7e-14 (degree 15), 3.2e-12 (31),
/// 8.3e-11 (39) and 7.2e-10 (47) of its peak; the first derivative matches its closed form
/// to 1e-12 of its peak at every degree up to 47 (plants of order 24).
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewisePolynomial {
    knots: Vec<f64>,
    pieces: Vec<Poly>,
    /// `left[i][k]`: the `k`-th derivative of piece `i` in `τ = t - knots[i]`.
    left: Vec<Vec<Poly>>,
    /// `right[i][k]`: the `k`-th `σ`-derivative of piece `i` in `σ = knots[i+1] - t`.
    right: Vec<Vec<Poly>>,
    /// `mid[i][k]`: the `k`-th derivative of piece `i` in `μ = t - (knots[i] + knots[i+1])/2`.
    mid: Vec<Vec<Poly>>,
    final_value: f64,
}

fn derivative_table(q: &Poly) -> Vec<Poly> {
    let mut out = vec![q.clone()];
    for _ in 0..q.degree() {
        let next = out[out.len() - 1].derivative();
        out.push(next);
    }
    out
}

impl PiecewisePolynomial {
    /// Builds and validates a reference: increasing finite knots, one polynomial per interval,
    /// continuous (value within `1e-9` relative) at every knot including the rest before and after.
    pub fn new(knots: Vec<f64>, pieces: Vec<Poly>) -> Result<Self, TrajError> {
        if pieces.is_empty() || knots.len() != pieces.len() + 1 {
            return Err(TrajError::Invalid(format!(
                "a piecewise polynomial needs one more knot than pieces (got {} knots, {} pieces)",
                knots.len(),
                pieces.len()
            )));
        }
        if knots.iter().any(|k| !k.is_finite()) || knots.windows(2).any(|w| w[1] <= w[0]) {
            return Err(TrajError::Invalid(
                "knots must be finite and strictly increasing".into(),
            ));
        }
        for (i, p) in pieces.iter().enumerate() {
            if p.check_finite().is_err() {
                return Err(TrajError::Invalid(format!(
                    "piece {i} has a non-finite coefficient"
                )));
            }
        }
        let right: Vec<Poly> = pieces
            .iter()
            .enumerate()
            .map(|(i, p)| p.compose_affine(knots[i + 1] - knots[i], -1.0))
            .collect();
        let mid: Vec<Poly> = pieces
            .iter()
            .enumerate()
            .map(|(i, p)| p.compose_affine(0.5 * (knots[i + 1] - knots[i]), 1.0))
            .collect();
        Self::from_parts(knots, pieces, right, mid, None)
    }

    fn from_parts(
        knots: Vec<f64>,
        pieces: Vec<Poly>,
        right: Vec<Poly>,
        mid: Vec<Poly>,
        final_value: Option<f64>,
    ) -> Result<Self, TrajError> {
        let last = pieces.len() - 1;
        let final_value = final_value.unwrap_or_else(|| right[last].coeff(0));
        let r = PiecewisePolynomial {
            left: pieces.iter().map(derivative_table).collect(),
            right: right.iter().map(derivative_table).collect(),
            mid: mid.iter().map(derivative_table).collect(),
            knots,
            pieces,
            final_value,
        };
        // every derivative must be representable: a step of 1e300 over 50 ms has a 15th
        // derivative beyond f64, and would otherwise read as having no continuous derivative
        for (kind, tables) in [("left", &r.left), ("right", &r.right), ("centred", &r.mid)] {
            for (i, table) in tables.iter().enumerate() {
                if let Some((k, _)) = table
                    .iter()
                    .enumerate()
                    .find(|(_, q)| q.coeffs().iter().any(|c| !c.is_finite()))
                {
                    return Err(TrajError::Overflow(format!(
                        "the reference overflows double precision: derivative {k} of piece {i} ({kind} expansion) exceeds 1.8e308; use a smaller height or a longer duration (or express the move in other units)"
                    )));
                }
            }
        }
        let scale = r.peak_abs().max(f64::MIN_POSITIVE);
        if r.jump(0, 0).abs() > 1e-9 * scale {
            return Err(TrajError::Invalid(
                "the reference jumps in value at a knot (or does not start from 0): the plant cannot follow a jump".into(),
            ));
        }
        Ok(r)
    }

    /// The polynomial step of odd degree `2k+1` from 0 to `height` over `[start, start+duration]`
    /// with `k` derivatives zero at both ends: `r = h S((t-t0)/T)`,
    /// `S(x) = C ∫₀^x σ^k (1-σ)^k dσ`, `C = (2k+1)!/(k!)²`. Degree 15 is the dissertation's.
    pub fn step(height: f64, duration: f64, degree: usize, start: f64) -> Result<Self, TrajError> {
        let bad = |m: String| TrajError::BadSpec {
            spec: "step".into(),
            message: m,
        };
        if !height.is_finite() || height == 0.0 {
            return Err(bad(format!(
                "height must be finite and nonzero, got {height}"
            )));
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(bad(format!("duration must be positive, got {duration}")));
        }
        if !start.is_finite() {
            return Err(bad(format!("start must be finite, got {start}")));
        }
        if degree.is_multiple_of(2) || !(1..=MAX_STEP_DEGREE).contains(&degree) {
            return Err(bad(format!(
                "degree must be odd, from 1 to {MAX_STEP_DEGREE}, got {degree}"
            )));
        }
        let k = (degree - 1) / 2;
        // exact binomials (C(47, 23) ≈ 1.6e13 fits easily), rounded once
        let binom = |n: usize, r: usize| -> f64 {
            (0..r).fold(1u128, |acc, i| acc * (n - i) as u128 / (i + 1) as u128) as f64
        };
        // C = (2k+1)!/(k!)² = (k+1)·binom(2k+1, k)
        let c = (k + 1) as f64 * binom(2 * k + 1, k);
        let mut coeffs = vec![0.0; degree + 1];
        for j in 0..=k {
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            coeffs[k + j + 1] = c * sign * binom(k, j) / (k + j + 1) as f64;
        }
        // scale x = τ/T and multiply by the height
        let s = Poly::new(coeffs)
            .scale_variable(1.0 / duration)
            .scale(height);
        // the right expansion by symmetry, S(1 - x) = 1 - S(x): exact, like the left one
        let right = &Poly::constant(height) - &s;
        // the centred one, x = (1 + u)/2: S = 1/2 + C 4^{-k}/2 Σ_j (-1)^j C(k,j) u^{2j+1}/(2j+1)
        let cm = c * 0.25f64.powi(k as i32) / 2.0;
        let mut mc = vec![0.0; degree + 1];
        mc[0] = 0.5;
        for j in 0..=k {
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            mc[2 * j + 1] = cm * sign * binom(k, j) / (2 * j + 1) as f64;
        }
        let mid = Poly::new(mc).scale_variable(2.0 / duration).scale(height);
        PiecewisePolynomial::from_parts(
            vec![start, start + duration],
            vec![s],
            vec![right],
            vec![mid],
            Some(height),
        )
    }

    /// Start of the motion (first knot).
    pub fn start(&self) -> f64 {
        self.knots[0]
    }
    /// End of the motion (last knot).
    pub fn end(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }
    /// The value held after the end.
    pub fn final_value(&self) -> f64 {
        self.final_value
    }
    /// Knots.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Pieces (polynomials in local time).
    pub fn pieces(&self) -> &[Poly] {
        &self.pieces
    }
    /// Highest polynomial degree.
    pub fn degree(&self) -> usize {
        self.left.iter().map(|q| q[0].degree()).max().unwrap_or(0)
    }

    /// The index of the piece in force on `[t, t + ε)`, or `None` outside the motion (and for
    /// a NaN `t`, which lies nowhere).
    pub fn piece_at(&self, t: f64) -> Option<usize> {
        if !(t >= self.start() && t < self.end()) {
            return None;
        }
        let i = self.knots.partition_point(|k| *k <= t);
        Some(i - 1)
    }

    /// `d^k r / dt^k` at `t`, taking the piece in force just after `t` at a knot (NaN at a NaN
    /// `t`).
    pub fn eval(&self, t: f64, k: usize) -> f64 {
        if t.is_nan() {
            return f64::NAN;
        }
        match self.piece_at(t) {
            Some(i) => self.piece_derivative(i, k, t),
            None if t >= self.end() && k == 0 => self.final_value,
            None => 0.0,
        }
    }

    /// `d^k r/dt^k` of piece `i` at `t` (extended beyond the piece as a polynomial), from the
    /// expansion about the nearer end.
    fn piece_derivative(&self, i: usize, k: usize, t: f64) -> f64 {
        let tau = t - self.knots[i];
        let sigma = self.knots[i + 1] - t;
        // hand-over at 9/64 of the piece, where the end expansions' cancellation and the
        // centred one's balance on the degree-47 step (with a quarter the end expansion loses
        // 1e-7 of a derivative's peak; see the test `high_degree_steps_are_accurate_everywhere`)
        let edge = 0.140625 * (self.knots[i + 1] - self.knots[i]);
        if tau <= edge {
            self.left[i].get(k).map_or(0.0, |q| q.eval(tau))
        } else if sigma <= edge {
            let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
            self.right[i].get(k).map_or(0.0, |q| sign * q.eval(sigma))
        } else {
            self.mid[i]
                .get(k)
                .map_or(0.0, |q| q.eval(0.5 * (tau - sigma)))
        }
    }

    /// `[r, r', …, r^(count-1)]` at `t` from the piece `piece` (or the rest value outside; NaNs
    /// at a NaN `t`).
    pub fn derivatives_on(&self, piece: Option<usize>, t: f64, out: &mut [f64]) {
        if t.is_nan() {
            out.fill(f64::NAN);
            return;
        }
        match piece {
            Some(i) => {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = self.piece_derivative(i, k, t);
                }
            }
            None => {
                out.fill(0.0);
                if t >= self.end() && !out.is_empty() {
                    out[0] = self.final_value;
                }
            }
        }
    }

    /// `[r, r', …, r^(count-1)]` at `t`.
    pub fn derivatives(&self, t: f64, count: usize) -> Vec<f64> {
        let mut out = vec![0.0; count];
        self.derivatives_on(self.piece_at(t), t, &mut out);
        out
    }

    /// The value of `r` of the largest magnitude, with its sign (65 points a piece and the final
    /// value; [`Self::peak_abs`] is its magnitude):
    /// the direction of the move, a step's final value or a scan's stroke (which ends at
    /// rest, where the final value's sign says nothing).
    pub fn extreme(&self) -> f64 {
        let mut m = self.final_value;
        for i in 0..self.pieces.len() {
            let len = self.knots[i + 1] - self.knots[i];
            for j in 0..=64 {
                let v = self.piece_derivative(i, 0, self.knots[i] + len * j as f64 / 64.0);
                if v.abs() > m.abs() {
                    m = v;
                }
            }
        }
        m
    }

    /// Largest `|r|` at the knots and piece extrema (sampled), for relative tolerances.
    pub fn peak_abs(&self) -> f64 {
        self.extreme().abs()
    }

    /// Jump of the `k`-th derivative at knot `i` (right limit minus left limit), with rest
    /// (`0`) before the first knot and the held final value after the last.
    fn jump(&self, i: usize, k: usize) -> f64 {
        let left = if i == 0 {
            0.0
        } else {
            self.piece_derivative(i - 1, k, self.knots[i])
        };
        let right = if i < self.pieces.len() {
            self.piece_derivative(i, k, self.knots[i])
        } else if k == 0 {
            self.final_value
        } else {
            0.0
        };
        right - left
    }

    /// Scale of the `k`-th derivative: the largest `Σ|c_j| (L/2)^j` of the derivative
    /// polynomials over the half-piece they are used on (the size of what evaluating them can
    /// cancel).
    fn derivative_scale(&self, k: usize) -> f64 {
        let mut m: f64 = 0.0;
        for i in 0..self.pieces.len() {
            let half = 0.5 * (self.knots[i + 1] - self.knots[i]);
            for table in [&self.left[i], &self.right[i]] {
                if let Some(p) = table.get(k) {
                    let norm: f64 = p
                        .coeffs()
                        .iter()
                        .enumerate()
                        .map(|(j, c)| c.abs() * half.powi(j as i32))
                        .sum();
                    m = m.max(norm);
                }
            }
        }
        m
    }

    fn continuous_derivatives_with(&self, scale: f64) -> usize {
        let mut k = 0;
        loop {
            if k > self.degree() + 1 {
                return usize::MAX;
            }
            let tol = 1e-9
                * self
                    .derivative_scale(k)
                    .max(if k == 0 { scale } else { 0.0 });
            let ok = (0..self.knots.len()).all(|i| self.jump(i, k).abs() <= tol);
            if !ok {
                return k;
            }
            k += 1;
        }
    }

    /// The number of orders `0, 1, …, k-1` whose derivative has no jump at any knot (including
    /// the start from rest and the end into rest): `r ∈ C^{k-1}`.
    pub fn continuous_derivatives(&self) -> usize {
        let scale = self.peak_abs().max(f64::MIN_POSITIVE);
        self.continuous_derivatives_with(scale)
    }

    /// Refuses references not `n-1` times differentiable (the state trajectory (2.28) needs
    /// `r, ρr, …, ρ^{n-1} r`); `need` is the number of continuous derivatives a method asks for.
    pub fn check_smooth(&self, order: usize, need: usize) -> Result<(), TrajError> {
        let have = self.continuous_derivatives();
        // `have` counts orders 0..have-1 as continuous
        if have < need {
            return Err(TrajError::NotSmoothEnough {
                have: have.saturating_sub(1),
                need: need.saturating_sub(1),
                order,
                suggest: 2 * need.saturating_sub(1) + 1,
            });
        }
        Ok(())
    }
}

/// The highest degree of the polynomial step, enough for plants up to order 24 (the state
/// trajectory of an order-`n` plant needs `n - 1` continuous derivatives: degree `2n - 1`).
/// With the three expansions the step meets its end conditions exactly and loses no more than
/// a few digits in the middle at this degree (tested against the closed-form derivative).
pub const MAX_STEP_DEGREE: usize = 47;

fn smoother_reference(degree: usize) -> String {
    if degree <= MAX_STEP_DEGREE {
        format!("use a smoother reference, e.g. step:degree={degree}")
    } else {
        format!(
            "the polynomial step would need degree {degree}, beyond the {MAX_STEP_DEGREE} it can represent in double precision: use a lower-order design model"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A NaN time lies in no piece: the reference and its derivatives are NaN there, never a
    /// panic (it indexed piece -1).
    #[test]
    fn a_nan_time_gives_nan_not_a_panic() {
        let r = default_step();
        assert_eq!(r.piece_at(f64::NAN), None);
        assert!(r.eval(f64::NAN, 0).is_nan());
        assert!(r.eval(f64::NAN, 3).is_nan());
        assert!(r.derivatives(f64::NAN, 4).iter().all(|v| v.is_nan()));
        // the infinities lie outside the motion
        assert_eq!(r.eval(f64::INFINITY, 0), r.final_value());
        assert_eq!(r.eval(f64::NEG_INFINITY, 0), 0.0);
    }

    #[test]
    fn step_is_smooth_and_hits_its_ends() {
        let r = default_step();
        assert_eq!(r.eval(-1.0, 0), 0.0);
        assert!((r.eval(0.05, 0) - 1.6e-3).abs() < 1e-18);
        // accurate up to the end of the motion (the monomial form is off by 2e-11 h there)
        assert!((r.eval(0.05 - 1e-17, 0) - 1.6e-3).abs() < 64.0 * f64::EPSILON * 1.6e-3);
        assert!((r.eval(0.01, 0) - r.pieces()[0].eval(0.01)).abs() < 1e-12 * 1.6e-3);
        assert!((r.eval(0.025, 0) - 0.8e-3).abs() < 1e-15);
        assert_eq!(r.eval(1.0, 0), 1.6e-3);
        // seven derivatives continuous (zero at both ends), the eighth jumps
        assert_eq!(r.continuous_derivatives(), 8);
        for k in 1..=7 {
            let peak = (0..=100)
                .map(|j| r.eval(0.0005 * j as f64, k).abs())
                .fold(0.0, f64::max);
            assert!(r.eval(0.0, k).abs() < 1e-12 * peak, "k={k}");
        }
        // peak velocity: h/T * (2k+1)!/(k!²) / 4^k = h/T * 51480/16384
        let v = r.eval(0.025, 1);
        assert!((v - 1.6e-3 / 0.05 * 51480.0 / 16384.0).abs() < 1e-12, "{v}");
        assert!(r.check_smooth(5, 5).is_ok());
        assert!(r.check_smooth(9, 9).is_err());
    }

    #[test]
    fn spec_parsing() {
        let r = from_spec("step:height=2e-3,duration=0.1,degree=7,start=0.01").unwrap();
        assert_eq!(r.start(), 0.01);
        assert!((r.end() - 0.11).abs() < 1e-15);
        assert_eq!(r.final_value(), 2e-3);
        assert_eq!(r.continuous_derivatives(), 4);
        assert_eq!(from_spec("step").unwrap(), default_step());
        for bad in [
            "step:degree=14",
            "step:height=0",
            "step:duration=-1",
            "ramp",
            "step:foo=1",
            "step:height=nan",
            "step:degree",
        ] {
            assert!(from_spec(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn an_overflowing_reference_is_refused_as_overflowing() {
        let e = from_spec("step:height=1e300").unwrap_err();
        assert!(matches!(e, TrajError::Overflow(_)), "{e}");
        assert!(e.to_string().contains("overflows"), "{e}");
        // a large but representable move is fine
        assert!(from_spec("step:height=1e200").is_ok());
    }

    #[test]
    fn jumps_are_refused() {
        let e = PiecewisePolynomial::new(vec![0.0, 1.0], vec![Poly::constant(1.0)]);
        assert!(e.is_err());
        // a ramp that is continuous in value but not in slope: 1 continuous order
        let ramp = PiecewisePolynomial::new(vec![0.0, 1.0], vec![Poly::x()]).unwrap();
        assert_eq!(ramp.continuous_derivatives(), 1);
        assert!(ramp.check_smooth(2, 2).is_err());
    }

    #[test]
    fn the_highest_step_degree_keeps_its_end_conditions() {
        let r = PiecewisePolynomial::step(1.6e-3, 0.05, MAX_STEP_DEGREE, 0.0).unwrap();
        assert!(r.continuous_derivatives() >= MAX_STEP_DEGREE.div_ceil(2));
        assert!(r.check_smooth(24, 24).is_ok());
        assert!(PiecewisePolynomial::step(1.6e-3, 0.05, MAX_STEP_DEGREE + 2, 0.0).is_err());
        // an order-28 plant cannot be served by the polynomial step: said so, not a bad hint
        let e = r.check_smooth(28, 28).unwrap_err().to_string();
        assert!(e.contains("would need degree 55"), "{e}");
        assert!(!e.contains("step:degree="), "{e}");
        // a rougher step gets the hint it needs
        let r15 = PiecewisePolynomial::step(1.6e-3, 0.05, 15, 0.0).unwrap();
        let e = r15.check_smooth(20, 20).unwrap_err().to_string();
        assert!(e.contains("step:degree=39"), "{e}");
    }

    #[test]
    fn high_degree_steps_are_accurate_everywhere() {
        for degree in [15usize, 31, 39, 47] {
            let (h, len) = (1.6e-3, 0.05);
            let r = PiecewisePolynomial::step(h, len, degree, 0.0).unwrap();
            let k = (degree - 1) / 2;
            assert!(r.continuous_derivatives() > k, "degree {degree}");
            // r' = (h/T) C x^k (1-x)^k, evaluated directly
            let binom =
                |n: usize, m: usize| (0..m).fold(1.0, |a, i| a * (n - i) as f64 / (i + 1) as f64);
            let c = (k + 1) as f64 * binom(2 * k + 1, k);
            let peak = h / len * c * 0.25f64.powi(k as i32);
            let mut worst: f64 = 0.0;
            for j in 0..=400 {
                let x = j as f64 / 400.0;
                let want = h / len * c * (x * (1.0 - x)).powi(k as i32);
                worst = worst.max((r.eval(x * len, 1) - want).abs() / peak);
            }
            assert!(
                worst < 1e-12,
                "degree {degree}: r' off by {worst:e} of its peak"
            );
            assert!((r.eval(0.5 * len, 0) - h / 2.0).abs() < 1e-15 * h);
            // the expansions agree where they hand over, in every derivative
            for d in 0..=k {
                let scale = (0..=200)
                    .map(|j| r.eval(len * j as f64 / 200.0, d).abs())
                    .fold(0.0, f64::max);
                for t in [0.140625 * len, 0.859375 * len] {
                    let a = r.eval(t * (1.0 - 1e-15), d);
                    let b = r.eval(t * (1.0 + 1e-15), d);
                    assert!(
                        (a - b).abs() <= 1e-9 * scale,
                        "degree {degree} d {d} at {t}: {a} vs {b}, scale {scale:e}"
                    );
                }
            }
        }
    }
}
