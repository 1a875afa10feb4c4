//! Typed requests and records of the studies: what a user asks (an `XRequest`, `serde`
//! `Deserialize` with every default in its `Default`), checked by `validate()` and run by
//! `run()`, and what comes back (an `XReport`, whose `Serialize` is the JSON contract that
//! `nmp … --json` prints and the Python package returns as a dict).
//!
//! The CLI maps its flags to a request in one place per command and renders the report; the
//! Python package turns its keyword arguments into the same request through serde and the
//! report into a dict the same way, so a default is written once (here) and a keyword is one
//! field. Shared groups ([`Setup`], [`FeedbackSettings`], [`Window`], [`Limits`]) are
//! `#[serde(flatten)]`ed into the requests, so the keys stay flat (`plant`, `ts`, `umax`, …).
//!
//! Why serde and not hand-built `json!` values: a record's keys are then its fields, checked by
//! the compiler, documented once, and the same for both front ends; the CLI's snapshot tests
//! (`crates/nmp-cli/tests/snapshots`) show that the printed JSON did not change.
//!
//! Key order: the CLI prints a report through [`serde_json::Value`] (a sorted map), so the keys
//! come out sorted whatever the field order.

use super::contract::{Limits, set_until};
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, PidDesign, PidShape, design_pid};
use crate::ff::table::FeedforwardTable;
use crate::ff::{DEFAULT_SAMPLE_BUDGET, Feedforward, FfError, Method, Problem, design};
use crate::lti::sos::Section;
use crate::plants::Plant;
use crate::setting::{Message, SettingError, key, text};
use crate::sim::{ErrorMode, Metrics, SimOptions, Trace, metrics, simulate, simulate_metrics};
use crate::traj::PiecewisePolynomial;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The plant of the studies that have a default one (`compare`, `sweep`, `robust`).
pub const DEFAULT_PLANT: &str = "stage-case8";

/// The default sampling period \[s\] of every study (the dissertation's 400 µs).
pub const DEFAULT_TS: f64 = 400e-6;

/// The plant of a study: a library spec or plant file (`"stage-case8"`, `"gantry:lm=0.3"`,
/// `"model.toml"`), or a plant the caller built (the Python package's `Plant`, a transfer
/// function; not deserializable).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PlantSource {
    /// A spec ([`crate::plants::from_spec`]).
    Spec(String),
    /// A plant built by the caller.
    #[serde(skip)]
    Given(Box<Plant>),
}

impl PlantSource {
    /// The plant (an empty spec: `missing` says what is asked for).
    pub fn resolve(&self) -> Result<Plant, crate::Error> {
        match self {
            PlantSource::Spec(s) if s.trim().is_empty() => Err(FfError::InvalidArgument(
                "no plant given: a plant spec (e.g. stage-case8) or a plant file is required"
                    .into(),
            )
            .into()),
            PlantSource::Spec(s) => Ok(crate::plants::from_spec(s)?),
            PlantSource::Given(p) => Ok((**p).clone()),
        }
    }
}

impl From<&str> for PlantSource {
    fn from(s: &str) -> Self {
        PlantSource::Spec(s.to_string())
    }
}

/// The reference of a study: a spec (`"step:height=1.6e-3,duration=0.05"`, a `.toml` file),
/// or a reference the caller built with the spec the records show.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TrajSource {
    /// A spec ([`crate::traj::from_spec`]); the default step is raised to degree `2n - 1` for
    /// a plant of order `n > 8` ([`crate::traj::step_spec_for_order`]).
    Spec(String),
    /// A reference built by the caller, and the spec the records show for it.
    #[serde(skip)]
    Given {
        /// The spec shown.
        spec: String,
        /// The reference.
        reference: Box<PiecewisePolynomial>,
    },
}

impl Default for TrajSource {
    fn default() -> Self {
        TrajSource::Spec(crate::traj::DEFAULT_STEP_SPEC.to_string())
    }
}

/// Plant, reference and sampling period: the setting every study of the loop starts from.
///
/// The plant is optional here because the studies differ in their default (`compare`,
/// `sweep`, `robust` take `stage-case8`, the others need one): a flattened group is
/// deserialized with its own `Default`, so the study passes its default to
/// [`Setup::resolve`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct Setup {
    /// The plant (`None`: the study's default, where it has one).
    pub plant: Option<PlantSource>,
    /// The reference (default [`crate::traj::DEFAULT_STEP_SPEC`]).
    pub traj: TrajSource,
    /// The sampling period `T_u` \[s\].
    pub ts: f64,
}

impl Setup {
    /// A setup on `plant` with the default reference and sampling period.
    pub fn on(plant: impl Into<PlantSource>) -> Self {
        Setup {
            plant: Some(plant.into()),
            traj: TrajSource::default(),
            ts: DEFAULT_TS,
        }
    }

    /// The plant (`default_plant` where none is given) and the reference, resolved.
    pub fn resolve(&self, default_plant: Option<&str>) -> Result<Resolved, crate::Error> {
        let plant = match (&self.plant, default_plant) {
            (Some(p), _) => p.resolve()?,
            (None, Some(spec)) => crate::plants::from_spec(spec)?,
            (None, None) => PlantSource::Spec(String::new()).resolve()?,
        };
        let (traj, reference) = match &self.traj {
            TrajSource::Spec(s) => {
                let spec = crate::traj::step_spec_for_order(s, plant.order());
                let r = crate::traj::from_spec(&spec)?;
                (spec, r)
            }
            TrajSource::Given { spec, reference } => (spec.clone(), (**reference).clone()),
        };
        Ok(Resolved {
            plant,
            traj,
            reference,
            ts: self.ts,
        })
    }
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            plant: None,
            traj: TrajSource::default(),
            ts: DEFAULT_TS,
        }
    }
}

/// A [`Setup`] resolved: the plant and reference a [`Problem`] borrows.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The plant.
    pub plant: Plant,
    /// The reference's spec as the records show it.
    pub traj: String,
    /// The reference.
    pub reference: PiecewisePolynomial,
    /// The sampling period \[s\].
    pub ts: f64,
}

