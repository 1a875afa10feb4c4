//! The JSON contracts of the studies: the records `nmp … --json` prints and the Python package
//! returns, built in one place from the library's results so that both front ends give the
//! same keys and the same figures.
//!
//! - [`simulate_record`]: one designed and simulated method (`nmp simulate`, each row of `nmp
//!   compare`);
//! - [`compare_record`], [`advise_record`], [`sweep_record`]: `nmp compare`, `nmp advise`, `nmp
//!   sweep`;
//!
//! The computations of `nmp mrff`, `nmp wave` and `nmp pneumatic` with their records are in
//! their own modules ([`super::mrff`], [`super::wave`], [`super::pneumatic`]).
//!
//! Every record is a [`serde_json::Value`]; its keys are the contract both front ends keep.

use super::{Advice, Comparison, SweepPoint, exponential_fit};
use crate::control::PidDesign;
use crate::ff::{Feedforward, FfError, Method, Problem};
use crate::plants::Plant;
use crate::sim::Metrics;
use serde_json::{Value, json};

/// The record of one designed method and the metrics of its run, with the feedback's summary
/// where `fb` is given (the keys of the `simulate` contract; `nmp compare` lists these records
/// without the feedback).
pub fn simulate_record(ff: &Feedforward, m: &Metrics, fb: Option<&PidDesign>) -> Value {
    let mut v = json!({
        "method": ff.method.name(),
        "ts": ff.ts,
        "frame_samples": ff.frame_samples,
        "preactuation_time": ff.preactuation_time,
        "max_error_frames": m.max_error_frames,
        "max_error_samples": m.max_error_samples,
        "max_error_intersample": m.max_error_intersample,
        "max_error_after_preactuation": m.max_error_after_preactuation,
        "max_abs_input": m.max_abs_input,
        "max_abs_feedback": m.max_abs_feedback,
        "lifted_condition_number": ff.lifted_condition_number,
        "lifted_condition_number_balanced": ff.lifted_condition_number_balanced,
        "max_error_between_frames": m.max_error_between_frames,
        "max_error_after_motion": m.max_error_after_motion,
        "rms_error_samples": m.rms_error_samples,
        "undershoot": m.undershoot,
        "feasible": true,
        "minimal_preactuation_time": if ff.method == Method::Mintime { Some(ff.preactuation_time) } else { None },
        "preview_samples": ff.preview_samples,
        "shift": ff.shift,
        "notes": ff.notes,
    });
    if let Some(fb) = fb {
        v["feedback"] = json!({
            "phase_margin_deg": fb.margins.phase_margin_deg,
            "gain_margin_db": fb.margins.gain_margin_db,
            "gain_crossover_hz": fb.margins.gain_crossover_rad_s.map(|w| w / std::f64::consts::TAU),
            "phase_crossover_hz": fb.margins.phase_crossover_rad_s.map(|w| w / std::f64::consts::TAU),
            "target_phase_margin_deg": fb.target_phase_margin_deg.is_finite().then_some(fb.target_phase_margin_deg),
            "margins_met": fb.margins_met,
            "source": fb.source,
            "shape": fb.shape,
            "notes": fb.notes,
        });
    }
    v
}

/// The feedback's summary in a comparison: margins, crossover, where it came from, its
/// sections.
pub fn feedback_record(fb: &PidDesign) -> Value {
    json!({
        "phase_margin_deg": fb.margins.phase_margin_deg,
        "gain_margin_db": fb.margins.gain_margin_db,
        "gain_crossover_hz": fb.margins.gain_crossover_rad_s.map(|w| w / std::f64::consts::TAU),
        "target_phase_margin_deg": fb.target_phase_margin_deg.is_finite().then_some(fb.target_phase_margin_deg),
        "source": fb.source,
        "notes": fb.notes,
        "sections": fb.sections,
    })
}

