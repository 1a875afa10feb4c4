//! `nmp wave`: the damped acoustic wave model of a chamber and its wave cancellation filter
//! (Chapter 8, (8.25)-(8.34)): frequency responses, and the discrete-time pressure loop of
//! Fig. 8.15 with and without the filter (mode attenuation, step responses of Fig. 8.16).

use crate::error::CliResult;
use crate::output::print_json;
use clap::Args;
use nmp::delay::wave::{LoopOptions, WaveModel, WaveParams};
use serde_json::json;

/// Arguments of `nmp wave`.
#[derive(Args, Debug)]
pub struct WaveArgs {
    /// Chamber length L \[m\] (Table 8.2: 2.2).
    #[arg(long, default_value_t = 2.2)]
    pub length: f64,
    /// Pressure-sensor position x from the valve end \[m\], 0 ≤ x ≤ L.
    #[arg(long, default_value_t = 0.0)]
    pub position: f64,
    /// Reflection (damping) coefficient k1 (Table 8.2: 0.92).
    #[arg(long, default_value_t = 0.92)]
    pub k1: f64,
    /// Reflection (damping) coefficient k2 (Table 8.2: 0.92).
    #[arg(long, default_value_t = 0.92)]
    pub k2: f64,
    /// Speed of sound c0 \[m/s\] (Table 8.2: 343.4).
    #[arg(long, default_value_t = 343.4)]
    pub c0: f64,
    /// How many modes to list.
    #[arg(long, default_value_t = 3)]
    pub modes: usize,
    /// Frequencies of the response (1-500 Hz, log-spaced) in the JSON `response` (0: none).
    #[arg(long, default_value_t = 0)]
    pub points: usize,
    /// PI crossover of the pressure loop \[Hz\] (default: the highest that keeps 6 dB gain
    /// margin without the filter).
    #[arg(long)]
    pub crossover: Option<f64>,
    /// Include the step responses (decimated to 1 ms) and the error spectrum (1-500 Hz) in
    /// the JSON (`step_response`, `error_spectrum`).
    #[arg(long)]
    pub traces: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `nmp wave`.
pub fn run(a: &WaveArgs) -> CliResult {
    let params = WaveParams {
        c0: a.c0,
        length: a.length,
        k1: a.k1,
        k2: a.k2,
        ..WaveParams::default()
    };
    let m = WaveModel::new(params, a.position)?;
    let modes = m.modes(a.modes);
    let shaping = m.shaping_error(1.0, 500.0, 4000)?;
    let lp = m.pressure_loop(&LoopOptions {
        crossover_hz: a.crossover,
        ..LoopOptions::default()
    })?;
    let attenuation: Vec<f64> = lp.modes.iter().map(|md| md.attenuation_db).collect();
    let removal = m.peak_removal(3);
    if a.json {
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
        return print_json(&json!({
            "response": response,
            "length": a.length, "position": a.position, "params": params,
            "resonances_hz": modes.iter().map(|md| md.damped_hz).collect::<Vec<_>>(),
            "modes": modes,
            "wcf_max_gain_error_db": shaping.max_gain_error_db,
            "wcf_max_phase_error_deg": shaping.max_phase_error_deg,
            "wcf_target": "exp(-s x/c0)/s",
            "transport_delay_s": m.transport_delay(),
            "mode_attenuation_db": attenuation,
            "peak_removal_db": removal.iter().map(|r| r.removal_db).collect::<Vec<_>>(),
            "peak_removal": removal,
            "dissertation": {"peak_removal_db": nmp::delay::wave::FIG_8_14_D_DB},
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
        }));
    }
    println!(
        "damped wave model (8.25): L = {} m, x = {} m, c0 = {} m/s, k1 = {}, k2 = {}",
        a.length, a.position, a.c0, a.k1, a.k2
    );
    println!(
        "{:>6} {:>14} {:>14} {:>10}",
        "mode", "damped [Hz]", "natural [Hz]", "ζ"
    );
    for (k, md) in modes.iter().enumerate() {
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
        shaping.max_gain_error_db,
        shaping.max_phase_error_deg,
        m.transport_delay() * 1e3
    );
    println!(
        "resonance peaks above 1/s before and after the filter (Fig. 8.14(b); the hardware's removal of Fig. 8.14(d) in brackets):"
    );
    for (r, d) in removal.iter().zip(nmp::delay::wave::FIG_8_14_D_DB) {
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
        hz(lp.max_crossover_without_wcf_hz),
        hz(lp.max_crossover_with_wcf_hz)
    );
    Ok(())
}
