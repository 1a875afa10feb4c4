//! State-space models `x' = A x + b u`, `y = c x + d u` and their realizations.
//!
//! Two realizations of a transfer function are offered on purpose:
//! - [`Ss::from_tf`]: the controllable companion form, **balanced** by a diagonal similarity of
//!   powers of two (Parlett–Reinsch). Balancing is exact in floating point and typically shrinks
//!   the norm of a companion matrix by orders of magnitude; this is the realization the library
//!   uses for numerics (ZOH discretization, simulation, frequency response).
//! - [`Ss::controllable_canonical`]: the controllable canonical form exactly as (2.3)-(2.4),
//!   normalized by `b0 = B(0)`, whose first state is `x1 = r / B(ρ)` (2.26). The PPTC state
//!   trajectory and multirate feedforward are defined on it.

use super::{Continuous, Domain, LtiError, Tf};
use crate::poly::Poly;
use nalgebra::{DMatrix, DVector, RowDVector, Schur};
use num_complex::Complex64;

/// A SISO state-space model in the domain `D`.
#[derive(Debug, Clone, PartialEq)]
pub struct Ss<D: Domain> {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: RowDVector<f64>,
    d: f64,
    domain: D,
}

impl<D: Domain> Ss<D> {
    /// A state-space model; sizes must agree and every entry must be finite.
    pub fn new(
        a: DMatrix<f64>,
        b: DVector<f64>,
        c: RowDVector<f64>,
        d: f64,
        domain: D,
    ) -> Result<Self, LtiError> {
        let n = a.nrows();
        if a.ncols() != n || b.len() != n || c.len() != n {
            return Err(LtiError::Dimension(format!(
                "A is {}x{}, b has {} rows, c has {} columns",
                a.nrows(),
                a.ncols(),
                b.len(),
                c.len()
            )));
        }
        for v in a.iter().chain(b.iter()).chain(c.iter()) {
            super::finite("state-space entry", *v)?;
        }
        super::finite("feedthrough d", d)?;
        Ok(Ss { a, b, c, d, domain })
    }

    /// The balanced controllable companion realization of `tf` (any proper model).
    pub fn from_tf(tf: &Tf<D>) -> Result<Self, LtiError> {
        let tf = tf.normalized();
        let n = tf.order();
        let den = tf.den();
        let num = tf.num();
        let d = if num.degree() == n { num.coeff(n) } else { 0.0 };
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        let mut c = RowDVector::zeros(n);
        for i in 0..n {
            a[(n - 1, i)] = -den.coeff(i);
            c[i] = num.coeff(i) - d * den.coeff(i);
        }
        let mut b = DVector::zeros(n);
        if n > 0 {
            b[n - 1] = 1.0;
        }
        Ss::new(a, b, c, d, tf.domain())?.balanced()
    }

    /// The same model after diagonal balancing of `A` by powers of two (exact similarity).
    pub fn balanced(&self) -> Result<Self, LtiError> {
        if self.order() == 0 {
            return Ok(self.clone());
        }
        let mut a = self.a.clone();
        let d = crate::linalg::balance(&mut a);
        let b = DVector::from_iterator(
            self.order(),
            self.b.iter().zip(d.iter()).map(|(b, d)| b / d),
        );
        let c = RowDVector::from_iterator(
            self.order(),
            self.c.iter().zip(d.iter()).map(|(c, d)| c * d),
        );
        Ss::new(a, b, c, self.d, self.domain)
    }

    /// The model in new coordinates `x = T x̃`: `(T⁻¹AT, T⁻¹b, cT, d)`.
    pub fn similarity(&self, t: &DMatrix<f64>) -> Result<Self, LtiError> {
        let lu = t.clone().lu();
        let a = lu.solve(&(&self.a * t)).ok_or(LtiError::Singular {
            what: "similarity transform",
        })?;
        let b = lu.solve(&self.b).ok_or(LtiError::Singular {
            what: "similarity transform",
        })?;
        Ss::new(a, b, &self.c * t, self.d, self.domain)
    }

    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// `b`.
    pub fn b(&self) -> &DVector<f64> {
        &self.b
    }
    /// `c`.
    pub fn c(&self) -> &RowDVector<f64> {
        &self.c
    }
    /// `d`.
    pub fn d(&self) -> f64 {
        self.d
    }
    /// Domain.
    pub fn domain(&self) -> D {
        self.domain
    }
    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Eigenvalues of `A`.
    pub fn poles(&self) -> Result<Vec<Complex64>, LtiError> {
        eigenvalues(&self.a)
    }

