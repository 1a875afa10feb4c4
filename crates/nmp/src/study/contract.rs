//! The problem settings shared by the studies ([`Limits`], [`set_until`]) and the preactuation
//! times of a sweep ([`sweep_times`]). The studies of the loop (simulate, design, compare,
//! advise, sweep, robust) are typed requests and records in `study::request`; the
//! computations of `nmp mrff`, `nmp wave` and `nmp pneumatic` with their records are in their
//! own modules (`study::mrff`, `study::wave`, `study::pneumatic`).

use crate::ff::{FfError, Problem};
use crate::setting::{SettingError, key, text};

/// The preactuation times of a sweep: `count` points evenly from `from` to `to`, in seconds or
/// (`in_tau`) in units of the dominant unstable zero's time constant of `base`. Refuses
/// `from <= 0`, `to < from`, `count = 0`, and `in_tau` on a plant without unstable zeros.
pub fn sweep_times(
    base: &Problem,
    from: f64,
    to: f64,
    count: usize,
    in_tau: bool,
) -> Result<Vec<f64>, FfError> {
    if !(from.is_finite() && to.is_finite() && from > 0.0 && to >= from && count >= 1) {
        return Err(SettingError::new(
            "preactuation",
            key("preactuation")
                + format!(" needs 0 < FROM ≤ TO and COUNT ≥ 1, got {from}:{to}:{count}"),
        )
        .into());
    }
    let unit = if in_tau {
        base.dominant_time_constant().ok_or_else(|| {
            FfError::from(SettingError::new(
                "in_tau",
                text(format!(
                    "{} has no unstable zero, so no τ: give the preactuation in seconds with ",
                    base.plant().name()
                )) + key("in_tau")
                    + " false",
            ))
        })?
    } else {
        1.0
    };
    Ok((0..count)
        .map(|i| {
            let x = if count == 1 {
                from
            } else {
                from + (to - from) * i as f64 / (count - 1) as f64
            };
            x * unit
        })
        .collect())
}

/// Frame length of the multirate methods, bounds and objective of the constrained methods (the
/// CLI's `--frame-samples`, `--redundancy`, `--mode`, `--umax` … `--objective`; flattened into
/// the requests of `study::request`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Limits {
    /// Samples per frame `N >= n` of the multirate methods (default: the design's choice).
    pub frame_samples: Option<usize>,
    /// FPPTC's redundancy `n_r` (3.10).
    pub redundancy: usize,
    /// The mode the modal schemes make exact: 0 the slowest.
    pub mode: usize,
    /// Upper input bound.
    pub umax: Option<f64>,
    /// Lower input bound (default: `-umax`).
    pub umin: Option<f64>,
    /// Upper output bound.
    pub ymax: Option<f64>,
    /// Lower output bound.
    pub ymin: Option<f64>,
    /// Largest `|error|` (sets `emin = -emax` unless `emin` is given).
    pub emax: Option<f64>,
    /// Lower error bound.
    pub emin: Option<f64>,
    /// Objective of the regeneration: `e1`, `e2`, `einf`, `du`.
    pub objective: String,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            frame_samples: None,
            redundancy: crate::ff::fpptc::DEFAULT_REDUNDANCY,
            mode: 0,
            umax: None,
            umin: None,
            ymax: None,
            ymin: None,
            emax: None,
            emin: None,
            objective: "einf".into(),
        }
    }
}

impl Limits {
    /// Applies the frame length, bounds and objective to `p`; refuses inconsistent bounds and
    /// unknown objectives.
    pub fn apply(&self, p: &mut Problem) -> Result<(), FfError> {
        // the bounds as given first, so that a refusal names the one the user set (a NaN
        // umax is not reported as its mirror umin)
        let given = crate::ff::optimal::Constraints {
            umax: self.umax,
            umin: self.umin,
            ymax: self.ymax,
            ymin: self.ymin,
            emax: self.emax,
            emin: self.emin,
        };
        given.validate()?;
        let limited = p
            .clone()
            .with_frame_samples(self.frame_samples)
            .with_settings(crate::ff::MethodSettings {
                fpptc_redundancy: self.redundancy,
                modal_mode: self.mode,
            })
            .with_constraints(crate::ff::optimal::Constraints {
                umin: given.umin.or(given.umax.map(|u| -u)),
                emin: given.emin.or(given.emax.map(|e| -e)),
                ..given
            })?;
        *p = limited.with_objective(crate::ff::optimal::Objective::parse(&self.objective)?);
        Ok(())
    }
}

/// Ends the simulated window of `p` at `until` \[s\], which must lie after the motion
/// ([`Problem::with_t_stop`]).
pub fn set_until(p: &mut Problem, until: f64) -> Result<(), FfError> {
    *p = p.clone().with_t_stop(until)?;
    Ok(())
}
