//! Real polynomials: arithmetic, evaluation, derivatives and roots.
//!
//! Coefficients are stored in **ascending** powers (`c[0] + c[1] x + …`), which keeps the
//! arithmetic simple; [`Poly::from_descending`] and [`Poly::coeffs_descending`] speak the
//! MATLAB-style order used in plant files and in the dissertation's printed models.
//!
//! Roots are the eigenvalues of the balanced companion matrix (Parlett–Reinsch balancing, real
//! Schur form), then polished by Newton's method on the polynomial itself and made exactly
//! conjugate-symmetric. Roots at the origin are split off exactly before the eigenvalue problem,
//! so integrators (`s`, `s²`) come out as exact zeros.

use nalgebra::{DMatrix, Schur};
use num_complex::Complex64;
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

/// Errors of polynomial operations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolyError {
    /// A coefficient is NaN or infinite.
    #[error("polynomial coefficient {index} is not finite ({value})")]
    NonFinite {
        /// Position of the coefficient (ascending powers).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The eigenvalue iteration for the roots did not converge.
    #[error("root finding did not converge for a polynomial of degree {degree}")]
    RootsDidNotConverge {
        /// Degree of the polynomial.
        degree: usize,
    },
    /// Complex roots given without their conjugates cannot form a real polynomial.
    #[error("roots are not closed under conjugation (root {re}{im:+}j has no conjugate partner)")]
    NotConjugateSymmetric {
        /// Real part of the unpaired root.
        re: f64,
        /// Imaginary part of the unpaired root.
        im: f64,
    },
    /// Division by the zero polynomial.
    #[error("division by the zero polynomial")]
    DivisionByZero,
}

/// A polynomial with real coefficients, stored in ascending powers.
///
/// The representation is normalized: the leading coefficient is nonzero, except for the zero
/// polynomial, which is stored as `[0.0]`.
#[derive(Clone, PartialEq)]
pub struct Poly {
    c: Vec<f64>,
}

impl fmt::Debug for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Poly(desc {:?})", self.coeffs_descending())
    }
}

impl fmt::Display for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_with_var(f, 's')
    }
}

impl Poly {
    /// From coefficients in ascending powers. Leading zeros are trimmed.
    pub fn new(ascending: Vec<f64>) -> Self {
        let mut c = ascending;
        while c.len() > 1 && c[c.len() - 1] == 0.0 {
            c.pop();
        }
        if c.is_empty() {
            c.push(0.0);
        }
        Poly { c }
    }

    /// From coefficients in descending powers, `[c_n, …, c_1, c_0]`.
    pub fn from_descending(descending: &[f64]) -> Self {
        let mut c = descending.to_vec();
        c.reverse();
        Poly::new(c)
    }

    /// The constant polynomial `k`.
    pub fn constant(k: f64) -> Self {
        Poly::new(vec![k])
    }

    /// The monomial `x`.
    pub fn x() -> Self {
        Poly::new(vec![0.0, 1.0])
    }

    /// `x^k`.
    pub fn monomial(k: usize) -> Self {
        let mut c = vec![0.0; k + 1];
        c[k] = 1.0;
        Poly { c }
    }

    /// The zero polynomial.
    pub fn zero() -> Self {
        Poly { c: vec![0.0] }
    }

