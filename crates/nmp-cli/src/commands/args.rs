//! The argument groups the commands share, declared once and `#[command(flatten)]`ed: each
//! group maps to its part of a study's request ([`nmp::study::request`]), so a command's
//! mapping from its flags to its request is one function.
//!
//! - [`PlantArgs`] (required `--plant`) or [`PlantOrDefault`] (`--plant`, default
//!   `stage-case8`), with [`TrajArgs`] (`--traj`, `--ts`): the [`Setup`];
//! - [`LoopArgs`] (`--controller`, `--phase-margin`): the [`FeedbackSettings`];
//! - [`WindowArgs`] (`--preactuation`, `--until`, `--max-samples`): the [`Window`];
//! - [`LimitArgs`] (`--frame-samples` … `--objective`): the [`Limits`].

use clap::Args;
use nmp::control::DEFAULT_PHASE_MARGIN_DEG;
use nmp::ff::{Setting, method_names};
use nmp::study::contract::Limits;
use nmp::study::request::{
    ControllerSource, DEFAULT_TS, FeedbackSettings, PlantSource, Setup, TrajSource, Window,
};
use std::path::PathBuf;

/// The default reference spec.
pub const DEFAULT_TRAJ: &str = nmp::traj::DEFAULT_STEP_SPEC;

/// `--plant`, required.
#[derive(Args, Debug, Clone)]
pub struct PlantArgs {
    /// Plant spec (name[:key=value,…] or a .toml file).
    #[arg(long)]
    pub plant: String,
}

/// `--plant`, `stage-case8` by default.
#[derive(Args, Debug, Clone)]
pub struct PlantOrDefault {
    /// Plant spec.
    #[arg(long, default_value = "stage-case8")]
    pub plant: String,
}

/// `--traj` and `--ts`.
#[derive(Args, Debug, Clone)]
pub struct TrajArgs {
    /// Reference: step[:height=…,duration=…,degree=…,start=…] or a .toml file. The default step
    /// is raised to degree 2n-1 for a plant of order n > 8 (n-1 continuous derivatives, (2.28)).
    #[arg(long, default_value = DEFAULT_TRAJ)]
    pub traj: String,
    /// Sampling period T_u \[s\].
    #[arg(long, default_value_t = DEFAULT_TS, allow_hyphen_values = true)]
    pub ts: f64,
}

impl TrajArgs {
    /// The setup on `plant`.
    pub fn setup(&self, plant: &str) -> Setup {
        Setup {
            plant: Some(PlantSource::Spec(plant.to_string())),
            traj: TrajSource::Spec(self.traj.clone()),
            ts: self.ts,
        }
    }
}

/// `--controller FILE`: the feedback controller of the commands that close the loop.
pub const CONTROLLER_HELP: &str = "Your feedback controller instead of the automatic PID: a TOML file with [pid] (kp, ki, kd, tau_d, prewarp_hz) and optional [[lowpass]] (hz, zeta) and [[notch]] (hz, depth_db, width), or [tf] / [zpk] with domain = \"continuous\" | \"discrete\" (see nmp::control::user)";

/// `--controller` and `--phase-margin`.
#[derive(Args, Debug, Clone)]
pub struct LoopArgs {
    /// Phase margin the PID feedback is designed for \[deg\].
    #[arg(long, default_value_t = DEFAULT_PHASE_MARGIN_DEG, allow_hyphen_values = true)]
    pub phase_margin: f64,
    #[arg(long, help = CONTROLLER_HELP)]
    pub controller: Option<PathBuf>,
}

impl LoopArgs {
    /// The feedback settings.
    pub fn settings(&self) -> FeedbackSettings {
        FeedbackSettings {
            controller: self.controller.clone().map(ControllerSource::File),
            phase_margin: self.phase_margin,
        }
    }
}

