//! `nmp pneumatic`: the pneumatic scan stage of Chapter 7 ([`crate::pneumatic`]) with the
//! three controller configurations of Tables 7.1-7.3, their scans and the disturbance-offset
//! test, as a typed request ([`PneumaticRequest`]) and record ([`PneumaticReport`], the JSON
//! contract).

use crate::delay::smith::{LoopFigures, PiLead, Predictor};
use crate::pneumatic::{
    Configuration, DisturbanceOffset, PressurePlant, PrintedLoop, ScanRun, ScanSpec, StageParams,
    TABLE_7_1, TABLE_7_2, ValveStep, configurations, design_pressure, disturbance_offset, scan,
    valve_step,
};
use crate::printed::TABLE_7_3;
use crate::setting::{SettingError, key};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `nmp pneumatic` / `nmp.pneumatic`: the valve's delay, the scan's velocity, the offset
/// test's disturbance, and whether the record carries the scans' traces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PneumaticRequest {
    /// The valve's apparent delay from command to pressure \[s\] (Fig. 7.4: about 10 ms): the
    /// valve low-pass of (8.29) plus a pure delay making up the rest.
    pub delay: f64,
    /// Scan velocity \[m/s\].
    pub velocity: f64,
    /// The constant input disturbance of the offset test \[Pa/s\].
    pub disturbance: f64,
    /// Whether the record carries the scans' traces (decimated to 5 ms).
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
    /// The record (the `pneumatic` contract).
    pub report: PneumaticReport,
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

/// The record of `nmp pneumatic --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PneumaticReport {
    /// The pressure loops `f̂/f_ref` (Table 7.1), `conv` and `prop`.
    pub pressure_loop: BTreeMap<&'static str, LoopFigures>,
    /// The position loops `x/x_ref` (Table 7.2), `conv`, `prop` and `prop2`.
    pub position_loop: BTreeMap<&'static str, LoopFigures>,
    /// The scans (Table 7.3), by configuration.
    pub scan: BTreeMap<&'static str, ScanRecord>,
    /// Fig. 7.4's valve step.
    pub valve_step: ValveStepRecord,
    /// How each configuration's designs met their printed targets.
    pub design_notes: BTreeMap<&'static str, Vec<String>>,
    /// The steady offsets under a constant input disturbance.
    pub disturbance_offset: OffsetRecord,
    /// The controllers of each configuration.
    pub controllers: Vec<ControllerRecord>,
    /// The stage.
    pub params: StageParams,
    /// The scan.
    pub scan_spec: ScanSpec,
    /// The dissertation's figures (Tables 7.1-7.3).
    pub dissertation: PneumaticDissertation,
}

/// One scan of a [`PneumaticReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanRecord {
    /// The largest tracking error \[m\].
    pub max_error: f64,
    /// Its RMS \[m\].
    pub rms_error: f64,
    /// Its standard deviation \[m\].
    pub std_error: f64,
    /// The peak valve command.
    pub peak_valve_command: f64,
    /// The run every 5 ms (with [`PneumaticRequest::traces`]; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub traces: Option<Vec<ScanPoint>>,
}

/// One sample of a scan's traces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScanPoint {
    /// Time \[s\].
    pub t: f64,
    /// The position reference \[m\].
    pub x_ref: f64,
    /// The position \[m\].
    pub x: f64,
    /// Chamber 1's pressure \[Pa\].
    pub p1: f64,
    /// Chamber 2's pressure \[Pa\].
    pub p2: f64,
}

/// Fig. 7.4's valve step in a [`PneumaticReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValveStepRecord {
    /// Where the pressure's asymptotic ramp crosses its start \[s\].
    pub apparent_delay_s: f64,
    /// The ramp \[Pa/s\].
    pub ramp_pa_per_s: f64,
    /// The valve opening.
    pub opening: f64,
    /// The valve's pure delay \[s\].
    pub pure_delay_s: f64,
    /// The valve low-pass's own lag \[s\].
    pub lowpass_lag_s: f64,
}

/// The disturbance-offset test of a [`PneumaticReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OffsetRecord {
    /// The steady offset with the plain Smith predictor \[Pa\].
    pub smith: f64,
    /// With the modified Smith predictor \[Pa\].
    pub modified_smith: f64,
    /// The plain predictor's offset as predicted, `K g τ d0` \[Pa\].
    pub smith_predicted: f64,
    /// The disturbance \[Pa/s\].
    pub disturbance: f64,
}

/// The controllers of one configuration in a [`PneumaticReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerRecord {
    /// `conv`, `prop` or `prop2`.
    pub name: &'static str,
    /// The pressure controllers of chambers 1 and 2.
    pub pressure: Vec<PiLead>,
    /// Their predictors (none in `conv`).
    pub predictors: Option<[Predictor; 2]>,
    /// The position controller.
    pub position: PiLead,
}

/// The printed figures of a [`PneumaticReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PneumaticDissertation {
    /// Table 7.1, by configuration.
    pub pressure_loop: BTreeMap<&'static str, PrintedLoopRecord>,
    /// Table 7.2, by configuration.
    pub position_loop: BTreeMap<&'static str, PrintedLoopRecord>,
    /// Table 7.3, by configuration.
    pub scan: BTreeMap<&'static str, PrintedScanRecord>,
}

