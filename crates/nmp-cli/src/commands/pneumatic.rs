//! `nmp pneumatic`: the pneumatically actuated scan stage of Chapter 7 — pressure loops with and
//! without the modified Smith predictor (Table 7.1), position loops (Table 7.2), the scan
//! (Table 7.3) and the steady offset under a constant input disturbance.

use crate::error::CliResult;
use crate::output::{print_json, to_json};
use clap::Args;
use nmp::pneumatic::{PrintedLoop, TABLE_7_1, TABLE_7_2};
use nmp::printed::TABLE_7_3;
use nmp::study::PneumaticRequest;

/// Arguments of `nmp pneumatic`.
#[derive(Args, Debug)]
pub struct PneumaticArgs {
    /// Delay from valve command to pressure \[s\] (Fig. 7.4: about 10 ms): the valve low-pass
    /// of (8.29) plus a pure delay making up the rest.
    #[arg(long, default_value_t = 10e-3, allow_hyphen_values = true)]
    pub delay: f64,
    /// Scan velocity \[m/s\].
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    pub velocity: f64,
    /// Constant input disturbance of the offset test \[Pa/s\] (a leak of 10 kPa/s).
    #[arg(long, default_value_t = 1e4, allow_hyphen_values = true)]
    pub disturbance: f64,
    /// Include the scan traces (decimated to 5 ms) in the JSON (`traces`).
    #[arg(long)]
    pub traces: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl PneumaticArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> PneumaticRequest {
        PneumaticRequest {
            delay: self.delay,
            velocity: self.velocity,
            disturbance: self.disturbance,
            traces: self.traces,
        }
    }
}

/// Runs `nmp pneumatic`.
pub fn run(a: &PneumaticArgs) -> CliResult {
    let study = a.request().run()?;
    if a.json {
        return print_json(&to_json(&study.report)?);
    }
    let a = &study.request;
    let (p, cfgs, step, runs, off_s, off_m) = (
        &study.params,
        &study.configurations,
        &study.step,
        &study.runs,
        &study.offset_smith,
        &study.offset_modified,
    );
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
    for c in cfgs.iter() {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The flags' defaults are the request's ([`PneumaticRequest::default`]).
    #[test]
    fn the_defaults_are_the_requests() {
        let a: PneumaticArgs = super::super::parse_args(&["pneumatic"]);
        assert_eq!(a.request(), PneumaticRequest::default());
    }
}