impl Resolved {
    /// The problem on this plant and reference with the preactuation `preactuation` (`None`:
    /// each method's default).
    pub fn problem(&self, preactuation: Option<f64>) -> Result<Problem<'_>, crate::Error> {
        Ok(Problem::new(
            &self.plant,
            &self.reference,
            self.ts,
            preactuation,
        )?)
    }
}

/// Where the feedback controller comes from.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ControllerSource {
    /// A controller file ([`crate::control::user`]).
    File(PathBuf),
    /// The contents of a controller file, and the name its messages use.
    #[serde(skip)]
    Toml {
        /// The TOML text.
        text: String,
        /// The name in messages.
        origin: String,
    },
}

/// The feedback of the 2-DOF loop: the user's controller, or the automatic PID of
/// [`design_pid`] at a phase margin.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct FeedbackSettings {
    /// The user's controller (`None`: the automatic PID).
    pub controller: Option<ControllerSource>,
    /// The phase margin the automatic PID is designed for \[deg\].
    pub phase_margin: f64,
}

impl Default for FeedbackSettings {
    fn default() -> Self {
        FeedbackSettings {
            controller: None,
            phase_margin: DEFAULT_PHASE_MARGIN_DEG,
        }
    }
}

impl FeedbackSettings {
    /// The controller on `plant` at `ts`.
    pub fn design(&self, plant: &Plant, ts: f64) -> Result<PidDesign, crate::Error> {
        Ok(match &self.controller {
            None => design_pid(plant, ts, self.phase_margin)?,
            Some(ControllerSource::File(path)) => crate::control::user::from_file(path, plant, ts)?,
            Some(ControllerSource::Toml { text, origin }) => {
                crate::control::user::from_toml_str(text, origin, plant, ts)?
            }
        })
    }
}

/// The window of a designed and simulated run: preactuation, end, and the sample budget.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct Window {
    /// Preactuation \[s\] (`None`: each method's default; PPTC's is long enough that the
    /// truncation stays below 1e-12 of the move).
    pub preactuation: Option<f64>,
    /// End of the simulated window \[s\] (`None`: the motion plus four durations, or the
    /// postactuation's settling time).
    pub until: Option<f64>,
    /// The most samples and intersample points a run may store; larger runs are refused
    /// before they allocate (a count in `[1, 1e15]`).
    pub max_samples: f64,
}

impl Default for Window {
    fn default() -> Self {
        Window {
            preactuation: None,
            until: None,
            max_samples: DEFAULT_SAMPLE_BUDGET as f64,
        }
    }
}

impl Window {
    /// The sample budget as a count.
    pub fn budget(&self) -> Result<usize, FfError> {
        if !(self.max_samples.is_finite() && self.max_samples >= 1.0 && self.max_samples <= 1e15) {
            return Err(SettingError::new(
                "max_samples",
                key("max_samples") + format!(" must lie in [1, 1e15], got {}", self.max_samples),
            )
            .into());
        }
        Ok(self.max_samples as usize)
    }

    /// The problem of `setup` with this window and `limits`.
    pub fn problem<'a>(
        &self,
        setup: &'a Resolved,
        limits: &Limits,
    ) -> Result<Problem<'a>, crate::Error> {
        let mut p = setup.problem(self.preactuation)?;
        if let Some(t) = self.until {
            set_until(&mut p, t)?;
        }
        p = p.with_sample_budget(self.budget()?);
        limits.apply(&mut p)?;
        Ok(p)
    }
}

/// `nmp design` / `nmp.design`: one feedforward designed for a plant and move.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct DesignRequest {
    /// Plant, reference, sampling period.
    #[serde(flatten)]
    pub setup: Setup,
    /// The method ([`Method::parse`]'s names).
    pub method: String,
    /// Preactuation, end, sample budget.
    #[serde(flatten)]
    pub window: Window,
    /// Frame length, bounds and objective.
    #[serde(flatten)]
    pub limits: Limits,
}

/// A designed feedforward with the setting it was designed in.
#[derive(Debug, Clone)]
pub struct Designed {
    /// The plant and reference.
    pub setup: Resolved,
    /// The design.
    pub ff: Feedforward,
}

impl DesignRequest {
    /// The method, checked.
    pub fn validate(&self) -> Result<Method, crate::Error> {
        Ok(Method::parse(&self.method)?)
    }

    /// The method, checked, of a feedforward that is designed; `None` where it is the table
    /// `table`, run as it is (`simulate --ff`, `export --ff`: [`table_run`]
    /// refuses a method beside it).
    pub fn method_unless_table(
        &self,
        table: Option<&std::path::Path>,
    ) -> Result<Option<Method>, crate::Error> {
        match table {
            Some(_) => Ok(None),
            None => self.validate().map(Some),
        }
    }

    /// The feedforward on `p`: the table `table` as it is, or `method` designed
    /// ([`DesignRequest::method_unless_table`]).
    pub fn feedforward(
        &self,
        method: Option<Method>,
        table: Option<&std::path::Path>,
        p: &Problem,
    ) -> Result<Feedforward, crate::Error> {
        match (table, method) {
            (Some(path), _) => table_run(path, self, p),
            (None, Some(m)) => Ok(design(m, p)?),
            (None, None) => Ok(design(self.validate()?, p)?),
        }
    }

    /// Designs the feedforward.
    pub fn run(&self) -> Result<Designed, crate::Error> {
        let setup = self.setup.resolve(None)?;
        let method = self.validate()?;
        let p = self.window.problem(&setup, &self.limits)?;
        let ff = design(method, &p)?;
        Ok(Designed { setup, ff })
    }
}

