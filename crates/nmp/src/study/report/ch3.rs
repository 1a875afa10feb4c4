//! Chapters 3-5 and 9: finite preactuation, minimum-time preactuation and no preactuation on
//! the fine stage (Tables 9.1-9.3 and 3.1, Figs. 3.7-3.8, 4.3-4.9, 9.1).

use super::page::{Chapter, Curve, Plot, ReportRow, Scale, TS};
use crate::Error;
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use crate::ff::{FfError, Method, Problem, design};
use crate::plants::from_spec;
use crate::printed::{TABLE_3_1, TABLE_3_1_PREACTUATION_TAUS};
use crate::sim::{SimOptions, metrics, simulate};
use crate::study::{TableOutcome, tables};

/// Tables 9.1-9.3 and 3.1 on `stage-case8`, the largest error against the preactuation time of
/// the truncated and finite-preactuation methods (Figs. 3.7, 9.1) and the inputs of PPTC,
/// minimum-time preactuation and FPPTC (Figs. 3.8, 4.3-4.9).
pub fn chapters3to5() -> Result<Chapter, Error> {
    let mut sec = Chapter::new(
        "ch3",
        "Chapters 3-5 and 9: finite preactuation, minimum time, no preactuation",
        "Tables 9.1-9.3 on stage-case8 (the dissertation's figures come from its identified 6th-order model of Fig. 4.1, which it does not print), and the largest error against the preactuation time (Figs. 3.7, 9.1).",
    );
    let plant = from_spec("stage-case8")?;
    let r = crate::traj::default_step();
    let base = Problem::new(&plant, &r, TS, None)?;
    let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG)?;
    let t9 = tables(&base, &fb)?;
    let tau = t9.tau;
    let mut out = Vec::new();
    for row in &t9.rows {
        let d = &row.printed;
        let quantity = format!("{} max |e|", d.method.name());
        out.push(match &row.outcome {
            TableOutcome::Refused(why) => ReportRow::new(
                d.table,
                &quantity,
                Some(d.max_error),
                None,
                "m",
                &format!("refused on our model: {why}"),
            ),
            TableOutcome::Ran {
                max_error,
                preactuation_time,
            } => ReportRow::new(
                d.table,
                &quantity,
                Some(d.max_error),
                Some(*max_error),
                "m",
                &format!(
                    "preactuation {:.2} τ; dissertation: identified 6th-order model (not printed)",
                    preactuation_time / tau
                ),
            ),
        });
    }
    sec.table("Tables 9.1-9.3", out);
    // Table 3.1: the finite-preactuation methods at 2.4 τ
    let at = TABLE_3_1_PREACTUATION_TAUS;
    let mut t31 = Vec::new();
    for row in TABLE_3_1 {
        let p = base.clone().with_preactuation(Some(at * tau))?;
        let ours = run_not_applicable_as_none(
            row.method,
            &p,
            |p, tr| metrics(p, tr).max_error_samples,
            &fb,
        )?;
        t31.push(ReportRow::new("3.1", &format!("{} max |e| at {at} τ (simulation)", row.method.name()), Some(row.simulation), ours, "m",
            "dissertation: identified 8th-order model (not printed); its window 0.04-0.06 s, ours the whole run"));
        t31.push(ReportRow::new(
            "3.1",
            &format!("{} max |e| at {at} τ (experiment)", row.method.name()),
            Some(row.experiment),
            None,
            "m",
            "experiment on the dissertation's hardware",
        ));
    }
    sec.table(format!("Table 3.1: finite preactuation at {at} τ"), t31);
    // truncation curves
    let grid: Vec<f64> = (1..=12).map(|k| 0.5 * k as f64).collect();
    let mut curves = Vec::new();
    for m in [
        Method::PptcTruncated,
        Method::CpmiTruncated,
        Method::Tsa,
        Method::Fpptc,
    ] {
        use rayon::prelude::*;
        let pts = grid
            .par_iter()
            .map(|&k| {
                let p = base.clone().with_preactuation(Some(k * tau))?;
                Ok(run_not_applicable_as_none(
                    m,
                    &p,
                    |p, tr| metrics(p, tr).max_error_samples,
                    &fb,
                )?
                .map(|e| (k, e)))
            })
            .collect::<Result<Vec<Option<(f64, f64)>>, Error>>()?;
        let pts: Vec<(f64, f64)> = pts.into_iter().flatten().collect();
        curves.push(Curve::new(
            m.name(),
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
        ));
    }
    sec.figure(
        "fig3_7_truncation.svg",
        "Figs. 3.7 and 9.1: largest tracking error against the preactuation time, in units of τ.",
        Plot::lines(
            "Error against preactuation, stage-case8",
            "preactuation [τ]",
            "max |r - y| [m]",
            curves,
            (Scale::Linear, Scale::Log),
        ),
    );
    // the minimum-time input against PPTC's (Figs. 4.3-4.9)
    let mut inputs = Vec::new();
    for m in [Method::Pptc, Method::Mintime, Method::Fpptc] {
        let p = base.for_method(m, Some(at * tau));
        match design(m, &p) {
            Ok(ff) => {
                let t: Vec<f64> = (0..ff.u.len()).map(|i| ff.time(i)).collect();
                inputs.push(Curve::new(m.name(), t, ff.u.clone()));
            }
            Err(e) if e.is_not_applicable() => {}
            Err(e) => return Err(e.into()),
        }
    }
    sec.figure(
        "fig4_3_inputs.svg",
        "Figs. 3.8, 4.3-4.9: feedforward inputs of PPTC (infinite preactuation), minimum-time preactuation under PPTC's peak input, and FPPTC at 2.4 τ.",
        Plot::lines(
            "Feedforward inputs, stage-case8",
            "time [s]",
            "u_ff [N]",
            inputs,
            (Scale::Linear, Scale::Linear),
        ),
    );
    Ok(sec)
}

/// Designs `m` for `p`, runs it in the loop with `fb` and returns `score` of the run; `None`
/// where the method does not apply ([`FfError::is_not_applicable`]), any other failure an error.
fn run_not_applicable_as_none(
    m: Method,
    p: &Problem,
    score: impl Fn(&Problem, &crate::sim::Trace) -> f64,
    fb: &crate::control::PidDesign,
) -> Result<Option<f64>, Error> {
    let ff = match design(m, p) {
        Ok(ff) => ff,
        Err(e) if e.is_not_applicable() => return Ok(None),
        Err(FfError::Internal(msg)) => {
            return Err(FfError::Internal(format!("{}: {msg}", m.name())).into());
        }
        Err(e) => return Err(e.into()),
    };
    let tr = simulate(p, &ff, &SimOptions::with_feedback(fb))?;
    Ok(Some(score(p, &tr)))
}
