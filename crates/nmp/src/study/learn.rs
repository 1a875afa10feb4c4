//! Learning from trials: iterative learning control (ILC) on the feedforward (`nmp learn`).
//!
//! PPTC is exact on its model, and the model is never exact: on stage-case8 at ±3 % natural
//! frequency its largest error grows from nanometres to tens of micrometres. A machine that
//! repeats a move closes that gap from its own trials (the dissertation's references [123, 124]
//! and the repetitive PTC of Fig. 1.11): after each trial the measured error corrects the next
//! trial's feedforward.
//!
//! # The learning model
//!
//! The map from the feedforward input to the output of the nominal 2-DOF loop (Fig. 2.4) with
//! the user's feedback ([`crate::control::feedforward_loop`]): `x⁺ = A x + B u_ff`, `y = C x`,
//! the sampled plant's states and the controller's. Over a trial of `N` samples it is the
//! lower-triangular Toeplitz operator `G`: a change `Δu` of the feedforward changes the output
//! by `G Δu` and the error `e = r - y` by `-G Δu`, whatever the reference and the nominal output
//! the feedback tracks (they enter the loop additively).
//!
//! # The law: norm-optimal ILC
//!
//! The next trial's input minimizes, on the model,
//!
//! ```text
//! J(Δu) = ‖e_k - G Δu‖² + β_Δ g² ‖Δu‖² + β_u g² ‖u_k + Δu‖²,   u_{k+1} = u_k + Δu,
//! ```
//!
//! `g` the largest gain of `G` over frequency (so that the weights `β` are dimensionless):
//! `Δu = (GᵀG + (β_Δ + β_u) g² I)⁻¹ (Gᵀ e_k - β_u g² u_k)`. On the model the error never grows
//! (`Δu = 0` is a candidate), and the weights regularize what `G` does not reach: the first
//! samples of a trial, whose directions the plant's unstable zeros make unreachable (singular
//! values of `G` down to 1e-21 on stage-case8), and the last ones, where an input acts on
//! nothing the trial sees.
//!
//! The update is computed as the finite-horizon LQ problem it is ([`NormOptimal::update`]): a
//! backward Riccati recursion with its affine term, then one forward pass, `O(N n³)` time and
//! `O(N n)` memory for `n` loop states, never the `N × N` matrix. The dense lifted solution
//! ([`NormOptimal::update_dense`]) is the tests' oracle on short trials. A 100 000-sample
//! trial's update takes 132 ms on the 2-core VM (`cargo run --release -p nmp --example
//! bench_learn`; nine loop states).
//!
//! # Convergence on the plants
//!
//! On the model the law never lets the error grow; on another plant it may. For each true
//! plant of a study the one-trial amplification of long trials, `max_ω |1 - G_true L|`
//! ([`contraction`]), is computed before the trials (`contraction`, `contraction_hz` in the
//! record: the worst plant). Where it is not below 1 and the user set no gain, the learning gain
//! `γ` is lowered in turn ([`LOWER_GAINS`]), then the change weight raised (up to
//! [`MAX_CHANGE_WEIGHT`]), and `notes` say so. A gain below 1 is tried first because it keeps
//! the learning fast where the model is right: on `gantry:lm=0.3` at ±3 % the gain 1 gives 1.047
//! at 33 Hz (the true loop's gain there twice the model's on some plant), 0.9 gives 0.981 and
//! the median falls from 80 µm to 0.53 nm in ten trials, where raising the change weight until
//! the bound held (1e-2) left 8.2 µm. Where nothing brings it below 1 (the true loop's phase
//! more than 90° from the model's), the note says so; the study is not refused, because the
//! bound is sufficient, not necessary, and the trials it runs show what happens.
//!
//! # The weights, measured
//!
//! On stage-case8 at ±3 % natural frequency (`nmp learn --plant stage-case8 --perturb wn=3%
//! --samples 50 --seed 1 --trials 10`, the automatic PID), the median over the plants of the
//! largest true error on the samples after ten trials, from 79.6 µm at trial 0:
//!
//! | `β_Δ` (no noise) | 1e-8 | 1e-10 | 1e-12 |
//! |---|---|---|---|
//! | trial 10 | 3.95 nm | 0.27 nm | 1.0e-15 m |
//! | monotone plants | 100 % | 100 % | 92 % |
//!
//! | `β_Δ` (2 nm RMS sensor) | 1e-10 | 1e-9 | 1e-8 | 1e-7 | 1e-6 |
//! |---|---|---|---|---|---|
//! | median | 5.39 nm | 4.62 nm | 4.95 nm | 5.67 nm | 16.8 nm |
//! | worst plant | 8.90 nm | 10.0 nm | 7.42 nm | 9.21 nm | 43.5 nm |
//!
//! So [`default_law`] takes `β_Δ = 1e-10` without noise (near the inverse, monotone on every
//! plant; 1e-12 reaches the rounding floor but lets 8 % of the plants rise once) and 1e-8 with
//! noise (each trial corrects less of the noise it measured: the best worst case). An input
//! weight `β_u` biases the whole move's input towards zero: with noise, 1e-6 left 2.4 µm and
//! 1e-4 diverged on 4 % of the plants; the default is 0. The intersample error (4.7-8 nm)
//! stays above the samples': the trials measure only the samples.
//!
//! # The laws compared: why norm-optimal is the default
//!
//! The inversion-based law (`--law inverse`, [`LawKind::Inverse`]) takes `Δu = γ G⁺ Q e`:
//! `G⁺` the lifted pseudo-inverse of the nominal loop in its Tikhonov form (the same Riccati
//! update at `β_Δ` = [`INVERSE_REGULARIZATION`], which cuts the directions a trial cannot
//! reach), `γ` the learning gain and `Q` an optional zero-phase low-pass on the error
//! (`--error-filter HZ`). Both laws on the same studies (`nmp learn --plant P --perturb wn=3%
//! --samples 50 --seed 1 --trials 10 [--noise 2e-9] [--law inverse] [--learning-gain G]
//! [--error-filter HZ]`; median / worst plant of the largest error on the samples after ten
//! trials, the median on the intersample grid, the plants whose `‖e‖₂` never rose):
//!
//! | case | norm-optimal (default) | inverse, `γ` = 1 | inverse, `γ` = 0.5 | inverse, `Q` at 200 Hz |
//! |---|---|---|---|---|
//! | stage-case8, no noise | 0.27 / 0.28 nm, 4.7 nm, 100 % | 1.0e-15 m / 9.6 pm, 4.7 nm, 96 % | | 275 / 540 nm, 480 nm, 100 % |
//! | stage-case8, 2 nm sensor | 4.95 / 7.42 nm, 8.1 nm | 7.6 / 21 nm, 10.4 nm | 78 / 641 nm | 275 / 539 nm |
//! | the same, 30 trials | 4.63 / 5.62 nm, 6.8 nm | 7.2 / 17 nm, 9.1 nm | 4.36 / 8.0 nm, 5.5 nm | |
//! | gantry:lm=0.3, no noise (`γ` lowered to 0.9 by the check) | 0.54 / 1.8 nm, 100 % | 0.013 / 1.8 nm, 100 % | | |
//! | gantry:lm=0.3, 2 nm sensor | 4.33 / 5.67 nm | 7.16 / 14.7 nm (`γ` 1 given: amplification 1.047 at 33 Hz) | | |
//!
//! The inverse reaches the rounding floor on the samples without noise, where norm-optimal
//! stops at a fraction of a nanometre; but it lets 4 % of the plants' `‖e‖₂` rise on some trial,
//! it copies the sensor's noise whole into the next trial (7.6 nm against 4.95 after ten trials,
//! 21 nm against 7.4 on the worst plant), and a lower gain that averages the noise (0.5: 4.36 nm
//! after 30 trials) converges too slowly for ten (78 nm). The error filter never helps on these
//! plants: the error of a mismatched resonance lies partly above any cutoff that the loop
//! passes, and what `Q` stops is never learned (0.1-0.6 µm left at 100-400 Hz); it is there for
//! a loop whose true phase leaves the model's at high frequency, where the check of the
//! section above finds an amplification that no gain removes. Norm-optimal is monotone on every
//! plant, holds the noise best at both horizons and needs no filter: it is the default. The
//! inverse's gain is 1 with or without noise (the better of the two at ten trials).

