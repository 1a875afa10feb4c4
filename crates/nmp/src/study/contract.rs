//! What is left of the hand-built records: [`MrffStudy`], [`WaveStudy`], [`PneumaticStudy`]
//! (the computations of `nmp mrff`, `nmp wave` and `nmp pneumatic` with their records, as
//! [`serde_json::Value`]s), the problem settings [`Limits`] and [`set_until`], and
//! [`sweep_times`]. The studies of the loop (simulate, design, compare, advise, sweep, robust)
//! are typed requests and records in [`super::request`].

use crate::delay::DelayError;
use crate::delay::pneumatic::{
    Configuration, PrintedLoop, ScanRun, ScanSpec, StageParams, TABLE_7_1, TABLE_7_2, TABLE_7_3,
    ValveStep, configurations, scan, valve_step,
};
use crate::delay::smith::{
    DisturbanceOffset, LoopFigures, Predictor, PressurePlant, design_pressure, disturbance_offset,
};
use crate::delay::wave::{
    LoopOptions, PeakRemoval, PressureLoop, ShapingError, WaveMode, WaveModel, WaveParams,
};
use crate::ff::modal::{ModalForm, lift_mode};
use crate::ff::{FfError, LiftedPlant, Method, Problem, design};
use crate::sim::{SimOptions, metrics, simulate};
use serde_json::{Value, json};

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

/// `nmp mrff`: the realizations of the multirate feedforward on `p` (the CCF lift, which may be
/// numerically singular, and the modal lift of the slowest mode) and Table 6.1's comparison
/// without feedback.
#[derive(Debug)]
pub struct MrffStudy {
    /// The record (`realizations`, `table_6_1`, `modes`).
    pub record: Value,
}

impl MrffStudy {
    /// Runs the study on `p`.
    pub fn run(p: &Problem) -> Result<Self, crate::Error> {
        let plant = p.plant;
        // the CCF lift may be numerically singular for high orders: reported, not fatal
        let lifted = LiftedPlant::new(plant.tf(), p.ts);
        let mf = ModalForm::new(p)?;
        let lift = lift_mode(&mf.modes[0], p.ts);
        let ccf_entry = match &lifted {
            Ok(l) => {
                json!({"name": "ccf", "frame_samples": l.frame_samples(), "condition_number": l.condition_number(),
                "condition_number_balanced": l.condition_number_balanced()})
            }
            Err(e) => {
                json!({"name": "ccf", "frame_samples": plant.order(), "condition_number": null,
                "singular": true, "reason": e.to_string()})
            }
        };
        let realizations = json!([
            ccf_entry,
            {"name": "modal", "frame_samples": mf.modes[0].order, "condition_number": lift.condition,
             "transform_route": mf.route, "transform_residual": mf.residual},
        ]);
        let mut table = Vec::new();
        for m in [Method::Mrff2ndApprox, Method::MrffCcf, Method::MrffModal] {
            let ff = match design(m, p) {
                Ok(ff) => ff,
                Err(e) if e.is_not_applicable() => {
                    table.push(json!({"method": m.name(), "refused": e.to_string()}));
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            let tr = simulate(p, &ff, &SimOptions::default())?;
            let x = metrics(p, &tr);
            // the error every n T_u (the CCF frames) and every 2 T_u, sample-wise
            let at = |every: i64| tr.max_error_every(every);
            table.push(json!({
                "method": m.name(), "frame_samples": ff.frame_samples,
                "max_error_samples": x.max_error_samples, "max_error_every_n_samples": at(plant.order() as i64),
                "max_error_every_2_samples": at(2), "max_error_intersample": x.max_error_intersample,
            }));
        }
        Ok(MrffStudy {
            record: json!({
                "plant": plant.name(), "ts": p.ts, "realizations": realizations, "table_6_1": table,
                "modes": mf.modes,
            }),
        })
    }
}

/// The inputs of `nmp wave` (its defaults are the CLI's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveRequest {
    /// Chamber length L \[m\].
    pub length: f64,
    /// Position x of the sensor \[m\].
    pub position: f64,
    /// Reflection coefficient k1.
    pub k1: f64,
    /// Reflection coefficient k2.
    pub k2: f64,
    /// Speed of sound c0 \[m/s\].
    pub c0: f64,
    /// How many modes to list.
    pub modes: usize,
    /// Frequency-response points over 1-500 Hz in the record (0: none).
    pub points: usize,
    /// The PI crossover of the pressure loop \[Hz\] (default: the library's).
    pub crossover: Option<f64>,
    /// Whether the record carries the step responses and the error spectrum.
    pub traces: bool,
}

impl Default for WaveRequest {
    fn default() -> Self {
        WaveRequest {
            length: 2.2,
            position: 0.0,
            k1: 0.92,
            k2: 0.92,
            c0: 343.4,
            modes: 3,
            points: 0,
            crossover: None,
            traces: false,
        }
    }
}

/// `nmp wave`: the damped wave model of a chamber, its wave cancellation filter and the
/// pressure loop with and without it (Chapter 8).
#[derive(Debug, Clone)]
pub struct WaveStudy {
    /// The inputs.
    pub request: WaveRequest,
    /// The model's parameters.
    pub params: WaveParams,
    /// The model.
    pub model: WaveModel,
    /// Its first modes.
    pub modes: Vec<WaveMode>,
    /// The filter's shaping error against `e^{-s x/c0}/s` over 1-500 Hz.
    pub shaping: ShapingError,
    /// The pressure loop.
    pub pressure_loop: PressureLoop,
    /// The resonance peaks before and after the filter.
    pub removal: Vec<PeakRemoval>,
}

impl WaveStudy {
    /// Runs the study.
    pub fn run(a: &WaveRequest) -> Result<Self, DelayError> {
        let params = WaveParams {
            c0: a.c0,
            length: a.length,
            k1: a.k1,
            k2: a.k2,
            ..WaveParams::default()
        };
        let model = WaveModel::new(params, a.position)?;
        let modes = model.modes(a.modes);
        let shaping = model.shaping_error(1.0, 500.0, 4000)?;
        let pressure_loop = model.pressure_loop(&LoopOptions {
            crossover_hz: a.crossover,
            ..LoopOptions::default()
        })?;
        let removal = model.peak_removal(3);
        Ok(WaveStudy {
            request: *a,
            params,
            model,
            modes,
            shaping,
            pressure_loop,
            removal,
        })
    }