    /// `c (xI - A)⁻¹ b + d` at a complex point.
    pub fn eval(&self, x: Complex64) -> Complex64 {
        let n = self.order();
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.a[(i, j)], 0.0);
            if i == j { v + x } else { v }
        });
        let rhs =
            DVector::<Complex64>::from_iterator(n, self.b.iter().map(|v| Complex64::new(*v, 0.0)));
        match m.lu().solve(&rhs) {
            Some(sol) => {
                let mut y = Complex64::new(self.d, 0.0);
                for i in 0..n {
                    y += sol[i] * self.c[i];
                }
                y
            }
            None => Complex64::new(f64::INFINITY, 0.0),
        }
    }

    /// Frequency response at `omega` [rad/s].
    pub fn freq_response(&self, omega: f64) -> Complex64 {
        self.eval(self.domain.point(omega))
    }

    /// The transfer function: poles from the eigenvalues of `A`, numerator by interpolation of
    /// `G(x)·den(x)` on a circle (a well-conditioned DFT), see `numerator_by_interpolation`.
    pub fn to_tf(&self) -> Result<Tf<D>, LtiError> {
        let poles = self.poles()?;
        let den = Poly::from_roots(&poles)?;
        let radius = if self.domain.ts().is_some() {
            1.0
        } else {
            geometric_radius(&poles)
        };
        let degree = if self.d == 0.0 {
            self.order().saturating_sub(1)
        } else {
            self.order()
        };
        let num = if self.domain.ts().is_some() {
            numerator_by_interpolation(|x| self.eval(x), &den, degree, radius)
        } else {
            numerator_over_radii(|x| self.eval(x), &den, degree, radius)
        };
        Tf::with_domain(num, den, self.domain)
    }
}

impl Ss<Continuous> {
    /// The controllable canonical form (2.3)-(2.4): with `A(s)` monic and
    /// `B(s) = b_m s^m + … + b_0`, `A_c` is the companion matrix of `A(s)`,
    /// `b_c = [0 … 0 b_0]ᵀ` and `c_c = [1, b_1/b_0, …, b_m/b_0, 0, …, 0]`.
    ///
    /// Errors: a zero at the origin (`b_0 = 0`) and models that are not strictly proper.
    pub fn controllable_canonical(tf: &Tf<Continuous>) -> Result<Self, LtiError> {
        if !tf.is_strictly_proper() {
            return Err(LtiError::NotStrictlyProper {
                what: "the controllable canonical form (2.4)",
            });
        }
        let tf = tf.normalized();
        let b0 = tf.num().coeff(0);
        if b0 == 0.0 {
            return Err(LtiError::CcfZeroAtOrigin);
        }
        let n = tf.order();
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n - 1 {
            a[(i, i + 1)] = 1.0;
        }
        let mut c = RowDVector::zeros(n);
        for i in 0..n {
            a[(n - 1, i)] = -tf.den().coeff(i);
            c[i] = tf.num().coeff(i) / b0;
        }
        let mut b = DVector::zeros(n);
        b[n - 1] = b0;
        Ss::new(a, b, c, 0.0, Continuous)
    }
}

/// Eigenvalues of a real square matrix (balanced real Schur form), conjugate pairs exact.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex64>, LtiError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut m = a.clone();
    crate::linalg::balance(&mut m);
    let schur = Schur::try_new(m, f64::EPSILON, 100 * n.max(10)).ok_or(LtiError::Poly(
        crate::poly::PolyError::RootsDidNotConverge { degree: n },
    ))?;
    let mut e = crate::poly::symmetrize(schur.complex_eigenvalues().iter().copied().collect());
    crate::poly::sort_roots(&mut e);
    Ok(e)
}

/// A radius for interpolation in the `s` plane: the geometric mean of the nonzero root moduli.
pub(crate) fn geometric_radius(roots: &[Complex64]) -> f64 {
    let logs: Vec<f64> = roots
        .iter()
        .map(|r| r.norm())
        .filter(|m| *m > 0.0)
        .map(f64::ln)
        .collect();
    if logs.is_empty() {
        1.0
    } else {
        (logs.iter().sum::<f64>() / logs.len() as f64).exp()
    }
}

