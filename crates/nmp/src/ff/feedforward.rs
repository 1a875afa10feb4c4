//! A designed feedforward ([`Feedforward`]): the input table on the sample grid, the design
//! model's nominal output at the same samples ([`nominal_output`]) and what the design reports
//! beside them ([`Diagnostics`]).

use super::error::FfError;
use super::method::Method;
use crate::plants::Plant;
use serde::Serialize;

/// A designed feedforward: built by [`Feedforward::new`], which checks the table (finite,
/// lengths, whole frames), and read through its accessors, so that a caller cannot break those
/// invariants (the fields are the crate's).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Feedforward {
    /// The method.
    pub(crate) method: Method,
    /// Sampling period.
    pub(crate) ts: f64,
    /// Index of the first sample: `u[0]` acts on `[k0 T, (k0+1) T)`.
    pub(crate) k0: i64,
    /// Inputs.
    pub(crate) u: Vec<f64>,
    /// The input held after the table.
    pub(crate) u_final: f64,
    /// Nominal output of the design model at the same samples.
    pub(crate) y_nominal: Vec<f64>,
    /// Samples per frame (1 for single-rate methods).
    pub(crate) frame_samples: usize,
    /// Preactuation before `t = 0` \[s\] (positive).
    pub(crate) preactuation_time: f64,
    /// Preview of the reference \[samples\] beyond what preactuation implies.
    pub(crate) preview_samples: usize,
    /// Condition number of the CCF lifted input matrix, where a lifted model is used.
    pub(crate) lifted_condition_number: Option<f64>,
    /// Condition number of the matrix actually factorized (balanced coordinates).
    pub(crate) lifted_condition_number_balanced: Option<f64>,
    /// Shift of the CPMI input \[s\] (cpmi-shifted).
    pub(crate) shift: Option<f64>,
    /// Remarks on the design (defaults taken, truncation).
    pub(crate) notes: Vec<String>,
    /// Where the table was read from, for a table run as it is (`simulate --ff`, `export
    /// --ff`): the run is then labelled [`TABLE_LABEL`], not by `method`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) table: Option<String>,
}

/// The label of a feedforward table run as it is ([`Feedforward::label`]).
pub const TABLE_LABEL: &str = "table";

/// What a design reports beside its input table ([`Feedforward::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Samples per frame (1 for single-rate methods).
    pub frame_samples: usize,
    /// Preactuation before `t = 0` \[s\] (positive).
    pub preactuation_time: f64,
    /// Preview of the reference \[samples\] beyond what preactuation implies.
    pub preview_samples: usize,
    /// Condition number of the CCF lifted input matrix, where a lifted model is used.
    pub lifted_condition_number: Option<f64>,
    /// Condition number of the matrix actually factorized (balanced coordinates).
    pub lifted_condition_number_balanced: Option<f64>,
    /// Shift of the CPMI input \[s\] (cpmi-shifted).
    pub shift: Option<f64>,
    /// Remarks on the design (defaults taken, truncation).
    pub notes: Vec<String>,
}

impl Diagnostics {
    /// A single-rate design's: frames of one sample, `preactuation_time` and `preview_samples`
    /// as given, no lift, no notes.
    pub fn single_rate(preactuation_time: f64, preview_samples: usize) -> Self {
        Self::frames(1, preactuation_time, preview_samples)
    }

    /// A multirate design's on frames of `frame_samples` samples (no condition numbers yet).
    pub fn frames(frame_samples: usize, preactuation_time: f64, preview_samples: usize) -> Self {
        Self {
            frame_samples,
            preactuation_time,
            preview_samples,
            lifted_condition_number: None,
            lifted_condition_number_balanced: None,
            shift: None,
            notes: Vec::new(),
        }
    }

    /// The same with `notes`.
    pub fn with_notes(mut self, notes: Vec<String>) -> Self {
        self.notes = notes;
        self
    }
}

