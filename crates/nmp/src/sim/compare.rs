//! Every method on one problem in the 2-DOF loop, side by side (Table 2.2's comparison, `nmp
//! compare`), and the orderings of the dissertation's tables among them.

use crate::control::PidDesign;
use crate::ff::{Feedforward, FfError, Method, Problem, Skipped, design};
use crate::sim::{Metrics, SimOptions, metrics, simulate};
use serde::Serialize;

/// One method of a comparison: its design and the metrics of its 2-DOF run.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareRow {
    /// The design.
    pub ff: Feedforward,
    /// The metrics of the run in the loop.
    pub metrics: Metrics,
}

/// The result of [`compare`].
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The methods that ran, in the order asked.
    pub rows: Vec<CompareRow>,
    /// The methods that do not apply ([`FfError::is_not_applicable`]).
    pub skipped: Vec<Skipped>,
}

impl Comparison {
    /// The row of `method`, if it ran.
    pub fn row(&self, method: Method) -> Option<&CompareRow> {
        self.rows.iter().find(|r| r.ff.method == method)
    }

    /// Whether Table 2.2's ordering of the approximate inverses, ZPETC < NPZI < ZMETC < FB
    /// only (largest error at the samples), holds among the methods that ran.
    pub fn table_2_2_ordering(&self) -> Ordering {
        self.ordering(&[Method::Zpetc, Method::Npzi, Method::Zmetc, Method::FbOnly])
    }

    /// Whether Table 3.1's ordering FPPTC < truncated PPTC < TSA (same preactuation) holds
    /// among the methods that ran; not applicable (`holds: None`) on a plant without unstable
    /// zeros, where the three need no preactuation and coincide.
    pub fn table_3_1_ordering(&self, p: &Problem) -> Ordering {
        if p.dominant_time_constant().is_none() {
            return Ordering {
                holds: None,
                verdict: "not applicable: the plant has no unstable continuous-time zero (unstable sampled zeros need no preactuation), so the finite-preactuation methods need none and coincide".into(),
            };
        }
        self.ordering(&[Method::Fpptc, Method::PptcTruncated, Method::Tsa])
    }

    /// Whether the largest errors at the samples increase along `order` among the methods that
    /// ran (checked where at least two did).
    pub fn ordering(&self, order: &[Method]) -> Ordering {
        let vals: Vec<(Method, f64)> = order
            .iter()
            .filter_map(|&m| self.row(m).map(|r| (m, r.metrics.max_error_samples)))
            .collect();
        let broken: Vec<String> = vals
            .windows(2)
            .filter(|w| w[0].1 >= w[1].1)
            .map(|w| {
                format!(
                    "{} ({:.3e}) is not below {} ({:.3e})",
                    w[0].0.name(),
                    w[0].1,
                    w[1].0.name(),
                    w[1].1
                )
            })
            .collect();
        let verdict = if vals.len() < 2 {
            "not checked (fewer than two of these methods)".to_string()
        } else if broken.is_empty() {
            "holds".to_string()
        } else {
            format!("does not hold: {}", broken.join("; "))
        };
        Ordering {
            holds: Some(vals.len() >= 2 && broken.is_empty()),
            verdict,
        }
    }
}

/// Whether an ordering of the methods' errors holds ([`Comparison::ordering`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Ordering {
    /// Whether it holds (`false` also where fewer than two of the methods ran); `None` where it
    /// does not apply.
    pub holds: Option<bool>,
    /// In words, naming the pairs out of order.
    pub verdict: String,
}

/// Designs every method of `methods` for `p` and simulates it in the 2-DOF loop with
/// `feedback`. The finite-preactuation methods ([`Method::finite_preactuation`]) share the
/// budget `finite_preactuation` (`None`: 2.4 τ, Table 3.1); the others take their own default.
/// A method that does not apply to the plant is reported in [`Comparison::skipped`]; any other
/// error stops the comparison.
pub fn compare(
    p: &Problem,
    methods: &[Method],
    feedback: &PidDesign,
    finite_preactuation: Option<f64>,
) -> Result<Comparison, FfError> {
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for &method in methods {
        let pm = p.for_method(method, finite_preactuation);
        match design(method, &pm) {
            Ok(ff) => {
                let tr = simulate(&pm, &ff, &SimOptions::with_feedback(feedback))?;
                let m = metrics(&pm, &tr);
                rows.push(CompareRow { ff, metrics: m });
            }
            Err(e) if e.is_not_applicable() => skipped.push(Skipped {
                method,
                reason: e.to_string(),
            }),
            Err(e) => return Err(e),
        }
    }
    Ok(Comparison { rows, skipped })
}
