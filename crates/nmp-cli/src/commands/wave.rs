//! `nmp wave`: the damped acoustic wave model of a chamber and its wave cancellation filter
//! (Chapter 8, (8.25)-(8.34)): frequency responses, and the discrete-time pressure loop of
//! Fig. 8.15 with and without the filter (mode attenuation, step responses of Fig. 8.16).

use crate::error::CliResult;
use crate::output::{print_json, to_json};
use clap::Args;
use nmp::study::WaveRequest;

/// Arguments of `nmp wave`.
#[derive(Args, Debug)]
pub struct WaveArgs {
    /// Chamber length L \[m\] (Table 8.2: 2.2).
    #[arg(long, default_value_t = 2.2, allow_hyphen_values = true)]
    pub length: f64,
    /// Pressure-sensor position x from the valve end \[m\], 0 ≤ x ≤ L.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub position: f64,
    /// Reflection (damping) coefficient k1 (Table 8.2: 0.92).
    #[arg(long, default_value_t = 0.92, allow_hyphen_values = true)]
    pub k1: f64,
    /// Reflection (damping) coefficient k2 (Table 8.2: 0.92).
    #[arg(long, default_value_t = 0.92, allow_hyphen_values = true)]
    pub k2: f64,
    /// Speed of sound c0 \[m/s\] (Table 8.2: 343.4).
    #[arg(long, default_value_t = 343.4, allow_hyphen_values = true)]
    pub c0: f64,
    /// How many modes to list.
    #[arg(long, default_value_t = 3, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub modes: usize,
    /// Frequencies of the response (1-500 Hz, log-spaced) in the JSON `response` (0: none).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub points: usize,
    /// PI crossover of the pressure loop \[Hz\] (default: the highest that keeps 6 dB gain
    /// margin without the filter).
    #[arg(long, allow_hyphen_values = true)]
    pub crossover: Option<f64>,
    /// Include the step responses (decimated to 1 ms) and the error spectrum (1-500 Hz) in
    /// the JSON (`step_response`, `error_spectrum`).
    #[arg(long)]
    pub traces: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl WaveArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> WaveRequest {
        WaveRequest {
            length: self.length,
            position: self.position,
            k1: self.k1,
            k2: self.k2,
            c0: self.c0,
            modes: self.modes,
            points: self.points,
            crossover: self.crossover,
            traces: self.traces,
        }
    }
}

/// Runs `nmp wave`.
pub fn run(a: &WaveArgs) -> CliResult {
    let report = a.request().run()?.report;
    if a.json {
        return print_json(&to_json(&report)?);
    }
    let (p, lp) = (&report.params, &report.pressure_loop);
    println!(
        "damped wave model (8.25): L = {} m, x = {} m, c0 = {} m/s, k1 = {}, k2 = {}",
        report.length, report.position, p.c0, p.k1, p.k2
    );
    println!(
        "{:>6} {:>14} {:>14} {:>10}",
        "mode", "damped [Hz]", "natural [Hz]", "ζ"
    );
    for (k, md) in report.modes.iter().enumerate() {
        println!(
            "{:>6} {:>14.3} {:>14.3} {:>10.5}",
            k + 1,
            md.damped_hz,
            md.natural_hz,
            md.zeta
        );
    }
    println!(
        "wave cancellation filter (8.34): C_wcf·G_wv against e^(-s x/c0)/s over 1-500 Hz: {:.2e} dB, {:.2e}° (transport delay x/c0 = {:.3} ms, left by any causal filter)",
        report.wcf_max_gain_error_db,
        report.wcf_max_phase_error_deg,
        report.transport_delay_s * 1e3
    );
    println!(
        "resonance peaks above 1/s before and after the filter (Fig. 8.14(b); the hardware's removal of Fig. 8.14(d) in brackets):"
    );
    for (r, d) in report
        .peak_removal
        .iter()
        .zip(report.dissertation.peak_removal_db)
    {
        println!(
            "  mode {} at {:7.2} Hz: {:6.1} dB -> {:6.2} dB, removal {:5.1} dB [{:.0} dB]",
            r.mode, r.hz, r.plant_db, r.shaped_db, r.removal_db, d
        );
    }
    println!(
        "pressure loop (Fig. 8.15, {} kHz, PI + lead (ratio {}) crossover {:.2} Hz, gain margin without the filter {:.1} dB): error spectrum at the modes (a simulation in which the filter inverts the model it was built from)",
        1e-3 / lp.options.ts,
        lp.options.lead_ratio,
        lp.crossover_hz,
        lp.without_wcf_gain_margin_db
    );
    println!(
        "{:>6} {:>10} {:>16} {:>16} {:>16}",
        "mode", "f [Hz]", "no WCF [dB Pa]", "WCF [dB Pa]", "attenuation [dB]"
    );
    for md in &lp.modes {
        println!(
            "{:>6} {:>10.2} {:>16.1} {:>16.1} {:>16.1}",
            md.mode, md.hz, md.without_wcf_db, md.with_wcf_db, md.attenuation_db
        );
    }
    let hz = |v: Option<f64>| {
        v.map(|f| format!("{f:.2} Hz"))
            .unwrap_or_else(|| "none above 0.1 Hz".into())
    };
    println!(
        "highest PI crossover with 6 dB gain margin (Fig. 8.17): without the filter {}, with it {}",
        hz(lp.max_crossover_hz.without_wcf),
        hz(lp.max_crossover_hz.with_wcf)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flags' defaults are the request's ([`WaveRequest::default`]).
    #[test]
    fn the_defaults_are_the_requests() {
        let a: WaveArgs = super::super::parse_args(&["wave"]);
        assert_eq!(a.request(), WaveRequest::default());
    }
}