use super::request::{DesignRequest, FeedbackSettings, PlantSource};
use crate::control::{PidDesign, stabilizes};
use crate::ff::{Diagnostics, Feedforward, FfError, design};
use crate::plants::Plant;
use crate::plants::perturb::{Deviation, Distribution, Perturbation};
use crate::sim::{ErrorMode, Sensor, SimOptions, simulate};
use crate::stats::quantile;
use nalgebra::{DMatrix, DVector, RowDVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The nominal loop from the feedforward input to the output, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopModel {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: RowDVector<f64>,
    gain: f64,
    ts: f64,
}

impl LoopModel {
    /// The loop of `plant` at `ts` closed by `feedback` (`None`: the plant alone).
    pub fn new(plant: &Plant, ts: f64, feedback: Option<&PidDesign>) -> Result<Self, crate::Error> {
        let (a, b, c) = crate::control::feedforward_loop(plant, ts, feedback)?;
        let mut m = LoopModel {
            a,
            b,
            c,
            gain: 1.0,
            ts,
        };
        m.gain = m.peak_gain();
        if !(m.gain.is_finite() && m.gain > 0.0) {
            return Err(FfError::Internal(format!(
                "the loop from the feedforward to the output has no finite gain ({})",
                m.gain
            ))
            .into());
        }
        Ok(m)
    }

    /// States.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Its largest gain over frequency, on [`GRID_POINTS`] log-spaced points up to the Nyquist
    /// frequency.
    pub fn peak_gain(&self) -> f64 {
        self.grid_response()
            .iter()
            .map(|g| g.norm())
            .fold(0.0, |m: f64, g| {
                if g.is_finite() {
                    m.max(g)
                } else {
                    f64::INFINITY
                }
            })
    }

    /// The frequency response on the [`GRID_POINTS`] points of the grid.
    pub fn grid_response(&self) -> Vec<num_complex::Complex64> {
        grid().map(|w| self.frequency_response(w)).collect()
    }

    /// The frequency response `C (z I - A)⁻¹ B` at `z = e^{jω}` (`ω` in radians per sample).
    pub fn frequency_response(&self, w: f64) -> num_complex::Complex64 {
        let n = self.order();
        let z = num_complex::Complex64::from_polar(1.0, w);
        let m = DMatrix::<num_complex::Complex64>::from_fn(n, n, |i, j| {
            let d = if i == j {
                z
            } else {
                num_complex::Complex64::new(0.0, 0.0)
            };
            d - self.a[(i, j)]
        });
        let b = self.b.map(|x| num_complex::Complex64::new(x, 0.0));
        match m.lu().solve(&b) {
            Some(x) => (0..n).map(|i| x[i] * self.c[i]).sum(),
            None => num_complex::Complex64::new(f64::INFINITY, 0.0),
        }
    }

    /// `G u`: the output of the loop from rest for the input `u`.
    pub fn response(&self, u: &[f64]) -> Vec<f64> {
        let mut x = DVector::zeros(self.order());
        u.iter()
            .map(|&v| {
                let y = (&self.c * &x)[(0, 0)];
                x = &self.a * &x + &self.b * v;
                y
            })
            .collect()
    }

    /// The lifted `N × N` matrix `G` (for tests: `N` small).
    pub fn lifted(&self, n: usize) -> DMatrix<f64> {
        let mut markov = Vec::with_capacity(n);
        let mut x = self.b.clone();
        markov.push(0.0);
        for _ in 1..n {
            markov.push((&self.c * &x)[(0, 0)]);
            x = &self.a * &x;
        }
        DMatrix::from_fn(n, n, |i, j| if i >= j { markov[i - j] } else { 0.0 })
    }
}

/// Points of the frequency grids (log-spaced from 1e-5 of the Nyquist frequency to it).
pub const GRID_POINTS: usize = 400;

fn grid() -> impl Iterator<Item = f64> {
    (0..GRID_POINTS).map(|i| {
        std::f64::consts::PI * 10f64.powf(-5.0 * (1.0 - i as f64 / (GRID_POINTS - 1) as f64))
    })
}

/// The one-trial amplification of the error by `law` on the loop `truth` when it learns on
/// `model`, in the frequency domain of long trials: `max_ω |1 - G_true(ω) L(ω) Q(ω)|` with
/// `L = γ G* / (|G|² + (β_Δ + β_u) g²)` and `Q = |H|²` the zero-phase filter on the error
/// (1 without one) (below 1: every trial shrinks the error at every frequency; the input
/// weight's own term, which pulls the input towards zero, left out).
/// Returns it and the frequency \[rad/sample\] where it is largest.
pub fn contraction(model: &LoopModel, truth: &LoopModel, law: &NormOptimal) -> (f64, f64) {
    contraction_on(
        &model.grid_response(),
        &truth.grid_response(),
        model.gain,
        model.ts,
        law,
    )
}

/// [`contraction`] from the two loops' responses on the grid (`g` the model's, of largest gain
/// `gain`), which a study computes once and tries every law on.
fn contraction_on(
    g: &[num_complex::Complex64],
    gt: &[num_complex::Complex64],
    gain: f64,
    ts: f64,
    law: &NormOptimal,
) -> (f64, f64) {
    contraction_at(grid(), g, gt, gain, ts, law)
}

/// [`contraction_on`] at the frequencies `ws` \[rad/sample\] of the responses.
fn contraction_at(
    ws: impl Iterator<Item = f64>,
    g: &[num_complex::Complex64],
    gt: &[num_complex::Complex64],
    gain: f64,
    ts: f64,
    law: &NormOptimal,
) -> (f64, f64) {
    let w2 = (law.change_weight + law.input_weight) * gain * gain;
    let filter = law.error_filter_hz.map(|hz| ErrorFilter::new(hz, ts));
    ws.zip(g.iter().zip(gt))
        .map(|(w, (g, gt))| {
            let q = filter.as_ref().map_or(1.0, |f| f.zero_phase_gain(w));
            let l = g.conj() * (law.learning_gain * q) / (g.norm_sqr() + w2);
            ((1.0 - gt * l).norm(), w)
        })
        .fold((0.0, 0.0), |best, c| if c.0 > best.0 { c } else { best })
}

/// The learning laws (the module docs compare them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawKind {
    /// Norm-optimal ILC: the weights `β_Δ`, `β_u` set what a trial corrects.
    NormOptimal,
    /// Inversion-based ILC through the lifted pseudo-inverse of the nominal loop (its
    /// Tikhonov form at [`INVERSE_REGULARIZATION`]), with a learning gain and an optional
    /// zero-phase filter on the error.
    Inverse,
}

impl LawKind {
    /// `norm-optimal` or `inverse`.
    pub fn parse(s: &str) -> Result<Self, FfError> {
        match s {
            "norm-optimal" | "normoptimal" | "no" => Ok(LawKind::NormOptimal),
            "inverse" | "inversion" => Ok(LawKind::Inverse),
            _ => Err(FfError::InvalidArgument(format!(
                "unknown learning law '{s}' (`law`): norm-optimal or inverse"
            ))),
        }
    }

    /// Its name in the records.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::NormOptimal => "norm-optimal",
            LawKind::Inverse => "inverse",
        }
    }
}

/// The regularization `β` of the inversion-based law's pseudo-inverse, relative to the loop's
/// largest gain squared: directions of `G` whose singular value is below `√β g` = 1e-7 of the
/// largest (the unreachable first samples, 1e-21 to 1e-25 on stage-case8) are cut, the rest
/// inverted.
pub const INVERSE_REGULARIZATION: f64 = 1e-14;

/// The weights of norm-optimal ILC (the module docs), relative to the model's largest gain;
/// the inversion-based law is the same update at `β_Δ` = [`INVERSE_REGULARIZATION`], `β_u` = 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NormOptimal {
    /// `β_Δ`: the weight of the input's change from trial to trial.
    pub change_weight: f64,
    /// `β_u`: the weight of the input itself.
    pub input_weight: f64,
    /// `γ` in `(0, 1]`: the fraction of the optimal change taken each trial.
    pub learning_gain: f64,
    /// The cutoff \[Hz\] of the zero-phase low-pass `Q` on the measured error (a second-order
    /// Butterworth section run forwards, then backwards), `None`: the error as measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_filter_hz: Option<f64>,
}

impl NormOptimal {
    /// Refuses weights that are negative or not finite, or that are both zero (the update
    /// would invert `G`, whose first directions are unreachable).
    pub fn check(&self) -> Result<(), FfError> {
        for (name, v) in [
            ("change_weight", self.change_weight),
            ("input_weight", self.input_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FfError::InvalidArgument(format!(
                    "`{name}` must be a finite number >= 0, got {v}"
                )));
            }
        }
        if !(self.learning_gain > 0.0 && self.learning_gain <= 1.0) {
            return Err(FfError::InvalidArgument(format!(
                "`learning_gain` must lie in (0, 1], got {}",
                self.learning_gain
            )));
        }
        if self.change_weight + self.input_weight <= 0.0 {
            return Err(FfError::InvalidArgument(
                "`change_weight` and `input_weight` cannot both be 0: the update would invert the loop, which does not reach a trial's first samples".into(),
            ));
        }
        if let Some(hz) = self.error_filter_hz
            && !(hz.is_finite() && hz > 0.0)
        {
            return Err(FfError::InvalidArgument(format!(
                "`error_filter_hz` must be a frequency > 0 in Hz, got {hz}"
            )));
        }
        Ok(())
    }

    /// [`NormOptimal::check`], and the error filter's cutoff below the Nyquist frequency of
    /// `ts`.
    fn check_at(&self, ts: f64) -> Result<(), FfError> {
        self.check()?;
        match self.error_filter_hz {
            Some(hz) if hz >= 0.5 / ts => Err(FfError::InvalidArgument(format!(
                "`error_filter_hz` {hz} Hz must lie below the Nyquist frequency {} Hz",
                0.5 / ts
            ))),
            _ => Ok(()),
        }
    }

    /// The measured error as the update uses it: through the zero-phase filter where there is
    /// one.
    fn filtered<'a>(&self, e: &'a [f64], ts: f64) -> std::borrow::Cow<'a, [f64]> {
        match self.error_filter_hz {
            Some(hz) => std::borrow::Cow::Owned(ErrorFilter::new(hz, ts).zero_phase(e)),
            None => std::borrow::Cow::Borrowed(e),
        }
    }

    /// The next trial's input from this trial's input `u` and measured error `e` (`r - y`,
    /// same samples), by the backward Riccati recursion of the LQ problem
    /// `min Σ_t (e_t - y_t)² + ρ v_t² + σ (u_t + v_t)²` with `x_{t+1} = A x_t + B v_t`, `y_t =
    /// C x_t`, `x_0 = 0` (`ρ = β_Δ g²`, `σ = β_u g²`). Value function `xᵀ P_t x + 2 p_tᵀ x`:
    ///
    /// ```text
    /// h_t = ρ + σ + Bᵀ P_{t+1} B,   k_t = Bᵀ P_{t+1} A,   f_t = σ u_t + Bᵀ p_{t+1}
    /// P_t = CᵀC + Aᵀ P_{t+1} A - k_tᵀ k_t / h_t
    /// p_t = -Cᵀ e_t + Aᵀ p_{t+1} - k_tᵀ f_t / h_t
    /// v_t = -(k_t x_t + f_t) / h_t
    /// ```
    pub fn update(&self, model: &LoopModel, u: &[f64], e: &[f64]) -> Result<Vec<f64>, FfError> {
        self.check_at(model.ts)?;
        check_trial(u, e)?;
        let e = self.filtered(e, model.ts);
        let g2 = model.gain * model.gain;
        let (rho, sigma) = (self.change_weight * g2, self.input_weight * g2);
        let n = model.order();
        let len = u.len();
        let (a, b, c) = (&model.a, &model.b, &model.c);
        let at = a.transpose();
        let ct = c.transpose();
        let ctc = &ct * c;
        let mut p = DMatrix::<f64>::zeros(n, n);
        let mut pv = DVector::<f64>::zeros(n);
        // the gains k_t / h_t and offsets f_t / h_t, backwards
        let mut gains = vec![0.0; len * n];
        let mut offsets = vec![0.0; len];
        for t in (0..len).rev() {
            let pb = &p * b;
            let h = rho + sigma + b.dot(&pb);
            let k = pb.transpose() * a; // Bᵀ P A (P symmetric)
            let f = sigma * u[t] + b.dot(&pv);
            let kh = &k / h;
            for j in 0..n {
                gains[t * n + j] = kh[j];
            }
            offsets[t] = f / h;
            let pa = &p * a;
            let mut next = &ctc + &at * pa - kh.transpose() * &k;
            // keep P symmetric against rounding
            next = (&next + next.transpose()) * 0.5;
            pv = &ct * (-e[t]) + &at * &pv - kh.transpose() * f;
            p = next;
        }
        let mut x = DVector::<f64>::zeros(n);
        let mut out = Vec::with_capacity(len);
        for t in 0..len {
            let mut v = -offsets[t];
            for j in 0..n {
                v -= gains[t * n + j] * x[j];
            }
            out.push(u[t] + self.learning_gain * v);
            x = a * &x + b * v;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(FfError::Internal(format!(
                "the learning update is not finite at sample {i}"
            )));
        }
        Ok(out)
    }

    /// The same update from the dense lifted matrix (`O(N³)`: the tests' oracle).
    pub fn update_dense(
        &self,
        model: &LoopModel,
        u: &[f64],
        e: &[f64],
    ) -> Result<Vec<f64>, FfError> {
        self.check_at(model.ts)?;
        check_trial(u, e)?;
        let e = self.filtered(e, model.ts);
        let n = u.len();
        let g = model.lifted(n);
        let g2 = model.gain * model.gain;
        let sigma = self.input_weight * g2;
        let w = (self.change_weight + self.input_weight) * g2;
        let lhs = g.transpose() * &g + DMatrix::<f64>::identity(n, n) * w;
        let uv = DVector::from_column_slice(u);
        let rhs = g.transpose() * DVector::from_column_slice(&e) - &uv * sigma;
        let du = lhs
            .cholesky()
            .ok_or_else(|| FfError::Internal("the lifted normal equations are singular".into()))?
            .solve(&rhs);
        Ok((uv + du * self.learning_gain).iter().copied().collect())
    }
}

