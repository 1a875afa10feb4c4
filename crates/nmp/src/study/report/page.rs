//! The pieces of a report page: table rows beside the printed values ([`ReportRow`]), figures
//! as data ([`Figure`], [`Plot`]), the chapter that holds them ([`Chapter`]), and the trace
//! figures every chapter draws the same way.

use crate::Error;
use crate::control::PidDesign;
use crate::ff::{Feedforward, Problem};
use crate::lti::freq::unwrapped_phase_deg;
use crate::sim::{SimOptions, simulate};
use num_complex::Complex64;
use serde::Serialize;

/// The sampling period of the report's stage experiments (the dissertation's `T_u = 400 µs`).
pub const TS: f64 = 400e-6;

/// One row of a reproduced table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportRow {
    /// Table or figure of the dissertation.
    pub table: String,
    /// What is compared.
    pub quantity: String,
    /// The dissertation's value, if it prints one for a model we have.
    pub dissertation: Option<f64>,
    /// Ours.
    pub ours: Option<f64>,
    /// Unit of both.
    pub unit: String,
    /// `(ours - dissertation)/dissertation`.
    pub difference_relative: Option<f64>,
    /// Why a value is missing, or what the comparison means.
    pub note: String,
}

impl ReportRow {
    /// A row; the relative difference is computed where both values exist (and the printed one
    /// is not zero).
    pub fn new(
        table: &str,
        quantity: &str,
        dissertation: Option<f64>,
        ours: Option<f64>,
        unit: &str,
        note: &str,
    ) -> Self {
        let difference_relative = match (dissertation, ours) {
            (Some(d), Some(o)) if d != 0.0 => Some((o - d) / d),
            _ => None,
        };
        Self {
            table: table.into(),
            quantity: quantity.into(),
            dissertation,
            ours,
            unit: unit.into(),
            difference_relative,
            note: note.into(),
        }
    }
}

/// Axis scale of a line plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Linear.
    Linear,
    /// Logarithmic (non-positive values are left out).
    Log,
}

/// One curve of a line plot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curve {
    /// Legend label (a curve whose label starts with a method's name is drawn in its colour).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
}

impl Curve {
    /// A curve from its label and points.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
        }
    }
}

/// One curve of a Bode plot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodeCurve {
    /// Legend label.
    pub label: String,
    /// Frequencies \[Hz\].
    pub hz: Vec<f64>,
    /// Magnitude \[dB\].
    pub magnitude_db: Vec<f64>,
    /// Phase \[deg\], unwrapped along the frequencies.
    pub phase_deg: Vec<f64>,
}

impl BodeCurve {
    /// The curve of a frequency response `values` on the frequencies `hz`.
    pub fn of_response(label: impl Into<String>, hz: Vec<f64>, values: &[Complex64]) -> Self {
        Self {
            label: label.into(),
            magnitude_db: values.iter().map(|g| 20.0 * g.norm().log10()).collect(),
            phase_deg: unwrapped_phase_deg(values),
            hz,
        }
    }
}

/// What a figure draws.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Plot {
    /// Curves on axes of the given scales.
    Lines {
        /// Title.
        title: String,
        /// Label of the abscissa.
        x_label: String,
        /// Label of the ordinate.
        y_label: String,
        /// The curves.
        curves: Vec<Curve>,
        /// Scales of the abscissa and the ordinate.
        scales: (Scale, Scale),
    },
    /// Magnitude over phase against a logarithmic frequency axis.
    Bode {
        /// Title.
        title: String,
        /// The curves.
        curves: Vec<BodeCurve>,
    },
    /// Box plots of distributions on one axis, a box per entry (the robustness study's errors
    /// per method).
    Boxes {
        /// Title.
        title: String,
        /// Label of the ordinate.
        y_label: String,
        /// The boxes, left to right.
        boxes: Vec<BoxStats>,
        /// Scale of the ordinate.
        scale: Scale,
    },
    /// Poles and zeros in the z-plane with the unit circle.
    PoleZero {
        /// Title.
        title: String,
        /// Poles as `(re, im)`.
        poles: Vec<(f64, f64)>,
        /// Zeros as `(re, im)`.
        zeros: Vec<(f64, f64)>,
    },
}

impl Plot {
    /// A line plot.
    pub fn lines(
        title: &str,
        x_label: &str,
        y_label: &str,
        curves: Vec<Curve>,
        scales: (Scale, Scale),
    ) -> Self {
        Plot::Lines {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            curves,
            scales,
        }
    }
}

/// The figures of one box: the box from the first to the third quartile with the median, the
/// whiskers from the minimum to the maximum, marks at the 90th and 99th percentiles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxStats {
    /// Label (a method's name draws the box in its colour).
    pub label: String,
    /// Smallest value.
    pub min: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub max: f64,
}

impl BoxStats {
    /// The figures of the finite values of `values` (NaN everywhere if there are none).
    pub fn of(label: impl Into<String>, values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let q = |q: f64| crate::stats::quantile(&v, q);
        BoxStats {
            label: label.into(),
            min: q(0.0),
            q1: q(0.25),
            median: q(0.5),
            q3: q(0.75),
            p90: q(0.9),
            p99: q(0.99),
            max: q(1.0),
        }
    }
}

/// A figure of the report: its file name, caption and data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// File name of the rendered figure (`.svg`).
    pub file: String,
    /// Caption.
    pub caption: String,
    /// What it draws.
    pub plot: Plot,
}

