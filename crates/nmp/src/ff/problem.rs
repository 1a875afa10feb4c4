//! A feedforward design problem ([`Problem`]): the plant, the reference, the sampling period
//! and the window, validated when built, with the defaults of the window and the budgets.

use super::constraints::{Constraints, Objective};
use super::error::FfError;
use super::method::{Method, MethodSettings};
use super::stateref::StableInverse;
use crate::lti::{Continuous, Tf};
use crate::plants::Plant;
use crate::setting::{SettingError, key, text};
use crate::traj::PiecewisePolynomial;

/// A feedforward design problem: the plant, the reference, the sampling period, the window and
/// the settings the methods read.
///
/// Built by [`Problem::new`], which checks the sampling period against the plant's unstable
/// roots and the move, and the preactuation, and sets the default window; read through its
/// accessors ([`Problem::ts`], [`Problem::plant`], …) and changed through its `with_*` methods,
/// which check what they change as [`Problem::new`] does ([`Problem::with_plant`],
/// [`Problem::with_preactuation`]) or as the requests check it ([`Problem::with_t_stop`]: after
/// the motion; [`Problem::with_constraints`]: finite, ordered bounds). The fields are private so
/// that an invalid problem cannot be built: a design or a simulation relies on a sampling
/// period the plant can take and on consistent bounds without checking them again. (The one
/// value taken unchecked is a comparison's shared budget, [`Problem::for_method`].)
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    plant: &'a Plant,
    reference: &'a PiecewisePolynomial,
    ts: f64,
    preactuation: Option<f64>,
    t_stop: f64,
    constraints: Constraints,
    objective: Objective,
    settings: MethodSettings,
    frame_samples: Option<usize>,
    sample_budget: usize,
}

/// Refuses a sampling period `ts` that the plant's time scales or the move cannot take, with
/// one message naming the bound and each reason that binds:
/// - the move (the reference from its start to its end) must hold a sample: `Ts` no longer
///   than its duration (a period beyond it samples a step, and the multirate methods' frames,
///   each `n` samples, would not meet the motion at all);
/// - every root with a positive real part `σ` (unstable zeros, unstable poles) must map to a
///   finite `e^{σT}` ([`crate::lti::MAX_EXPONENT`], the bound the sampled model itself
///   checks in [`crate::lti::check_period`]): beyond it the sampled model is not a number
///   (the stable inverse's recursions then do not terminate).
///
/// Checked once, by [`Problem::new`], before anything is sized or designed by `ts`.
pub(crate) fn check_sampling_period(
    plant: &Plant,
    reference: &PiecewisePolynomial,
    ts: f64,
) -> Result<(), FfError> {
    let mut bound = f64::INFINITY;
    let mut reasons = Vec::new();
    let duration = reference.end() - reference.start();
    if duration > 0.0 && ts > duration {
        bound = bound.min(duration);
        reasons.push(format!(
            "the move lasts {} s, and a longer period has no sample within the motion",
            crate::fmt::seconds(duration)
        ));
    }
    let zpk = plant.zpk();
    let unstable = |roots, what| crate::lti::fastest_unstable(roots).map(|s| (s, what));
    let fastest = [unstable(zpk.zeros(), "zero"), unstable(zpk.poles(), "pole")]
        .into_iter()
        .flatten()
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((sigma, what)) = fastest {
        let limit = crate::lti::MAX_EXPONENT / sigma;
        if ts > limit {
            bound = bound.min(limit);
            reasons.push(format!(
                "the unstable {what} at s = {} rad/s maps to e^(s Ts), which leaves double precision beyond {} s",
                crate::fmt::significant(sigma, 6),
                crate::fmt::significant(limit, 4)
            ));
        }
    }
    if reasons.is_empty() {
        return Ok(());
    }
    Err(SettingError::new(
        "ts",
        text("the sampling period ")
            + key("ts")
            + format!(
                " = {} s is too long for this plant and move: it must be at most {} s ({})",
                crate::fmt::seconds(ts),
                crate::fmt::seconds(bound),
                reasons.join("; ")
            ),
    )
    .into())
}

