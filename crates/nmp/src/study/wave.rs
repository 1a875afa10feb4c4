//! `nmp wave`: the damped wave model of a chamber (8.25), its wave cancellation filter (8.34)
//! and the pressure loop of Fig. 8.15 with and without it, on the model of
//! [`crate::acoustic`], with its record.

use crate::acoustic::{
    LoopOptions, PeakRemoval, PressureLoop, ShapingError, WaveMode, WaveModel, WaveParams,
};
use crate::delay::DelayError;
use crate::study::printed::FIG_8_14_D_DB;
use serde_json::{Value, json};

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
            "dissertation": {"peak_removal_db": FIG_8_14_D_DB},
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
