//! The report's experiments, chapter by chapter (`nmp reproduce`, and the page of `nmp compare
//! --report`): every table row puts the dissertation's printed value ([`crate::printed`]) beside
//! ours, and every figure is data ([`Figure`]: curves, a Bode plot, a pole-zero map) that the
//! CLI renders as SVG and HTML and the Python package hands to its user as arrays.
//!
//! One function per chapter ([`chapter2`], [`chapters3to5`], [`chapter6`], [`chapter7`],
//! [`chapter8`]), each in its own file; [`chapters`] runs them all and [`comparison_page`] builds
//! the page of one comparison. Everything runs on the models the library embeds, so a failure
//! here is an internal one, not a verdict on a user's input.

mod ch2;
mod ch3;
mod ch6;
mod ch7;
mod ch8;
pub mod learning;
pub mod page;
pub mod robustness;

pub use ch2::chapter2;
pub use ch3::chapters3to5;
pub use ch6::chapter6;
pub use ch7::chapter7;
pub use ch8::chapter8;
pub use learning::{chapter_learning, learning_page};
pub use page::{Block, BodeCurve, BoxStats, Chapter, Curve, Figure, Plot, ReportRow, Scale, TS};
pub use robustness::{chapter_robustness, robustness_page};

use crate::Error;
use crate::control::PidDesign;
use crate::ff::{Feedforward, Method, Problem};
use crate::sim::compare::Comparison;
use page::{margins_text, trace_figures};

/// A chapter's experiment.
pub type ChapterFn = fn() -> Result<Chapter, Error>;

/// The chapters of `nmp reproduce` with a short name each (for progress), in order.
pub const CHAPTERS: [(&str, ChapterFn); 7] = [
    ("Chapter 2", chapter2),
    ("Chapters 3-5, 9", chapters3to5),
    ("Chapter 6", chapter6),
    ("Chapter 7", chapter7),
    ("Chapter 8", chapter8),
    ("Robustness", chapter_robustness),
    ("Learning from trials", chapter_learning),
];

/// What the report does not reproduce, and why.
pub fn not_reproduced() -> Chapter {
    Chapter::new(
        "not-reproduced",
        "What is not reproduced",
        "Table 1.2 (plate sizes of display manufacturing) and Table 2.1 (a qualitative comparison of NPZI, ZPETC and ZMETC) hold no experiment; Table 8.1 lists symbols and Table 8.2 the wave-model parameters, which we use as given. Every experimental row (Tables 2.2, 3.1, 7.1-7.3, Fig. 8.14(d)) was measured on the dissertation's hardware, and its simulation rows of Tables 2.2, 3.1 and 9.1-9.3 on identified models it does not print: those rows carry our value on the printed models beside it, with a note.",
    )
}

/// Every chapter of the report ([`CHAPTERS`], then [`not_reproduced`]); `progress` is called
/// with each chapter's name before it runs.
pub fn chapters(mut progress: impl FnMut(&str)) -> Result<Vec<Chapter>, Error> {
    let mut out = Vec::with_capacity(CHAPTERS.len() + 1);
    for (name, f) in CHAPTERS {
        progress(name);
        out.push(f()?);
    }
    out.push(not_reproduced());
    Ok(out)
}

/// The page of one comparison (`nmp compare --report DIR`): the table of the largest errors
/// (with `dissertation(method)`'s printed value beside ours where there is one) and the
/// output, error and input plots of every method that ran.
pub fn comparison_page(
    p: &Problem,
    traj: &str,
    comparison: &Comparison,
    feedback: &PidDesign,
    dissertation: &dyn Fn(Method) -> Option<f64>,
) -> Result<Chapter, Error> {
    let mut sec = Chapter::new(
        "compare",
        "Comparison of feedforward methods",
        format!(
            "{} with {traj}, Tu = {} s, PID feedback: {}.",
            p.plant().name(),
            p.ts(),
            margins_text(feedback)
        ),
    );
    let unit = p.plant().units().output.clone();
    let mut table = Vec::new();
    for r in &comparison.rows {
        let m = r.ff.method;
        table.push(ReportRow::new(
            "compare",
            &format!("{} max |e| at the samples", m.name()),
            dissertation(m),
            Some(r.metrics.max_error_samples),
            &unit,
            &format!(
                "intersample {:.4e}, peak |u| {:.4e}, preactuation {:.4} s",
                r.metrics.max_error_intersample, r.metrics.max_abs_input, r.ff.preactuation_time
            ),
        ));
    }
    for s in &comparison.skipped {
        table.push(ReportRow::new(
            "compare",
            &format!("{} (not run)", s.method.name()),
            None,
            None,
            &unit,
            &s.reason,
        ));
    }
    sec.table("Largest tracking error per method", table);
    let ffs: Vec<Feedforward> = comparison.rows.iter().map(|r| r.ff.clone()).collect();
    trace_figures(&mut sec, p, &ffs, feedback, "compare", "")?;
    Ok(sec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_their_relative_difference() {
        let r = ReportRow::new("2.2", "x", Some(2.0), Some(3.0), "m", "n");
        assert!((r.difference_relative.unwrap() - 0.5).abs() < 1e-15);
        assert!(
            ReportRow::new("2.2", "q", Some(2.0), None, "m", "n")
                .difference_relative
                .is_none()
        );
        assert!(
            ReportRow::new("2.2", "q", Some(0.0), Some(1.0), "m", "n")
                .difference_relative
                .is_none()
        );
    }

    #[test]
    fn a_chapter_lists_its_rows_and_figures_in_order() {
        let mut c = Chapter::new("x", "X: y", "intro");
        c.table(
            "t",
            vec![ReportRow::new("a", "q1", None, Some(1.0), "", "")],
        );
        c.figure(
            "f.svg",
            "cap",
            Plot::lines("t", "x", "y", vec![], (Scale::Linear, Scale::Log)),
        );
        c.table(
            "u",
            vec![ReportRow::new("b", "q2", None, Some(2.0), "", "")],
        );
        let q: Vec<&str> = c.rows().map(|r| r.quantity.as_str()).collect();
        assert_eq!(q, ["q1", "q2"]);
        assert_eq!(
            c.figures().map(|f| f.file.as_str()).collect::<Vec<_>>(),
            ["f.svg"]
        );
        assert_eq!(c.blocks.len(), 4);
    }
}