    /// The record.
    pub fn record(&self) -> Result<Value, DelayError> {
        let (a, m, lp, modes) = (&self.request, &self.model, &self.pressure_loop, &self.modes);
        let attenuation: Vec<f64> = lp.modes.iter().map(|md| md.attenuation_db).collect();
        let (step_response, error_spectrum) = if a.traces {
            let every = ((1e-3 / lp.options.ts).round() as usize).max(1);
            let rows: Vec<_> = (0..lp.t.len())
                .step_by(every)
                .map(|k| {
                    json!({"t": lp.t[k], "reference": lp.reference[k],
                        "with_wcf": lp.with_wcf[k], "without_wcf": lp.without_wcf[k]})
                })
                .collect();
            (json!(rows), json!(lp.spectrum))
        } else {
            (json!(null), json!(null))
        };
        let response = match a.points {
            0 => Vec::new(),
            n => m.response(1.0, 500.0, n.max(2))?,
        };
        Ok(json!({
            "response": response,
            "length": a.length, "position": a.position, "params": self.params,
            "resonances_hz": modes.iter().map(|md| md.damped_hz).collect::<Vec<_>>(),
            "modes": modes,
            "wcf_max_gain_error_db": self.shaping.max_gain_error_db,
            "wcf_max_phase_error_deg": self.shaping.max_phase_error_deg,
            "wcf_target": "exp(-s x/c0)/s",
            "transport_delay_s": m.transport_delay(),
            "mode_attenuation_db": attenuation,
            "peak_removal_db": self.removal.iter().map(|r| r.removal_db).collect::<Vec<_>>(),
            "peak_removal": self.removal,
            "dissertation": {"peak_removal_db": crate::delay::wave::FIG_8_14_D_DB},
            "pressure_loop": {
                "crossover_hz": lp.crossover_hz,
                "pi_gain": lp.pi_gain,
                "without_wcf_gain_margin_db": lp.without_wcf_gain_margin_db,
                "max_crossover_hz": {
                    "without_wcf": lp.max_crossover_without_wcf_hz,
                    "with_wcf": lp.max_crossover_with_wcf_hz,
                },
                "modes": lp.modes,
                "options": lp.options,
            },
            "step_response": step_response,
            "error_spectrum": error_spectrum,
        }))
    }
}

/// The inputs of `nmp pneumatic` (its defaults are the CLI's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PneumaticRequest {
    /// The valve's apparent delay \[s\].
    pub delay: f64,
    /// Scan velocity \[m/s\].
    pub velocity: f64,
    /// The constant input disturbance of the offset test \[Pa/s\].
    pub disturbance: f64,
    /// Whether the record carries the scans' traces.
    pub traces: bool,
}