/// The loop from the feedforward to the output as measured: at each line of a measured FRF of
/// the plant `P_m(f)` below the Nyquist frequency, `G_m = P̂ / (1 + C P̂)` with `P̂ = P_m
/// (1 - e^{-jωTs}) / (jωTs)` the sampled plant (the hold's response; aliasing left out, as the
/// plant rolls off) and `C(e^{jωTs})` the discrete feedback (`G_m = P̂` without feedback),
/// beside the model's loop at the same frequencies. The check that frequency-domain ILC
/// practice uses, because it needs no parametric model: [`MeasuredLoop::contraction`].
#[derive(Debug, Clone)]
pub struct MeasuredLoop {
    /// The lines used \[rad/sample\].
    pub w: Vec<f64>,
    /// The model's loop there.
    pub model: Vec<num_complex::Complex64>,
    /// The measured loop there.
    pub measured: Vec<num_complex::Complex64>,
    /// Lines at or above the Nyquist frequency, left out.
    pub above_nyquist: usize,
    gain: f64,
    ts: f64,
}

impl MeasuredLoop {
    /// The loop of the FRF `frf` (frequencies in Hz) closed by `feedback` beside `model`.
    pub fn new(
        frf: &super::fit::FitData,
        model: &LoopModel,
        feedback: Option<&PidDesign>,
    ) -> Result<Self, FfError> {
        use num_complex::Complex64;
        let ts = model.ts;
        let (mut w, mut mdl, mut measured) = (Vec::new(), Vec::new(), Vec::new());
        let mut above = 0;
        for (&hz, &p) in frf.hz.iter().zip(&frf.response) {
            let wn = std::f64::consts::TAU * hz * ts;
            if !(hz > 0.0 && wn < std::f64::consts::PI) {
                above += usize::from(hz > 0.0);
                continue;
            }
            let jw = Complex64::new(0.0, wn);
            let hold = (1.0 - (-jw).exp()) / jw;
            let ph = p * hold;
            let g = match feedback {
                Some(fb) => {
                    let c = fb.discrete.eval(Complex64::from_polar(1.0, wn));
                    ph / (1.0 + c * ph)
                }
                None => ph,
            };
            if !(g.re.is_finite() && g.im.is_finite()) {
                return Err(FfError::InvalidArgument(format!(
                    "the measured loop is not finite at {hz} Hz"
                )));
            }
            w.push(wn);
            mdl.push(model.frequency_response(wn));
            measured.push(g);
        }
        if w.is_empty() {
            return Err(FfError::InvalidArgument(format!(
                "the FRF has no line between 0 and the Nyquist frequency {} Hz of Ts = {ts} s",
                0.5 / ts
            )));
        }
        Ok(MeasuredLoop {
            w,
            model: mdl,
            measured,
            above_nyquist: above,
            gain: model.gain,
            ts,
        })
    }

    /// `max |1 - G_m L Q|` over the lines ([`contraction`]'s bound on the measured loop) and
    /// the line \[rad/sample\] where it is largest.
    pub fn contraction(&self, law: &NormOptimal) -> (f64, f64) {
        contraction_at(
            self.w.iter().copied(),
            &self.model,
            &self.measured,
            self.gain,
            self.ts,
            law,
        )
    }
}

/// The zero-phase low-pass `Q` on the measured error: a second-order Butterworth section
/// (bilinear, prewarped to the cutoff) run forwards, then backwards over the trial, each pass
/// starting at rest at the trial's first (last) value, so that an error that does not end at
/// zero is not cut at the trial's end. `|Q| = |H|²`, no phase.
#[derive(Debug, Clone, Copy)]
struct ErrorFilter {
    section: nmp_rt::Biquad,
}

impl ErrorFilter {
    fn new(hz: f64, ts: f64) -> Self {
        let k = (std::f64::consts::PI * hz * ts).tan();
        let (k2, r2) = (k * k, std::f64::consts::SQRT_2 * k);
        let norm = 1.0 / (1.0 + r2 + k2);
        let b0 = k2 * norm;
        ErrorFilter {
            section: nmp_rt::Biquad::new(
                b0,
                2.0 * b0,
                b0,
                2.0 * (k2 - 1.0) * norm,
                (1.0 - r2 + k2) * norm,
            ),
        }
    }

    /// One pass from rest at the first value (unit DC gain: the output there is the value).
    fn pass(&self, x: impl Iterator<Item = f64>, first: f64, out: &mut Vec<f64>) {
        let mut section = self.section;
        section.set_rest(first, first);
        out.extend(x.map(|v| section.step(v)));
    }

    fn zero_phase(&self, e: &[f64]) -> Vec<f64> {
        let mut fwd = Vec::with_capacity(e.len());
        self.pass(
            e.iter().copied(),
            e.first().copied().unwrap_or(0.0),
            &mut fwd,
        );
        let mut back = Vec::with_capacity(e.len());
        let last = fwd.last().copied().unwrap_or(0.0);
        self.pass(fwd.iter().rev().copied(), last, &mut back);
        back.reverse();
        back
    }

    /// `|H(e^{jω})|²` at `ω` radians per sample.
    fn zero_phase_gain(&self, w: f64) -> f64 {
        let z1 = num_complex::Complex64::from_polar(1.0, -w);
        let z2 = z1 * z1;
        let [b0, b1, b2, a1, a2] = self.section.coefficients();
        let h = (b0 + b1 * z1 + b2 * z2) / (1.0 + a1 * z1 + a2 * z2);
        h.norm_sqr()
    }
}

/// `nmp learn` / `nmp.learn` in simulation: method `M`'s feedforward designed on the nominal
/// plant, then `trials` trials on each true plant (`true_plant`, or `samples` plants drawn by
/// `perturb`), each with fresh sensor noise, the feedforward updated after each by
/// [`NormOptimal`] on the nominal loop.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct LearnRequest {
    /// Plant (the model), reference, sampling period, method (default PPTC), window, limits.
    #[serde(flatten)]
    pub design: DesignRequest,
    /// The feedback controller, designed on the model.
    #[serde(flatten)]
    pub feedback_settings: FeedbackSettings,
    /// Close the loop (`false`: the feedforward alone is learned).
    pub feedback: bool,
    /// The plant the trials run on (instead of `perturb`).
    pub true_plant: Option<PlantSource>,
    /// The plants the trials run on, drawn from the model ([`Perturbation::parse`]).
    pub perturb: Option<String>,
    /// How `perturb`'s deviations are drawn: `uniform` or `normal`.
    pub distribution: String,
    /// Plants drawn by `perturb`.
    pub samples: usize,
    /// Seed of the draws and of the sensor noise.
    pub seed: u64,
    /// Learning trials after the first run (trial 0).
    pub trials: usize,
    /// RMS of the sensor's white noise \[output unit\] (0: none).
    pub noise: f64,
    /// The sensor's quantization step \[output unit\] (0: none).
    pub quantization: f64,
    /// `β_Δ` (`None`: [`default_law`]).
    pub change_weight: Option<f64>,
    /// `β_u` (`None`: [`default_law`]).
    pub input_weight: Option<f64>,
    /// `γ` (`None`: 1, lowered where a trial would amplify the error on a plant).
    pub learning_gain: Option<f64>,
    /// The learning law: `norm-optimal` (the default) or `inverse` ([`LawKind`]).
    pub law: String,
    /// The cutoff \[Hz\] of the zero-phase low-pass on the measured error (`None`: none).
    pub error_filter_hz: Option<f64>,
    /// Keep the errors of the first and last trial of the median plant (`traces` in the
    /// report, for its plots; not in the JSON, nor a key of the request).
    #[serde(skip)]
    pub traces: bool,
    /// The trial's first sample's time \[s\] (`None`: the starting feedforward's first
    /// sample, e.g. `-t_pa` for PPTC): where it is earlier, the feedforward is zero from there
    /// to its table, and the learning may preactuate (a start without preactuation, ZPETC's or
    /// none, cannot learn what the unstable zeros ask before `t = 0` without it).
    pub trial_start: Option<f64>,
    /// A measured FRF of the plant (what `nmp frf` writes, CSV or JSON): the law's one-trial
    /// amplification on the measured loop is checked at every line below the Nyquist
    /// frequency, with the plants' ([`MeasuredLoop`]).
    pub frf: Option<std::path::PathBuf>,
    /// On the machine: the feedforward that ran (the CSV of `nmp design --out`, `t,u,y_nominal`),
    /// with `trial` instead of `true_plant`/`perturb` ([`LearnRequest::next`]).
    pub ff: Option<std::path::PathBuf>,
    /// On the machine: the measured trial, a CSV with `t` and `error` (`r - y`) or `y`.
    pub trial: Option<std::path::PathBuf>,
}

