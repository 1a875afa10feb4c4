//! Zero-pole-gain form `k ∏(x - z_i) / ∏(x - p_i)`.

use super::{Continuous, Domain, LtiError, Tf};
use crate::poly::{Poly, check_conjugate_symmetric, sort_roots};
use num_complex::Complex64;

/// A proper SISO model in zero-pole-gain form. Zeros and poles are closed under conjugation,
/// finite, and sorted by real then imaginary part; the gain is finite and nonzero.
#[derive(Debug, Clone, PartialEq)]
pub struct Zpk<D: Domain> {
    zeros: Vec<Complex64>,
    poles: Vec<Complex64>,
    gain: f64,
    domain: D,
}

impl Zpk<Continuous> {
    /// A continuous ZPK model.
    pub fn new(zeros: Vec<Complex64>, poles: Vec<Complex64>, gain: f64) -> Result<Self, LtiError> {
        Zpk::with_domain(zeros, poles, gain, Continuous)
    }
}

impl<D: Domain> Zpk<D> {
    /// A ZPK model in an explicit domain.
    pub fn with_domain(
        mut zeros: Vec<Complex64>,
        mut poles: Vec<Complex64>,
        gain: f64,
        domain: D,
    ) -> Result<Self, LtiError> {
        super::finite("ZPK gain", gain)?;
        if gain == 0.0 {
            return Err(LtiError::ZeroGain);
        }
        for z in zeros.iter().chain(poles.iter()) {
            super::finite("real part of a zero or pole", z.re)?;
            super::finite("imaginary part of a zero or pole", z.im)?;
        }
        if zeros.len() > poles.len() {
            return Err(LtiError::Improper {
                num_degree: zeros.len(),
                den_degree: poles.len(),
            });
        }
        check_conjugate_symmetric(&zeros)?;
        check_conjugate_symmetric(&poles)?;
        sort_roots(&mut zeros);
        sort_roots(&mut poles);
        Ok(Zpk {
            zeros,
            poles,
            gain,
            domain,
        })
    }

    /// Zeros.
    pub fn zeros(&self) -> &[Complex64] {
        &self.zeros
    }
    /// Poles.
    pub fn poles(&self) -> &[Complex64] {
        &self.poles
    }
    /// Gain `k`.
    pub fn gain(&self) -> f64 {
        self.gain
    }
    /// Domain.
    pub fn domain(&self) -> D {
        self.domain
    }

    /// Evaluation at `x` in product form.
    pub fn eval(&self, x: Complex64) -> Complex64 {
        let mut v = Complex64::new(self.gain, 0.0);
        for z in &self.zeros {
            v *= x - z;
        }
        for p in &self.poles {
            v /= x - p;
        }
        v
    }

    /// Frequency response at `omega` [rad/s].
    pub fn freq_response(&self, omega: f64) -> Complex64 {
        self.eval(self.domain.point(omega))
    }

    /// Transfer function form (the polynomials are formed from real factors).
    pub fn to_tf(&self) -> Result<Tf<D>, LtiError> {
        let num = Poly::from_roots(&self.zeros)?.scale(self.gain);
        let den = Poly::from_roots(&self.poles)?;
        Tf::with_domain(num, den, self.domain)
    }

    /// Zeros outside the stability region (right half-plane, outside the unit disc).
    pub fn unstable_zeros(&self) -> Vec<Complex64> {
        self.zeros
            .iter()
            .copied()
            .filter(|z| !self.domain.is_stable(*z))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tf_zpk_round_trip() {
        let z = vec![Complex64::new(250.0, 0.0), Complex64::new(140.0, 0.0)];
        let p = vec![
            Complex64::new(-1e4, 0.0),
            Complex64::new(-41.5, 20.78),
            Complex64::new(-41.5, -20.78),
            Complex64::new(-12.5, 104.1),
            Complex64::new(-12.5, -104.1),
        ];
        let m = Zpk::new(z.clone(), p.clone(), 470.0).unwrap();
        let tf = m.to_tf().unwrap();
        let back = tf.to_zpk().unwrap();
        assert!((back.gain() - 470.0).abs() < 1e-12 * 470.0);
        for (a, b) in back.zeros().iter().zip(m.zeros()) {
            assert!((a - b).norm() < 1e-9 * b.norm());
        }
        for (a, b) in back.poles().iter().zip(m.poles()) {
            assert!((a - b).norm() < 1e-9 * b.norm());
        }
        let s = Complex64::new(3.0, 70.0);
        assert!((tf.eval(s) - m.eval(s)).norm() < 1e-12 * m.eval(s).norm());
        assert_eq!(m.unstable_zeros().len(), 2);
    }

    #[test]
    fn invalid_zpk() {
        assert_eq!(
            Zpk::new(vec![], vec![Complex64::new(-1.0, 0.0)], 0.0),
            Err(LtiError::ZeroGain)
        );
        assert!(
            Zpk::new(
                vec![Complex64::new(-1.0, 1.0)],
                vec![Complex64::new(-1.0, 0.0)],
                1.0
            )
            .is_err()
        );
        assert!(matches!(
            Zpk::new(vec![Complex64::new(-1.0, 0.0)], vec![], 1.0),
            Err(LtiError::Improper { .. })
        ));
    }
}
