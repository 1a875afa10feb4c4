//! `nmp fit`: a model fitted to a measured frequency response, a request ([`FitRequest`]) and
//! its record ([`FitReport`]). The fit is [`crate::ident::fit()`] (the docs of [`crate::ident`]
//! say how: the structures tried, the rules of a plausible model, the weights and the
//! uncertainty).

use crate::ident::{
    self, Candidate, DelayChoice, Fit, FitErrors, FitOptions, FittedModel, IdentError,
    IntegratorEstimate, Integrators, Mode, Order, UNCERTAINTY_QUANTILE, UncertaintyPoint,
    Weighting, WeightsFrom,
};
use crate::setting::{SettingError, key, text};
use serde::Serialize;

/// `nmp fit` / `nmp.fit`: a model fitted to a measured FRF ([`ident::fit()`]), from a file of
/// `nmp frf --out` / `--json` (`frf`) or from a measurement ([`super::frf::FrfRequest`]'s keys).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct FitRequest {
    /// A measured FRF: the CSV of `nmp frf --out` or the JSON of `nmp frf --json` (instead of
    /// `data`).
    pub frf: Option<std::path::PathBuf>,
    /// The measurement the FRF is computed from.
    #[serde(flatten)]
    pub data: super::frf::FrfRequest,
    /// Integrators (poles at the origin): `auto` (from the low-frequency slope and phase) or a
    /// count.
    pub integrators: String,
    /// Poles besides the integrators, or `auto` (chosen on held-out lines).
    pub order: String,
    /// Zeros (`None`: every count up to the poles is tried).
    pub zeros: Option<usize>,
    /// The largest number of poles `auto` tries.
    pub max_order: usize,
    /// Input delay: `auto` (fitted where the held-out lines ask for one), `fitted` (always
    /// fitted, >= 0), `samples` (fitted as whole samples of `ts`) or seconds (0: none).
    pub delay: String,
    /// Sampling period \[s\] of `delay = samples` (and at which the CLI's report shows the
    /// discrete zeros).
    pub ts: f64,
    /// The band `[from_hz, to_hz]` every root but the integrators must lie in (`None`: from
    /// 1/20 of the lowest line to 4 times the highest).
    pub band: Option<[f64; 2]>,
    /// How the lines are weighted: `total` (the spread over periods and the nonlinear
    /// distortion), `spread` or `uniform`.
    pub weights: String,
    /// A second measurement with the same columns (or a second FRF file, where `frf` is given)
    /// on which the chosen model is validated.
    pub validate: Option<std::path::PathBuf>,
}

impl Default for FitRequest {
    fn default() -> Self {
        let opts = FitOptions::default();
        FitRequest {
            frf: None,
            data: super::frf::FrfRequest::default(),
            integrators: "auto".into(),
            order: "auto".into(),
            zeros: opts.zeros,
            max_order: opts.max_poles,
            delay: "auto".into(),
            ts: super::request::DEFAULT_TS,
            band: None,
            weights: "total".into(),
            validate: None,
        }
    }
}

/// The result of a [`FitRequest`].
#[derive(Debug, Clone)]
pub struct FitStudy {
    /// The record (the `fit` contract).
    pub report: FitReport,
    /// The fit.
    pub fit: Fit,
    /// The lines fitted.
    pub data: ident::FitData,
    /// The lines of the validation measurement, where one was given.
    pub validation: Option<ident::FitData>,
    /// The model's name: the FRF file's stem, or `INPUT to OUTPUT`.
    pub name: String,
    /// The input's name (`u` from an FRF file).
    pub input: String,
    /// The output's name (`y` from an FRF file).
    pub output: String,
}

/// The fit's errors in the record: over every line, and held out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitSummary {
    /// Over every line.
    #[serde(flatten)]
    pub errors: FitErrors,
    /// The median relative error of the lines when held out ([`FOLDS`](ident::FOLDS)-fold).
    pub holdout_median_relative_error: Option<f64>,
}

/// A band of frequencies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// From \[Hz\].
    pub from_hz: f64,
    /// To \[Hz\].
    pub to_hz: f64,
}