    /// The monic polynomial with the given roots. The roots must be closed under conjugation
    /// (within `1e-9` relative); the product is formed in complex arithmetic and its real part
    /// kept.
    pub fn from_roots(roots: &[Complex64]) -> Result<Self, PolyError> {
        check_conjugate_symmetric(roots)?;
        let mut acc = vec![Complex64::new(1.0, 0.0)];
        // Multiply real roots and conjugate pairs as real factors where possible, so that the
        // result is exactly real.
        let mut real_acc = Poly::constant(1.0);
        let mut used = vec![false; roots.len()];
        for i in 0..roots.len() {
            if used[i] {
                continue;
            }
            let r = roots[i];
            if r.im == 0.0 {
                real_acc = &real_acc * &Poly::new(vec![-r.re, 1.0]);
                used[i] = true;
                continue;
            }
            // find the conjugate partner
            let partner = (0..roots.len())
                .filter(|&j| j != i && !used[j])
                .min_by(|&a, &b| {
                    (roots[a] - r.conj())
                        .norm()
                        .total_cmp(&(roots[b] - r.conj()).norm())
                });
            match partner {
                Some(j) if (roots[j] - r.conj()).norm() <= 1e-9 * r.norm().max(1e-300) => {
                    used[i] = true;
                    used[j] = true;
                    let re = 0.5 * (r.re + roots[j].re);
                    let im2 = 0.5 * (r.im.abs() + roots[j].im.abs());
                    real_acc = &real_acc * &Poly::new(vec![re * re + im2 * im2, -2.0 * re, 1.0]);
                }
                _ => {
                    // unreachable after the symmetry check, but keep a complex fallback
                    used[i] = true;
                    let mut next = vec![Complex64::new(0.0, 0.0); acc.len() + 1];
                    for (k, a) in acc.iter().enumerate() {
                        next[k] -= a * r;
                        next[k + 1] += a;
                    }
                    acc = next;
                }
            }
        }
        let extra = Poly::new(acc.iter().map(|z| z.re).collect());
        Ok(&real_acc * &extra)
    }

    /// Rejects NaN and infinite coefficients.
    pub fn check_finite(&self) -> Result<(), PolyError> {
        for (index, &value) in self.c.iter().enumerate() {
            if !value.is_finite() {
                return Err(PolyError::NonFinite { index, value });
            }
        }
        Ok(())
    }