/// As [`numerator_by_interpolation`] on `|s| = radius` (which fixes the degree), each
/// coefficient then taken from the circle among `radius · 10^j` (`|j| ≤`[`RADII`]) on which it
/// weighs most against the others: coefficient `c_k` read on a circle of radius `r` carries an
/// error of `ε · max_j |c_j| r^{j-k}`, so the low coefficients of a numerator whose zeros lie far
/// below the poles (zeros at 3 rad/s, poles at 700-900 rad/s: the constant term to 1e-7 on the
/// poles' circle) come from a smaller circle, and the high ones of zeros far above the poles
/// from a larger one.
fn numerator_over_radii(
    g: impl Fn(Complex64) -> Complex64,
    den: &Poly,
    degree: usize,
    radius: f64,
) -> Poly {
    let base = numerator_by_interpolation(&g, den, degree, radius);
    let d = base.degree();
    let mut best: Vec<(f64, f64)> = (0..=d)
        .map(|k| (weight(&base, k, radius), base.coeff(k)))
        .collect();
    for j in (-(RADII as i32)..=RADII as i32).filter(|j| *j != 0) {
        let r = radius * 10f64.powi(j);
        let q = interpolated_coefficients(&g, den, d, r);
        for (k, b) in best.iter_mut().enumerate() {
            let w = weight(&q, k, r);
            if w > b.0 {
                *b = (w, q.coeff(k));
            }
        }
    }
    Poly::new(best.into_iter().map(|(_, c)| c).collect())
}

/// The decades below and above the poles' circle on which [`numerator_over_radii`] reads
/// coefficients.
const RADII: usize = 6;

/// `|c_k| r^k / max_j |c_j| r^j`: how much coefficient `k` weighs on the circle of radius `r`.
fn weight(p: &Poly, k: usize, r: f64) -> f64 {
    let scaled = |j: usize| (p.coeff(j) * r.powi(j as i32)).abs();
    let max = (0..=p.degree()).map(scaled).fold(0.0, f64::max);
    if max > 0.0 && max.is_finite() {
        scaled(k) / max
    } else {
        0.0
    }
}

/// The `degree + 1` coefficients interpolated on `|x| = radius`, none dropped.
fn interpolated_coefficients(
    g: impl Fn(Complex64) -> Complex64,
    den: &Poly,
    degree: usize,
    radius: f64,
) -> Poly {
    let (scaled, rho) = scaled_coefficients(g, den, degree, radius);
    Poly::new(unscaled(scaled, rho))
}

/// The inverse DFT of `G(x)·den(x)` at `degree + 1` points of the circle `|x| = radius` (rotated
/// off the real axis): the coefficients scaled by `ρ^j`, and `ρ`.
fn scaled_coefficients(
    g: impl Fn(Complex64) -> Complex64,
    den: &Poly,
    degree: usize,
    radius: f64,
) -> (Vec<Complex64>, Complex64) {
    let m = degree + 1;
    let theta0 = 0.61803398875 * std::f64::consts::PI / m as f64 + 0.1234;
    let rho = Complex64::from_polar(radius, theta0);
    let w: Vec<Complex64> = (0..m)
        .map(|k| Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / m as f64))
        .collect();
    let vals: Vec<Complex64> = w
        .iter()
        .map(|wk| {
            let x = rho * wk;
            g(x) * den.eval_complex(x)
        })
        .collect();
    let scaled = (0..m)
        .map(|j| {
            let mut acc = Complex64::new(0.0, 0.0);
            for (k, v) in vals.iter().enumerate() {
                acc += v * w[(k * j) % m].conj();
            }
            acc / m as f64
        })
        .collect();
    (scaled, rho)
}

/// The real coefficients `Re(a_j / ρ^j)` of scaled ones.
fn unscaled(scaled: Vec<Complex64>, rho: Complex64) -> Vec<f64> {
    let mut coeffs = Vec::with_capacity(scaled.len());
    let mut rj = Complex64::new(1.0, 0.0);
    for a in scaled {
        coeffs.push((a / rj).re);
        rj *= rho;
    }
    coeffs
}