/// `nmp simulate` / `nmp.simulate`: one feedforward designed and run in the 2-DOF loop.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct SimulateRequest {
    /// The design.
    #[serde(flatten)]
    pub design: DesignRequest,
    /// The feedback controller.
    #[serde(flatten)]
    pub feedback_settings: FeedbackSettings,
    /// Close the loop (`false`: the feedforward alone).
    pub feedback: bool,
    /// Let the feedback act on `r - y` (the wrong 2-DOF error of Fig. 2.23) instead of
    /// `y_nominal - y`.
    pub wrong_error: bool,
    /// The plant actually driven (model mismatch; `None`: the design model).
    pub true_plant: Option<PlantSource>,
    /// Keep the trace at the samples and between them (`false`: metrics taken while stepping,
    /// without storing the run).
    pub keep_trace: bool,
    /// Points per sample of the intersample grid on which the largest error between the
    /// samples is measured (at least 1).
    pub substeps: usize,
    /// A feedforward table to run as it is instead of designing one (the CSV of `nmp design
    /// --out` or of `nmp learn --out`: `t,u,y_nominal`): `method` must then be empty, and the
    /// record's `method` is `table`, its `table` the file ([`table_run`]).
    pub ff: Option<std::path::PathBuf>,
}

impl Default for SimulateRequest {
    fn default() -> Self {
        SimulateRequest {
            design: DesignRequest::default(),
            feedback_settings: FeedbackSettings::default(),
            feedback: true,
            wrong_error: false,
            true_plant: None,
            keep_trace: false,
            substeps: crate::sim::DEFAULT_SUBSTEPS,
            ff: None,
        }
    }
}

/// The result of a [`SimulateRequest`]: the record and, where asked, the trace.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The record (the `simulate` contract).
    pub report: SimulateReport,
    /// The design.
    pub ff: Feedforward,
    /// The feedback controller (`None` open loop).
    pub feedback: Option<PidDesign>,
    /// The metrics of the run.
    pub metrics: Metrics,
    /// The trace (with [`SimulateRequest::keep_trace`]).
    pub trace: Option<Trace>,
    /// The plant and reference.
    pub setup: Resolved,
}

impl SimulateRequest {
    /// Designs and simulates.
    pub fn run(&self) -> Result<Simulated, crate::Error> {
        let d = &self.design;
        let setup = d.setup.resolve(None)?;
        let method = d.method_unless_table(self.ff.as_deref())?;
        let truth = self.true_plant.as_ref().map(|t| t.resolve()).transpose()?;
        if !(1..=1000).contains(&self.substeps) {
            return Err(SettingError::new(
                "substeps",
                key("substeps")
                    + format!(
                        " must be a whole number from 1 to 1000, got {}",
                        self.substeps
                    ),
            )
            .into());
        }
        let p = d.window.problem(&setup, &d.limits)?;
        let ff = d.feedforward(method, self.ff.as_deref(), &p)?;
        let fb = if self.feedback {
            Some(self.feedback_settings.design(&setup.plant, p.ts())?)
        } else {
            None
        };
        let opts = SimOptions {
            feedback: fb.as_ref(),
            error_mode: if self.wrong_error {
                ErrorMode::Reference
            } else {
                ErrorMode::Nominal
            },
            true_plant: truth.as_ref(),
            substeps: self.substeps,
            ..Default::default()
        };
        let (m, trace) = if self.keep_trace {
            let tr = simulate(&p, &ff, &opts)?;
            (metrics(&p, &tr), Some(tr))
        } else {
            (simulate_metrics(&p, &ff, &opts)?, None)
        };
        let report = SimulateReport {
            record: MethodRecord::new(&ff, &m),
            feedback: fb.as_ref().map(FeedbackRecord::summary),
            plant: setup.plant.name().to_string(),
            traj: setup.traj.clone(),
        };
        Ok(Simulated {
            report,
            ff,
            feedback: fb,
            metrics: m,
            trace,
            setup,
        })
    }
}

/// One designed method and the metrics of its run (each entry of `compare`'s `methods`, and
/// the body of the `simulate` record).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodRecord {
    /// The method's name.
    pub method: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// Samples per frame.
    pub frame_samples: usize,
    /// Preactuation \[s\].
    pub preactuation_time: f64,
    /// The largest error at the frames.
    pub max_error_frames: f64,
    /// The largest error at the samples.
    pub max_error_samples: f64,
    /// The largest error between the samples (the intersample grid).
    pub max_error_intersample: f64,
    /// The largest error after the preactuation.
    pub max_error_after_preactuation: f64,
    /// The peak input.
    pub max_abs_input: f64,
    /// The peak feedback input.
    pub max_abs_feedback: f64,
    /// The lifted system's condition number (CCF), where the method lifts.
    pub lifted_condition_number: Option<f64>,
    /// The same, balanced (the system solved).
    pub lifted_condition_number_balanced: Option<f64>,
    /// The largest error at the samples between frames.
    pub max_error_between_frames: f64,
    /// The largest error after the motion.
    pub max_error_after_motion: f64,
    /// The RMS error at the samples.
    pub rms_error_samples: f64,
    /// The undershoot.
    pub undershoot: f64,
    /// Always `true` (a design that exists).
    pub feasible: bool,
    /// mintime's minimal preactuation \[s\].
    pub minimal_preactuation_time: Option<f64>,
    /// Preview samples.
    pub preview_samples: usize,
    /// CPMI's shift, where used.
    pub shift: Option<f64>,
    /// The design's notes.
    pub notes: Vec<String>,
    /// The file of a table run as it is (`ff`; `method` is then `table`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub table: Option<String>,
}

