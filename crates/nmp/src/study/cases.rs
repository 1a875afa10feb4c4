//! `nmp cases` / `nmp.cases`: Section 2.5's eight zero placements of the stage (Table 2.1's
//! numerators, [`crate::plants::stage_case`]), each with PPTC on the default step in the 2-DOF
//! loop: the preview, preactuation and postactuation each placement needs, as a typed request
//! ([`CasesRequest`]) and record ([`CasesReport`], the JSON contract).

use super::request::DEFAULT_TS;
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use crate::ff::{FfError, Method, Problem, design};
use crate::sim::{SimOptions, metrics, simulate};
use serde::{Deserialize, Serialize};

/// The zero placements of Section 2.5 (`stage-case1` … `stage-case8`).
pub const CASES: std::ops::RangeInclusive<usize> = 1..=8;

/// The fraction of the peak input below which the input counts as at rest: the preactuation
/// starts, and the postactuation ends, where `|u|` (resp. `|u - u_final|`) last exceeds it.
pub const REST_FRACTION: f64 = 1e-9;

/// `nmp cases` / `nmp.cases`: the eight zero placements at one sampling period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CasesRequest {
    /// The sampling period `T_u` \[s\].
    pub ts: f64,
}

impl Default for CasesRequest {
    fn default() -> Self {
        CasesRequest { ts: DEFAULT_TS }
    }
}

/// The record of `nmp cases --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CasesReport {
    /// The sampling period \[s\].
    pub ts: f64,
    /// One record per placement, in order.
    pub cases: Vec<CaseRecord>,
}

/// One zero placement of Section 2.5 with PPTC's run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseRecord {
    /// The case number (1-8).
    pub case: usize,
    /// The plant's name.
    pub plant: String,
    /// The continuous zeros as `[re, im]`.
    pub zeros: Vec<[f64; 2]>,
    /// What the placement needs ([`needs`]).
    pub needs: &'static str,
    /// PPTC's preview samples.
    pub preview_samples: usize,
    /// How long before `t = 0` the input starts \[s\] ([`REST_FRACTION`] of the peak).
    pub preactuation_time: f64,
    /// How long after the motion the input settles \[s\] (the same).
    pub postactuation_time: f64,
    /// The largest error at the frames.
    pub max_error_frames: f64,
    /// The largest error at the samples.
    pub max_error_samples: f64,
    /// The peak feedback input.
    pub max_abs_feedback: f64,
}

/// What a plant with `stable` stable and `unstable` unstable zeros needs of an exact inverse
/// (Section 2.5): the preview `T_r` of the relative degree always, preactuation (and an
/// infinite preview) for unstable zeros, postactuation for stable ones.
pub fn needs(stable: usize, unstable: usize) -> &'static str {
    match (stable, unstable) {
        (0, 0) => "preview T_r only",
        (_, 0) => "preview T_r + postactuation",
        (0, _) => "infinite preview + preactuation",
        _ => "infinite preview + preactuation + postactuation",
    }
}

impl CasesRequest {
    /// Refuses a sampling period that is not a positive number of seconds (in the words of
    /// [`Problem::new`], which checks it for each case).
    pub fn validate(&self) -> Result<(), crate::Error> {
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(FfError::InvalidArgument(format!(
                "sampling period must be positive and finite, got {}",
                self.ts
            ))
            .into());
        }
        Ok(())
    }

    /// Runs the eight cases.
    pub fn run(&self) -> Result<CasesReport, crate::Error> {
        let r = crate::traj::from_spec(crate::traj::DEFAULT_STEP_SPEC)?;
        self.validate()?;
        let mut cases = Vec::with_capacity(CASES.count());
        for case in CASES {
            let plant = crate::plants::stage_case(case)?;
            let p = Problem::new(&plant, &r, self.ts, None)?;
            let fb = design_pid(&plant, p.ts(), DEFAULT_PHASE_MARGIN_DEG)?;
            let ff = design(Method::Pptc, &p)?;
            let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb))?;
            let m = metrics(&p, &tr);
            let umax = ff.u.iter().fold(0.0f64, |x, v| x.max(v.abs()));
            let tol = REST_FRACTION * umax;
            let first =
                ff.u.iter()
                    .position(|v| v.abs() > tol)
                    .map(|i| ff.time(i))
                    .unwrap_or(0.0);
            let last =
                ff.u.iter()
                    .rposition(|v| (v - ff.u_final).abs() > tol)
                    .map(|i| ff.time(i + 1))
                    .unwrap_or(0.0);
            let zeros = plant.zpk().zeros();
            let stable = zeros.iter().filter(|z| z.re < 0.0).count();
            cases.push(CaseRecord {
                case,
                plant: plant.name().to_string(),
                zeros: crate::plants::complex_pairs(zeros),
                needs: needs(stable, zeros.len() - stable),
                preview_samples: ff.preview_samples,
                preactuation_time: (-first).max(0.0),
                postactuation_time: (last - r.end()).max(0.0),
                max_error_frames: m.max_error_frames,
                max_error_samples: m.max_error_samples,
                max_abs_feedback: m.max_abs_feedback,
            });
        }
        Ok(CasesReport { ts: self.ts, cases })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The placements need what Section 2.5 says: unstable zeros preactuation, stable ones
    /// postactuation.
    #[test]
    fn each_placement_needs_what_its_zeros_ask() {
        assert_eq!(needs(0, 0), "preview T_r only");
        assert_eq!(needs(2, 0), "preview T_r + postactuation");
        assert_eq!(needs(0, 1), "infinite preview + preactuation");
        assert_eq!(
            needs(1, 1),
            "infinite preview + preactuation + postactuation"
        );
    }

    /// A sampling period that is not positive is refused before any case runs.
    #[test]
    fn a_bad_sampling_period_is_refused() {
        for ts in [0.0, -1.0, f64::NAN] {
            let e = CasesRequest { ts }.run().unwrap_err().to_string();
            assert!(e.contains("sampling period must be positive"), "{e}");
        }
        let r: CasesRequest = serde_json::from_str("{}").unwrap();
        assert_eq!(r, CasesRequest::default());
    }
}
