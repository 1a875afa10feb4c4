//! Transfer functions `N(x)/D(x)` in `s` or `z`.

use super::{Continuous, Discrete, Domain, LtiError, Zpk};
use crate::poly::Poly;
use num_complex::Complex64;

/// A proper SISO transfer function `num/den` in the domain `D`.
///
/// Invariants (checked by every constructor): finite coefficients, nonzero numerator and
/// denominator, `deg num ≤ deg den`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tf<D: Domain> {
    num: Poly,
    den: Poly,
    domain: D,
}

impl Tf<Continuous> {
    /// A continuous transfer function from numerator and denominator polynomials in `s`.
    pub fn new(num: Poly, den: Poly) -> Result<Self, LtiError> {
        Tf::with_domain(num, den, Continuous)
    }

    /// From coefficient slices in descending powers of `s`.
    pub fn from_descending(num: &[f64], den: &[f64]) -> Result<Self, LtiError> {
        if num.is_empty() {
            return Err(LtiError::ZeroNumerator);
        }
        if den.is_empty() {
            return Err(LtiError::ZeroDenominator);
        }
        Tf::new(Poly::from_descending(num), Poly::from_descending(den))
    }
}

impl Tf<Discrete> {
    /// A discrete transfer function in `z` with sampling period `ts`.
    pub fn new_discrete(num: Poly, den: Poly, ts: f64) -> Result<Self, LtiError> {
        Tf::with_domain(num, den, Discrete::new(ts)?)
    }

    /// The sampling period.
    pub fn ts(&self) -> f64 {
        self.domain.period()
    }
}

impl<D: Domain> Tf<D> {
    /// A transfer function in an explicit domain.
    pub fn with_domain(num: Poly, den: Poly, domain: D) -> Result<Self, LtiError> {
        num.check_finite()?;
        den.check_finite()?;
        if num.is_zero() {
            return Err(LtiError::ZeroNumerator);
        }
        if den.is_zero() {
            return Err(LtiError::ZeroDenominator);
        }
        if num.degree() > den.degree() {
            return Err(LtiError::Improper {
                num_degree: num.degree(),
                den_degree: den.degree(),
            });
        }
        Ok(Tf { num, den, domain })
    }

    /// Numerator polynomial.
    pub fn num(&self) -> &Poly {
        &self.num
    }
    /// Denominator polynomial.
    pub fn den(&self) -> &Poly {
        &self.den
    }
    /// The time domain.
    pub fn domain(&self) -> D {
        self.domain
    }
    /// Order (denominator degree).
    pub fn order(&self) -> usize {
        self.den.degree()
    }
    /// Relative degree `deg den - deg num`.
    pub fn relative_degree(&self) -> usize {
        self.den.degree() - self.num.degree()
    }
    /// Whether `deg num < deg den`.
    pub fn is_strictly_proper(&self) -> bool {
        self.num.degree() < self.den.degree()
    }

    /// Same model with a monic denominator.
    pub fn normalized(&self) -> Self {
        let l = self.den.leading();
        Tf {
            num: self.num.scale(1.0 / l),
            den: self.den.scale(1.0 / l),
            domain: self.domain,
        }
    }

    /// Zeros (roots of the numerator).
    pub fn zeros(&self) -> Result<Vec<Complex64>, LtiError> {
        Ok(self.num.roots()?)
    }
    /// Poles (roots of the denominator).
    pub fn poles(&self) -> Result<Vec<Complex64>, LtiError> {
        Ok(self.den.roots()?)
    }
    /// The ZPK gain: leading numerator over leading denominator coefficient.
    pub fn gain(&self) -> f64 {
        self.num.leading() / self.den.leading()
    }

    /// Evaluation at a complex point `x` (`s` or `z`).
    pub fn eval(&self, x: Complex64) -> Complex64 {
        self.num.eval_complex(x) / self.den.eval_complex(x)
    }

    /// Frequency response at `omega` [rad/s]. For many frequencies, convert once with
    /// [`Tf::to_zpk`]: the product form is more accurate for high orders.
    pub fn freq_response(&self, omega: f64) -> Complex64 {
        self.eval(self.domain.point(omega))
    }