    /// Degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.c.len() - 1
    }

    /// Whether this is the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.len() == 1 && self.c[0] == 0.0
    }

    /// Leading coefficient.
    pub fn leading(&self) -> f64 {
        self.c[self.c.len() - 1]
    }

    /// Coefficient of `x^k` (0 beyond the degree).
    pub fn coeff(&self, k: usize) -> f64 {
        self.c.get(k).copied().unwrap_or(0.0)
    }

    /// Coefficients in ascending powers.
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Coefficients in descending powers.
    pub fn coeffs_descending(&self) -> Vec<f64> {
        self.c.iter().rev().copied().collect()
    }

    /// Multiplies every coefficient by `k`.
    pub fn scale(&self, k: f64) -> Self {
        Poly::new(self.c.iter().map(|v| v * k).collect())
    }

    /// Divides by the leading coefficient.
    pub fn monic(&self) -> Self {
        self.scale(1.0 / self.leading())
    }

    /// Evaluation at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.c.iter().rev().fold(0.0, |acc, &v| acc * x + v)
    }

    /// Evaluation at a complex point (Horner).
    pub fn eval_complex(&self, x: Complex64) -> Complex64 {
        self.c
            .iter()
            .rev()
            .fold(Complex64::new(0.0, 0.0), |acc, &v| acc * x + v)
    }

    /// First derivative.
    pub fn derivative(&self) -> Self {
        if self.c.len() <= 1 {
            return Poly::zero();
        }
        Poly::new(
            self.c
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &v)| v * k as f64)
                .collect(),
        )
    }

    /// The `k`-th derivative.
    pub fn derivative_n(&self, k: usize) -> Self {
        (0..k).fold(self.clone(), |p, _| p.derivative())
    }

    /// `self^k`.
    pub fn powi(&self, k: usize) -> Self {
        (0..k).fold(Poly::constant(1.0), |acc, _| &acc * self)
    }

    /// `p(a x)`: the polynomial with its variable scaled by `a`.
    pub fn scale_variable(&self, a: f64) -> Self {
        let mut f = 1.0;
        Poly::new(
            self.c
                .iter()
                .map(|&v| {
                    let out = v * f;
                    f *= a;
                    out
                })
                .collect(),
        )
    }

    /// `p(a + b x)` (Horner on polynomials).
    pub fn compose_affine(&self, a: f64, b: f64) -> Self {
        let lin = Poly::new(vec![a, b]);
        self.c
            .iter()
            .rev()
            .fold(Poly::zero(), |acc, &v| &(&acc * &lin) + &Poly::constant(v))
    }

    /// `p(-x)`.
    pub fn mirror(&self) -> Self {
        self.scale_variable(-1.0)
    }

    /// Polynomial long division: `self = q * d + r`, `deg r < deg d`.
    pub fn div_rem(&self, d: &Poly) -> Result<(Poly, Poly), PolyError> {
        if d.is_zero() {
            return Err(PolyError::DivisionByZero);
        }
        if self.degree() < d.degree() || self.is_zero() {
            return Ok((Poly::zero(), self.clone()));
        }
        let mut r = self.c.clone();
        let dn = d.degree();
        let lead = d.leading();
        let mut q = vec![0.0; self.degree() - dn + 1];
        for k in (0..q.len()).rev() {
            let coef = r[k + dn] / lead;
            q[k] = coef;
            for (j, &dv) in d.c.iter().enumerate() {
                r[k + j] -= coef * dv;
            }
            r[k + dn] = 0.0;
        }
        r.truncate(dn.max(1));
        Ok((Poly::new(q), Poly::new(r)))
    }

    /// Number of exact roots at the origin (trailing zero coefficients).
    pub fn roots_at_origin(&self) -> usize {
        if self.is_zero() {
            return 0;
        }
        self.c.iter().take_while(|&&v| v == 0.0).count()
    }

    /// All complex roots, sorted by real part then imaginary part, conjugate pairs exact.
    pub fn roots(&self) -> Result<Vec<Complex64>, PolyError> {
        self.check_finite()?;
        if self.is_zero() || self.degree() == 0 {
            return Ok(Vec::new());
        }
        let k0 = self.roots_at_origin();
        let reduced = Poly::new(self.c[k0..].to_vec());
        let mut roots = vec![Complex64::new(0.0, 0.0); k0];
        let n = reduced.degree();
        match n {
            0 => {}
            1 => roots.push(Complex64::new(-reduced.c[0] / reduced.c[1], 0.0)),
            2 => roots.extend(quadratic_roots(reduced.c[2], reduced.c[1], reduced.c[0])),
            _ => {
                let mut comp = DMatrix::<f64>::zeros(n, n);
                let lead = reduced.leading();
                for i in 1..n {
                    comp[(i, i - 1)] = 1.0;
                }
                for i in 0..n {
                    comp[(i, n - 1)] = -reduced.c[i] / lead;
                }
                crate::linalg::balance(&mut comp);
                let schur = Schur::try_new(comp, f64::EPSILON, 100 * n.max(10))
                    .ok_or(PolyError::RootsDidNotConverge { degree: n })?;
                let eig = schur.complex_eigenvalues();
                let mut found: Vec<Complex64> = eig.iter().copied().collect();
                if found.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
                    return Err(PolyError::RootsDidNotConverge { degree: n });
                }
                for z in found.iter_mut() {
                    *z = newton_polish(&reduced, *z);
                }
                roots.extend(symmetrize(found));
            }
        }
        sort_roots(&mut roots);
        Ok(roots)
    }

    fn fmt_with_var(&self, f: &mut fmt::Formatter<'_>, var: char) -> fmt::Result {
        if self.is_zero() {
            return write!(f, "0");
        }
        let mut first = true;
        for k in (0..self.c.len()).rev() {
            let v = self.c[k];
            if v == 0.0 {
                continue;
            }
            let sign = if v < 0.0 { "-" } else { "+" };
            if first {
                if v < 0.0 {
                    write!(f, "-")?;
                }
            } else {
                write!(f, " {sign} ")?;
            }
            let a = v.abs();
            match k {
                0 => write!(f, "{a:.6e}")?,
                1 => write!(f, "{a:.6e} {var}")?,
                _ => write!(f, "{a:.6e} {var}^{k}")?,
            }
            first = false;
        }
        Ok(())
    }

    /// Renders the polynomial with variable `var` (for `z` polynomials).
    pub fn display_var(&self, var: char) -> impl fmt::Display + '_ {
        struct D<'a>(&'a Poly, char);
        impl fmt::Display for D<'_> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.0.fmt_with_var(f, self.1)
            }
        }
        D(self, var)
    }
}

