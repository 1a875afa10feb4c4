//! Chapter 9's decision guide made executable. For the preactuation the user can afford, the
//! dissertation recommends (Section 9, "strategies for compensating unstable zeros"):
//!
//! - infinite (long enough) preactuation: PPTC;
//! - finite preactuation: FPPTC;
//! - minimum-time preactuation under input/output limits: minimum-time PPTC;
//! - no preactuation: the optimal regeneration without preactuation (optmrff).
//!
//! [`advise`] designs every candidate of the budget's class (and the classic baselines) on the
//! user's plant and move, simulates each in the 2-DOF loop, and reports the predicted error,
//! peak input and preactuation of each; the recommendation is the guide's method if it meets
//! the limits, otherwise the candidate with the smallest error that does, and none if no
//! candidate does.

use crate::control::PidDesign;
use crate::ff::{FfError, Method, Problem, design};
use crate::sim::{SimOptions, metrics, simulate};

/// One candidate of [`advise`] (serialized as the `advise` record's `candidates[]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AdviceCandidate {
    /// The method.
    pub method: Method,
    /// Its largest error on the intersample grid in the loop, if it was designed.
    pub max_error: Option<f64>,
    /// Its peak input, if it was designed.
    pub peak_input: Option<f64>,
    /// Its preactuation \[s\], if it was designed.
    pub preactuation_time: Option<f64>,
    /// Whether it was designed within the budget and meets the limits.
    pub meets_limits: bool,
    /// Why it was refused or is outside the budget.
    pub refused: Option<String>,
}

/// The result of [`advise`].
#[derive(Debug, Clone, PartialEq)]
pub struct Advice {
    /// The budget's class: `"unlimited preactuation"`, `"finite preactuation"` or
    /// `"no preactuation"`.
    pub class: &'static str,
    /// Chapter 9's method for the class.
    pub guide: Method,
    /// The recommendation: the guide if it meets the limits, else the smallest error that does.
    pub recommendation: Option<Method>,
    /// Why, in one sentence.
    pub reason: String,
    /// The candidate with the smallest error within the limits, where that is not the
    /// recommendation.
    pub smallest_error: Option<Method>,
    /// Every candidate, the guide's first.
    pub candidates: Vec<AdviceCandidate>,
}

/// The guide of Chapter 9 for preactuation `budget` \[s\] (`None`: unlimited, `Some(0)`: none)
/// on `base` in the loop with `feedback`, within the input bound `umax` and the error bound
/// `emax` where given.
pub fn advise(
    base: &Problem,
    feedback: &PidDesign,
    budget: Option<f64>,
    umax: Option<f64>,
    emax: Option<f64>,
) -> Result<Advice, FfError> {
    if let Some(b) = budget.filter(|b| !(b.is_finite() && *b >= 0.0)) {
        return Err(FfError::InvalidArgument(format!(
            "the preactuation budget must be a non-negative number of seconds, got {b}"
        )));
    }
    let (class, guide, methods): (&'static str, Method, Vec<Method>) = match budget {
        None => (
            "unlimited preactuation",
            Method::Pptc,
            vec![Method::Pptc, Method::Cpmi, Method::Zpetc],
        ),
        Some(0.0) => (
            "no preactuation",
            Method::Optmrff,
            vec![Method::Optmrff, Method::Zpetc, Method::Npzi, Method::Zmetc],
        ),
        Some(_) => (
            "finite preactuation",
            Method::Fpptc,
            vec![
                Method::Fpptc,
                Method::PptcTruncated,
                Method::Tsa,
                Method::CpmiTruncated,
                Method::Mintime,
                Method::Zpetc,
            ],
        ),
    };
    let mut cands = Vec::new();
    for m in methods {
        let p = base.for_method(m, budget);
        let mut c = match design(m, &p) {
            Ok(ff) => {
                let tr = simulate(&p, &ff, &SimOptions::with_feedback(feedback))?;
                let x = metrics(&p, &tr);
                let over = budget.is_some_and(|b| ff.preactuation_time > b + 0.5 * p.ts());
                AdviceCandidate {
                    method: m,
                    max_error: Some(x.max_error_intersample),
                    peak_input: Some(x.max_abs_input),
                    preactuation_time: Some(ff.preactuation_time),
                    meets_limits: false,
                    refused: over.then(|| {
                        format!(
                            "needs {:.4} s of preactuation, beyond the budget",
                            ff.preactuation_time
                        )
                    }),
                }
            }
            Err(e) => AdviceCandidate {
                method: m,
                max_error: None,
                peak_input: None,
                preactuation_time: None,
                meets_limits: false,
                refused: Some(e.to_string()),
            },
        };
        c.meets_limits = c.refused.is_none()
            && c.max_error.is_some()
            && umax.is_none_or(|u| c.peak_input.unwrap_or(f64::INFINITY) <= u * (1.0 + 1e-9))
            && emax.is_none_or(|e| c.max_error.unwrap_or(f64::INFINITY) <= e);
        cands.push(c);
    }
    let guide_ok = cands
        .iter()
        .find(|c| c.method == guide)
        .is_some_and(|c| c.meets_limits);
    // the smallest predicted error among the candidates that meet the limits
    let smallest = cands
        .iter()
        .filter(|c| c.meets_limits)
        .min_by(|x, y| {
            x.max_error
                .unwrap_or(f64::INFINITY)
                .total_cmp(&y.max_error.unwrap_or(f64::INFINITY))
        })
        .map(|c| c.method);
    let pick = if guide_ok { Some(guide) } else { smallest };
    let reason = match (pick, guide_ok) {
        (Some(m), true) => format!(
            "{class}: Chapter 9 recommends {}, and it meets the limits",
            m.name()
        ),
        (Some(m), false) => format!(
            "{class}: Chapter 9 recommends {}, which does not meet the limits here; {} has the smallest error of those that do",
            guide.name(),
            m.name()
        ),
        (None, _) => format!("{class}: no candidate meets the limits on this plant and move"),
    };
    Ok(Advice {
        class,
        guide,
        recommendation: pick,
        reason,
        smallest_error: smallest.filter(|m| Some(*m) != pick),
        candidates: cands,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};

    #[test]
    fn unlimited_preactuation_recommends_pptc_and_a_bad_budget_is_refused() {
        let plant = crate::plants::from_spec("stage-case8").unwrap();
        let r = crate::traj::default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let fb = design_pid(&plant, p.ts(), DEFAULT_PHASE_MARGIN_DEG).unwrap();
        let a = advise(&p, &fb, None, None, None).unwrap();
        assert_eq!(a.guide, Method::Pptc);
        assert_eq!(a.recommendation, Some(Method::Pptc));
        assert!(a.candidates.iter().all(|c| c.meets_limits), "{a:?}");
        // an error bound below PPTC's predicted error: nothing meets it
        let a = advise(&p, &fb, None, None, Some(1e-12)).unwrap();
        assert_eq!(a.recommendation, None);
        assert!(matches!(
            advise(&p, &fb, Some(-1.0), None, None),
            Err(FfError::InvalidArgument(_))
        ));
    }
}