impl Default for PneumaticRequest {
    fn default() -> Self {
        PneumaticRequest {
            delay: 10e-3,
            velocity: 0.1,
            disturbance: 1e4,
            traces: false,
        }
    }
}

/// `nmp pneumatic`: the pneumatic scan stage of Chapter 7 with the three controller
/// configurations, their scans and the disturbance-offset test.
#[derive(Debug, Clone)]
pub struct PneumaticStudy {
    /// The inputs.
    pub request: PneumaticRequest,
    /// The stage.
    pub params: StageParams,
    /// The scan.
    pub spec: ScanSpec,
    /// The three configurations (conv, prop, prop2).
    pub configurations: [Configuration; 3],
    /// Fig. 7.4's valve step.
    pub step: ValveStep,
    /// The scans, one per configuration.
    pub runs: Vec<ScanRun>,
    /// The offset with the plain Smith predictor.
    pub offset_smith: DisturbanceOffset,
    /// The offset with the modified Smith predictor.
    pub offset_modified: DisturbanceOffset,
}

fn printed_by_name(t: &[PrintedLoop]) -> serde_json::Map<String, Value> {
    t.iter()
        .map(|d| {
            (
                d.name.to_string(),
                json!({"bandwidth_hz": d.bandwidth_hz, "phase_margin_deg": d.phase_margin_deg,
                    "gain_margin_db": d.gain_margin_db, "phase_margin_hz": d.phase_margin_hz,
                    "gain_margin_hz": d.gain_margin_hz}),
            )
        })
        .collect()
}

fn loop_record(f: &LoopFigures) -> Value {
    json!({
        "bandwidth_hz": f.bandwidth_hz,
        "phase_margin_deg": f.phase_margin_deg,
        "phase_margin_hz": f.phase_margin_hz,
        "gain_margin_db": f.gain_margin_db,
        "gain_margin_hz": f.gain_margin_hz,
        "minus_3db_hz": f.minus_3db_hz,
        "peak_db": f.peak_db,
        "plant_input_phase_margin_deg": f.plant_input_phase_margin_deg,
        "plant_input_gain_margin_db": f.plant_input_gain_margin_db,
        "stable": f.stable,
    })
}