    /// Static gain: `G(0)` for `s`, `G(1)` for `z`; `None` when the model has a pole there
    /// (an integrator).
    pub fn dc_gain(&self) -> Option<f64> {
        let x = match self.domain.ts() {
            None => 0.0,
            Some(_) => 1.0,
        };
        let d = self.den.eval(x);
        if d == 0.0 {
            return None;
        }
        Some(self.num.eval(x) / d)
    }

    /// Zero-pole-gain form.
    pub fn to_zpk(&self) -> Result<Zpk<D>, LtiError> {
        Zpk::with_domain(self.zeros()?, self.poles()?, self.gain(), self.domain)
    }

    /// Series connection `self · other`.
    pub fn series(&self, other: &Tf<D>) -> Result<Tf<D>, LtiError> {
        self.check_same_domain(other)?;
        Tf::with_domain(&self.num * &other.num, &self.den * &other.den, self.domain)
    }

    /// Parallel connection `self + other`.
    pub fn parallel(&self, other: &Tf<D>) -> Result<Tf<D>, LtiError> {
        self.check_same_domain(other)?;
        let num = &(&self.num * &other.den) + &(&other.num * &self.den);
        Tf::with_domain(num, &self.den * &other.den, self.domain)
    }

    /// Negative feedback: `self / (1 + self · other)`.
    pub fn feedback(&self, other: &Tf<D>) -> Result<Tf<D>, LtiError> {
        self.check_same_domain(other)?;
        let num = &self.num * &other.den;
        let den = &(&self.den * &other.den) + &(&self.num * &other.num);
        Tf::with_domain(num, den, self.domain)
    }

    /// `k · self`.
    pub fn scale(&self, k: f64) -> Result<Tf<D>, LtiError> {
        Tf::with_domain(self.num.scale(k), self.den.clone(), self.domain)
    }

    fn check_same_domain(&self, other: &Tf<D>) -> Result<(), LtiError> {
        if self.domain != other.domain {
            return Err(LtiError::Dimension(format!(
                "models of different sampling periods ({:?} and {:?})",
                self.domain.ts(),
                other.domain.ts()
            )));
        }
        Ok(())
    }
}

impl<D: Domain> std::fmt::Display for Tf<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.domain.variable();
        write!(
            f,
            "({}) / ({})",
            self.num.display_var(v),
            self.den.display_var(v)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_inputs_are_typed_errors() {
        assert_eq!(
            Tf::from_descending(&[1.0, 0.0, 0.0], &[1.0, 1.0]),
            Err(LtiError::Improper {
                num_degree: 2,
                den_degree: 1
            })
        );
        assert_eq!(
            Tf::from_descending(&[0.0], &[1.0, 1.0]),
            Err(LtiError::ZeroNumerator)
        );
        assert_eq!(
            Tf::from_descending(&[], &[1.0, 1.0]),
            Err(LtiError::ZeroNumerator)
        );
        assert_eq!(
            Tf::from_descending(&[1.0], &[0.0, 0.0]),
            Err(LtiError::ZeroDenominator)
        );
        assert!(matches!(
            Tf::from_descending(&[f64::NAN], &[1.0, 1.0]),
            Err(LtiError::Poly(_))
        ));
        assert!(matches!(
            Tf::new_discrete(Poly::constant(1.0), Poly::x(), 0.0),
            Err(LtiError::InvalidSamplingTime(_))
        ));
        assert!(matches!(
            Tf::new_discrete(Poly::constant(1.0), Poly::x(), -1e-3),
            Err(LtiError::InvalidSamplingTime(_))
        ));
    }

    #[test]
    fn interconnections() {
        let p = Tf::from_descending(&[1.0], &[1.0, 0.0]).unwrap(); // 1/s
        let k = Tf::from_descending(&[2.0], &[1.0]).unwrap();
        let cl = p
            .series(&k)
            .unwrap()
            .feedback(&Tf::from_descending(&[1.0], &[1.0]).unwrap());
        let cl = cl.unwrap();
        // 2/(s+2)
        assert_eq!(cl.den().coeffs_descending(), vec![1.0, 2.0]);
        assert_eq!(cl.dc_gain(), Some(1.0));
        assert_eq!(p.dc_gain(), None);
        assert_eq!(p.relative_degree(), 1);
    }
}
