//! `nmp wave` / `nmp.wave`: the damped wave model of a chamber (8.25), its wave cancellation
//! filter (8.34) and the pressure loop of Fig. 8.15 with and without it, on the model of
//! [`crate::acoustic`], as a typed request ([`WaveRequest`]) and record ([`WaveReport`], the
//! JSON contract).

use crate::acoustic::{
    LoopOptions, ModeAttenuation, PeakRemoval, PressureLoop, ShapingError, SpectrumPoint, WaveMode,
    WaveModel, WaveParams, WaveResponse,
};
use crate::printed::FIG_8_14_D_DB;
use serde::{Deserialize, Serialize};

/// `nmp wave` / `nmp.wave`: the chamber (Table 8.2's by default), the modes to list, and what
/// the record carries.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WaveRequest {
    /// Chamber length L \[m\] (Table 8.2: 2.2).
    pub length: f64,
    /// Position x of the pressure sensor from the valve end \[m\], `0 <= x <= L`.
    pub position: f64,
    /// Reflection (damping) coefficient k1 (Table 8.2: 0.92).
    pub k1: f64,
    /// Reflection (damping) coefficient k2 (Table 8.2: 0.92).
    pub k2: f64,
    /// Speed of sound c0 \[m/s\] (Table 8.2: 343.4).
    pub c0: f64,
    /// How many modes to list.
    pub modes: usize,
    /// Frequency-response points over 1-500 Hz, log-spaced, in the record (0: none).
    pub points: usize,
    /// The PI crossover of the pressure loop \[Hz\] (`None`: the highest that keeps 6 dB gain
    /// margin without the filter).
    pub crossover: Option<f64>,
    /// Whether the record carries the step responses (decimated to 1 ms) and the error
    /// spectrum (1-500 Hz).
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
    /// The record (the `wave` contract).
    pub report: WaveReport,
    /// The inputs.
    pub request: WaveRequest,
    /// The model.
    pub model: WaveModel,
    /// The filter's shaping error against `e^{-s x/c0}/s` over 1-500 Hz.
    pub shaping: ShapingError,
    /// The pressure loop.
    pub pressure_loop: PressureLoop,
}

/// The record of `nmp wave --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WaveReport {
    /// The frequency responses (with [`WaveRequest::points`]; empty otherwise).
    pub response: Vec<WaveResponse>,
    /// Chamber length \[m\].
    pub length: f64,
    /// Sensor position \[m\].
    pub position: f64,
    /// The model's parameters.
    pub params: WaveParams,
    /// The first modes' damped frequencies \[Hz\].
    pub resonances_hz: Vec<f64>,
    /// The first modes.
    pub modes: Vec<WaveMode>,
    /// The filter's largest gain error against `e^{-s x/c0}/s` over 1-500 Hz \[dB\].
    pub wcf_max_gain_error_db: f64,
    /// Its largest phase error \[deg\].
    pub wcf_max_phase_error_deg: f64,
    /// What the shaped model is compared with.
    pub wcf_target: &'static str,
    /// The transport delay `x/c0` \[s\].
    pub transport_delay_s: f64,
    /// The pressure loop's attenuation at each mode \[dB\].
    pub mode_attenuation_db: Vec<f64>,
    /// The removal of each resonance peak by the filter \[dB\] (Fig. 8.14(b)).
    pub peak_removal_db: Vec<f64>,
    /// The peaks before and after the filter.
    pub peak_removal: Vec<PeakRemoval>,
    /// The hardware's figures.
    pub dissertation: WaveDissertation,
    /// The pressure loop of Fig. 8.15.
    pub pressure_loop: PressureLoopRecord,
    /// The step responses with and without the filter, every 1 ms (with
    /// [`WaveRequest::traces`]; null otherwise).
    pub step_response: Option<Vec<StepPoint>>,
    /// The error spectrum (with [`WaveRequest::traces`]; null otherwise).
    pub error_spectrum: Option<Vec<SpectrumPoint>>,
}

/// The hardware's figures of a [`WaveReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WaveDissertation {
    /// Fig. 8.14(d)'s peak removal \[dB\].
    pub peak_removal_db: [f64; 3],
}

/// The pressure loop of a [`WaveReport`] (Fig. 8.15).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PressureLoopRecord {
    /// The PI crossover \[Hz\].
    pub crossover_hz: f64,
    /// The PI gain.
    pub pi_gain: f64,
    /// The gain margin without the filter \[dB\].
    pub without_wcf_gain_margin_db: f64,
    /// The highest crossovers with 6 dB gain margin (Fig. 8.17).
    pub max_crossover_hz: MaxCrossover,
    /// The error spectrum at the modes, with and without the filter.
    pub modes: Vec<ModeAttenuation>,
    /// The loop's settings.
    pub options: LoopOptions,
}

