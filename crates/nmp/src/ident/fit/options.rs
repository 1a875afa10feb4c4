//! The settings of a fit ([`FitOptions`]) and the constants of its rules.

use crate::ident::error::IdentError;
use crate::setting::{SettingError, key};

/// How many poles, or `Auto`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// Chosen on held-out lines.
    Auto,
    /// This many poles besides the integrators.
    Poles(usize),
}

/// How many integrators (poles at the origin), or decided from the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrators {
    /// From the low-frequency slope and phase
    /// ([`estimate_integrators`](super::integrators::estimate_integrators)); with `q` of them
    /// found, `q - 1` integrators and a free real pole (the viscous rigid body) are a candidate
    /// beside `q`.
    Auto,
    /// This many.
    Count(usize),
}

/// The input delay: none, given, or fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayChoice {
    /// Given \[s\] (0: none).
    Fixed(f64),
    /// Fitted where the data show one (the default): every structure is a candidate with a
    /// fitted delay and without one, and the held-out lines decide (a delay is one parameter
    /// more, so it is kept only where it earns its place).
    Auto,
    /// Always fitted (`τ ≥ 0`).
    Fitted,
    /// Fitted as a whole number of samples of this period \[s\] (0 to
    /// [`MAX_DELAY_SAMPLES`]), so that the feedforward designs advance the input by it exactly.
    WholeSamples(f64),
}

/// The largest delay [`DelayChoice::WholeSamples`] tries, in samples.
pub const MAX_DELAY_SAMPLES: usize = 6;

/// How the lines are weighted against each other (the module docs compare them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Weighting {
    /// By the total error level: the spread over periods and the nonlinear distortion, from
    /// the scatter of a pilot fit's residuals over neighbouring lines (the default).
    #[default]
    Total,
    /// By the spread over periods alone.
    Spread,
    /// Every line alike.
    Uniform,
}

impl Weighting {
    /// `total`, `spread` or `uniform`.
    pub fn parse(s: &str) -> Result<Self, IdentError> {
        match s.trim() {
            "total" => Ok(Weighting::Total),
            "spread" => Ok(Weighting::Spread),
            "uniform" => Ok(Weighting::Uniform),
            other => Err(SettingError::new(
                "weights",
                key("weights") + format!(" must be total, spread or uniform, got '{other}'"),
            )
            .into()),
        }
    }

    /// Its name in the request.
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Total => "total",
            Weighting::Spread => "spread",
            Weighting::Uniform => "uniform",
        }
    }
}

/// Settings of `fit`.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Integrators (poles at the origin, fixed), or decided from the data.
    pub integrators: Integrators,
    /// Poles besides the integrators.
    pub order: Order,
    /// Zeros (`None`: every count from 0 to the number of poles is tried, the model strictly
    /// proper).
    pub zeros: Option<usize>,
    /// The delay.
    pub delay: DelayChoice,
    /// The largest number of poles `auto` tries.
    pub max_poles: usize,
    /// The band \[Hz\] every root other than the integrators must lie in (`None`: from
    /// 1/[`BAND_BELOW`] of the lowest line to [`BAND_ABOVE`] times the highest).
    pub band: Option<(f64, f64)>,
    /// How the lines are weighted.
    pub weighting: Weighting,
}

/// The default band reaches this factor below the lowest measured line.
pub const BAND_BELOW: f64 = 20.0;
/// The default band reaches this factor above the highest measured line.
pub const BAND_ABOVE: f64 = 4.0;
/// Two roots closer than this, relative to the larger modulus, are a near-cancelling pair
/// (pole and zero) or a split of one pole (two poles): an implausible structure.
pub const MIN_ROOT_SEPARATION: f64 = 0.05;
/// The held-out lines are every `FOLDS`-th line, each of the `FOLDS` offsets in turn.
pub const FOLDS: usize = 4;
/// The most rounds of weights, search and choice [`Weighting::Total`] takes for the weights to
/// come from the structure chosen with them (the module docs).
pub const MAX_WEIGHT_ROUNDS: usize = 4;
/// A real pole below this fraction of the lowest line acts as an integrator on every line
/// (it changes the response there by less than this, relative) and is counted as one.
pub const AT_THE_ORIGIN: f64 = 1e-3;

impl FitOptions {
    /// Refuses settings no fit takes, before any data is read: more than 4 integrators, a
    /// given delay that is negative or not finite, a delay in whole samples of a period that
    /// is not positive, a band that is not `0 < from < to`.
    pub fn check(&self) -> Result<(), IdentError> {
        if !(1..=24).contains(&self.max_poles) {
            return Err(SettingError::new(
                "max_order",
                key("max_order")
                    + format!(
                        " {}: the structure search needs at least 1 pole and takes at most 24",
                        self.max_poles
                    ),
            )
            .into());
        }
        if let Integrators::Count(q) = self.integrators
            && q > 4
        {
            return Err(IdentError::InvalidArgument(format!(
                "{q} integrators: at most 4"
            )));
        }
        if let DelayChoice::Fixed(t) = self.delay {
            if t < 0.0 {
                return Err(IdentError::InvalidArgument(format!(
                    "a negative delay ({t} s) has no meaning: the model's input delay is a number of seconds >= 0 (0: none), or fitted"
                )));
            }
            if !t.is_finite() {
                return Err(IdentError::InvalidArgument(format!(
                    "the delay must be a finite number of seconds >= 0, got {t}"
                )));
            }
        }
        if let DelayChoice::WholeSamples(t) = self.delay
            && !(t.is_finite() && t > 0.0)
        {
            return Err(IdentError::InvalidArgument(format!(
                "the sampling period of a delay in whole samples must be positive, got {t}"
            )));
        }
        if let Some((a, b)) = self.band
            && !(a.is_finite() && b.is_finite() && a > 0.0 && b > a)
        {
            return Err(SettingError::new(
                "band",
                key("band") + format!(" {a}:{b}: needs 0 < FROM_HZ < TO_HZ"),
            )
            .into());
        }
        Ok(())
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            integrators: Integrators::Auto,
            order: Order::Auto,
            zeros: None,
            delay: DelayChoice::Auto,
            max_poles: 6,
            band: None,
            weighting: Weighting::Total,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A given delay below zero is refused as one, before any data is looked at.
    #[test]
    fn a_negative_delay_is_refused_by_the_settings() {
        let opts = |delay| FitOptions {
            delay,
            ..FitOptions::default()
        };
        assert!(opts(DelayChoice::Fixed(0.0)).check().is_ok());
        assert!(opts(DelayChoice::Auto).check().is_ok());
        let e = opts(DelayChoice::Fixed(-1.0))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a negative delay (-1 s)"), "{e}");
        let e = opts(DelayChoice::Fixed(f64::NAN))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("finite"), "{e}");
        assert!(opts(DelayChoice::WholeSamples(-4e-4)).check().is_err());
        let too_many = FitOptions {
            integrators: Integrators::Count(5),
            ..FitOptions::default()
        };
        assert!(too_many.check().is_err());
    }
}