impl Feedforward {
    // accessors: the fields are the crate's, so that the table's invariants hold

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// What the run is called: the method's name, or [`TABLE_LABEL`] for a table read from a
    /// file ([`Feedforward::table_source`]).
    pub fn label(&self) -> &'static str {
        if self.table.is_some() {
            TABLE_LABEL
        } else {
            self.method.name()
        }
    }

    /// The file a table run as it is was read from.
    pub fn table_source(&self) -> Option<&str> {
        self.table.as_deref()
    }

    /// The same feedforward marked as a table read from `source` (labelled [`TABLE_LABEL`]).
    pub fn as_table(mut self, source: impl Into<String>) -> Self {
        self.table = Some(source.into());
        self
    }

    /// The sampling period \\[s\\].
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// The index of the first sample: `u()[0]` acts on `[k0 T, (k0+1) T)`.
    pub fn k0(&self) -> i64 {
        self.k0
    }

    /// The input held after the table.
    pub fn u_final(&self) -> f64 {
        self.u_final
    }

    /// Samples per frame (1 for single-rate methods).
    pub fn frame_samples(&self) -> usize {
        self.frame_samples
    }

    /// Preactuation before `t = 0` \\[s\\] (positive).
    pub fn preactuation_time(&self) -> f64 {
        self.preactuation_time
    }

    /// Preview of the reference \\[samples\\] beyond what preactuation implies.
    pub fn preview_samples(&self) -> usize {
        self.preview_samples
    }

    /// Condition number of the CCF lifted input matrix, where a lifted model is used.
    pub fn lifted_condition_number(&self) -> Option<f64> {
        self.lifted_condition_number
    }

    /// Condition number of the matrix actually factorized (balanced coordinates).
    pub fn lifted_condition_number_balanced(&self) -> Option<f64> {
        self.lifted_condition_number_balanced
    }

    /// Shift of the CPMI input \\[s\\] (cpmi-shifted).
    pub fn shift(&self) -> Option<f64> {
        self.shift
    }

    /// The inputs, one a sample from `k0()`.
    pub fn u(&self) -> &[f64] {
        &self.u
    }

    /// The design model's output at the same samples.
    pub fn y_nominal(&self) -> &[f64] {
        &self.y_nominal
    }

    /// Remarks on the design (defaults taken, truncation).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// The input table, by value.
    pub fn into_u(self) -> Vec<f64> {
        self.u
    }

    /// A design's result: the input table `u` from sample `k0` on (then `u_final`), the design
    /// model's nominal output at the same samples, and its diagnostics. Every design goes through
    /// here, which checks what the simulator and the runtime rely on: a table of at least one
    /// sample, finite inputs and outputs of the same length, frames of at least one sample. A
    /// violation is an internal failure of the method ([`FfError::Internal`]), not a verdict.
    pub fn new(
        method: Method,
        ts: f64,
        k0: i64,
        u: Vec<f64>,
        u_final: f64,
        y_nominal: Vec<f64>,
        diagnostics: Diagnostics,
    ) -> Result<Self, FfError> {
        let bad = |what: String| FfError::Internal(format!("{}: {what}", method.name()));
        if u.is_empty() {
            return Err(bad("the design gave an empty input table".into()));
        }
        if y_nominal.len() != u.len() {
            return Err(bad(format!(
                "{} nominal outputs for {} inputs",
                y_nominal.len(),
                u.len()
            )));
        }
        if let Some(i) = crate::linalg::first_non_finite(&u) {
            return Err(bad(format!(
                "the input is not finite at sample {} (t = {:.6e} s)",
                k0 + i as i64,
                (k0 + i as i64) as f64 * ts
            )));
        }
        if !u_final.is_finite() {
            return Err(bad(format!("the final input {u_final} is not finite")));
        }
        if diagnostics.frame_samples == 0 {
            return Err(bad("frames of zero samples".into()));
        }
        let Diagnostics {
            frame_samples,
            preactuation_time,
            preview_samples,
            lifted_condition_number,
            lifted_condition_number_balanced,
            shift,
            notes,
        } = diagnostics;
        Ok(Self {
            method,
            ts,
            k0,
            u,
            u_final,
            y_nominal,
            frame_samples,
            preactuation_time,
            preview_samples,
            lifted_condition_number,
            lifted_condition_number_balanced,
            shift,
            notes,
            table: None,
        })
    }

    /// Time of table entry `i`.
    pub fn time(&self, i: usize) -> f64 {
        (self.k0 + i as i64) as f64 * self.ts
    }

    /// The input at sample index `k` (0 before the table, `u_final` after).
    pub fn input_at(&self, k: i64) -> f64 {
        if k < self.k0 {
            0.0
        } else {
            self.u
                .get((k - self.k0) as usize)
                .copied()
                .unwrap_or(self.u_final)
        }
    }
}

/// The design-side discrete model (the plant's realization, [`Plant::realization`], under the
/// ZOH) and its nominal output from rest.
pub(crate) fn nominal_output(plant: &Plant, ts: f64, u: &[f64]) -> Result<Vec<f64>, FfError> {
    if plant.delay() > 0.0 {
        let sim =
            crate::lti::ZohSimulator::with_delay(&plant.realization()?, ts, 1, plant.delay())?;
        return Ok(sim.simulate(u, None)?.samples);
    }
    let d = plant.realization()?.c2d_zoh(ts)?;
    let mut x = nalgebra::DVector::zeros(d.order());
    let mut y = Vec::with_capacity(u.len());
    for &uk in u {
        y.push((d.c() * &x)[0] + d.d() * uk);
        x = d.a() * &x + d.b() * uk;
    }
    Ok(y)
}