impl Default for LearnRequest {
    fn default() -> Self {
        LearnRequest {
            design: DesignRequest {
                method: "pptc".into(),
                ..DesignRequest::default()
            },
            feedback_settings: FeedbackSettings::default(),
            feedback: true,
            true_plant: None,
            perturb: None,
            distribution: "uniform".into(),
            samples: 50,
            seed: 1,
            trials: 10,
            noise: 0.0,
            quantization: 0.0,
            change_weight: None,
            input_weight: None,
            learning_gain: None,
            law: "norm-optimal".into(),
            error_filter_hz: None,
            traces: false,
            trial_start: None,
            frf: None,
            ff: None,
            trial: None,
        }
    }
}

/// How far above 1 the one-trial amplification may lie and still count as not amplifying: at
/// frequencies that the error filter stops (or that the loop does not pass) a trial leaves the
/// error as it was, an amplification of 1 to rounding.
pub const CONTRACTION_SLACK: f64 = 1e-9;

/// The learning gains tried, in turn, where a trial would amplify the error with the gain 1.
pub const LOWER_GAINS: [f64; 5] = [0.9, 0.8, 0.7, 0.5, 0.3];

/// The largest change weight the study raises `β_Δ` to where a trial would amplify the error.
pub const MAX_CHANGE_WEIGHT: f64 = 1e-2;

/// The most trials a study runs.
pub const MAX_TRIALS: usize = 1000;

/// The default weights of the law `kind` for a sensor of noise RMS `noise` (the module docs
/// give the measurements they come from).
pub fn default_law(kind: LawKind, noise: f64) -> NormOptimal {
    if kind == LawKind::Inverse {
        return NormOptimal {
            change_weight: INVERSE_REGULARIZATION,
            input_weight: 0.0,
            learning_gain: 1.0,
            error_filter_hz: None,
        };
    }
    if noise > 0.0 {
        NormOptimal {
            change_weight: DEFAULT_CHANGE_WEIGHT_NOISY,
            input_weight: DEFAULT_INPUT_WEIGHT_NOISY,
            error_filter_hz: None,
            learning_gain: 1.0,
        }
    } else {
        NormOptimal {
            change_weight: DEFAULT_CHANGE_WEIGHT,
            input_weight: 0.0,
            error_filter_hz: None,
            learning_gain: 1.0,
        }
    }
}

/// `β_Δ` without sensor noise: nearly the inverse of the loop.
pub const DEFAULT_CHANGE_WEIGHT: f64 = 1e-10;
/// `β_Δ` with sensor noise: each trial corrects less of what it measured, so that the noise
/// of one trial is not copied whole into the next.
pub const DEFAULT_CHANGE_WEIGHT_NOISY: f64 = 1e-8;
/// `β_u` with sensor noise (an input weight biases the whole move's input towards zero: on
/// stage-case8 even 1e-6 left 2.4 µm after ten trials).
pub const DEFAULT_INPUT_WEIGHT_NOISY: f64 = 0.0;

/// The figures of one trial over the plants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialRecord {
    /// The trial (0: before learning).
    pub trial: usize,
    /// Median over the plants of the largest true `|r - y|` on the samples.
    pub median_max_error: f64,
    /// Its 90th percentile.
    pub p90_max_error: f64,
    /// Its largest.
    pub max_max_error: f64,
    /// Median of the largest true `|r - y|` on the intersample grid.
    pub median_max_error_intersample: f64,
    /// Median of the RMS of the true `r - y` on the samples.
    pub median_rms_error: f64,
    /// The largest `|u|` (feedforward and feedback) over the plants.
    pub max_abs_input: f64,
}

/// The record of `nmp learn --json` (a contract: `trials[]`, `monotone_fraction`,
/// `diverged_fraction`, `samples`, `seed`, `law`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnReport {
    /// The model's name.
    pub plant: String,
    /// The method the learning starts from.
    pub method: String,
    /// The reference.
    pub traj: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// Samples per trial.
    pub trial_samples: usize,
    /// The trial's first sample's time \[s\].
    pub trial_start: f64,
    /// Per trial, over the plants whose loop is stable.
    pub trials: Vec<TrialRecord>,
    /// Plants whose `‖e‖₂` (true, on the samples) never rose from trial to trial.
    pub monotone_fraction: f64,
    /// Plants whose last trial's `‖e‖₂` exceeds the first's, or is not finite.
    pub diverged_fraction: f64,
    /// Plants whose loop the feedback does not stabilize (left out of the figures).
    pub unstable_fraction: f64,
    /// The largest one-trial amplification over the stable plants ([`contraction`]): below 1,
    /// every trial shrinks the error at every frequency on every plant.
    pub contraction: f64,
    /// The frequency where it is largest \[Hz\].
    pub contraction_hz: f64,
    /// With `frf`: the one-trial amplification on the measured loop (included in
    /// `contraction`), and the line where it is largest \[Hz\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf_contraction: Option<f64>,
    /// Its line \[Hz\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf_contraction_hz: Option<f64>,
    /// What the study found that the figures do not say.
    pub notes: Vec<String>,
    /// Plants.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// The learning law.
    pub law: &'static str,
    /// Its weights.
    pub weights: NormOptimal,
    /// The sensor noise RMS and quantization step.
    pub noise: f64,
    /// The quantization step.
    pub quantization: f64,
    /// With `traces`: the median plant's errors of the first and last trial (not in the JSON).
    #[serde(skip)]
    pub traces: Option<LearnTraces>,
}

/// One plant's trials.
/// One plant's figures of one trial (true errors).
struct PlantTrial {
    max_error: f64,
    max_error_intersample: f64,
    rms_error: f64,
    max_abs_input: f64,
}

struct PlantTrials {
    figures: Vec<PlantTrial>,
    norms: Vec<f64>,
    /// With `traces`: the true error on the samples of the first and the last trial.
    errors: Option<(Vec<f64>, Vec<f64>)>,
}

/// The errors of one plant's first and last trial (`traces` of [`LearnRequest`]): the plant
/// whose last trial's largest error is the median.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnTraces {
    /// The plant's index among the draws.
    pub plant: usize,
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// `r - y` on the samples of trial 0.
    pub first: Vec<f64>,
    /// `r - y` on the samples of the last trial.
    pub last: Vec<f64>,
}

