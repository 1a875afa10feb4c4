//! `nmp pneumatic`: the pneumatic scan stage of Chapter 7 ([`crate::pneumatic`]) with the
//! three controller configurations of Tables 7.1-7.3, their scans and the disturbance-offset
//! test, with its record.

use crate::delay::DelayError;
use crate::delay::smith::{LoopFigures, Predictor};
use crate::pneumatic::{
    Configuration, DisturbanceOffset, PressurePlant, PrintedLoop, ScanRun, ScanSpec, StageParams,
    TABLE_7_1, TABLE_7_2, ValveStep, configurations, design_pressure, disturbance_offset, scan,
    valve_step,
};
use crate::study::printed::TABLE_7_3;
use serde_json::{Value, json};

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