/// The record of a comparison ([`super::compare`]) of `p` (plant `plant`, reference spec
/// `traj`) in the loop with `fb`.
pub fn compare_record(
    plant: &Plant,
    traj: &str,
    p: &Problem,
    comparison: &Comparison,
    fb: &PidDesign,
) -> Value {
    json!({
        "plant": plant.name(),
        "traj": traj,
        "ts": p.ts,
        "methods": comparison.rows.iter().map(|row| simulate_record(&row.ff, &row.metrics, None)).collect::<Vec<_>>(),
        "skipped": comparison.skipped,
        "feedback": feedback_record(fb),
        "table_2_2_ordering": comparison.table_2_2_ordering(),
        "table_3_1_ordering": comparison.table_3_1_ordering(p),
        "finite_preactuation_time": p.finite_preactuation_frames() as f64 * plant.order() as f64 * p.ts,
        "tau": p.dominant_time_constant(),
    })
}

/// The record of an advice ([`super::advise()`]) on `base` (plant `plant`, reference spec
/// `traj`).
pub fn advise_record(plant: &Plant, traj: &str, base: &Problem, advice: &Advice) -> Value {
    json!({
        "plant": plant.name(), "traj": traj, "ts": base.ts, "tau": base.dominant_time_constant(),
        "class": advice.class, "guide": advice.guide.name(),
        "recommendation": advice.recommendation.map(|m| m.name()), "reason": advice.reason,
        "smallest_error": advice.smallest_error.map(|m| m.name()),
        "candidates": advice.candidates.iter().map(|c| json!({
            "method": c.method.name(), "max_error": c.max_error, "peak_input": c.peak_input,
            "preactuation_time": c.preactuation_time, "meets_limits": c.meets_limits, "refused": c.refused,
        })).collect::<Vec<_>>(),
    })
}

/// The preactuation times of a sweep: `count` points evenly from `from` to `to`, in seconds or
/// (`in_tau`) in units of the dominant unstable zero's time constant of `base`. Refuses
/// `from <= 0`, `to < from`, `count = 0`, and `in_tau` on a plant without unstable zeros.
pub fn sweep_times(
    base: &Problem,
    from: f64,
    to: f64,
    count: usize,
    in_tau: bool,
) -> Result<Vec<f64>, FfError> {
    if !(from.is_finite() && to.is_finite() && from > 0.0 && to >= from && count >= 1) {
        return Err(FfError::InvalidArgument(format!(
            "--preactuation needs 0 < FROM ≤ TO and COUNT ≥ 1, got {from}:{to}:{count}"
        )));
    }
    let unit = if in_tau {
        base.dominant_time_constant().ok_or_else(|| {
            FfError::InvalidArgument(format!(
                "{} has no unstable zero, so no τ: give the preactuation in seconds with --in-tau false",
                base.plant.name()
            ))
        })?
    } else {
        1.0
    };
    Ok((0..count)
        .map(|i| {
            let x = if count == 1 {
                from
            } else {
                from + (to - from) * i as f64 / (count - 1) as f64
            };
            x * unit
        })
        .collect())
}

/// The record of a sweep ([`super::sweep()`]) of `methods` on `base` (plant `plant`, reference
/// spec `traj`): per method the preactuation times used (also in τ), the largest errors, and
/// for truncated PPTC the exponential fit of Section 3.4.
pub fn sweep_record(
    plant: &Plant,
    traj: &str,
    base: &Problem,
    methods: &[Method],
    points: &[SweepPoint],
) -> Value {
    let tau = base.dominant_time_constant();
    let height = base.reference.final_value().abs();
    let tau_or = |t: f64| tau.map(|tau| t / tau);
    let mut per_method = Vec::new();
    for m in methods {
        let pts: Vec<&SweepPoint> = points.iter().filter(|p| p.method == *m).collect();
        let mut entry = json!({
            "method": m.name(),
            "preactuation_time": pts.iter().map(|p| p.preactuation_time).collect::<Vec<_>>(),
            "preactuation_tau": pts.iter().map(|p| tau_or(p.preactuation_time)).collect::<Vec<_>>(),
            "max_error": pts.iter().map(|p| p.max_error).collect::<Vec<_>>(),
            "max_error_after_preactuation": pts.iter().map(|p| p.max_error_after_preactuation).collect::<Vec<_>>(),
        });
        if let (Method::PptcTruncated, Some(tau)) = (*m, tau) {
            let data: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.preactuation_time / tau, p.max_error))
                .collect();
            if let Some((slope, intercept, used)) = exponential_fit(&data, 1e-12 * height) {
                entry["fit"] = json!({"slope_per_tau": slope, "intercept": intercept, "points": used,
                    "model": "max_error ≈ exp(slope_per_tau · t_pa/τ + intercept)"});
            }
        }
        per_method.push(entry);
    }
    json!({
        "plant": plant.name(), "traj": traj, "ts": base.ts, "tau": tau, "methods": per_method
    })
}