impl PneumaticStudy {
    /// Runs the study.
    pub fn run(a: &PneumaticRequest) -> Result<Self, DelayError> {
        let mut p = StageParams::default();
        p.valve =
            PressurePlant::with_apparent_delay(a.delay, p.valve.valve_zeta, p.valve.valve_hz)?;
        let spec = ScanSpec {
            velocity: a.velocity,
            ..ScanSpec::default()
        };
        // the scan is refused before the loops are designed (a negative velocity was refused
        // by the first scan, after the 12 s of the pressure-loop designs)
        spec.check(&p)?;
        let cfgs = configurations(&p)?;
        // Fig. 7.4: the supply valve opened to 20 % at t = 0, chamber 1 at the set pressure
        let step = valve_step(&p, 0.2, 0.06)?;
        let runs = cfgs
            .iter()
            .map(|c| scan(&p, c, &spec))
            .collect::<Result<Vec<_>, _>>()?;
        // the offset test on the integrating pressure plant: the plain Smith predictor (K = 1,
        // no filter, its own PI at 35°) against the modified one of chamber 2 (K = 0.4)
        let smith = Predictor::smith(a.delay);
        let cs = design_pressure(&p.valve, Some(&smith), &TABLE_7_1[1].target())?.design;
        let modified = cfgs[1]
            .predictors
            .map(|x| x[1])
            .unwrap_or(Predictor::modified(0.4));
        let offset_smith =
            disturbance_offset(&p.valve, &cs.controller, &smith, a.disturbance, 1e-3, 20.0)?;
        let offset_modified = disturbance_offset(
            &p.valve,
            &cfgs[1].pressure[1].controller,
            &modified,
            a.disturbance,
            1e-3,
            20.0,
        )?;
        Ok(PneumaticStudy {
            request: *a,
            params: p,
            spec,
            configurations: cfgs,
            step,
            runs,
            offset_smith,
            offset_modified,
        })
    }

    /// The record.
    pub fn record(&self) -> Value {
        let (a, p, cfgs, step) = (
            &self.request,
            &self.params,
            &self.configurations,
            &self.step,
        );
        let mut scan_obj = serde_json::Map::new();
        for r in &self.runs {
            let mut o = json!({
                "max_error": r.max_error, "rms_error": r.rms_error, "std_error": r.std_error,
                "peak_valve_command": r.peak_valve_command,
            });
            if a.traces {
                let every = ((5e-3 / p.ts).round() as usize).max(1);
                let rows: Vec<_> = (0..r.t.len())
                    .step_by(every)
                    .map(|k| json!({"t": r.t[k], "x_ref": r.x_ref[k], "x": r.x[k], "p1": r.p1[k], "p2": r.p2[k]}))
                    .collect();
                o["traces"] = json!(rows);
            }
            scan_obj.insert(r.name.to_string(), o);
        }
        json!({
            "pressure_loop": {
                "conv": loop_record(&cfgs[0].pressure_loop),
                "prop": loop_record(&cfgs[1].pressure_loop),
            },
            "position_loop": {
                "conv": loop_record(&cfgs[0].position_loop),
                "prop": loop_record(&cfgs[1].position_loop),
                "prop2": loop_record(&cfgs[2].position_loop),
            },
            "scan": scan_obj,
            "valve_step": {
                "apparent_delay_s": step.apparent_delay_s,
                "ramp_pa_per_s": step.ramp_pa_per_s,
                "opening": step.opening,
                "pure_delay_s": p.valve.delay,
                "lowpass_lag_s": p.valve.apparent_delay() - p.valve.delay,
            },
            "design_notes": cfgs.iter().map(|c| (c.name.to_string(), json!(c.notes))).collect::<serde_json::Map<_, _>>(),
            "disturbance_offset": {
                "smith": self.offset_smith.offset,
                "modified_smith": self.offset_modified.offset,
                "smith_predicted": self.offset_smith.predicted,
                "disturbance": a.disturbance,
            },
            "controllers": cfgs.iter().map(|c| json!({
                "name": c.name, "pressure": c.pressure.iter().map(|d| d.controller).collect::<Vec<_>>(),
                "predictors": c.predictors, "position": c.position,
            })).collect::<Vec<_>>(),
            "params": p,
            "scan_spec": self.spec,
            "dissertation": {
                "pressure_loop": printed_by_name(&TABLE_7_1),
                "position_loop": printed_by_name(&TABLE_7_2),
                "scan": TABLE_7_3
                    .iter()
                    .map(|d| (d.name.to_string(), json!({"max_error": d.max_error, "std_error": d.std_error})))
                    .collect::<serde_json::Map<_, _>>(),
            },
        })
    }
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
        // the bounds as given first, so that a refusal names the one the user set (a NaN
        // umax is not reported as its mirror umin)
        crate::ff::optimal::Constraints {
            umax: self.umax,
            umin: self.umin,
            ymax: self.ymax,
            ymin: self.ymin,
            emax: self.emax,
            emin: self.emin,
        }
        .validate()?;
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