/// The record of `nmp fit --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The model.
    pub model: FittedModel,
    /// Its errors over every line, and held out.
    pub fit: FitSummary,
    /// The chosen model's errors on the validation measurement's lines (`validate`).
    pub validation: Option<FitErrors>,
    /// The model's uncertainty `W(f)`: a bound on `|P/P_model - 1|`
    /// ([`uncertainty_of`](ident::uncertainty_of)).
    pub uncertainty: Vec<UncertaintyPoint>,
    /// The quantile `W` states.
    pub uncertainty_quantile: f64,
    /// The band the roots were held to.
    pub band: Band,
    /// The measured lines' band.
    pub measured_band: Band,
    /// What the lowest lines say about the integrators.
    pub integrator_estimate: IntegratorEstimate,
    /// How the lines were weighted (`total`, `spread`, `uniform`).
    pub weights: &'static str,
    /// The structure whose fit gave the weights (`total`; null otherwise), the rounds it took
    /// and whether it is the one chosen.
    pub weights_from: Option<WeightsFrom>,
    /// Complex pole pairs, by frequency.
    pub resonances: Vec<Mode>,
    /// Complex zero pairs, by frequency.
    pub antiresonances: Vec<Mode>,
    /// Poles less zeros.
    pub relative_degree: usize,
    /// Integrators.
    pub integrators: usize,
    /// Zeros in the right half plane `[re, im]` \[rad/s\].
    pub unstable_zeros: Vec<[f64; 2]>,
    /// The lines fitted.
    pub lines: usize,
    /// How the structure was chosen.
    pub criterion: String,
    /// The structures tried.
    pub candidates: Vec<Candidate>,
    /// What the data do not determine.
    pub notes: Vec<String>,
}

impl FitReport {
    /// The record of `f` fitted to `data`, validated on `validation` where given.
    pub fn new(f: &Fit, data: &ident::FitData, validation: Option<&ident::FitData>) -> Self {
        FitReport {
            model: f.model.clone(),
            fit: FitSummary {
                errors: f.fit,
                holdout_median_relative_error: f.holdout_median_relative_error,
            },
            validation: validation.map(|v| FitErrors::of(&f.relative_errors_on(v))),
            uncertainty: f.uncertainty.clone(),
            uncertainty_quantile: UNCERTAINTY_QUANTILE,
            band: Band {
                from_hz: f.band.0,
                to_hz: f.band.1,
            },
            measured_band: Band {
                from_hz: data.hz[0],
                to_hz: data.hz[data.hz.len() - 1],
            },
            integrator_estimate: f.integrator_estimate,
            weights: f.weighting.name(),
            weights_from: f.weights_from.clone(),
            resonances: f.resonances.clone(),
            antiresonances: f.antiresonances.clone(),
            relative_degree: f.relative_degree,
            integrators: f.integrators,
            unstable_zeros: f.unstable_zeros.clone(),
            lines: data.hz.len(),
            criterion: f.criterion.clone(),
            candidates: f.candidates.clone(),
            notes: f.notes.clone(),
        }
    }
}