/// Frame length of the multirate methods, bounds and objective of the constrained methods (the
/// CLI's `--frame-samples`, `--redundancy`, `--mode`, `--umax` … `--objective`; flattened into
/// the requests of [`super::request`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Limits {
    /// Samples per frame `N >= n` of the multirate methods (default: the design's choice).
    pub frame_samples: Option<usize>,
    /// FPPTC's redundancy `n_r` (3.10).
    pub redundancy: usize,
    /// The mode the modal schemes make exact: 0 the slowest.
    pub mode: usize,
    /// Upper input bound.
    pub umax: Option<f64>,
    /// Lower input bound (default: `-umax`).
    pub umin: Option<f64>,
    /// Upper output bound.
    pub ymax: Option<f64>,
    /// Lower output bound.
    pub ymin: Option<f64>,
    /// Largest `|error|` (sets `emin = -emax` unless `emin` is given).
    pub emax: Option<f64>,
    /// Lower error bound.
    pub emin: Option<f64>,
    /// Objective of the regeneration: `e1`, `e2`, `einf`, `du`.
    pub objective: String,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            frame_samples: None,
            redundancy: crate::ff::fpptc::DEFAULT_REDUNDANCY,
            mode: 0,
            umax: None,
            umin: None,
            ymax: None,
            ymin: None,
            emax: None,
            emin: None,
            objective: "einf".into(),
        }
    }
}

impl Limits {
    /// Applies the frame length, bounds and objective to `p`; refuses inconsistent bounds and
    /// unknown objectives.
    pub fn apply(&self, p: &mut Problem) -> Result<(), FfError> {
        p.frame_samples = self.frame_samples;
        p.settings = crate::ff::MethodSettings {
            fpptc_redundancy: self.redundancy,
            modal_mode: self.mode,
        };
        p.constraints = crate::ff::optimal::Constraints {
            umax: self.umax,
            umin: self.umin.or(self.umax.map(|u| -u)),
            ymax: self.ymax,
            ymin: self.ymin,
            emax: self.emax,
            emin: self.emin.or(self.emax.map(|e| -e)),
        };
        p.constraints.validate()?;
        p.objective = crate::ff::optimal::Objective::parse(&self.objective)?;
        Ok(())
    }
}

/// Ends the simulated window of `p` at `until` \[s\], which must lie after the motion.
pub fn set_until(p: &mut Problem, until: f64) -> Result<(), FfError> {
    if !(until.is_finite() && until > p.reference.end()) {
        return Err(FfError::InvalidArgument(format!(
            "--until must be after the end of the motion ({} s), got {until}",
            p.reference.end()
        )));
    }
    p.t_stop = until;
    Ok(())
}

/// The record of `nmp robust --json` (a contract: `methods[]` with `method`, `median`, `p90`,
/// `p99`, `max`, `unstable_fraction`, `rms_feedback`; `samples`, `seed`, `perturb`), from the
/// study and the sweep that ran.
pub fn robust_record(
    plant: &Plant,
    traj: &str,
    ts: f64,
    spec: &str,
    settings: &super::robust::RobustSettings,
    study: Option<&super::robust::Robustness>,
    sweep: Option<&super::robust::Sensitivity>,
) -> Value {
    let mut v = json!({
        "plant": plant.name(),
        "traj": traj,
        "ts": ts,
        "samples": settings.samples,
        "seed": settings.seed,
        "perturb": {
            "spec": spec,
            "gain": settings.perturbation.gain,
            "wn": settings.perturbation.wn,
            "zeta": settings.perturbation.zeta,
            "delay": [settings.perturbation.delay_min, settings.perturbation.delay_max],
            "distribution": settings.distribution,
        },
        "quantization": settings.quantization,
        "noise": settings.noise_rms,
    });
    if let Some(s) = study {
        v["methods"] = json!(s.methods);
        v["skipped"] = json!(s.skipped);
        v["unstable_samples"] = json!(s.unstable_samples);
    }
    if let Some(s) = sweep {
        v["sweep"] = json!(s);
    }
    v
}