/// The highest PI crossover with 6 dB gain margin \[Hz\] (`None`: none above 0.1 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MaxCrossover {
    /// Without the filter.
    pub without_wcf: Option<f64>,
    /// With it.
    pub with_wcf: Option<f64>,
}

/// One sample of the step responses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepPoint {
    /// Time \[s\].
    pub t: f64,
    /// The reference pressure.
    pub reference: f64,
    /// The pressure with the filter.
    pub with_wcf: f64,
    /// The pressure without it.
    pub without_wcf: f64,
}

impl WaveRequest {
    /// The model of the chamber, checked ([`WaveModel::new`]: a positive length and speed of
    /// sound, damping coefficients in `(0, 1)` (8.25), the sensor in the chamber).
    pub fn validate(&self) -> Result<WaveModel, crate::Error> {
        let params = WaveParams {
            c0: self.c0,
            length: self.length,
            k1: self.k1,
            k2: self.k2,
            ..WaveParams::default()
        };
        Ok(WaveModel::new(params, self.position)?)
    }

    /// Runs the study.
    pub fn run(&self) -> Result<WaveStudy, crate::Error> {
        let model = self.validate()?;
        let modes = model.modes(self.modes);
        let shaping = model.shaping_error(1.0, 500.0, 4000)?;
        let lp = model.pressure_loop(&LoopOptions {
            crossover_hz: self.crossover,
            ..LoopOptions::default()
        })?;
        let removal = model.peak_removal(3);
        let (step_response, error_spectrum) = if self.traces {
            let every = ((1e-3 / lp.options.ts).round() as usize).max(1);
            let rows = (0..lp.t.len())
                .step_by(every)
                .map(|k| StepPoint {
                    t: lp.t[k],
                    reference: lp.reference[k],
                    with_wcf: lp.with_wcf[k],
                    without_wcf: lp.without_wcf[k],
                })
                .collect();
            (Some(rows), Some(lp.spectrum.clone()))
        } else {
            (None, None)
        };
        let response = match self.points {
            0 => Vec::new(),
            n => model.response(1.0, 500.0, n.max(2))?,
        };
        let report = WaveReport {
            response,
            length: self.length,
            position: self.position,
            params: model.params,
            resonances_hz: modes.iter().map(|md| md.damped_hz).collect(),
            modes,
            wcf_max_gain_error_db: shaping.max_gain_error_db,
            wcf_max_phase_error_deg: shaping.max_phase_error_deg,
            wcf_target: "exp(-s x/c0)/s",
            transport_delay_s: model.transport_delay(),
            mode_attenuation_db: lp.modes.iter().map(|md| md.attenuation_db).collect(),
            peak_removal_db: removal.iter().map(|r| r.removal_db).collect(),
            peak_removal: removal,
            dissertation: WaveDissertation {
                peak_removal_db: FIG_8_14_D_DB,
            },
            pressure_loop: PressureLoopRecord {
                crossover_hz: lp.crossover_hz,
                pi_gain: lp.pi_gain,
                without_wcf_gain_margin_db: lp.without_wcf_gain_margin_db,
                max_crossover_hz: MaxCrossover {
                    without_wcf: lp.max_crossover_without_wcf_hz,
                    with_wcf: lp.max_crossover_with_wcf_hz,
                },
                modes: lp.modes.clone(),
                options: lp.options,
            },
            step_response,
            error_spectrum,
        };
        Ok(WaveStudy {
            report,
            request: *self,
            model,
            shaping,
            pressure_loop: lp,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Without `traces` the record's traces are null (present, not absent); with `points` the
    /// response has that many lines; a request read from nothing is the default.
    #[test]
    fn the_record_keeps_its_keys() {
        let r: WaveRequest = serde_json::from_str("{}").unwrap();
        assert_eq!(r, WaveRequest::default());
        let v = serde_json::to_value(WaveRequest::default().run().unwrap().report).unwrap();
        assert!(v["step_response"].is_null() && v["error_spectrum"].is_null());
        assert!(v.get("step_response").is_some());
        assert_eq!(v["response"].as_array().unwrap().len(), 0);
        assert_eq!(v["modes"].as_array().unwrap().len(), 3);
        assert_eq!(v["dissertation"]["peak_removal_db"][1], 23.0);
        let e = WaveRequest {
            length: -1.0,
            ..Default::default()
        }
        .run()
        .unwrap_err();
        assert!(e.to_string().contains("chamber length"), "{e}");
    }
}
