//! Exact simulation of a continuous plant driven through a zero-order hold.
//!
//! Between samples the input is constant, so the state evolves exactly as
//! `x(kT + τ) = e^{Aτ} x_k + Γ(τ) u_k` with `Γ(τ) = ∫₀^τ e^{Aσ} dσ b`; the output on an
//! intersample grid `τ_j = j T / m` is `y = c x(kT + τ_j) + d u_k` (DESIGN.md, "Intersample").
//! All transition matrices are computed once, by matrix exponentials of the augmented matrix.

use super::c2d::zoh_matrices;

/// Intersample points per sample by default (the simulator's grid, and the grid on which the
/// constrained regenerations bound the output).
pub const DEFAULT_SUBSTEPS: usize = 20;
use super::{Continuous, LtiError, Ss};
use nalgebra::{DMatrix, DVector, RowDVector};

/// A precomputed exact ZOH simulator with `substeps` output points per sample.
#[derive(Debug, Clone)]
pub struct ZohSimulator {
    ts: f64,
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    c: RowDVector<f64>,
    d: f64,
    sub: Vec<(RowDVector<f64>, f64)>,
}

/// Output of [`ZohSimulator::simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct ZohResponse {
    /// `y(kT)` for every input sample `k` (before the input `u_k` acts, plus `d u_k`).
    pub samples: Vec<f64>,
    /// `y(kT + jT/m)` for `k` over the inputs and `j = 0..m`, sample-major.
    pub intersample: Vec<f64>,
    /// The state after the last input sample.
    pub final_state: DVector<f64>,
}

impl ZohSimulator {
    /// Prepares the simulator for `plant` at sampling period `ts` with `substeps ≥ 1` output
    /// points per sample.
    pub fn new(plant: &Ss<Continuous>, ts: f64, substeps: usize) -> Result<Self, LtiError> {
        let ts = super::Discrete::new(ts)?.period();
        if substeps == 0 {
            return Err(LtiError::InvalidArgument(
                "the intersample grid needs at least one point per sample".into(),
            ));
        }
        let (phi, gamma) = zoh_matrices(plant.a(), plant.b(), ts);
        let sub = (0..substeps)
            .map(|j| {
                let tau = ts * j as f64 / substeps as f64;
                let (p, g) = zoh_matrices(plant.a(), plant.b(), tau);
                (plant.c() * p, (plant.c() * g)[0] + plant.d())
            })
            .collect();
        Ok(ZohSimulator {
            ts,
            phi,
            gamma,
            c: plant.c().clone(),
            d: plant.d(),
            sub,
        })
    }

    /// Sampling period.
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// Points per sample of the intersample grid.
    pub fn substeps(&self) -> usize {
        self.sub.len()
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.phi.nrows()
    }

    /// `y(kT) = c x_k + d u_k`.
    pub fn output(&self, x: &DVector<f64>, u: f64) -> f64 {
        self.c.dot(&x.transpose()) + self.d * u
    }

    /// Appends the outputs on the intersample grid of the step from `x` under `u`.
    pub fn intersample(&self, x: &DVector<f64>, u: f64, out: &mut Vec<f64>) {
        for (cp, cg) in &self.sub {
            out.push(cp.dot(&x.transpose()) + cg * u);
        }
    }

    /// The sampled model `(Φ, Γ, c, d)`.
    pub fn matrices(&self) -> (&DMatrix<f64>, &DVector<f64>, &RowDVector<f64>, f64) {
        (&self.phi, &self.gamma, &self.c, self.d)
    }

    /// [`Self::intersample`] from a state held as a slice (the runtime block's).
    pub fn intersample_from(&self, x: &[f64], u: f64, out: &mut Vec<f64>) {
        for (cp, cg) in &self.sub {
            let mut acc = 0.0;
            for (c, v) in cp.iter().zip(x) {
                acc += c * v;
            }
            out.push(acc + cg * u);
        }
    }

    /// The runtime block of the sampled plant ([`nmp_rt::StateSpace`], capacity `N`).
    pub fn runtime<const N: usize>(&self) -> Result<nmp_rt::StateSpace<N>, LtiError> {
        let n = self.order();
        let mut a = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                a.push(self.phi[(i, j)]);
            }
        }
        let b: Vec<f64> = self.gamma.iter().copied().collect();
        let c: Vec<f64> = self.c.iter().copied().collect();
        nmp_rt::StateSpace::new(&a, &b, &c, self.d).map_err(|e| {
            LtiError::InvalidArgument(format!("plant of order {n} for the runtime block: {e}"))
        })
    }

    /// `x ← Φ x + Γ u`.
    pub fn advance(&self, x: &mut DVector<f64>, u: f64) {
        let next = &self.phi * &*x + &self.gamma * u;
        *x = next;
    }

    /// Simulates from `x0` (zero if `None`) under the held inputs `u`.
    pub fn simulate(&self, u: &[f64], x0: Option<&DVector<f64>>) -> Result<ZohResponse, LtiError> {
        let n = self.phi.nrows();
        let mut x = match x0 {
            Some(x) if x.len() != n => {
                return Err(LtiError::Dimension(format!(
                    "initial state has {} entries, the plant has {n} states",
                    x.len()
                )));
            }
            Some(x) => x.clone(),
            None => DVector::zeros(n),
        };
        let mut samples = Vec::with_capacity(u.len());
        let mut intersample = Vec::with_capacity(u.len() * self.sub.len());
        for (k, &uk) in u.iter().enumerate() {
            if !uk.is_finite() {
                return Err(LtiError::InvalidArgument(format!(
                    "input sample {k} is not finite ({uk})"
                )));
            }
            samples.push((&self.c * &x)[0] + self.d * uk);
            for (cp, cg) in &self.sub {
                intersample.push((cp * &x)[0] + cg * uk);
            }
            x = &self.phi * &x + &self.gamma * uk;
        }
        Ok(ZohResponse {
            samples,
            intersample,
            final_state: x,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Tf;

    #[test]
    fn first_order_and_double_integrator_are_exact() {
        let tf = Tf::from_descending(&[1.0], &[1.0, 1.0]).unwrap();
        let sim = ZohSimulator::new(&Ss::from_tf(&tf).unwrap(), 0.1, 10).unwrap();
        let r = sim.simulate(&[1.0; 20], None).unwrap();
        for (i, y) in r.intersample.iter().enumerate() {
            let t = i as f64 * 0.01;
            assert!((y - (1.0 - (-t).exp())).abs() < 1e-14, "t={t}");
        }
        let tf2 = Tf::from_descending(&[1.0], &[1.0, 0.0, 0.0]).unwrap();
        let sim2 = ZohSimulator::new(&Ss::from_tf(&tf2).unwrap(), 0.5, 5).unwrap();
        let r2 = sim2.simulate(&[1.0; 8], None).unwrap();
        for (i, y) in r2.intersample.iter().enumerate() {
            let t = i as f64 * 0.1;
            assert!((y - t * t / 2.0).abs() < 1e-13, "t={t}: {y}");
        }
        assert_eq!(r2.samples.len(), 8);
        assert!(sim2.simulate(&[f64::NAN], None).is_err());
    }
}
