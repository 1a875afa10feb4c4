//! Exact simulation of a continuous plant driven through a zero-order hold.
//!
//! Between samples the input is constant, so the state evolves exactly as
//! `x(kT + τ) = e^{Aτ} x_k + Γ(τ) u_k` with `Γ(τ) = ∫₀^τ e^{Aσ} dσ b`; the output on an
//! intersample grid `τ_j = j T / m` is `y = c x(kT + τ_j) + d u_k` (DESIGN.md, "Intersample").
//! All transition matrices are computed once, by matrix exponentials of the augmented matrix.

use super::c2d::zoh_matrices;
pub use super::delay_states::{MAX_DELAY_STATES, check_delay_states, split_delay};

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

    /// The simulator of `e^{-s delay} plant` under the ZOH: with `delay = d T + θ`
    /// (`0 ≤ θ < T`), the plant's input is `u_{k-d-1}` on `[kT, kT + θ)` and `u_{k-d}` on
    /// `[kT + θ, (k+1)T)`, so
    ///
    /// ```text
    /// x_{k+1} = Φ x_k + Γ(T - θ) u_{k-d} + e^{A(T-θ)} Γ(θ) u_{k-d-1}
    /// ```
    ///
    /// (the modified z-transform in state space), simulated exactly with the past inputs as
    /// `m = d + [θ > 0]` extra states `w_j = u_{k-j}`; the intersample outputs split each step at
    /// `θ`. Without a delay it is [`ZohSimulator::new`]. A delay of more than
    /// [`MAX_DELAY_STATES`] samples is refused ([`LtiError::DelayTooLong`]).
    pub fn with_delay(
        plant: &Ss<Continuous>,
        ts: f64,
        substeps: usize,
        delay: f64,
    ) -> Result<Self, LtiError> {
        check_delay_states(
            delay,
            ts,
            MAX_DELAY_STATES,
            "the sampled delayed model holds (one state a sample)",
        )?;
        let base = Self::new(plant, ts, substeps)?;
        if delay == 0.0 {
            return Ok(base);
        }
        let ts = base.ts;
        let (d, theta) = split_delay(delay, ts);
        let frac = theta > 0.0;
        let n = plant.order();
        let m = d + usize::from(frac);
        if m == 0 {
            return Ok(base);
        }
        let (a, b, c, dd) = (plant.a(), plant.b(), plant.c(), plant.d());
        let (g0, g1) = if frac {
            let (_, g0, g1) = super::c2d::zoh_split(a, b, ts, theta);
            (g0, g1)
        } else {
            (base.gamma.clone(), DVector::zeros(n))
        };
        let na = n + m;
        let mut phi = DMatrix::zeros(na, na);
        phi.view_mut((0, 0), (n, n)).copy_from(&base.phi);
        let mut gamma = DVector::zeros(na);
        // u_{k-d}: the input itself (d = 0) or the state w_d
        if d == 0 {
            gamma.rows_mut(0, n).copy_from(&g0);
        } else {
            phi.view_mut((0, n + d - 1), (n, 1)).copy_from(&g0);
        }
        if frac {
            phi.view_mut((0, n + d), (n, 1)).copy_from(&g1);
        }
        gamma[n] = 1.0;
        for j in 1..m {
            phi[(n + j, n + j - 1)] = 1.0;
        }
        // y(kT) = c x_k + D (the plant's input at kT)
        let mut ca = RowDVector::zeros(na);
        ca.columns_mut(0, n).copy_from(c);
        let mut da = 0.0;
        let input_now = if frac {
            Some(n + d)
        } else if d > 0 {
            Some(n + d - 1)
        } else {
            None
        };
        match input_now {
            Some(j) => ca[j] += dd,
            None => da = dd,
        }
        let sub = (0..base.sub.len())
            .map(|j| {
                let tau = ts * j as f64 / base.sub.len() as f64;
                let (p, g) = zoh_matrices(a, b, tau);
                let mut row = RowDVector::zeros(na);
                row.columns_mut(0, n).copy_from(&(c * &p));
                let mut coef_u = 0.0;
                // the coefficient of u_{k-d} goes to w_d, or to the input for d = 0
                let mut add_current = |row: &mut RowDVector<f64>, v: f64| {
                    if d == 0 {
                        coef_u += v;
                    } else {
                        row[n + d - 1] += v;
                    }
                };
                if frac && tau < theta {
                    row[n + d] += (c * &g)[0] + dd;
                } else if frac {
                    let (p_rest, g_rest) = zoh_matrices(a, b, tau - theta);
                    let (_, g_theta) = zoh_matrices(a, b, theta);
                    row[n + d] += (c * (&p_rest * &g_theta))[0];
                    add_current(&mut row, (c * &g_rest)[0] + dd);
                } else {
                    add_current(&mut row, (c * &g)[0] + dd);
                }
                (row, coef_u)
            })
            .collect();
        Ok(ZohSimulator {
            ts,
            phi,
            gamma,
            c: ca,
            d: da,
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
        let (a, b, c, d) = self.runtime_matrices();
        nmp_rt::StateSpace::new(&a, &b, &c, d).map_err(|e| {
            LtiError::InvalidArgument(format!("plant of order {n} for the runtime block: {e}"))
        })
    }

    /// The sampled model `x⁺ = Φ x + Γ u`, `y = C x + D u` as the runtime block takes it:
    /// `Φ` row-major, `Γ`, `C`, `D`.
    pub fn runtime_matrices(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
        let n = self.order();
        let mut a = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                a.push(self.phi[(i, j)]);
            }
        }
        let b: Vec<f64> = self.gamma.iter().copied().collect();
        let c: Vec<f64> = self.c.iter().copied().collect();
        (a, b, c, self.d)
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
    /// A delay of 1e6 s (2.5e9 samples at 400 µs) asked for a model of 2.5e9 states and
    /// ended in a failed allocation: it is refused before anything is sized by it, naming its
    /// samples and the limit; 1e300 s alike, and a delay within the limit is taken.
    #[test]
    fn delays_longer_than_the_delayed_model_holds_are_refused_at_once() {
        let tf = Tf::from_descending(&[1.0], &[1.0, 1.0]).unwrap();
        let ss = Ss::from_tf(&tf).unwrap();
        for (delay, samples) in [(1e6, "2500000000"), (1e300, "2.500e303")] {
            let e = ZohSimulator::with_delay(&ss, 4e-4, 1, delay).unwrap_err();
            assert!(
                matches!(
                    e,
                    LtiError::DelayTooLong {
                        limit: MAX_DELAY_STATES,
                        ..
                    }
                ),
                "{e}"
            );
            let text = e.to_string();
            assert!(
                text.contains(&format!("{samples} samples"))
                    && text.contains(&format!("the {MAX_DELAY_STATES} samples")),
                "{text}"
            );
            let zpk = tf.to_zpk().unwrap();
            assert!(matches!(
                crate::lti::c2d_zoh_zpk_delayed(&zpk, 4e-4, delay),
                Err(LtiError::DelayTooLong { .. })
            ));
        }
        // the limit itself is held, one sample more (a fraction counts as one) is not
        let ts = 1e-3;
        let at = MAX_DELAY_STATES as f64 * ts;
        assert!(check_delay_states(at, ts, MAX_DELAY_STATES, "x").is_ok());
        assert!(check_delay_states(at + 0.5 * ts, ts, MAX_DELAY_STATES, "x").is_err());
        assert!(ZohSimulator::with_delay(&ss, ts, 1, 20.0 * ts).is_ok());
        for bad in [f64::NAN, f64::INFINITY, -1.0] {
            assert!(matches!(
                check_delay_states(bad, ts, 10, "x"),
                Err(LtiError::InvalidArgument(_))
            ));
        }
        assert!(matches!(
            check_delay_states(1.0, 0.0, 10, "x"),
            Err(LtiError::InvalidSamplingTime(_))
        ));
    }
}