/// The two roots of `a x² + b x + c` without cancellation.
fn quadratic_roots(a: f64, b: f64, c: f64) -> [Complex64; 2] {
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 {
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        if q == 0.0 {
            return [Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0)];
        }
        [Complex64::new(q / a, 0.0), Complex64::new(c / q, 0.0)]
    } else {
        let re = -b / (2.0 * a);
        let im = (-disc).sqrt() / (2.0 * a.abs());
        [Complex64::new(re, -im), Complex64::new(re, im)]
    }
}

/// A few Newton steps on `p`, each accepted only if it reduces `|p|`.
fn newton_polish(p: &Poly, z0: Complex64) -> Complex64 {
    let dp = p.derivative();
    let mut z = z0;
    let mut fz = p.eval_complex(z).norm();
    for _ in 0..8 {
        let d = dp.eval_complex(z);
        if d.norm() == 0.0 {
            break;
        }
        let step = p.eval_complex(z) / d;
        let cand = z - step;
        let fc = p.eval_complex(cand).norm();
        if fc < fz {
            z = cand;
            fz = fc;
        } else {
            break;
        }
        if step.norm() <= f64::EPSILON * z.norm() {
            break;
        }
    }
    z
}

/// Makes nearly-real roots real and pairs the others into exact conjugates.
pub(crate) fn symmetrize(mut roots: Vec<Complex64>) -> Vec<Complex64> {
    let scale = |z: Complex64| z.norm().max(1e-300);
    let mut out = Vec::with_capacity(roots.len());
    // real ones
    roots.retain(|z| {
        if z.im.abs() <= 1e-10 * scale(*z) {
            out.push(Complex64::new(z.re, 0.0));
            false
        } else {
            true
        }
    });
    let mut upper: Vec<Complex64> = roots.iter().copied().filter(|z| z.im > 0.0).collect();
    let mut lower: Vec<Complex64> = roots.iter().copied().filter(|z| z.im < 0.0).collect();
    // pair greedily by distance to the conjugate
    while let Some(u) = upper.pop() {
        if lower.is_empty() {
            out.push(u);
            continue;
        }
        let (j, _) = lower
            .iter()
            .enumerate()
            .map(|(j, l)| (j, (l.conj() - u).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("nonempty");
        let l = lower.swap_remove(j);
        let re = 0.5 * (u.re + l.re);
        let im = 0.5 * (u.im - l.im);
        out.push(Complex64::new(re, im));
        out.push(Complex64::new(re, -im));
    }
    out.extend(lower);
    out
}

/// Sorts roots by real part, then imaginary part.
pub fn sort_roots(roots: &mut [Complex64]) {
    roots.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
}

/// Checks that complex roots come in conjugate pairs (within `1e-9` relative).
pub fn check_conjugate_symmetric(roots: &[Complex64]) -> Result<(), PolyError> {
    let mut pending: Vec<Complex64> = roots.iter().copied().filter(|z| z.im != 0.0).collect();
    while let Some(z) = pending.pop() {
        let tol = 1e-9 * z.norm();
        match pending.iter().position(|w| (*w - z.conj()).norm() <= tol) {
            Some(j) => {
                pending.swap_remove(j);
            }
            None => return Err(PolyError::NotConjugateSymmetric { re: z.re, im: z.im }),
        }
    }
    Ok(())
}

/// Pairs of roots of `a` and `b` closer than `rel_tol · max(1, |root|)`: common factors.
pub fn common_roots(a: &[Complex64], b: &[Complex64], rel_tol: f64) -> Vec<Complex64> {
    let mut used = vec![false; b.len()];
    let mut out = Vec::new();
    for za in a {
        let tol = rel_tol * za.norm().max(1.0);
        if let Some(j) = (0..b.len()).find(|&j| !used[j] && (b[j] - za).norm() <= tol) {
            used[j] = true;
            out.push(*za);
        }
    }
    out
}

impl Add for &Poly {
    type Output = Poly;
    fn add(self, o: &Poly) -> Poly {
        let n = self.c.len().max(o.c.len());
        Poly::new((0..n).map(|k| self.coeff(k) + o.coeff(k)).collect())
    }
}

impl Sub for &Poly {
    type Output = Poly;
    fn sub(self, o: &Poly) -> Poly {
        let n = self.c.len().max(o.c.len());
        Poly::new((0..n).map(|k| self.coeff(k) - o.coeff(k)).collect())
    }
}

impl Mul for &Poly {
    type Output = Poly;
    fn mul(self, o: &Poly) -> Poly {
        let mut c = vec![0.0; self.c.len() + o.c.len() - 1];
        for (i, &a) in self.c.iter().enumerate() {
            if a == 0.0 {
                continue;
            }
            for (j, &b) in o.c.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly::new(c)
    }
}

impl Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scale(-1.0)
    }
}

macro_rules! forward_owned {
    ($tr:ident, $m:ident) => {
        impl $tr for Poly {
            type Output = Poly;
            fn $m(self, o: Poly) -> Poly {
                (&self).$m(&o)
            }
        }
    };
}
forward_owned!(Add, add);
forward_owned!(Sub, sub);
forward_owned!(Mul, mul);

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    #[test]
    fn arithmetic_and_eval() {
        let p = Poly::from_descending(&[1.0, -3.0, 2.0]); // (x-1)(x-2)
        assert_eq!(p.eval(1.0), 0.0);
        assert_eq!(p.eval(3.0), 2.0);
        let q = Poly::from_descending(&[1.0, 1.0]);
        let prod = &p * &q;
        assert_eq!(prod.coeffs_descending(), vec![1.0, -2.0, -1.0, 2.0]);
        let (qq, r) = prod.div_rem(&q).unwrap();
        assert_eq!(qq, p);
        assert!(r.is_zero());
        assert_eq!(p.derivative().coeffs_descending(), vec![2.0, -3.0]);
        assert_eq!((&p - &p), Poly::zero());
        let z = p.eval_complex(c(0.0, 1.0));
        assert_eq!(z, c(1.0, -3.0));
    }

    #[test]
    fn roots_real_complex_and_origin() {
        let roots = vec![
            c(0.0, 0.0),
            c(-1e4, 0.0),
            c(-41.5, 20.8),
            c(-41.5, -20.8),
            c(250.0, 0.0),
        ];
        let p = Poly::from_roots(&roots).unwrap();
        let found = p.roots().unwrap();
        let mut expect = roots.clone();
        sort_roots(&mut expect);
        assert_eq!(found.len(), 5);
        for (a, b) in found.iter().zip(expect.iter()) {
            assert!((a - b).norm() <= 1e-10 * b.norm().max(1.0), "{a} vs {b}");
        }
        assert_eq!(found.iter().filter(|z| **z == c(0.0, 0.0)).count(), 1);
        // conjugates are exact
        let cpl: Vec<_> = found.iter().filter(|z| z.im != 0.0).collect();
        assert_eq!(cpl[0].conj(), *cpl[1]);
    }

    #[test]
    fn unpaired_complex_root_is_an_error() {
        assert!(matches!(
            Poly::from_roots(&[c(1.0, 2.0)]),
            Err(PolyError::NotConjugateSymmetric { .. })
        ));
    }

    #[test]
    fn nonfinite_roots_error() {
        let p = Poly::new(vec![1.0, f64::NAN, 1.0]);
        assert!(matches!(p.roots(), Err(PolyError::NonFinite { .. })));
    }

    #[test]
    fn common_roots_are_detected() {
        let a = vec![c(-1.0, 0.0), c(-2.0, 0.0)];
        let b = vec![c(-3.0, 0.0), c(-2.0 + 1e-12, 0.0)];
        assert_eq!(common_roots(&a, &b, 1e-8).len(), 1);
        assert!(common_roots(&a, &[c(-2.1, 0.0)], 1e-8).is_empty());
    }
}
