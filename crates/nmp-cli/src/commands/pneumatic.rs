//! `nmp pneumatic`: the pneumatically actuated scan stage of Chapter 7 — pressure loops with and
//! without the modified Smith predictor (Table 7.1), position loops (Table 7.2), the scan
//! (Table 7.3) and the steady offset under a constant input disturbance.

use crate::error::CliResult;
use crate::output::print_json;
use clap::Args;
use nmp::delay::pneumatic::{
    PrintedLoop, ScanSpec, StageParams, TABLE_7_1, TABLE_7_2, TABLE_7_3, configurations, scan,
    valve_step,
};
use nmp::delay::smith::{Predictor, PressurePlant, design_pressure, disturbance_offset};
use serde_json::json;

/// Arguments of `nmp pneumatic`.
#[derive(Args, Debug)]
pub struct PneumaticArgs {
    /// Delay from valve command to pressure \[s\] (Fig. 7.4: about 10 ms): the valve low-pass
    /// of (8.29) plus a pure delay making up the rest.
    #[arg(long, default_value_t = 10e-3)]
    pub delay: f64,
    /// Scan velocity \[m/s\].
    #[arg(long, default_value_t = 0.1)]
    pub velocity: f64,
    /// Constant input disturbance of the offset test \[Pa/s\] (a leak of 10 kPa/s).
    #[arg(long, default_value_t = 1e4)]
    pub disturbance: f64,
    /// Include the scan traces (decimated to 5 ms) in the JSON (`traces`).
    #[arg(long)]
    pub traces: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Printed loop figures keyed by configuration, with the keys of `pressure_loop`.
fn by_name(t: &[PrintedLoop]) -> serde_json::Map<String, serde_json::Value> {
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

/// Runs `nmp pneumatic`.
pub fn run(a: &PneumaticArgs) -> CliResult {
    let mut p = StageParams::default();
    p.valve = PressurePlant::with_apparent_delay(a.delay, p.valve.valve_zeta, p.valve.valve_hz)?;
    let spec = ScanSpec {
        velocity: a.velocity,
        ..ScanSpec::default()
    };
    let cfgs = configurations(&p)?;
    // Fig. 7.4: the supply valve opened to 20 % at t = 0, chamber 1 at the set pressure
    let step = valve_step(&p, 0.2, 0.06)?;
    let runs = cfgs
        .iter()
        .map(|c| scan(&p, c, &spec))
        .collect::<Result<Vec<_>, _>>()?;
    // the offset test on the integrating pressure plant: the plain Smith predictor (K = 1, no
    // filter, its own PI at 35°) against the modified one of chamber 2 (K = 0.4)
    let smith = Predictor::smith(a.delay);
    let cs = design_pressure(&p.valve, Some(&smith), &TABLE_7_1[1].target())?.design;
    let modified = cfgs[1]
        .predictors
        .map(|x| x[1])
        .unwrap_or(Predictor::modified(0.4));
    let off_s = disturbance_offset(&p.valve, &cs.controller, &smith, a.disturbance, 1e-3, 20.0)?;
    let off_m = disturbance_offset(
        &p.valve,
        &cfgs[1].pressure[1].controller,
        &modified,
        a.disturbance,
        1e-3,
        20.0,
    )?;
    let loop_json = |f: &nmp::delay::smith::LoopFigures| {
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
    };
    if a.json {
        let mut scan_obj = serde_json::Map::new();
        for r in &runs {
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
        return print_json(&json!({
            "pressure_loop": {
                "conv": loop_json(&cfgs[0].pressure_loop),
                "prop": loop_json(&cfgs[1].pressure_loop),
            },
            "position_loop": {
                "conv": loop_json(&cfgs[0].position_loop),
                "prop": loop_json(&cfgs[1].position_loop),
                "prop2": loop_json(&cfgs[2].position_loop),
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
                "smith": off_s.offset,
                "modified_smith": off_m.offset,
                "smith_predicted": off_s.predicted,
                "disturbance": a.disturbance,
            },
            "controllers": cfgs.iter().map(|c| json!({
                "name": c.name, "pressure": c.pressure.iter().map(|d| d.controller).collect::<Vec<_>>(),
                "predictors": c.predictors, "position": c.position,
            })).collect::<Vec<_>>(),
            "params": p,
            "scan_spec": spec,
            "dissertation": {
                "pressure_loop": by_name(&TABLE_7_1),
                "position_loop": by_name(&TABLE_7_2),
                "scan": TABLE_7_3
                    .iter()
                    .map(|d| (d.name.to_string(), json!({"max_error": d.max_error, "std_error": d.std_error})))
                    .collect::<serde_json::Map<_, _>>(),
            },
        }));
    }
    println!(
        "pneumatic scan stage (Chapter 7): valve delay {:.1} ms (pure {:.2} ms + the low-pass's {:.2} ms), scan at {} m/s",
        a.delay * 1e3,
        p.valve.delay * 1e3,
        (p.valve.apparent_delay() - p.valve.delay) * 1e3,
        a.velocity
    );
    println!(
        "valve step (Fig. 7.4): the pressure's asymptotic ramp crosses its start at {:.2} ms",
        step.apparent_delay_s * 1e3
    );
    println!("pressure loop f̂/f_ref (Table 7.1; dissertation in brackets):");
    let row = |f: &nmp::delay::smith::LoopFigures, d: &PrintedLoop| {
        println!(
            "  {:<6} bandwidth {:6.2} Hz [{:4.1}]  PM {:5.1}° at {:5.2} Hz [{:4.1}° at {:4.1}]  GM {:5.1} dB at {:5.2} Hz [{:4.1} at {:4.1}]",
            d.name,
            f.bandwidth_hz,
            d.bandwidth_hz,
            f.phase_margin_deg,
            f.phase_margin_hz,
            d.phase_margin_deg,
            d.phase_margin_hz,
            f.gain_margin_db,
            f.gain_margin_hz,
            d.gain_margin_db,
            d.gain_margin_hz
        );
    };
    for (c, d) in cfgs.iter().zip(&TABLE_7_1) {
        row(&c.pressure_loop, d);
    }
    println!(
        "  bandwidth ratio prop/conv {:.2} (dissertation {:.2})",
        cfgs[1].pressure_loop.bandwidth_hz / cfgs[0].pressure_loop.bandwidth_hz,
        TABLE_7_1[1].bandwidth_hz / TABLE_7_1[0].bandwidth_hz
    );
    println!("position loop x/x_ref (Table 7.2):");
    for (c, d) in cfgs.iter().zip(&TABLE_7_2) {
        row(&c.position_loop, d);
    }
    println!("designs to the printed targets:");
    for c in &cfgs {
        for n in &c.notes {
            println!("  {:<6} {n}", c.name);
        }
    }
    println!("scan (Table 7.3): max error, std of the error [dissertation]");
    for (r, d) in runs.iter().zip(&TABLE_7_3) {
        println!(
            "  {:<6} {:8.1} µm [{:5.1}]  {:7.1} µm [{:5.1}]  rms {:7.1} µm",
            r.name,
            r.max_error * 1e6,
            d.max_error * 1e6,
            r.std_error * 1e6,
            d.std_error * 1e6,
            r.rms_error * 1e6
        );
    }
    println!(
        "constant input disturbance {} Pa/s on the pressure plant: steady offset Smith {:.3} Pa (predicted K g τ d0 = {:.3}), modified Smith {:.2e} Pa",
        a.disturbance, off_s.offset, off_s.predicted, off_m.offset
    );
    Ok(())
}