impl LearnRequest {
    /// Checks the settings before any plant is loaded.
    pub fn validate(&self) -> Result<(LawKind, NormOptimal), crate::Error> {
        let bad = |m: String| -> crate::Error { FfError::InvalidArgument(m).into() };
        if self.trials > MAX_TRIALS {
            return Err(bad(format!(
                "`trials` {}: at most {MAX_TRIALS}",
                self.trials
            )));
        }
        for (name, v) in [("noise", self.noise), ("quantization", self.quantization)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(format!(
                    "`{name}` must be a finite number >= 0 in the output's unit, got {v}"
                )));
            }
            // the noise's samples reach several times its RMS: a tenth of the table bound keeps
            // every measured error's square finite
            if v > MAX_SENSOR_LEVEL {
                return Err(bad(format!(
                    "`{name}` = {v:e} is beyond {MAX_SENSOR_LEVEL:e}: the trials' errors would exceed {MAX_TABLE_VALUE:e}, whose square overflows double precision"
                )));
            }
        }
        let machine = self.ff.is_some() || self.trial.is_some();
        match (&self.true_plant, &self.perturb) {
            _ if machine => {
                if self.ff.is_none() || self.trial.is_none() {
                    return Err(bad(
                        "learning from a measured trial takes the feedforward that ran (`ff`) and the trial (`trial`)".into(),
                    ));
                }
                if self.true_plant.is_some() || self.perturb.is_some() {
                    return Err(bad(
                        "give a measured trial (`ff` and `trial`) or plants to simulate (`true_plant`, `perturb`), not both".into(),
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(bad(
                    "give the plant the trials run on (`true_plant`) or the plants to draw (`perturb`), not both".into(),
                ));
            }
            (None, None) => {
                return Err(bad(
                    "give the plant the trials run on (`true_plant`) or the plants to draw (`perturb`, e.g. wn=3%)".into(),
                ));
            }
            _ => {}
        }
        if self.perturb.is_some() && !(1..=crate::robust::MAX_SAMPLES).contains(&self.samples) {
            return Err(bad(format!(
                "`samples` must lie in [1, {}], got {}",
                crate::robust::MAX_SAMPLES,
                self.samples
            )));
        }
        let kind = LawKind::parse(&self.law)?;
        if kind == LawKind::Inverse && self.input_weight.is_some_and(|w| w != 0.0) {
            return Err(bad(
                "the inversion-based law has no input weight: give `input_weight` with the norm-optimal law".into(),
            ));
        }
        let d = default_law(kind, self.noise);
        let law = NormOptimal {
            change_weight: self.change_weight.unwrap_or(d.change_weight),
            input_weight: self.input_weight.unwrap_or(d.input_weight),
            error_filter_hz: self.error_filter_hz,
            learning_gain: self.learning_gain.unwrap_or(d.learning_gain),
        };
        law.check_at(self.design.setup.ts)?;
        Ok((kind, law))
    }

    /// On the machine: the next feedforward from the one that ran (`ff`) and the measured
    /// `trial`, on the model's loop with the feedback (the defaults of [`default_law`] follow
    /// `noise`). Refused, before anything is computed, where the files' times are not the
    /// samples of `ts`, a value is missing or not finite, or the trial starts before the
    /// feedforward's table.
    pub fn next(&self) -> Result<(NextTrial, NextTrialReport), crate::Error> {
        let (kind, mut law) = self.validate()?;
        let (Some(ffp), Some(trp)) = (&self.ff, &self.trial) else {
            return Err(FfError::InvalidArgument(
                "learning from a measured trial takes `ff` and `trial`".into(),
            )
            .into());
        };
        let d = &self.design;
        let setup = d.setup.resolve(Some(super::request::DEFAULT_PLANT))?;
        let ts = setup.ts;
        let ff = FeedforwardTable::from_path(ffp, ts)?;
        let trial =
            MeasuredTrial::from_csv_str(&read(trp)?, &trp.display().to_string(), ts, &|t| {
                setup.reference.eval(t, 0)
            })?;
        check_coverage(&ff, &trial, ffp, trp)?;
        let fb = if self.feedback {
            Some(self.feedback_settings.design(&setup.plant, ts)?)
        } else {
            None
        };
        let model = LoopModel::new(&setup.plant, ts, fb.as_ref())?;
        let measured = self.measured_loop(&model, fb.as_ref())?;
        let mut notes = Vec::new();
        let amplification = measured
            .as_ref()
            .map(|m| self.settle(kind, &mut law, &|l| m.contraction(l), ts, &mut notes));
        let next = next_from_trial(&model, &law, &ff, &trial)?;
        let report = NextTrialReport {
            samples: trial.error.len(),
            trial_start: trial.k0 as f64 * ts,
            measured_max_error: next.measured_max_error,
            predicted_max_error: next.predicted_max_error,
            contraction: amplification.map(|a| a.0),
            contraction_hz: amplification.map(|a| a.1 / (std::f64::consts::TAU * ts)),
            notes,
            law: kind.name(),
            weights: law,
        };
        Ok((next, report))
    }

    /// The measured loop of `frf` beside `model` (`None` without `frf`).
    fn measured_loop(
        &self,
        model: &LoopModel,
        fb: Option<&PidDesign>,
    ) -> Result<Option<MeasuredLoop>, crate::Error> {
        let Some(path) = &self.frf else {
            return Ok(None);
        };
        let data = super::fit::FitData::from_path(path)?;
        Ok(Some(MeasuredLoop::new(&data, model, fb)?))
    }

    /// Adjusts `law` until `worst` (its largest one-trial amplification, and where) no longer
    /// exceeds 1: the gain lowered in turn where the user gave none, then (norm-optimal) the
    /// change weight raised; what was done goes to `notes`. Returns the amplification reached.
    fn settle(
        &self,
        kind: LawKind,
        law: &mut NormOptimal,
        worst: &dyn Fn(&NormOptimal) -> (f64, f64),
        ts: f64,
        notes: &mut Vec<String>,
    ) -> (f64, f64) {
        let mut amplification = worst(law);
        let default_gain = law.learning_gain;
        if amplification.0 > 1.0 + CONTRACTION_SLACK && self.learning_gain.is_none() {
            let asked = amplification.0;
            for g in LOWER_GAINS.iter().map(|g| g * default_gain) {
                law.learning_gain = g;
                amplification = worst(law);
                if amplification.0 <= 1.0 + CONTRACTION_SLACK {
                    break;
                }
            }
            notes.push(format!(
                "with the learning gain {default_gain} a trial could amplify the error on some plant by {asked:.4}; lowered to {}, where the largest one-trial amplification is {:.4}",
                law.learning_gain, amplification.0
            ));
        }
        // the inverse's regularization only cuts unreachable directions: raising it would make
        // the law norm-optimal
        if amplification.0 > 1.0 + CONTRACTION_SLACK
            && self.change_weight.is_none()
            && kind == LawKind::NormOptimal
        {
            let asked = law.change_weight;
            while amplification.0 > 1.0 + CONTRACTION_SLACK && law.change_weight < MAX_CHANGE_WEIGHT
            {
                law.change_weight *= 10.0;
                amplification = worst(law);
            }
            notes.push(format!(
                "the change weight {asked:e} let a trial amplify the error on some plant; raised to {:e}, where the largest one-trial amplification is {:.4}",
                law.change_weight, amplification.0
            ));
        }
        if amplification.0 > 1.0 + CONTRACTION_SLACK {
            notes.push(format!(
                "on some plant a trial amplifies the error by {:.4} at {:.1} Hz: the true loop's phase is more than 90° from the model's there (or its gain far larger), which no weight of the law removes; the frequency-domain bound is sufficient, not necessary, and the trials show what happens",
                amplification.0,
                amplification.1 / (std::f64::consts::TAU * ts)
            ));
        }
        amplification
    }

    /// Designs, draws the plants and runs the trials (plants in parallel; the figures do not
    /// depend on the number of threads).
    pub fn run(&self) -> Result<LearnReport, crate::Error> {
        let (kind, mut law) = self.validate()?;
        if self.ff.is_some() {
            return Err(FfError::InvalidArgument(
                "a measured trial (`ff`, `trial`) gives the next feedforward (LearnRequest::next), not a simulated study".into(),
            )
            .into());
        }
        let d = &self.design;
        let method = d.validate()?;
        let setup = d.setup.resolve(Some(super::request::DEFAULT_PLANT))?;
        let p = d.window.problem(&setup, &d.limits)?;
        let ff0 = design(method, &p)?;
        let fb = if self.feedback {
            Some(self.feedback_settings.design(&setup.plant, p.ts)?)
        } else {
            None
        };
        let model = LoopModel::new(&setup.plant, p.ts, fb.as_ref())?;
        let error_mode = if method.feedback_on_reference() {
            ErrorMode::Reference
        } else {
            ErrorMode::Nominal
        };
        // the trial's samples and the nominal output the feedback tracks, from the nominal run
        let nominal = simulate(
            &p,
            &ff0,
            &SimOptions {
                feedback: fb.as_ref(),
                error_mode,
                substeps: 0,
                ..Default::default()
            },
        )?;
        // an earlier trial start: the nominal output at rest before the simulated window
        let pad = trial_padding(self.trial_start, nominal.k0, nominal.y.len(), &p)?;
        let k0 = nominal.k0 - pad as i64;
        let len = nominal.y.len() + pad;
        let y_nominal: Vec<f64> =
            std::iter::repeat_n(nominal.y_nominal.first().copied().unwrap_or(0.0), pad)
                .chain(nominal.y_nominal.iter().copied())
                .collect();
        let u0: Vec<f64> = (0..len).map(|i| ff0.input_at(k0 + i as i64)).collect();
        let table = |u: Vec<f64>| -> Result<Feedforward, FfError> {
            let last = *u.last().unwrap_or(&0.0);
            Feedforward::new(
                method,
                p.ts,
                k0,
                u,
                last,
                y_nominal.clone(),
                Diagnostics::frames(ff0.frame_samples(), ff0.preactuation_time(), 0),
            )
        };
        let plants: Vec<Plant> = match (&self.true_plant, &self.perturb) {
            (Some(t), _) => vec![t.resolve()?],
            (None, Some(spec)) => {
                let pert = Perturbation::parse(spec)?;
                let dist = Distribution::parse(&self.distribution)?;
                pert.check(dist)?;
                if pert.fit {
                    // the spreads come from the plant file's [uncertainty]: refused without one
                    crate::plants::perturb::FitSpread::of(&setup.plant)?;
                }
                (0..self.samples)
                    .map(|i| {
                        Deviation::draw(&setup.plant, &pert, dist, self.seed, i as u64)
                            .apply(&setup.plant)
                    })
                    .collect::<Result<_, _>>()?
            }
            (None, None) => Vec::new(),
        };
        // each stable plant's loop, and the law's one-trial amplification on it
        // (each stable plant's loop response on the grid, computed once for every law tried)
        let truths: Vec<Option<Vec<num_complex::Complex64>>> = plants
            .par_iter()
            .map(|plant| -> Result<Option<_>, crate::Error> {
                if let Some(fb) = &fb
                    && !stabilizes(plant, p.ts, fb)?
                {
                    return Ok(None);
                }
                Ok(Some(
                    LoopModel::new(plant, p.ts, fb.as_ref())?.grid_response(),
                ))
            })
            .collect::<Result<_, _>>()?;
        let nominal_grid = model.grid_response();
        let worst = |law: &NormOptimal| {
            truths
                .par_iter()
                .flatten()
                .map(|t| contraction_on(&nominal_grid, t, model.gain, p.ts, law))
                .reduce(|| (0.0, 0.0), |b, c| if c.0 > b.0 { c } else { b })
        };
        let measured = self.measured_loop(&model, fb.as_ref())?;
        let worst_all = |law: &NormOptimal| {
            let plants = worst(law);
            match &measured {
                Some(m) => {
                    let f = m.contraction(law);
                    if f.0 > plants.0 { f } else { plants }
                }
                None => plants,
            }
        };
        let mut notes = Vec::new();
        let amplification = self.settle(kind, &mut law, &worst_all, p.ts, &mut notes);
        let frf_amp = measured.as_ref().map(|m| m.contraction(&law));
        let hz = |w: f64| w / (std::f64::consts::TAU * p.ts);
        let substeps = crate::sim::DEFAULT_SUBSTEPS;
        let trials = self.trials;
        let runs: Vec<Option<PlantTrials>> = plants
            .par_iter()
            .enumerate()
            .map(|(j, plant)| -> Result<Option<PlantTrials>, crate::Error> {
                if truths[j].is_none() {
                    return Ok(None);
                }
                let mut u = u0.clone();
                let mut figures = Vec::with_capacity(trials + 1);
                let mut norms = Vec::with_capacity(trials + 1);
                let (mut first, mut last) = (Vec::new(), Vec::new());
                for k in 0..=trials {
                    let ff = table(u.clone())?;
                    let sensor = (self.noise > 0.0 || self.quantization > 0.0).then_some(Sensor {
                        quantization: self.quantization,
                        noise_rms: self.noise,
                        seed: self.seed,
                        stream: (j * (trials + 1) + k) as u64,
                    });
                    let tr = simulate(
                        &p,
                        &ff,
                        &SimOptions {
                            feedback: fb.as_ref(),
                            error_mode,
                            true_plant: Some(plant),
                            substeps,
                            sensor,
                        },
                    )?;
                    let n = tr.y.len().min(len);
                    let truth: Vec<f64> =
                        (0..n).map(|i| tr.r[i] - tr.y_fine[i * substeps]).collect();
                    let max = truth.iter().fold(0.0f64, |m, e| m.max(e.abs()));
                    let inter = tr
                        .r_fine
                        .iter()
                        .zip(&tr.y_fine)
                        .fold(0.0f64, |m, (r, y)| m.max((r - y).abs()));
                    let norm = truth.iter().map(|e| e * e).sum::<f64>().sqrt();
                    let u_max = tr
                        .u_ff
                        .iter()
                        .zip(&tr.u_fb)
                        .fold(0.0f64, |m, (a, b)| m.max((a + b).abs()));
                    if self.traces && k == 0 {
                        first = truth.clone();
                    }
                    if self.traces && k == trials {
                        last = truth.clone();
                    }
                    figures.push(PlantTrial {
                        max_error: max,
                        max_error_intersample: inter,
                        rms_error: norm / (n.max(1) as f64).sqrt(),
                        max_abs_input: u_max,
                    });
                    norms.push(norm);
                    if k < trials {
                        let e: Vec<f64> = (0..len)
                            .map(|i| if i < n { tr.r[i] - tr.y[i] } else { 0.0 })
                            .collect();
                        u = law.update(&model, &u, &e)?;
                    }
                }
                Ok(Some(PlantTrials {
                    figures,
                    norms,
                    errors: self.traces.then_some((first, last)),
                }))
            })
            .collect::<Result<_, _>>()?;
        let stable: Vec<&PlantTrials> = runs.iter().flatten().collect();
        let traces = if self.traces {
            let mut order: Vec<(usize, f64)> = runs
                .iter()
                .enumerate()
                .filter_map(|(j, r)| r.as_ref().map(|r| (j, r.figures[trials].max_error)))
                .collect();
            order.sort_by(|a, b| a.1.total_cmp(&b.1));
            order.get(order.len() / 2).and_then(|&(j, _)| {
                let (first, last) = runs[j].as_ref()?.errors.clone()?;
                Some(LearnTraces {
                    plant: j,
                    t: (0..first.len())
                        .map(|i| (k0 + i as i64) as f64 * p.ts)
                        .collect(),
                    first,
                    last,
                })
            })
        } else {
            None
        };
        let per = |k: usize, f: fn(&PlantTrial) -> f64| -> Vec<f64> {
            let mut v: Vec<f64> = stable.iter().map(|r| f(&r.figures[k])).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let trials_out = (0..=trials)
            .map(|k| {
                let max = per(k, |t| t.max_error);
                TrialRecord {
                    trial: k,
                    median_max_error: quantile(&max, 0.5),
                    p90_max_error: quantile(&max, 0.9),
                    max_max_error: max.last().copied().unwrap_or(f64::NAN),
                    median_max_error_intersample: quantile(
                        &per(k, |t| t.max_error_intersample),
                        0.5,
                    ),
                    median_rms_error: quantile(&per(k, |t| t.rms_error), 0.5),
                    max_abs_input: per(k, |t| t.max_abs_input)
                        .last()
                        .copied()
                        .unwrap_or(f64::NAN),
                }
            })
            .collect();
        let count = stable.len().max(1) as f64;
        let monotone = stable
            .iter()
            .filter(|r| r.norms.windows(2).all(|w| w[1] <= w[0]))
            .count() as f64
            / count;
        let diverged = stable
            .iter()
            .filter(|r| {
                let (a, b) = (r.norms[0], r.norms[r.norms.len() - 1]);
                !b.is_finite() || b > a
            })
            .count() as f64
            / count;
        Ok(LearnReport {
            contraction: amplification.0,
            contraction_hz: hz(amplification.1),
            frf_contraction: frf_amp.map(|a| a.0),
            frf_contraction_hz: frf_amp.map(|a| hz(a.1)),
            notes,
            plant: setup.plant.name().to_string(),
            method: method.name().to_string(),
            traj: setup.traj.clone(),
            ts: p.ts,
            trial_samples: len,
            trial_start: k0 as f64 * p.ts,
            trials: trials_out,
            monotone_fraction: monotone,
            diverged_fraction: diverged,
            unstable_fraction: (plants.len() - stable.len()) as f64 / plants.len().max(1) as f64,
            samples: plants.len(),
            seed: self.seed,
            law: kind.name(),
            weights: law,
            noise: self.noise,
            quantization: self.quantization,
            traces,
        })
    }
}

/// The samples a trial starting at `trial_start` adds before the nominal run's first sample
/// `k0` (of `len` samples): refused where `trial_start` is not a time, lies after `k0` (a trial
/// starts at or before the feedforward's first sample, or it would not see the preactuation),
/// or makes the window exceed the sample budget (checked on the count, before anything is
/// allocated, as `until` is).
fn trial_padding(
    trial_start: Option<f64>,
    k0: i64,
    len: usize,
    p: &crate::ff::Problem,
) -> Result<usize, crate::Error> {
    let Some(t) = trial_start else {
        return Ok(0);
    };
    let bad = |m: String| -> crate::Error { FfError::InvalidArgument(m).into() };
    if !t.is_finite() {
        return Err(bad(format!(
            "`trial_start` must be a time in seconds, got {t}"
        )));
    }
    let first = k0 as f64 * p.ts;
    let pad = (k0 as f64 - (t / p.ts).round()).max(0.0);
    if t > first + 0.5 * p.ts {
        return Err(bad(format!(
            "`trial_start` = {} s lies after the feedforward's first sample (t = {} s): a trial starts at or before it",
            crate::fmt::seconds(t),
            crate::fmt::seconds(first)
        )));
    }
    p.check_budget(
        "the trial window (`trial_start` to the window's end)",
        pad + len as f64,
    )?;
    Ok(pad as usize)
}

/// A feedforward table on the samples: what `nmp design --out` writes (`t,u,y_nominal`), and
/// what the learning from a measured trial writes for the next one.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedforwardTable {
    /// The first sample's index (`t = k0 Ts`).
    pub k0: i64,
    /// The sampling period \[s\].
    pub ts: f64,
    /// The feedforward input at each sample (held after the last).
    pub u: Vec<f64>,
    /// The nominal output the feedback tracks (held after the last).
    pub y_nominal: Vec<f64>,
}

/// The first sample index of the times `t` at period `ts`, refused unless they are the samples
/// `k0, k0 + 1, …` (within 1e-6 of a period) and finite.
fn sample_times(t: &[f64], ts: f64, source: &str) -> Result<i64, FfError> {
    let bad = |m: String| FfError::InvalidArgument(format!("{source}: {m}"));
    let Some(&t0) = t.first() else {
        return Err(bad("no samples".into()));
    };
    let k0 = (t0 / ts).round();
    for (i, &ti) in t.iter().enumerate() {
        let want = (k0 + i as f64) * ts;
        if !ti.is_finite() || (ti - want).abs() > 1e-6 * ts {
            return Err(bad(format!(
                "line {}: t = {ti} s is not the sample {} of Ts = {ts} s (t = {want} s): the times must be the samples one after another",
                i + 2,
                k0 as i64 + i as i64
            )));
        }
    }
    Ok(k0 as i64)
}

/// The largest magnitude a value of a table or a trial may have, the bound of every record
/// ([`super::frf::MAX_VALUE`]): beyond it its square (the norms of the learning law, the RMS of
/// the metrics) overflows double precision, and no actuator or sensor gives such a number.
pub const MAX_TABLE_VALUE: f64 = super::frf::MAX_VALUE;

/// Refuses a trial that does not cover the feedforward's samples exactly from its first one to
/// its last (a trial stopped mid-move, one started late or early, a single row: the next
/// table would be cut to the trial, or hold values the trial never measured), with both ranges.
fn check_coverage(
    ff: &FeedforwardTable,
    trial: &MeasuredTrial,
    ff_path: &std::path::Path,
    trial_path: &std::path::Path,
) -> Result<(), FfError> {
    let ff_last = ff.k0 + ff.u.len() as i64 - 1;
    let trial_last = trial.k0 + trial.error.len() as i64 - 1;
    if trial.k0 == ff.k0 && trial_last >= ff_last {
        return Ok(());
    }
    let range = |k0: i64, last: i64, n: usize| {
        format!(
            "t = {} to {} s ({})",
            crate::fmt::seconds(k0 as f64 * ff.ts),
            crate::fmt::seconds(last as f64 * ff.ts),
            crate::fmt::count(n, "sample", "samples")
        )
    };
    let why = if trial.k0 != ff.k0 {
        "a trial starts on the feedforward's first sample"
    } else {
        "a trial covers the feedforward to its last sample (a run stopped mid-move cannot say what the rest of the table did)"
    };
    Err(FfError::InvalidArgument(format!(
        "the trial '{}' covers {}, the feedforward '{}' {}: {why}",
        trial_path.display(),
        range(trial.k0, trial_last, trial.error.len()),
        ff_path.display(),
        range(ff.k0, ff_last, ff.u.len()),
    )))
}

/// The largest sensor noise RMS or quantization step a simulated trial may have
/// ([`MAX_TABLE_VALUE`] over ten: the noise's samples stay below the table bound).
pub const MAX_SENSOR_LEVEL: f64 = 1e149;

impl FeedforwardTable {
    /// Reads `t,u,y_nominal` (the CSV of `nmp design --out`) at period `ts`; the record
    /// refuses a value that is not finite or beyond [`MAX_TABLE_VALUE`], naming its line.
    pub fn from_csv_str(text: &str, source: &str, ts: f64) -> Result<Self, crate::Error> {
        let rec = super::frf::Record::from_csv_str(text, source)?;
        let col = |name: &str| -> Result<Vec<f64>, crate::Error> { Ok(rec.column(name)?.to_vec()) };
        let t = col("t")?;
        Ok(FeedforwardTable {
            k0: sample_times(&t, ts, source)?,
            ts,
            u: col("u")?,
            y_nominal: col("y_nominal")?,
        })
    }

    /// The samples it covers, as times: `[first, last]` \[s\].
    pub fn range(&self) -> (f64, f64) {
        (
            self.k0 as f64 * self.ts,
            (self.k0 + self.u.len() as i64 - 1) as f64 * self.ts,
        )
    }

    /// Reads the file of [`FeedforwardTable::from_csv_str`].
    pub fn from_path(path: &std::path::Path, ts: f64) -> Result<Self, crate::Error> {
        Self::from_csv_str(&read(path)?, &path.display().to_string(), ts)
    }

    /// The table of a design.
    pub fn of(ff: &Feedforward) -> Self {
        FeedforwardTable {
            k0: ff.k0(),
            ts: ff.ts(),
            u: ff.u().to_vec(),
            y_nominal: ff.y_nominal().to_vec(),
        }
    }

    /// The input at sample `k`: 0 before the table, the last value after.
    pub fn u_at(&self, k: i64) -> f64 {
        hold(&self.u, k - self.k0)
    }

    /// The nominal output at sample `k`: 0 before the table, the last value after.
    pub fn y_nominal_at(&self, k: i64) -> f64 {
        hold(&self.y_nominal, k - self.k0)
    }

    /// The table as a [`Feedforward`] labelled `method`: single-rate (the frames it was designed on are
    /// not in the file), its preactuation time how far its first sample lies before `t = 0`.
    pub fn feedforward(&self, method: crate::ff::Method) -> Result<Feedforward, FfError> {
        Feedforward::new(
            method,
            self.ts,
            self.k0,
            self.u.clone(),
            *self.u.last().unwrap_or(&0.0),
            self.y_nominal.clone(),
            // a table carries no frames; its preactuation is how far it starts before t = 0
            Diagnostics::single_rate((-(self.k0 as f64) * self.ts).max(0.0), 0),
        )
    }

    /// Its rows `[t, u, y_nominal]`.
    pub fn rows(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..self.u.len()).map(|i| {
            [
                (self.k0 + i as i64) as f64 * self.ts,
                self.u[i],
                self.y_nominal[i],
            ]
        })
    }
}