/// `--preactuation`, `--until` and `--max-samples`.
#[derive(Args, Debug, Clone)]
pub struct WindowArgs {
    /// Preactuation \[s\] (PPTC default: long enough that truncation stays below 1e-12 of the move).
    #[arg(long, allow_hyphen_values = true)]
    pub preactuation: Option<f64>,
    /// End of the simulated window \[s\] (default: the motion plus four durations, or the
    /// postactuation's settling time).
    #[arg(long, allow_hyphen_values = true)]
    pub until: Option<f64>,
    /// The most samples and intersample points a run may store (tables and traces); larger
    /// runs are refused before they allocate.
    #[arg(long, default_value_t = nmp::ff::DEFAULT_SAMPLE_BUDGET as f64, allow_hyphen_values = true)]
    pub max_samples: f64,
}

impl WindowArgs {
    /// The window.
    pub fn window(&self) -> Window {
        Window {
            preactuation: self.preactuation,
            until: self.until,
            max_samples: self.max_samples,
        }
    }
}

/// Frame length of the multirate methods; bounds and objective of the constrained methods
/// (mintime, optmrff).
#[derive(Args, Debug, Clone, Default)]
pub struct LimitArgs {
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole::<usize>, help = frame_samples_help())]
    pub frame_samples: Option<usize>,
    #[arg(long, default_value_t = nmp::ff::fpptc::DEFAULT_REDUNDANCY, allow_hyphen_values = true, value_parser = super::whole::<usize>, help = redundancy_help())]
    pub redundancy: usize,
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = super::whole::<usize>, help = mode_help())]
    pub mode: usize,
    #[arg(long, allow_hyphen_values = true, help = umax_help())]
    pub umax: Option<f64>,
    /// Lower input bound (default: -umax).
    #[arg(long, allow_hyphen_values = true)]
    pub umin: Option<f64>,
    /// Upper output bound.
    #[arg(long, allow_hyphen_values = true)]
    pub ymax: Option<f64>,
    /// Lower output bound (stroke; e.g. the allowed undershoot).
    #[arg(long, allow_hyphen_values = true)]
    pub ymin: Option<f64>,
    /// Largest |error| allowed (sets emin = -emax unless --emin is given).
    #[arg(long, allow_hyphen_values = true)]
    pub emax: Option<f64>,
    /// Lower error bound.
    #[arg(long, allow_hyphen_values = true)]
    pub emin: Option<f64>,
    /// Objective of the regeneration: e1, e2, einf, du.
    #[arg(long, default_value = "einf")]
    pub objective: String,
}

/// The help of `--frame-samples`, naming the multirate methods of the registry.
fn frame_samples_help() -> String {
    format!(
        "Samples per frame N >= n of the multirate methods ({}; default: n where that lift meets the frames, else the smallest well-conditioned N, reported as frame_samples)",
        method_names(|i| i.multirate)
    )
}

/// The help of `--redundancy`, naming the methods that read it.
fn redundancy_help() -> String {
    format!(
        "FPPTC's redundancy n_r (3.10): the regenerating polynomial's degree above 2n - 1 (read by {})",
        method_names(|i| i.settings.contains(&Setting::FpptcRedundancy))
    )
}

/// The help of `--mode`, naming the methods that read it.
fn mode_help() -> String {
    format!(
        "The mode the modal schemes ({}) make exact: 0 the slowest",
        method_names(|i| i.settings.contains(&Setting::ModalMode))
    )
}

/// The help of `--umax`, naming the constrained methods.
fn umax_help() -> String {
    format!("Upper input bound ({})", method_names(|i| i.constrained))
}

/// A list of methods as the comma-separated value of `--methods`.
pub fn methods_flag(methods: &[nmp::ff::Method]) -> String {
    methods
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join(",")
}

impl LimitArgs {
    /// The limits.
    pub fn limits(&self) -> Limits {
        Limits {
            frame_samples: self.frame_samples,
            redundancy: self.redundancy,
            mode: self.mode,
            umax: self.umax,
            umin: self.umin,
            ymax: self.ymax,
            ymin: self.ymin,
            emax: self.emax,
            emin: self.emin,
            objective: self.objective.clone(),
        }
    }
}