impl MethodRecord {
    /// The record of `ff` and the metrics `m` of its run.
    pub fn new(ff: &Feedforward, m: &Metrics) -> Self {
        MethodRecord {
            method: ff.label().to_string(),
            table: ff.table_source().map(str::to_string),
            ts: ff.ts,
            frame_samples: ff.frame_samples,
            preactuation_time: ff.preactuation_time,
            max_error_frames: m.max_error_frames,
            max_error_samples: m.max_error_samples,
            max_error_intersample: m.max_error_intersample,
            max_error_after_preactuation: m.max_error_after_preactuation,
            max_abs_input: m.max_abs_input,
            max_abs_feedback: m.max_abs_feedback,
            lifted_condition_number: ff.lifted_condition_number,
            lifted_condition_number_balanced: ff.lifted_condition_number_balanced,
            max_error_between_frames: m.max_error_between_frames,
            max_error_after_motion: m.max_error_after_motion,
            rms_error_samples: m.rms_error_samples,
            undershoot: m.undershoot,
            feasible: true,
            minimal_preactuation_time: (ff.method == Method::Mintime)
                .then_some(ff.preactuation_time),
            preview_samples: ff.preview_samples,
            shift: ff.shift,
            notes: ff.notes.clone(),
        }
    }
}

/// The feedback controller's record: margins, crossovers, where it came from; the summary of
/// `simulate` carries the PID's shape, the comparison's the sections.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeedbackRecord {
    /// Phase margin \[deg\].
    pub phase_margin_deg: Option<f64>,
    /// Gain margin \[dB\].
    pub gain_margin_db: Option<f64>,
    /// Gain crossover \[Hz\].
    pub gain_crossover_hz: Option<f64>,
    /// Phase crossover \[Hz\] (in `simulate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_crossover_hz: Option<Option<f64>>,
    /// The phase margin asked of the automatic PID \[deg\].
    pub target_phase_margin_deg: Option<f64>,
    /// Whether the margins were met (in `simulate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margins_met: Option<bool>,
    /// `automatic` or the controller file.
    pub source: String,
    /// The margin that bounds the automatic PID's gain: `phase` or `gain` (absent for a
    /// user's controller): stage-case8's PID has PM 89.3° where 37° was asked, because its
    /// gain margin of 6 dB binds first.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub binding_margin: Option<&'static str>,
    /// The automatic PID's shape (in `simulate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<Option<PidShape>>,
    /// Warnings on the margins.
    pub notes: Vec<String>,
    /// The controller's sections (in `compare`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sections: Option<Vec<Section>>,
}

impl FeedbackRecord {
    fn common(fb: &PidDesign) -> Self {
        let hz = |w: Option<f64>| w.map(|w| w / std::f64::consts::TAU);
        FeedbackRecord {
            phase_margin_deg: fb.margins.phase_margin_deg,
            gain_margin_db: fb.margins.gain_margin_db,
            gain_crossover_hz: hz(fb.margins.gain_crossover_rad_s),
            phase_crossover_hz: None,
            target_phase_margin_deg: fb
                .target_phase_margin_deg
                .is_finite()
                .then_some(fb.target_phase_margin_deg),
            margins_met: None,
            source: fb.source.clone(),
            binding_margin: fb.binding_margin,
            shape: None,
            notes: fb.notes.clone(),
            sections: None,
        }
    }

    /// The record of `simulate`: with the phase crossover, whether the margins were met and
    /// the PID's shape.
    pub fn summary(fb: &PidDesign) -> Self {
        FeedbackRecord {
            phase_crossover_hz: Some(
                fb.margins
                    .phase_crossover_rad_s
                    .map(|w| w / std::f64::consts::TAU),
            ),
            margins_met: Some(fb.margins_met),
            shape: Some(fb.shape),
            ..Self::common(fb)
        }
    }

    /// The record of a comparison: with the sections.
    pub fn with_sections(fb: &PidDesign) -> Self {
        FeedbackRecord {
            sections: Some(fb.sections.clone()),
            ..Self::common(fb)
        }
    }
}

/// The record of `nmp simulate --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulateReport {
    /// The method and its run.
    #[serde(flatten)]
    pub record: MethodRecord,
    /// The feedback (absent open loop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback: Option<FeedbackRecord>,
    /// The plant's name.
    pub plant: String,
    /// The reference's spec.
    pub traj: String,
}

/// The methods of a `methods` list (`None`: `default`); refused when empty.
fn methods_or(list: &Option<Vec<String>>, default: &[Method]) -> Result<Vec<Method>, crate::Error> {
    match list {
        None => Ok(default.to_vec()),
        Some(l) => {
            let m = l
                .iter()
                .map(|s| Method::parse(s))
                .collect::<Result<Vec<_>, _>>()?;
            if m.is_empty() {
                return Err(FfError::InvalidArgument("methods is empty".into()).into());
            }
            Ok(m)
        }
    }
}

/// Refuses a sampling period that is not a positive number of seconds.
fn check_ts(ts: f64) -> Result<(), crate::Error> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(SettingError::new(
            "ts",
            key("ts") + format!(" must be a positive number of seconds, got {ts}"),
        )
        .into());
    }
    Ok(())
}

/// `nmp compare` / `nmp.compare`: every method (or `methods`) on one plant and move in the
/// loop with the feedback ([`crate::sim::compare::compare`], Table 2.2).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct CompareRequest {
    /// Plant (default `stage-case8`), reference, sampling period.
    #[serde(flatten)]
    pub setup: Setup,
    /// The methods (`None`: every method of the registry; those that do not apply are
    /// listed as skipped).
    pub methods: Option<Vec<String>>,
    /// The feedback controller.
    #[serde(flatten)]
    pub feedback_settings: FeedbackSettings,
    /// Preactuation budget of the finite-preactuation methods \[s\] (`None`: 2.4 τ).
    pub preactuation: Option<f64>,
    /// Frame length, bounds and objective.
    #[serde(flatten)]
    pub limits: Limits,
}

/// The result of a [`CompareRequest`].
#[derive(Debug, Clone)]
pub struct Compared {
    /// The record (the `compare` contract).
    pub report: CompareReport,
    /// The comparison.
    pub comparison: crate::sim::compare::Comparison,
    /// The feedback controller.
    pub feedback: PidDesign,
    /// The plant and reference.
    pub setup: Resolved,
    /// The limits the problem was set up with.
    pub limits: Limits,
}