/// Recovers the numerator `N(x) = G(x)·den(x)` of degree `≤ degree` from values of `G` at
/// `degree + 1` points on the circle `|x| = radius` (rotated off the real axis so that poles on
/// the axis are never hit). The coefficients are an inverse DFT, which is unitary and hence well
/// conditioned. Leading coefficients below `1e-10` of the largest scaled one are noise from the
/// relative degree and are dropped.
pub(crate) fn numerator_by_interpolation(
    g: impl Fn(Complex64) -> Complex64,
    den: &Poly,
    degree: usize,
    radius: f64,
) -> Poly {
    let (mut scaled, rho) = scaled_coefficients(g, den, degree, radius);
    let max = scaled.iter().map(|v| v.norm()).fold(0.0, f64::max);
    while scaled.len() > 1 && scaled[scaled.len() - 1].norm() <= 1e-10 * max {
        scaled.pop();
    }
    Poly::new(unscaled(scaled, rho))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Discrete;

    fn stage8() -> Tf<Continuous> {
        let a = &(&Poly::from_descending(&[1.0, 1e4])
            * &Poly::from_descending(&[1.0, 83.0, 2100.0]))
            * &Poly::from_descending(&[1.0, 25.0, 11000.0]);
        let b = Poly::from_descending(&[1.0, -250.0]) * Poly::from_descending(&[1.0, -140.0]);
        Tf::new(b.scale(470.0), a).unwrap()
    }

    fn assert_tf_close<D: Domain>(a: &Tf<D>, b: &Tf<D>, tol: f64) {
        let a = a.normalized();
        let b = b.normalized();
        assert_eq!(a.num().degree(), b.num().degree(), "{a} vs {b}");
        assert_eq!(a.den().degree(), b.den().degree());
        let nmax = b.num().coeffs().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..=b.num().degree() {
            assert!(
                (a.num().coeff(k) - b.num().coeff(k)).abs() <= tol * nmax,
                "num {k}: {a} vs {b}"
            );
        }
        for k in 0..=b.den().degree() {
            let s = b.den().coeff(k).abs().max(1e-300);
            assert!(
                (a.den().coeff(k) - b.den().coeff(k)).abs() <= tol * s,
                "den {k}"
            );
        }
    }

    #[test]
    fn tf_ss_tf_round_trip() {
        let tf = stage8();
        let ss = Ss::from_tf(&tf).unwrap();
        assert_tf_close(&ss.to_tf().unwrap(), &tf, 1e-9);
        let ccf = Ss::controllable_canonical(&tf).unwrap();
        assert_tf_close(&ccf.to_tf().unwrap(), &tf, 1e-9);
        // biproper with feedthrough
        let bi = Tf::from_descending(&[2.0, 3.0, 5.0], &[1.0, 0.5, 4.0]).unwrap();
        let ss = Ss::from_tf(&bi).unwrap();
        assert_eq!(ss.d(), 2.0);
        assert_tf_close(&ss.to_tf().unwrap(), &bi, 1e-12);
        // discrete
        let dz = Tf::new_discrete(
            Poly::from_descending(&[1e-9, 2e-9]),
            Poly::from_descending(&[1.0, -1.9, 0.95]),
            1e-3,
        )
        .unwrap();
        let ss: Ss<Discrete> = Ss::from_tf(&dz).unwrap();
        assert_tf_close(&ss.to_tf().unwrap(), &dz, 1e-12);
    }

    #[test]
    fn ccf_matches_equation_2_4() {
        let tf = stage8();
        let ccf = Ss::controllable_canonical(&tf).unwrap();
        let b0 = 470.0 * 250.0 * 140.0;
        assert_eq!(ccf.b()[4], b0);
        assert_eq!(ccf.c()[0], 1.0);
        assert!((ccf.c()[1] - 470.0 * (-390.0) / b0).abs() < 1e-15);
        assert!((ccf.c()[2] - 470.0 / b0).abs() < 1e-18);
        assert_eq!(ccf.c()[3], 0.0);
        let s = Complex64::new(0.0, 300.0);
        assert!((ccf.eval(s) - tf.eval(s)).norm() < 1e-10 * tf.eval(s).norm());
    }

    #[test]
    fn ccf_refuses_zero_at_origin_and_biproper() {
        let tf = Tf::from_descending(&[1.0, 0.0], &[1.0, 2.0, 1.0]).unwrap();
        assert_eq!(
            Ss::controllable_canonical(&tf),
            Err(LtiError::CcfZeroAtOrigin)
        );
        // the general realization has no such restriction
        assert!(Ss::from_tf(&tf).is_ok());
        let bi = Tf::from_descending(&[1.0, 1.0], &[1.0, 2.0]).unwrap();
        assert!(matches!(
            Ss::controllable_canonical(&bi),
            Err(LtiError::NotStrictlyProper { .. })
        ));
    }

    #[test]
    fn balancing_shrinks_the_companion_matrix() {
        let tf = stage8();
        let ccf = Ss::controllable_canonical(&tf).unwrap();
        let bal = Ss::from_tf(&tf).unwrap();
        assert!(bal.a().norm() < 1e-3 * ccf.a().norm());
    }
}