/// A table read from `path` and run as it is (`simulate --ff`, `export --ff`): labelled
/// [`crate::ff::TABLE_LABEL`] with the file's name, on the samples of `p`. Refused where the
/// request also asks what only a design honours (`method`, `preactuation`, a frame length, a
/// bound or an objective: the table is not redesigned), and where the table's nominal output
/// ends elsewhere than the reference (more than 1 % of the move apart: the table was made for
/// another move, and its error against this reference would be the difference).
pub fn table_run(
    path: &std::path::Path,
    design: &DesignRequest,
    p: &crate::ff::Problem,
) -> Result<Feedforward, crate::Error> {
    let bad = |m: String| -> crate::Error { FfError::InvalidArgument(m).into() };
    if !design.method.trim().is_empty() {
        return Err(bad(format!(
            "`ff` runs the table '{}' as it is: `method` designs a feedforward instead; give one of them",
            path.display()
        )));
    }
    let mut unhonoured = Vec::new();
    if design.window.preactuation.is_some() {
        unhonoured.push("`preactuation`");
    }
    let (l, d) = (&design.limits, super::contract::Limits::default());
    for (given, name) in [
        (l.frame_samples.is_some(), "`frame_samples`"),
        (l.redundancy != d.redundancy, "`redundancy`"),
        (l.mode != d.mode, "`mode`"),
        (l.umax.is_some(), "`umax`"),
        (l.umin.is_some(), "`umin`"),
        (l.ymax.is_some(), "`ymax`"),
        (l.ymin.is_some(), "`ymin`"),
        (l.emax.is_some(), "`emax`"),
        (l.emin.is_some(), "`emin`"),
        (l.objective != d.objective, "`objective`"),
    ] {
        if given {
            unhonoured.push(name);
        }
    }
    if !unhonoured.is_empty() {
        return Err(bad(format!(
            "`ff` runs the table '{}' as it is, which {} would shape only in a design: drop {}",
            path.display(),
            unhonoured.join(", "),
            if unhonoured.len() == 1 { "it" } else { "them" }
        )));
    }
    let table = FeedforwardTable::from_path(path, p.ts)?;
    let end = *table.y_nominal.last().unwrap_or(&0.0);
    let want = p.reference.final_value();
    let scale = p.move_height().max(end.abs());
    if (end - want).abs() > 1e-2 * scale {
        return Err(bad(format!(
            "the table '{}' ends at y_nominal = {end:e}, the reference at {want:e}: the table was made for another move (give the `traj` it was designed for)",
            path.display()
        )));
    }
    Ok(table
        .feedforward(crate::ff::Method::Pptc)?
        .as_table(path.display().to_string()))
}