/// Refuses a preactuation that is not a non-negative number of seconds ([`Problem::new`],
/// [`Problem::with_preactuation`]).
fn check_preactuation(preactuation: Option<f64>) -> Result<(), FfError> {
    if let Some(p) = preactuation.filter(|p| !(p.is_finite() && *p >= 0.0)) {
        return Err(FfError::InvalidArgument(format!(
            "preactuation must be a non-negative number of seconds, got {p}"
        )));
    }
    Ok(())
}

/// The default [`Problem::sample_budget`]: 5e7 points (400 MB of one `f64` table).
pub const DEFAULT_SAMPLE_BUDGET: usize = 50_000_000;

/// The default finite preactuation in units of τ (Table 3.1: `t_pa = -2.4 τ`).
pub const DEFAULT_PREACTUATION_TAUS: f64 = 2.4;

/// The relative truncation level of the default PPTC preactuation.
pub const DEFAULT_TRUNCATION: f64 = 1e-12;

impl<'a> Problem<'a> {
    /// A problem with the default window: the motion plus four times its duration, or the time
    /// the postactuation of stable zeros needs to settle to 1e-12, whichever is longer.
    pub fn new(
        plant: &'a Plant,
        reference: &'a PiecewisePolynomial,
        ts: f64,
        preactuation: Option<f64>,
    ) -> Result<Self, FfError> {
        let ts = crate::lti::Discrete::new(ts)?.period();
        check_sampling_period(plant, reference, ts)?;
        check_preactuation(preactuation)?;
        let duration = reference.end() - reference.start();
        let mut post = 4.0 * duration;
        let num = plant.tf().num();
        if num.coeff(0) != 0.0 {
            let inv = StableInverse::new(plant.tf(), 1)?;
            if let Some(rate) = inv.postactuation_rate() {
                post = post.max(1.2 * (1.0 / DEFAULT_TRUNCATION).ln() / rate);
            }
        }
        Ok(Problem {
            plant,
            reference,
            ts,
            preactuation,
            t_stop: reference.end() + post,
            constraints: Constraints::default(),
            objective: Objective::default(),
            settings: MethodSettings::default(),
            frame_samples: None,
            sample_budget: DEFAULT_SAMPLE_BUDGET,
        })
    }

