//! The largest tracking error against the preactuation time (Figs. 3.7, 9.1), in parallel
//! (rayon; each point is independent, so the result does not depend on the thread count), and
//! the exponential fit of the truncated PPTC error (Section 3.4).

use crate::control::PidDesign;
use crate::ff::{FfError, Method, Problem, design};
use crate::sim::{SimOptions, metrics, simulate};
use rayon::prelude::*;

/// One point of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// The method.
    pub method: Method,
    /// The preactuation asked \[s\].
    pub asked: f64,
    /// The largest error on the samples (NaN where the bounds cannot be met: a gap).
    pub max_error: f64,
    /// The largest error at the frames after the preactuation (NaN alike).
    pub max_error_after_preactuation: f64,
    /// The preactuation actually used \[s\] (whole frames).
    pub preactuation_time: f64,
}

/// Every method at every preactuation time of `times`, in the 2-DOF loop with `feedback`, in
/// the order method-major; `progress` is called once a point is done (from any thread). An
/// infeasible point (mintime with too short a window) is a gap (NaN), any other error stops
/// the sweep, naming the method and time.
pub fn sweep(
    base: &Problem,
    methods: &[Method],
    times: &[f64],
    feedback: &PidDesign,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, FfError> {
    let jobs: Vec<(Method, f64)> = methods
        .iter()
        .flat_map(|m| times.iter().map(move |t| (*m, *t)))
        .collect();
    let results: Vec<Result<SweepPoint, FfError>> = jobs
        .par_iter()
        .map(|&(method, t)| {
            let p = base.clone().with_preactuation(Some(t))?;
            let gap = SweepPoint {
                method,
                asked: t,
                max_error: f64::NAN,
                max_error_after_preactuation: f64::NAN,
                preactuation_time: t,
            };
            let out = match design(method, &p) {
                Err(FfError::Infeasible(_)) => Ok(gap),
                Err(e) => Err(FfError::InvalidArgument(format!(
                    "{} at {t} s: {e}",
                    method.name()
                ))),
                Ok(ff) => simulate(&p, &ff, &SimOptions::with_feedback(feedback)).map(|tr| {
                    let x = metrics(&p, &tr);
                    SweepPoint {
                        max_error: x.max_error_samples,
                        max_error_after_preactuation: x.max_error_after_preactuation,
                        preactuation_time: ff.preactuation_time,
                        ..gap
                    }
                }),
            };
            progress();
            out
        })
        .collect();
    results.into_iter().collect()
}

/// Least-squares line `ln e = slope x + intercept` through the points with `e > floor`:
/// `(slope, intercept, points used)`, `None` with fewer than two.
pub fn exponential_fit(points: &[(f64, f64)], floor: f64) -> Option<(f64, f64, usize)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(_, e)| *e > floor && e.is_finite())
        .map(|(x, e)| (*x, e.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    Some((slope, my - slope * mx, pts.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_an_exponential_and_skips_the_floor() {
        let pts: Vec<(f64, f64)> = (0..8)
            .map(|i| (i as f64, (-0.94 * i as f64 - 7.45).exp()))
            .chain([(9.0, 1e-30)])
            .collect();
        let (slope, intercept, used) = exponential_fit(&pts, 1e-20).unwrap();
        assert!((slope + 0.94).abs() < 1e-12 && (intercept + 7.45).abs() < 1e-12);
        assert_eq!(used, 8);
        assert!(exponential_fit(&pts[..1], 0.0).is_none());
    }
}