/// One block of a chapter, in reading order.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Block {
    /// A paragraph.
    Text {
        /// The text.
        text: String,
    },
    /// A table of rows.
    Table {
        /// Caption.
        caption: String,
        /// Rows.
        rows: Vec<ReportRow>,
    },
    /// A figure.
    Figure(Figure),
}

/// A chapter (a section of the report).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Chapter {
    /// Anchor of the section (`ch2`, …).
    pub id: &'static str,
    /// Title.
    pub title: &'static str,
    /// Its blocks, in reading order.
    pub blocks: Vec<Block>,
}

impl Chapter {
    /// An empty chapter that opens with `intro`.
    pub fn new(id: &'static str, title: &'static str, intro: impl Into<String>) -> Self {
        Self {
            id,
            title,
            blocks: vec![Block::Text { text: intro.into() }],
        }
    }

    /// Appends a paragraph.
    pub fn text(&mut self, text: impl Into<String>) {
        self.blocks.push(Block::Text { text: text.into() });
    }

    /// Appends a table.
    pub fn table(&mut self, caption: impl Into<String>, rows: Vec<ReportRow>) {
        self.blocks.push(Block::Table {
            caption: caption.into(),
            rows,
        });
    }

    /// Appends a figure.
    pub fn figure(&mut self, file: impl Into<String>, caption: impl Into<String>, plot: Plot) {
        self.blocks.push(Block::Figure(Figure {
            file: file.into(),
            caption: caption.into(),
            plot,
        }));
    }

    /// Every table row, in order.
    pub fn rows(&self) -> impl Iterator<Item = &ReportRow> {
        self.blocks.iter().flat_map(|b| match b {
            Block::Table { rows, .. } => rows.as_slice(),
            _ => &[],
        })
    }

    /// Every figure, in order.
    pub fn figures(&self) -> impl Iterator<Item = &Figure> {
        self.blocks.iter().filter_map(|b| match b {
            Block::Figure(f) => Some(f),
            _ => None,
        })
    }
}

/// `"37.0° phase margin at 9.87 Hz"`: the feedback's margins in words (Table 2.2's PID).
pub(crate) fn margins_text(fb: &PidDesign) -> String {
    format!(
        "{:.1}° phase margin at {:.2} Hz",
        fb.margins.phase_margin_deg.unwrap_or(f64::NAN),
        fb.margins.gain_crossover_rad_s.unwrap_or(f64::NAN) / std::f64::consts::TAU
    )
}

/// The output, tracking-error and input plots of a set of designs on one problem, in the loop
/// with `fb`, on the intersample grid (at most about 3000 points per curve).
pub(crate) fn trace_figures(
    sec: &mut Chapter,
    p: &Problem,
    ffs: &[Feedforward],
    fb: &PidDesign,
    prefix: &str,
    caption: &str,
) -> Result<(), Error> {
    let mut err_curves = Vec::new();
    let mut u_curves = Vec::new();
    let mut y_curves = Vec::new();
    for ff in ffs {
        let tr = simulate(p, ff, &SimOptions::with_feedback(fb))?;
        let dt = tr.ts / tr.substeps as f64;
        let t: Vec<f64> = (0..tr.y_fine.len())
            .map(|j| tr.k0 as f64 * tr.ts + j as f64 * dt)
            .collect();
        let every = (t.len() / 3000).max(1);
        let thin = |v: &[f64]| -> Vec<f64> { v.iter().step_by(every).copied().collect() };
        let e: Vec<f64> = tr
            .y_fine
            .iter()
            .zip(&tr.r_fine)
            .map(|(y, r)| (r - y).abs())
            .collect();
        err_curves.push(Curve::new(ff.method.name(), thin(&t), thin(&e)));
        if y_curves.is_empty() {
            y_curves.push(Curve::new("reference", thin(&t), thin(&tr.r_fine)));
        }
        y_curves.push(Curve::new(ff.method.name(), thin(&t), thin(&tr.y_fine)));
        let tu: Vec<f64> = (0..tr.u_ff.len()).map(|i| tr.time(i)).collect();
        let u: Vec<f64> = tr.u_ff.iter().zip(&tr.u_fb).map(|(a, b)| a + b).collect();
        u_curves.push(Curve::new(ff.method.name(), tu, u));
    }
    let units = p.plant().units();
    let name = p.plant().name();
    let lin = (Scale::Linear, Scale::Linear);
    sec.figure(
        format!("{prefix}_outputs.svg"),
        format!("{caption}reference and output y on the intersample grid, per method."),
        Plot::lines(
            &format!("Reference and output, {name}"),
            "time [s]",
            &format!("y [{}]", units.output),
            y_curves,
            lin,
        ),
    );
    sec.figure(
        format!("{prefix}_errors.svg"),
        format!("{caption}tracking error |r - y| on the intersample grid, per method (log scale)."),
        Plot::lines(
            &format!("Tracking error, {name}"),
            "time [s]",
            &format!("|r - y| [{}]", units.output),
            err_curves,
            (Scale::Linear, Scale::Log),
        ),
    );
    sec.figure(
        format!("{prefix}_inputs.svg"),
        format!("{caption}plant input u = u_ff + u_fb per method."),
        Plot::lines(
            &format!("Plant input, {name}"),
            "time [s]",
            &format!("u [{}]", units.input),
            u_curves,
            lin,
        ),
    );
    Ok(())
}