impl Compared {
    /// The problem the comparison ran on.
    pub fn problem(&self) -> Result<Problem<'_>, crate::Error> {
        let mut p = self.setup.problem(None)?;
        self.limits.apply(&mut p)?;
        Ok(p)
    }
}

impl CompareRequest {
    /// Runs the comparison.
    pub fn run(&self) -> Result<Compared, crate::Error> {
        let setup = self.setup.resolve(Some(DEFAULT_PLANT))?;
        let methods = methods_or(&self.methods, &Method::ALL)?;
        let mut p = setup.problem(None)?;
        self.limits.apply(&mut p)?;
        let fb = self.feedback_settings.design(&setup.plant, p.ts())?;
        let comparison = crate::sim::compare::compare(&p, &methods, &fb, self.preactuation)?;
        let report = CompareReport {
            plant: setup.plant.name().to_string(),
            traj: setup.traj.clone(),
            ts: p.ts(),
            methods: comparison
                .rows
                .iter()
                .map(|r| MethodRecord::new(&r.ff, &r.metrics))
                .collect(),
            skipped: comparison.skipped.clone(),
            feedback: FeedbackRecord::with_sections(&fb),
            table_2_2_ordering: comparison.table_2_2_ordering(),
            table_3_1_ordering: comparison.table_3_1_ordering(&p),
            finite_preactuation_time: p.finite_preactuation_frames() as f64
                * setup.plant.order() as f64
                * p.ts(),
            tau: p.dominant_time_constant(),
        };
        Ok(Compared {
            report,
            comparison,
            feedback: fb,
            setup,
            limits: self.limits.clone(),
        })
    }
}

/// The record of `nmp compare --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// The plant's name.
    pub plant: String,
    /// The reference's spec.
    pub traj: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// The methods that ran, in the order asked.
    pub methods: Vec<MethodRecord>,
    /// The methods that do not apply, with why.
    pub skipped: Vec<crate::ff::Skipped>,
    /// The feedback controller, with its sections.
    pub feedback: FeedbackRecord,
    /// Table 2.2's ordering ZPETC < NPZI < ZMETC < FB only.
    pub table_2_2_ordering: crate::sim::compare::Ordering,
    /// Table 3.1's ordering FPPTC < truncated PPTC < TSA.
    pub table_3_1_ordering: crate::sim::compare::Ordering,
    /// The finite-preactuation methods' preactuation \[s\].
    pub finite_preactuation_time: f64,
    /// The dominant unstable zero's time constant \[s\].
    pub tau: Option<f64>,
}

/// `nmp advise` / `nmp.advise`: Chapter 9's guide for the preactuation the application allows
/// ([`crate::sim::advise::advise()`]).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct AdviseRequest {
    /// Plant, reference, sampling period.
    #[serde(flatten)]
    pub setup: Setup,
    /// The preactuation the application allows \[s\]: 0 none, `None` unlimited.
    pub preactuation_budget: Option<f64>,
    /// The user's controller (`None`: the automatic PID at the default phase margin).
    pub controller: Option<ControllerSource>,
    /// Frame length, bounds (`umax`, `emax` decide which candidates meet the limits) and
    /// objective.
    #[serde(flatten)]
    pub limits: Limits,
}

/// The result of an [`AdviseRequest`].
#[derive(Debug, Clone)]
pub struct Advised {
    /// The record (the `advise` contract).
    pub report: AdviseReport,
    /// The advice.
    pub advice: crate::sim::advise::Advice,
    /// The plant and reference.
    pub setup: Resolved,
}

impl AdviseRequest {
    /// Refuses a budget that is not a non-negative number of seconds.
    pub fn validate(&self) -> Result<(), crate::Error> {
        check_ts(self.setup.ts)?;
        if let Some(b) = self.preactuation_budget
            && !(b.is_finite() && b >= 0.0)
        {
            return Err(SettingError::new(
                "preactuation_budget",
                key("preactuation_budget")
                    + format!(" must be a non-negative number of seconds, got {b}"),
            )
            .into());
        }
        Ok(())
    }

    /// Runs the guide.
    pub fn run(&self) -> Result<Advised, crate::Error> {
        let setup = self.setup.resolve(None)?;
        self.validate()?;
        let mut base = setup.problem(None)?;
        self.limits.apply(&mut base)?;
        let fb = FeedbackSettings {
            controller: self.controller.clone(),
            phase_margin: DEFAULT_PHASE_MARGIN_DEG,
        }
        .design(&setup.plant, base.ts())?;
        let advice = crate::sim::advise::advise(
            &base,
            &fb,
            self.preactuation_budget,
            self.limits.umax,
            self.limits.emax,
        )?;
        let report = AdviseReport {
            plant: setup.plant.name().to_string(),
            traj: setup.traj.clone(),
            ts: base.ts(),
            tau: base.dominant_time_constant(),
            class: advice.class.to_string(),
            guide: advice.guide,
            recommendation: advice.recommendation,
            reason: advice.reason.clone(),
            smallest_error: advice.smallest_error,
            candidates: advice.candidates.clone(),
        };
        Ok(Advised {
            report,
            advice,
            setup,
        })
    }
}

/// The record of `nmp advise --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdviseReport {
    /// The plant's name.
    pub plant: String,
    /// The reference's spec.
    pub traj: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// The dominant unstable zero's time constant \[s\].
    pub tau: Option<f64>,
    /// The budget's class in Chapter 9's guide.
    pub class: String,
    /// The guide's method for that class.
    pub guide: Method,
    /// The recommended method (`None`: no candidate meets the limits).
    pub recommendation: Option<Method>,
    /// Why.
    pub reason: String,
    /// The candidate with the smallest predicted error within the limits.
    pub smallest_error: Option<Method>,
    /// Every candidate.
    pub candidates: Vec<crate::sim::advise::AdviceCandidate>,
}

/// The methods `nmp sweep` compares by default.
pub const SWEEP_METHODS: [Method; 4] = [
    Method::PptcTruncated,
    Method::CpmiTruncated,
    Method::Tsa,
    Method::Fpptc,
];