/// A printed row of Tables 7.1-7.2 without its name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrintedLoopRecord {
    /// Bandwidth \[Hz\].
    pub bandwidth_hz: f64,
    /// Phase margin \[deg\].
    pub phase_margin_deg: f64,
    /// Gain margin \[dB\].
    pub gain_margin_db: f64,
    /// The phase margin's frequency \[Hz\].
    pub phase_margin_hz: f64,
    /// The gain margin's frequency \[Hz\].
    pub gain_margin_hz: f64,
}

/// A printed row of Table 7.3 without its name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrintedScanRecord {
    /// The largest tracking error \[m\].
    pub max_error: f64,
    /// Its standard deviation \[m\].
    pub std_error: f64,
}

fn printed_by_name(t: &[PrintedLoop]) -> BTreeMap<&'static str, PrintedLoopRecord> {
    t.iter()
        .map(|d| {
            (
                d.name,
                PrintedLoopRecord {
                    bandwidth_hz: d.bandwidth_hz,
                    phase_margin_deg: d.phase_margin_deg,
                    gain_margin_db: d.gain_margin_db,
                    phase_margin_hz: d.phase_margin_hz,
                    gain_margin_hz: d.gain_margin_hz,
                },
            )
        })
        .collect()
}

impl PneumaticRequest {
    /// Runs the study ([`PneumaticStudy::run`]).
    pub fn run(&self) -> Result<PneumaticStudy, crate::Error> {
        PneumaticStudy::run(self)
    }
}

impl PneumaticStudy {
    /// Runs the study.
    pub fn run(a: &PneumaticRequest) -> Result<Self, crate::Error> {
        // the settings are refused before the loops are designed (a NaN disturbance ran the
        // whole study)
        if !(a.disturbance.is_finite() && a.disturbance.abs() <= 1e150) {
            return Err(SettingError::new(
                "disturbance",
                key("disturbance")
                    + format!(
                        " must be a finite number of Pa/s within ±1e150, got {}",
                        a.disturbance
                    ),
            )
            .into());
        }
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
        if a.delay > spec.duration() {
            return Err(SettingError::new(
                "delay",
                key("delay")
                    + format!(
                        " = {} s is longer than the scan ({} s): the valve's delay is milliseconds (Fig. 7.4: about 10 ms)",
                        crate::fmt::seconds(a.delay),
                        crate::fmt::seconds(spec.duration())
                    ),
            )
            .into());
        }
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
        let report = report(
            a,
            &p,
            &spec,
            &cfgs,
            &step,
            &runs,
            &offset_smith,
            &offset_modified,
        );
        Ok(PneumaticStudy {
            report,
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
}

/// The record of a study's results.
#[allow(clippy::too_many_arguments)]
fn report(
    a: &PneumaticRequest,
    p: &StageParams,
    spec: &ScanSpec,
    cfgs: &[Configuration; 3],
    step: &ValveStep,
    runs: &[ScanRun],
    offset_smith: &DisturbanceOffset,
    offset_modified: &DisturbanceOffset,
) -> PneumaticReport {
    let every = ((5e-3 / p.ts).round() as usize).max(1);
    let scan = runs
        .iter()
        .map(|r| {
            let traces = a.traces.then(|| {
                (0..r.t.len())
                    .step_by(every)
                    .map(|k| ScanPoint {
                        t: r.t[k],
                        x_ref: r.x_ref[k],
                        x: r.x[k],
                        p1: r.p1[k],
                        p2: r.p2[k],
                    })
                    .collect()
            });
            (
                r.name,
                ScanRecord {
                    max_error: r.max_error,
                    rms_error: r.rms_error,
                    std_error: r.std_error,
                    peak_valve_command: r.peak_valve_command,
                    traces,
                },
            )
        })
        .collect();
    PneumaticReport {
        pressure_loop: cfgs[..2]
            .iter()
            .map(|c| (c.name, c.pressure_loop))
            .collect(),
        position_loop: cfgs.iter().map(|c| (c.name, c.position_loop)).collect(),
        scan,
        valve_step: ValveStepRecord {
            apparent_delay_s: step.apparent_delay_s,
            ramp_pa_per_s: step.ramp_pa_per_s,
            opening: step.opening,
            pure_delay_s: p.valve.delay,
            lowpass_lag_s: p.valve.apparent_delay() - p.valve.delay,
        },
        design_notes: cfgs.iter().map(|c| (c.name, c.notes.clone())).collect(),
        disturbance_offset: OffsetRecord {
            smith: offset_smith.offset,
            modified_smith: offset_modified.offset,
            smith_predicted: offset_smith.predicted,
            disturbance: a.disturbance,
        },
        controllers: cfgs
            .iter()
            .map(|c| ControllerRecord {
                name: c.name,
                pressure: c.pressure.iter().map(|d| d.controller).collect(),
                predictors: c.predictors,
                position: c.position,
            })
            .collect(),
        params: *p,
        scan_spec: *spec,
        dissertation: PneumaticDissertation {
            pressure_loop: printed_by_name(&TABLE_7_1),
            position_loop: printed_by_name(&TABLE_7_2),
            scan: TABLE_7_3
                .iter()
                .map(|d| {
                    (
                        d.name,
                        PrintedScanRecord {
                            max_error: d.max_error,
                            std_error: d.std_error,
                        },
                    )
                })
                .collect(),
        },
    }
}