/// A file's text, refused with its path where it cannot be read.
fn read(path: &std::path::Path) -> Result<String, crate::Error> {
    std::fs::read_to_string(path).map_err(|e| {
        FfError::InvalidArgument(format!("cannot read '{}': {e}", path.display())).into()
    })
}

fn hold(v: &[f64], i: i64) -> f64 {
    if i < 0 {
        0.0
    } else {
        v.get(i as usize)
            .copied()
            .unwrap_or_else(|| *v.last().unwrap_or(&0.0))
    }
}

/// A measured trial: the error `r - y` at the samples from `k0`, from a CSV with `t` and
/// `error` (what `nmp simulate --out` writes), or `t` and `y` (the error then against `r` if
/// given, else against the reference of the request).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredTrial {
    /// The first sample's index.
    pub k0: i64,
    /// The error at each sample.
    pub error: Vec<f64>,
}

impl MeasuredTrial {
    /// Reads the trial at period `ts`; `reference(t)` gives `r` where the file has only `y`.
    pub fn from_csv_str(
        text: &str,
        source: &str,
        ts: f64,
        reference: &dyn Fn(f64) -> f64,
    ) -> Result<Self, crate::Error> {
        let rec = super::frf::Record::from_csv_str(text, source)?;
        let t = rec.column("t")?.to_vec();
        let k0 = sample_times(&t, ts, source)?;
        let error = match rec.column("error") {
            Ok(e) => e.to_vec(),
            Err(_) => {
                let y = rec.column("y").map_err(|_| {
                    FfError::InvalidArgument(format!(
                        "{source}: a trial needs a column 'error' (r - y) or 'y'"
                    ))
                })?;
                match rec.column("r") {
                    Ok(r) => r.iter().zip(y).map(|(r, y)| r - y).collect(),
                    Err(_) => t.iter().zip(y).map(|(&t, y)| reference(t) - y).collect(),
                }
            }
        };
        // `r` and `y` within the record's bound, their difference is finite
        Ok(MeasuredTrial { k0, error })
    }
}

/// The next trial's feedforward from a measured one ([`next_from_trial`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NextTrial {
    /// The next feedforward on the trial's samples.
    pub table: FeedforwardTable,
    /// The largest `|r - y|` measured in the trial.
    pub measured_max_error: f64,
    /// The largest error the model predicts for the next trial (`e - G Δu`).
    pub predicted_max_error: f64,
}

/// The record of `nmp learn --ff --trial --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NextTrialReport {
    /// Samples of the trial (and of the next feedforward).
    pub samples: usize,
    /// The trial's first sample's time \[s\].
    pub trial_start: f64,
    /// The largest `|r - y|` measured.
    pub measured_max_error: f64,
    /// The largest error the model predicts for the next trial.
    pub predicted_max_error: f64,
    /// With `frf`: the law's one-trial amplification on the measured loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contraction: Option<f64>,
    /// The line where it is largest \[Hz\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contraction_hz: Option<f64>,
    /// How the law was adjusted to the measured loop, and what the check found.
    pub notes: Vec<String>,
    /// The learning law.
    pub law: &'static str,
    /// Its weights.
    pub weights: NormOptimal,
}