impl FitRequest {
    /// The settings of the fit, refused before any data is read: the integrators, the order,
    /// the delay, the sampling period, the weights, then [`FitOptions::check`].
    pub fn validate(&self) -> Result<FitOptions, IdentError> {
        let count = |k: &'static str, s: &str, what: &str| -> Result<Option<usize>, IdentError> {
            match s {
                "auto" => Ok(None),
                s => s.parse().map(Some).map_err(|_| {
                    let m = if s.parse::<f64>().is_ok_and(|v| v < 0.0) {
                        key(k)
                            + format!(
                                " {s}: a negative number of {what}; give a count of {what} or 'auto'"
                            )
                    } else {
                        key(k) + format!(" must be a number of {what} or 'auto', got '{s}'")
                    };
                    SettingError::new(k, m).into()
                }),
            }
        };
        let order = count("order", &self.order, "poles")?.map_or(Order::Auto, Order::Poles);
        let integrators = count("integrators", &self.integrators, "integrators")?
            .map_or(Integrators::Auto, Integrators::Count);
        let delay = match self.delay.as_str() {
            "auto" => DelayChoice::Auto,
            "fitted" => DelayChoice::Fitted,
            "samples" => DelayChoice::WholeSamples(self.ts),
            s => DelayChoice::Fixed(s.parse().map_err(|_| {
                IdentError::from(SettingError::new(
                    "delay",
                    key("delay")
                        + format!(" must be seconds, 'auto', 'fitted' or 'samples', got '{s}'"),
                ))
            })?),
        };
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(SettingError::new(
                "ts",
                key("ts") + format!(" must be a positive number of seconds, got {}", self.ts),
            )
            .into());
        }
        if self.frf.is_some() && self.data.data.is_some() {
            return Err(SettingError::new(
                "data",
                text("give a measured FRF (")
                    + key("frf")
                    + ") or a measurement ("
                    + key("data")
                    + "), not both",
            )
            .into());
        }
        let opts = FitOptions {
            integrators,
            order,
            zeros: self.zeros,
            delay,
            max_poles: self.max_order,
            band: self.band.map(|[a, b]| (a, b)),
            weighting: Weighting::parse(&self.weights)?,
        };
        opts.check()?;
        Ok(opts)
    }

    /// Checks the settings, reads the data and fits.
    pub fn run(&self) -> Result<FitStudy, IdentError> {
        let opts = self.validate()?;
        let (data, name, input, output) = match &self.frf {
            Some(p) => (
                ident::FitData::from_path(p)?,
                p.file_stem()
                    .map_or("model".into(), |s| s.to_string_lossy().into_owned()),
                "u".to_string(),
                "y".to_string(),
            ),
            None => {
                let m = self.data.run()?;
                let name = format!("{} to {}", m.input, m.output);
                (ident::FitData::from_frf(&m.frf), name, m.input, m.output)
            }
        };
        // the validation measurement is read (and refused) before the fit's time is spent
        let validation = match (&self.validate, &self.frf) {
            (None, _) => None,
            (Some(v), Some(_)) => Some(ident::FitData::from_path(v)?),
            (Some(v), None) => {
                let req = super::frf::FrfRequest {
                    data: Some(v.clone()),
                    ..self.data.clone()
                };
                Some(ident::FitData::from_frf(&req.run()?.frf))
            }
        };
        let f = ident::fit(&data, &opts)?;
        let report = FitReport::new(&f, &data, validation.as_ref());
        if let (Some(v), Some(path)) = (&report.validation, &self.validate)
            && !(v.median_relative_error.is_finite() && v.max_relative_error.is_finite())
        {
            return Err(SettingError::new(
                "validate",
                text(format!(
                    "{}: the model's errors on the validation measurement (",
                    path.display()
                )) + key("validate")
                    + format!(
                        ") are not finite (median {}, largest {}): its response is zero or not a number at some line",
                        v.median_relative_error, v.max_relative_error
                    ),
            )
            .into());
        }
        Ok(FitStudy {
            report,
            fit: f,
            data,
            validation,
            name,
            input,
            output,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fit request refuses its settings before it reads any data, in the CLI's words, and
    /// one read from nothing is its default.
    #[test]
    fn a_fit_request_refuses_its_settings_first() {
        let r: FitRequest = serde_json::from_str("{}").unwrap();
        assert_eq!(r, FitRequest::default());
        let refusal = |r: FitRequest| r.run().unwrap_err().to_string();
        let e = refusal(FitRequest {
            order: "-2".into(),
            ..Default::default()
        });
        assert!(e.contains("a negative number of poles"), "{e}");
        let e = refusal(FitRequest {
            delay: "soon".into(),
            ..Default::default()
        });
        assert!(e.contains("`delay` must be seconds"), "{e}");
        let e = refusal(FitRequest {
            ts: 0.0,
            ..Default::default()
        });
        assert!(e.contains("`ts` must be a positive"), "{e}");
        // the settings pass; then the data is asked for
        assert!(refusal(FitRequest::default()).contains("`data`"));
    }
}