/// `nmp sweep` / `nmp.sweep`: the largest error against the preactuation time, and the
/// exponential fit of truncated PPTC's error (Section 3.4, Figs. 3.7, 9.1).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct SweepRequest {
    /// Plant (default `stage-case8`), reference, sampling period.
    #[serde(flatten)]
    pub setup: Setup,
    /// The methods (`None`: [`SWEEP_METHODS`]).
    pub methods: Option<Vec<String>>,
    /// The preactuation times `(FROM, TO, COUNT)`, in units of τ with `in_tau`, else seconds.
    pub preactuation: (f64, f64, usize),
    /// Read `FROM` and `TO` in units of τ, the dominant unstable zero's time constant.
    pub in_tau: bool,
    /// The user's controller (`None`: the automatic PID at the default phase margin).
    pub controller: Option<ControllerSource>,
}

impl Default for SweepRequest {
    fn default() -> Self {
        SweepRequest {
            setup: Setup::default(),
            methods: None,
            preactuation: (0.5, 8.0, 16),
            in_tau: true,
            controller: None,
        }
    }
}

/// The result of a [`SweepRequest`].
#[derive(Debug, Clone)]
pub struct Swept {
    /// The record (the `sweep` contract).
    pub report: SweepReport,
    /// The points.
    pub points: Vec<crate::sim::sweep::SweepPoint>,
    /// The methods, in order.
    pub methods: Vec<Method>,
    /// The preactuation times asked \[s\].
    pub times: Vec<f64>,
    /// The plant and reference.
    pub setup: Resolved,
}

impl SweepRequest {
    /// Runs the sweep; `progress` is called once per point.
    pub fn run(&self, progress: &(dyn Fn() + Sync)) -> Result<Swept, crate::Error> {
        let setup = self.setup.resolve(Some(DEFAULT_PLANT))?;
        let methods = methods_or(&self.methods, &SWEEP_METHODS)?;
        let base = setup.problem(None)?;
        let (from, to, count) = self.preactuation;
        let times = super::contract::sweep_times(&base, from, to, count, self.in_tau)?;
        let fb = FeedbackSettings {
            controller: self.controller.clone(),
            phase_margin: DEFAULT_PHASE_MARGIN_DEG,
        }
        .design(&setup.plant, base.ts())?;
        let points = crate::sim::sweep::sweep(&base, &methods, &times, &fb, progress)?;
        let report = SweepReport::new(&setup, &base, &methods, &points);
        Ok(Swept {
            report,
            points,
            methods,
            times,
            setup,
        })
    }
}

/// The record of `nmp sweep --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// The plant's name.
    pub plant: String,
    /// The reference's spec.
    pub traj: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// The dominant unstable zero's time constant \[s\].
    pub tau: Option<f64>,
    /// Per method, the swept points.
    pub methods: Vec<SweepMethodRecord>,
}

/// One method's points in a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepMethodRecord {
    /// The method.
    pub method: Method,
    /// The preactuation used \[s\].
    pub preactuation_time: Vec<f64>,
    /// The same in units of τ.
    pub preactuation_tau: Vec<Option<f64>>,
    /// The largest error (`null`: infeasible).
    pub max_error: Vec<f64>,
    /// The largest error after the preactuation.
    pub max_error_after_preactuation: Vec<f64>,
    /// Truncated PPTC's exponential fit (Section 3.4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<SweepFit>,
}

/// The fit `max_error ≈ exp(slope_per_tau · t_pa/τ + intercept)` of Section 3.4.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepFit {
    /// The slope per τ.
    pub slope_per_tau: f64,
    /// The intercept.
    pub intercept: f64,
    /// The points above the floor that entered the fit.
    pub points: usize,
    /// The model in words.
    pub model: String,
}

impl SweepReport {
    /// The record of `points` of `methods` on `base`.
    pub fn new(
        setup: &Resolved,
        base: &Problem,
        methods: &[Method],
        points: &[crate::sim::sweep::SweepPoint],
    ) -> Self {
        let tau = base.dominant_time_constant();
        let height = base.reference().final_value().abs();
        let tau_or = |t: f64| tau.map(|tau| t / tau);
        let methods = methods
            .iter()
            .map(|m| {
                let pts: Vec<&crate::sim::sweep::SweepPoint> =
                    points.iter().filter(|p| p.method == *m).collect();
                let fit = match (*m, tau) {
                    (Method::PptcTruncated, Some(tau)) => {
                        let data: Vec<(f64, f64)> = pts
                            .iter()
                            .map(|p| (p.preactuation_time / tau, p.max_error))
                            .collect();
                        crate::sim::sweep::exponential_fit(&data, 1e-12 * height).map(
                            |(slope_per_tau, intercept, points)| SweepFit {
                                slope_per_tau,
                                intercept,
                                points,
                                model: "max_error ≈ exp(slope_per_tau · t_pa/τ + intercept)".into(),
                            },
                        )
                    }
                    _ => None,
                };
                SweepMethodRecord {
                    method: *m,
                    preactuation_time: pts.iter().map(|p| p.preactuation_time).collect(),
                    preactuation_tau: pts.iter().map(|p| tau_or(p.preactuation_time)).collect(),
                    max_error: pts.iter().map(|p| p.max_error).collect(),
                    max_error_after_preactuation: pts
                        .iter()
                        .map(|p| p.max_error_after_preactuation)
                        .collect(),
                    fit,
                }
            })
            .collect();
        SweepReport {
            plant: setup.plant.name().to_string(),
            traj: setup.traj.clone(),
            ts: base.ts(),
            tau,
            methods,
        }
    }
}