/// The next feedforward after the trial `trial`, run with `ff` on the loop `model`: `ff`
/// is read on the trial's samples (0 before its table, its last values after) and updated by
/// `law`. A trial with a non-finite sample is refused.
pub fn next_from_trial(
    model: &LoopModel,
    law: &NormOptimal,
    ff: &FeedforwardTable,
    trial: &MeasuredTrial,
) -> Result<NextTrial, FfError> {
    let k0 = trial.k0;
    let n = trial.error.len();
    let u: Vec<f64> = (0..n).map(|i| ff.u_at(k0 + i as i64)).collect();
    let next = law.update(model, &u, &trial.error)?;
    let du: Vec<f64> = next.iter().zip(&u).map(|(a, b)| a - b).collect();
    let dy = model.response(&du);
    let predicted = trial
        .error
        .iter()
        .zip(&dy)
        .fold(0.0f64, |m, (e, d)| m.max((e - d).abs()));
    Ok(NextTrial {
        table: FeedforwardTable {
            k0,
            ts: ff.ts,
            u: next,
            y_nominal: (0..n).map(|i| ff.y_nominal_at(k0 + i as i64)).collect(),
        },
        measured_max_error: trial.error.iter().fold(0.0f64, |m, e| m.max(e.abs())),
        predicted_max_error: predicted,
    })
}

fn check_trial(u: &[f64], e: &[f64]) -> Result<(), FfError> {
    if u.is_empty() || u.len() != e.len() {
        return Err(FfError::InvalidArgument(format!(
            "a trial needs its input and its error on the same samples: {} inputs, {} errors",
            u.len(),
            e.len()
        )));
    }
    if let Some(i) = e.iter().chain(u).position(|v| !v.is_finite()) {
        return Err(FfError::InvalidArgument(format!(
            "the trial is not finite at value {i} (a missing or NaN sample)"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(feedback: bool) -> (Plant, LoopModel) {
        let plant = crate::plants::from_spec("stage-case8").unwrap();
        let fb = crate::control::design_pid(&plant, 400e-6, 37.0).unwrap();
        let m = LoopModel::new(&plant, 400e-6, feedback.then_some(&fb)).unwrap();
        (plant, m)
    }

    /// The Riccati update equals the dense lifted one on short trials, with and without the
    /// feedback, for weights from near-inversion to heavy.
    #[test]
    fn the_riccati_update_equals_the_dense_lifted_one() {
        for fb in [true, false] {
            let (_, m) = model(fb);
            let n = 240;
            let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.07).sin() * 1e-2).collect();
            let e: Vec<f64> = (0..n)
                .map(|i| (i as f64 * 0.031).cos() * 1e-6 + 1e-7 * (i as f64 * 1.7).sin())
                .collect();
            for (dw, iw) in [(1e-6, 0.0), (1e-3, 1e-4), (0.0, 1e-2), (1.0, 1.0)] {
                let law = NormOptimal {
                    change_weight: dw,
                    input_weight: iw,
                    error_filter_hz: None,
                    learning_gain: 1.0,
                };
                let fast = law.update(&m, &u, &e).unwrap();
                let dense = law.update_dense(&m, &u, &e).unwrap();
                let du: Vec<f64> = dense.iter().zip(&u).map(|(a, b)| a - b).collect();
                let scale = du.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                let diff = fast
                    .iter()
                    .zip(&dense)
                    .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
                assert!(
                    diff <= 1e-9 * scale,
                    "feedback {fb}, weights ({dw}, {iw}): {diff:e} of {scale:e}"
                );
            }
        }
    }

    /// On the model the error never grows from trial to trial, and on a reachable target it
    /// falls to a fraction of a thousandth in eight trials.
    #[test]
    fn on_the_model_the_error_falls_monotonically() {
        let (_, m) = model(true);
        let n = 600;
        // a target the loop reaches: the response to a smooth input
        let u_true: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                (std::f64::consts::PI * t).sin().powi(4)
            })
            .collect();
        let target = m.response(&u_true);
        let law = NormOptimal {
            change_weight: 1e-6,
            input_weight: 0.0,
            error_filter_hz: None,
            learning_gain: 1.0,
        };
        let mut u = vec![0.0; n];
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let err = |u: &[f64]| -> Vec<f64> {
            let y = m.response(u);
            target.iter().zip(&y).map(|(r, y)| r - y).collect()
        };
        let mut last = norm(&err(&u));
        let first = last;
        for _ in 0..8 {
            let e = err(&u);
            u = law.update(&m, &u, &e).unwrap();
            let now = norm(&err(&u));
            assert!(now <= last * (1.0 + 1e-12), "{now:e} > {last:e}");
            last = now;
        }
        assert!(last < 1e-3 * first, "{last:e} of {first:e}");
    }

    #[test]
    fn the_inverse_law_removes_a_reachable_error_in_one_trial() {
        let (_, model) = model(true);
        let law = default_law(LawKind::Inverse, 0.0);
        // an error the loop can produce: the response to an input that starts after the
        // unreachable first samples and ends before the trial's last ones
        let n = 300;
        let v: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                if (0.2..0.7).contains(&t) {
                    (std::f64::consts::TAU * 3.0 * t).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let e = model.response(&v);
        let u = vec![0.0; n];
        let next = law.update(&model, &u, &e).unwrap();
        let after: Vec<f64> = e
            .iter()
            .zip(model.response(&next))
            .map(|(e, y)| e - y)
            .collect();
        let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(
            norm(&after) < 1e-6 * norm(&e),
            "{:e} of the error left",
            norm(&after) / norm(&e)
        );
        // norm-optimal's default leaves more of it: the two laws differ
        let no = default_law(LawKind::NormOptimal, 0.0)
            .update(&model, &u, &e)
            .unwrap();
        let left: Vec<f64> = e
            .iter()
            .zip(model.response(&no))
            .map(|(e, y)| e - y)
            .collect();
        assert!(norm(&left) > 10.0 * norm(&after));
    }

    #[test]
    fn the_error_filter_is_zero_phase_with_half_power_at_its_cutoff() {
        let ts = 1e-3;
        let f = ErrorFilter::new(50.0, ts);
        let wc = std::f64::consts::TAU * 50.0 * ts;
        assert!((f.zero_phase_gain(wc) - 0.5).abs() < 1e-12);
        assert!((f.zero_phase_gain(1e-6) - 1.0).abs() < 1e-9);
        // a constant passes unchanged, ends included
        let c = f.zero_phase(&[2.5; 200]);
        assert!(c.iter().all(|v| (v - 2.5).abs() < 1e-12), "{c:?}");
        // a slow sine keeps its phase; one at the cutoff is halved in amplitude
        let sine = |hz: f64| -> Vec<f64> {
            (0..4000)
                .map(|k| (std::f64::consts::TAU * hz * k as f64 * ts).sin())
                .collect()
        };
        for (hz, gain) in [
            (2.0, f.zero_phase_gain(std::f64::consts::TAU * 2.0 * ts)),
            (50.0, 0.5),
        ] {
            let x = sine(hz);
            let y = f.zero_phase(&x);
            // away from the ends, y = gain · x sample by sample (no lag)
            for k in 1000..3000 {
                assert!(
                    (y[k] - gain * x[k]).abs() < 1e-3,
                    "{hz} Hz, sample {k}: {} against {}",
                    y[k],
                    gain * x[k]
                );
            }
        }
        // the contraction counts what the filter stops as left alone, not as amplified
        let (_, m) = model(true);
        let law = NormOptimal {
            error_filter_hz: Some(100.0),
            ..default_law(LawKind::NormOptimal, 0.0)
        };
        let (c, _) = contraction(&m, &m, &law);
        assert!(c <= 1.0 + CONTRACTION_SLACK, "{c}");
    }

    /// The measured loop of an FRF taken from the model plant's own continuous response is the
    /// model's sampled loop, to the hold's aliasing: within 1 % up to a tenth of the Nyquist
    /// frequency, and the law's amplification on it is the model-on-model one there.
    #[test]
    fn a_measured_loop_of_the_models_own_response_is_the_model_loop() {
        let plant = crate::plants::from_spec("stage-case8").unwrap();
        let ts = 400e-6;
        let fb = crate::control::design_pid(&plant, ts, 37.0).unwrap();
        let model = LoopModel::new(&plant, ts, Some(&fb)).unwrap();
        let hz: Vec<f64> = (1..=120).map(|k| k as f64 * 1.0).chain([5000.0]).collect();
        let data = crate::study::fit::FitData {
            response: hz
                .iter()
                .map(|f| plant.tf().freq_response(std::f64::consts::TAU * f))
                .collect(),
            hz: hz.clone(),
            std_relative: None,
        };
        let m = MeasuredLoop::new(&data, &model, Some(&fb)).unwrap();
        assert_eq!(m.above_nyquist, 1);
        assert_eq!(m.w.len(), 120);
        for (k, (g, gm)) in m.model.iter().zip(&m.measured).enumerate() {
            let rel = (g - gm).norm() / g.norm();
            assert!(rel < 1e-2, "{} Hz: {rel:e}", hz[k]);
        }
        let law = default_law(LawKind::NormOptimal, 0.0);
        let (c, _) = m.contraction(&law);
        let (c_model, _) = contraction_at(
            m.w.iter().copied(),
            &m.model,
            &m.model,
            model.gain,
            ts,
            &law,
        );
        assert!(
            c < 1.0 && (c - c_model).abs() < 0.05,
            "{c} against {c_model}"
        );
        // without lines below the Nyquist frequency the check is refused
        let high = crate::study::fit::FitData {
            hz: vec![2000.0],
            response: vec![num_complex::Complex64::new(1e-9, 0.0)],
            std_relative: None,
        };
        assert!(MeasuredLoop::new(&high, &model, Some(&fb)).is_err());
    }

    #[test]
    fn bad_trials_and_weights_are_refused() {
        let (_, m) = model(true);
        let law = NormOptimal {
            change_weight: 1e-6,
            input_weight: 0.0,
            error_filter_hz: None,
            learning_gain: 1.0,
        };
        assert!(law.update(&m, &[0.0; 3], &[0.0; 2]).is_err());
        assert!(law.update(&m, &[0.0; 3], &[0.0, f64::NAN, 0.0]).is_err());
        let none = NormOptimal {
            change_weight: 0.0,
            input_weight: 0.0,
            error_filter_hz: None,
            learning_gain: 1.0,
        };
        assert!(none.update(&m, &[0.0; 3], &[0.0; 3]).is_err());
    }
}