    /// The problem as `method` takes it in a comparison: the finite-preactuation methods
    /// ([`Method::finite_preactuation`]) share `budget` (`None`: 2.4 τ), every other method
    /// takes its own default preactuation. The budget is taken as given, as the comparisons
    /// always took it (not checked as [`Problem::with_preactuation`] checks a preactuation).
    pub fn for_method(&self, method: Method, budget: Option<f64>) -> Problem<'a> {
        Problem {
            preactuation: if method.finite_preactuation() {
                budget
            } else {
                None
            },
            ..self.clone()
        }
    }

    /// The plant.
    pub fn plant(&self) -> &'a Plant {
        self.plant
    }

    /// The reference.
    pub fn reference(&self) -> &'a PiecewisePolynomial {
        self.reference
    }

    /// Sampling period `T_u` \[s\].
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// Preactuation \[s\]: `None` for each method's default (PPTC: long enough that the
    /// truncation stays below 1e-12 of the move).
    pub fn preactuation(&self) -> Option<f64> {
        self.preactuation
    }

    /// The last time \[s\] the feedforward table covers.
    pub fn t_stop(&self) -> f64 {
        self.t_stop
    }

    /// Bounds for the constrained regenerations (mintime, optmrff).
    pub fn constraints(&self) -> &Constraints {
        &self.constraints
    }

    /// Objective of the constrained regenerations.
    pub fn objective(&self) -> Objective {
        self.objective
    }

    /// Settings of single methods.
    pub fn settings(&self) -> MethodSettings {
        self.settings
    }

    /// Samples per frame of the multirate methods (PPTC, FPPTC and the constrained
    /// regenerations built on PPTC): `None` for the automatic choice (the plant's order `n`
    /// where that lift is exact, else the smallest well-conditioned `N > n`, see `pptc`); at
    /// least `n`, which the multirate designs check.
    pub fn frame_samples(&self) -> Option<usize> {
        self.frame_samples
    }

    /// The most samples (and intersample points) a design or a simulation may store:
    /// anything larger is refused before it allocates ([`FfError::TooLarge`]).
    pub fn sample_budget(&self) -> usize {
        self.sample_budget
    }

    /// The same problem on `plant` (the window and every setting kept as they are), its
    /// sampling period checked against the new plant's unstable roots as [`Problem::new`]
    /// checks it.
    pub fn with_plant<'b>(self, plant: &'b Plant) -> Result<Problem<'b>, FfError>
    where
        'a: 'b,
    {
        check_sampling_period(plant, self.reference, self.ts)?;
        Ok(Problem { plant, ..self })
    }

    /// The same problem with the preactuation `preactuation` (`None`: each method's default),
    /// refused as [`Problem::new`] refuses it unless a non-negative number of seconds.
    pub fn with_preactuation(self, preactuation: Option<f64>) -> Result<Self, FfError> {
        check_preactuation(preactuation)?;
        Ok(Problem {
            preactuation,
            ..self
        })
    }

    /// The same problem with its window ending at `t_stop` \[s\], which must be finite and lie
    /// after the end of the motion (refused as the key `until`, the requests' name for it).
    pub fn with_t_stop(self, t_stop: f64) -> Result<Self, FfError> {
        if !(t_stop.is_finite() && t_stop > self.reference.end()) {
            return Err(SettingError::new(
                "until",
                key("until")
                    + format!(
                        " must be after the end of the motion ({} s), got {t_stop}",
                        self.reference.end()
                    ),
            )
            .into());
        }
        Ok(Problem { t_stop, ..self })
    }

    /// The same problem with the bounds `constraints`, refused unless every bound is finite
    /// and every pair ordered ([`Constraints::validate`]).
    pub fn with_constraints(self, constraints: Constraints) -> Result<Self, FfError> {
        constraints.validate()?;
        Ok(Problem {
            constraints,
            ..self
        })
    }

    /// The same problem with the objective of the constrained regenerations.
    pub fn with_objective(self, objective: Objective) -> Self {
        Problem { objective, ..self }
    }

    /// The same problem with the settings of single methods (each method checks its own where
    /// it reads it: the modal mode against the plant's modes).
    pub fn with_settings(self, settings: MethodSettings) -> Self {
        Problem { settings, ..self }
    }

    /// The same problem with `frame_samples` samples per frame (`None`: the automatic
    /// choice); a frame shorter than the plant's order is refused by the multirate designs
    /// that lift frames, not here, so that the other methods still take the problem.
    pub fn with_frame_samples(self, frame_samples: Option<usize>) -> Self {
        Problem {
            frame_samples,
            ..self
        }
    }

    /// The same problem with the sample budget `sample_budget` (see [`Problem::sample_budget`]).
    pub fn with_sample_budget(self, sample_budget: usize) -> Self {
        Problem {
            sample_budget,
            ..self
        }
    }

    /// The plant's transfer function.
    pub fn tf(&self) -> &Tf<Continuous> {
        self.plant.tf()
    }

    /// Refuses to store `points` values (samples or intersample points) of `what` beyond the
    /// budget, naming the count and the memory (8 bytes a point) it would need.
    pub fn check_budget(
        &self,
        what: impl Into<crate::setting::Message>,
        points: f64,
    ) -> Result<(), FfError> {
        if !(points.is_finite() && points <= self.sample_budget as f64) {
            return Err(FfError::TooLarge {
                what: what.into(),
                points,
                budget: self.sample_budget,
            });
        }
        Ok(())
    }

    /// Refuses a plant whose input delay, in samples, and the feedforward table together
    /// exceed [`Problem::sample_budget`] ([`FfError::DelayBeyondBudget`]): a design advances its
    /// table by the delay's whole samples, which the table and the simulation's trace then
    /// hold. Checked by `ff::design` before anything is sized by the delay.
    pub fn check_delay(&self) -> Result<(), FfError> {
        let delay = self.plant.delay();
        if delay == 0.0 {
            return Ok(());
        }
        let samples = delay / self.ts;
        let table = self.table_samples();
        // a NaN count (it cannot be: delay and ts are checked) is refused too
        let fits = samples + table <= self.sample_budget as f64;
        if !fits {
            return Err(FfError::DelayBeyondBudget {
                delay,
                ts: self.ts,
                samples,
                table,
                budget: self.sample_budget,
            });
        }
        Ok(())
    }

    /// The number of samples of the feedforward table from `-preactuation` (as given, or 0)
    /// to the end of the window.
    pub fn table_samples(&self) -> f64 {
        (self.t_stop + self.preactuation.unwrap_or(0.0)) / self.ts
    }

    /// The size of the move, the scale of output errors: the larger of `|r_end|` and the
    /// reference's peak.
    pub fn move_height(&self) -> f64 {
        self.reference
            .final_value()
            .abs()
            .max(self.reference.peak_abs())
    }

    /// Sample index of `t` rounded up.
    pub fn sample_ceil(&self, t: f64) -> i64 {
        (t / self.ts - 1e-9).ceil() as i64
    }

    /// The time constant `τ = 1/σ` of the dominant (slowest) unstable zero, `σ = min Re ζ`.
    pub fn dominant_time_constant(&self) -> Option<f64> {
        self.plant
            .zpk()
            .zeros()
            .iter()
            .filter(|z| z.re > 0.0)
            .map(|z| 1.0 / z.re)
            .max_by(|a, b| a.total_cmp(b))
    }

    /// The preactuation budget of the finite-preactuation methods: `--preactuation`, or
    /// `2.4 τ` (Table 3.1), or four frames without unstable zeros.
    pub fn finite_preactuation(&self) -> f64 {
        self.preactuation
            .unwrap_or_else(|| match self.dominant_time_constant() {
                Some(tau) => DEFAULT_PREACTUATION_TAUS * tau,
                None => 4.0 * self.plant.order() as f64 * self.ts,
            })
    }

    /// The finite preactuation budget rounded to the nearest whole number of frames
    /// `T_r = n T_u`: every finite-preactuation method uses exactly this time, so that their
    /// comparison is fair.
    pub fn finite_preactuation_frames(&self) -> usize {
        self.finite_preactuation_frames_of(self.plant.order())
    }

    /// This problem with the preactuation set to the finite budget in whole frames of `n`
    /// samples ([`Problem::finite_preactuation_frames`]): the single-rate finite-preactuation
    /// methods (CPMI truncated) take exactly the time the multirate ones do.
    pub fn with_finite_preactuation(&self) -> Problem<'a> {
        Problem {
            preactuation: Some(
                self.finite_preactuation_frames() as f64 * self.plant.order() as f64 * self.ts,
            ),
            ..self.clone()
        }
    }

    /// The finite preactuation budget rounded to whole frames of `frame` samples.
    pub fn finite_preactuation_frames_of(&self, frame: usize) -> usize {
        let tr = frame as f64 * self.ts;
        (self.finite_preactuation() / tr).round().max(0.0) as usize
    }

    /// The steady-state input holding the final value: `r_end · A(0)/B(0)` (0 with integrators).
    pub fn final_input(&self) -> f64 {
        let tf = self.tf();
        self.reference.final_value() * tf.den().coeff(0) / tf.num().coeff(0)
    }
}

/// The fractional input delay `0 ≤ θ < T` the frame lifts take ([`LiftedPlant::with_delay`](super::lifted::LiftedPlant::with_delay)):
/// the plant's delay, which the design's dispatch (`design_delayed`) has reduced to less than a sample.
pub(crate) fn frame_delay(p: &Problem) -> Result<f64, FfError> {
    let delay = p.plant.delay();
    if delay == 0.0 {
        return Ok(0.0);
    }
    match crate::lti::sim::split_delay(delay, p.ts) {
        (0, theta) => Ok(theta),
        (d, _) => Err(FfError::Internal(format!(
            "a frame lift was asked for a delay of {d} whole samples, which the design advances"
        ))),
    }
}