/// `nmp robust` / `nmp.robust`: every method designed on the nominal plant and run on
/// perturbed plants with sensor quantization and noise, and/or the sensitivity sweep of one
/// parameter ([`crate::robust`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct RobustRequest {
    /// Plant (default `stage-case8`), reference, sampling period.
    #[serde(flatten)]
    pub setup: Setup,
    /// The methods (`None`: [`crate::robust::DEFAULT_METHODS`]).
    pub methods: Option<Vec<String>>,
    /// Preactuation budget of the finite-preactuation methods \[s\] (`None`: 2.4 τ).
    pub preactuation: Option<f64>,
    /// The feedback controller, designed on the nominal plant.
    #[serde(flatten)]
    pub feedback_settings: FeedbackSettings,
    /// Frame length, bounds and objective.
    #[serde(flatten)]
    pub limits: Limits,
    /// The uncertainties, e.g. `gain=5%,wn=3%,zeta=30%,delay=0:200e-6`
    /// ([`crate::plants::perturb::Perturbation::parse`]).
    pub perturb: Option<String>,
    /// How the relative deviations are drawn: `uniform` on `[-a, a]` or `normal` with `σ = a`
    /// (truncated at 3σ).
    pub distribution: String,
    /// Perturbed plants (at most 1 000 000).
    #[serde(deserialize_with = "sample_count")]
    pub samples: usize,
    /// Seed of the draws (sample `i` uses stream `i`).
    pub seed: u64,
    /// Encoder step of the sensor \[output unit\] (0: none).
    pub quantization: f64,
    /// RMS of the white measurement noise \[output unit\] (0: none).
    pub noise: f64,
    /// The time budget \[s\]: a study estimated from its first runs to take longer is refused.
    pub max_seconds: f64,
    /// A deterministic sensitivity sweep `PARAM:FROM:TO:N` ([`crate::robust::SweepGrid::parse`]).
    pub sweep: Option<String>,
}

impl Default for RobustRequest {
    fn default() -> Self {
        RobustRequest {
            setup: Setup::default(),
            methods: None,
            preactuation: None,
            feedback_settings: FeedbackSettings::default(),
            limits: Limits::default(),
            perturb: None,
            distribution: "uniform".into(),
            samples: 500,
            seed: 1,
            quantization: 0.0,
            noise: 0.0,
            max_seconds: crate::robust::DEFAULT_MAX_SECONDS,
            sweep: None,
        }
    }
}

/// A count of perturbed plants, refused below one with the study's own words (not serde's
/// "expected usize").
fn sample_count<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    let n = i64::deserialize(d)?;
    if n < 1 {
        return Err(serde::de::Error::custom(format!(
            "a robustness study needs at least one sample, got samples = {n}"
        )));
    }
    Ok(n as usize)
}

/// The refusal of a [`RobustRequest`] that asks for neither perturbed plants nor a sweep (a
/// front end may name its own flags instead).
pub const NO_ROBUST_STUDY: &str = "give perturb (e.g. wn=3%), sweep (PARAM:FROM:TO:N), or both";

/// The settings of a [`RobustRequest`], parsed and checked.
#[derive(Debug, Clone)]
pub struct RobustPlan {
    /// The settings of the runs.
    pub settings: crate::robust::RobustSettings,
    /// Whether perturbed plants are drawn.
    pub perturbed: bool,
    /// The sensitivity sweep.
    pub grid: Option<crate::robust::SweepGrid>,
}

/// Which part of a robustness study reports its progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobustPhase {
    /// The perturbed plants.
    Perturbed,
    /// The sensitivity sweep.
    Sweep,
}

/// The result of a [`RobustRequest`].
#[derive(Debug, Clone)]
pub struct Robusted {
    /// The record (the `robust` contract).
    pub report: RobustReport,
    /// The study on perturbed plants.
    pub study: Option<crate::robust::Robustness>,
    /// The sensitivity sweep.
    pub sensitivity: Option<crate::robust::Sensitivity>,
    /// The feedback controller.
    pub feedback: PidDesign,
    /// The plant and reference.
    pub setup: Resolved,
    /// The settings.
    pub plan: RobustPlan,
    /// The limits the problem was set up with.
    pub limits: Limits,
}

impl Robusted {
    /// The nominal problem.
    pub fn problem(&self) -> Result<Problem<'_>, crate::Error> {
        let mut p = self.setup.problem(None)?;
        self.limits.apply(&mut p)?;
        Ok(p)
    }
}

impl RobustRequest {
    /// Parses and checks the settings, before any plant is loaded: the sensor first, then
    /// that a study is asked for, then the perturbed plants' count and budget.
    pub fn validate(&self) -> Result<RobustPlan, crate::Error> {
        use crate::plants::perturb::{Distribution, Perturbation};
        use crate::robust::{RobustSettings, SweepGrid};
        let distribution = Distribution::parse(&self.distribution)?;
        let perturbation = self
            .perturb
            .as_deref()
            .map(Perturbation::parse)
            .transpose()?;
        let grid = self.sweep.as_deref().map(SweepGrid::parse).transpose()?;
        let settings = RobustSettings {
            perturbation: perturbation.unwrap_or_default(),
            distribution,
            samples: self.samples,
            seed: self.seed,
            quantization: self.quantization,
            noise_rms: self.noise,
            max_seconds: self.max_seconds,
        };
        settings.check_sensor()?;
        if perturbation.is_none() && grid.is_none() {
            return Err(FfError::InvalidArgument(NO_ROBUST_STUDY.into()).into());
        }
        if perturbation.is_some() {
            settings.check()?;
        }
        Ok(RobustPlan {
            settings,
            perturbed: perturbation.is_some(),
            grid,
        })
    }

    /// Runs the study; `progress(phase, runs)` gives the progress of each part.
    pub fn run<'a>(
        &self,
        progress: &dyn Fn(RobustPhase, usize) -> Box<dyn crate::robust::Progress + 'a>,
    ) -> Result<Robusted, crate::Error> {
        let plan = self.validate()?;
        let setup = self.setup.resolve(Some(DEFAULT_PLANT))?;
        let methods = methods_or(&self.methods, &crate::robust::DEFAULT_METHODS)?;
        let mut p = setup.problem(None)?;
        self.limits.apply(&mut p)?;
        let fb = self.feedback_settings.design(&setup.plant, p.ts())?;
        let study = if plan.perturbed {
            let bar = progress(RobustPhase::Perturbed, plan.settings.samples);
            Some(crate::robust::robust(
                &p,
                &methods,
                &fb,
                self.preactuation,
                &plan.settings,
                &*bar,
            )?)
        } else {
            None
        };
        let sensitivity = match &plan.grid {
            Some(grid) => {
                let bar = progress(RobustPhase::Sweep, grid.values.len());
                Some(crate::robust::sensitivity(
                    &p,
                    &methods,
                    &fb,
                    self.preactuation,
                    grid,
                    &plan.settings,
                    &*bar,
                )?)
            }
            None => None,
        };
        let s = &plan.settings;
        let report = RobustReport {
            plant: setup.plant.name().to_string(),
            traj: setup.traj.clone(),
            ts: p.ts(),
            samples: s.samples,
            seed: s.seed,
            perturb: PerturbRecord {
                spec: self.perturb.clone().unwrap_or_default(),
                gain: s.perturbation.gain,
                wn: s.perturbation.wn,
                zeta: s.perturbation.zeta,
                delay: [s.perturbation.delay_min, s.perturbation.delay_max],
                fit: s.perturbation.fit,
                distribution: s.distribution,
            },
            quantization: s.quantization,
            noise: s.noise_rms,
            methods: study.as_ref().map(|r| r.methods.clone()),
            skipped: study.as_ref().map(|r| r.skipped.clone()),
            unstable_samples: study.as_ref().map(|r| r.unstable_samples.clone()),
            fit_spread: study.as_ref().and_then(|r| r.fit_spread.clone()),
            sweep: sensitivity.clone(),
        };
        Ok(Robusted {
            report,
            study,
            sensitivity,
            feedback: fb,
            setup,
            plan,
            limits: self.limits.clone(),
        })
    }
}

/// The record of `nmp robust --json` (a contract: `methods[]` with `method`, `median`, `p90`,
/// `p99`, `max`, `unstable_fraction`, `rms_feedback`; `samples`, `seed`, `perturb`).
#[derive(Debug, Clone, Serialize)]
pub struct RobustReport {
    /// The plant's name.
    pub plant: String,
    /// The reference's spec.
    pub traj: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// Perturbed plants.
    pub samples: usize,
    /// The seed.
    pub seed: u64,
    /// The uncertainties.
    pub perturb: PerturbRecord,
    /// The encoder step.
    pub quantization: f64,
    /// The noise RMS.
    pub noise: f64,
    /// Per method, the distribution of the largest error (with `perturb`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<crate::robust::MethodRobustness>>,
    /// The methods that do not apply (with `perturb`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped: Option<Vec<crate::ff::Skipped>>,
    /// The samples whose loop is unstable (with `perturb`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unstable_samples: Option<Vec<usize>>,
    /// The spreads drawn from the plant's measured uncertainty, and the draws against it
    /// (`perturb = fit`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_spread: Option<crate::plants::perturb::FitSpread>,
    /// The sensitivity sweep (with `sweep`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<crate::robust::Sensitivity>,
}

/// The uncertainties of a robustness record.
#[derive(Debug, Clone, Serialize)]
pub struct PerturbRecord {
    /// The spec as given.
    pub spec: String,
    /// Relative gain uncertainty.
    pub gain: f64,
    /// Relative natural-frequency uncertainty.
    pub wn: f64,
    /// Relative damping uncertainty.
    pub zeta: f64,
    /// The extra delay's range \[s\].
    pub delay: [f64; 2],
    /// Whether the spreads come from the plant's measured uncertainty (`fit`).
    pub fit: bool,
    /// How the deviations are drawn.
    pub distribution: crate::plants::perturb::Distribution,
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
    let bad = |k: &'static str, m: Message| -> crate::Error { SettingError::new(k, m).into() };
    if !design.method.trim().is_empty() {
        return Err(bad(
            "method",
            key("ff")
                + format!(" runs the table '{}' as it is: ", path.display())
                + key("method")
                + " designs a feedforward instead; give one of them",
        ));
    }
    let mut unhonoured: Vec<&'static str> = Vec::new();
    if design.window.preactuation.is_some() {
        unhonoured.push("preactuation");
    }
    let (l, d) = (&design.limits, Limits::default());
    for (given, name) in [
        (l.frame_samples.is_some(), "frame_samples"),
        (l.redundancy != d.redundancy, "redundancy"),
        (l.mode != d.mode, "mode"),
        (l.umax.is_some(), "umax"),
        (l.umin.is_some(), "umin"),
        (l.ymax.is_some(), "ymax"),
        (l.ymin.is_some(), "ymin"),
        (l.emax.is_some(), "emax"),
        (l.emin.is_some(), "emin"),
        (l.objective != d.objective, "objective"),
    ] {
        if given {
            unhonoured.push(name);
        }
    }
    if let Some(&first) = unhonoured.first() {
        let mut names = key(first);
        for &k in &unhonoured[1..] {
            names = names + ", " + key(k);
        }
        return Err(bad(
            first,
            key("ff")
                + format!(" runs the table '{}' as it is, which ", path.display())
                + names
                + format!(
                    " would shape only in a design: drop {}",
                    if unhonoured.len() == 1 { "it" } else { "them" }
                ),
        ));
    }
    let table = FeedforwardTable::from_path(path, p.ts())?;
    let end = *table.y_nominal.last().unwrap_or(&0.0);
    let want = p.reference().final_value();
    let scale = p.move_height().max(end.abs());
    if (end - want).abs() > 1e-2 * scale {
        return Err(bad(
            "traj",
            text(format!(
                "the table '{}' ends at y_nominal = {end:e}, the reference at {want:e}: the table was made for another move (give the ",
                path.display()
            )) + key("traj")
                + " it was designed for)",
        ));
    }
    Ok(table
        .feedforward(crate::ff::Method::Pptc)?
        .as_table(path.display().to_string()))
}

#[cfg(test)]
mod tests;
