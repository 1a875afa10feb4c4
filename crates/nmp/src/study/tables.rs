//! Chapter 9's comparison (Tables 9.1-9.3) computed on one of our plants: [`tables`], and the
//! study `nmp tables` / `nmp.tables` as a typed request ([`TablesRequest`]) and record
//! ([`TablesReport`], the JSON contract).

use super::request::{ControllerSource, DEFAULT_PLANT, FeedbackSettings, Resolved, Setup};
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, PidDesign};
use crate::ff::{FfError, Method, Problem, design};
use crate::printed::{TABLES_9, Table9Row};
use crate::sim::{SimOptions, metrics, simulate};
use serde::{Deserialize, Serialize};

/// What a row gave on our plant.
#[derive(Debug, Clone, PartialEq)]
pub enum TableOutcome {
    /// Designed and run in the loop.
    Ran {
        /// The largest error on the samples (PPTC's: between the frames, as the table's).
        max_error: f64,
        /// The preactuation used \[s\].
        preactuation_time: f64,
    },
    /// The method does not apply with the row's settings ([`FfError::is_not_applicable`]).
    Refused(String),
}

/// One row of [`tables`].
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// The dissertation's row.
    pub printed: Table9Row,
    /// Ours.
    pub outcome: TableOutcome,
}

/// The result of [`tables`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tables {
    /// The sampling period used \[s\].
    pub ts: f64,
    /// τ, the time constant of the slowest unstable zero \[s\].
    pub tau: f64,
    /// Every row of Tables 9.1-9.3.
    pub rows: Vec<TableRow>,
}

/// Every row of Tables 9.1-9.3 ([`TABLES_9`]) on `base`'s plant and reference in the loop with
/// `feedback`, each method given the row's preactuation (in τ). Needs an unstable zero.
pub fn tables(base: &Problem, feedback: &PidDesign) -> Result<Tables, FfError> {
    let tau = base
        .dominant_time_constant()
        .ok_or_else(|| no_unstable_zero(base))?;
    let mut rows = Vec::with_capacity(TABLES_9.len());
    for printed in TABLES_9 {
        let p = base
            .clone()
            .with_preactuation(printed.preactuation_taus.map(|k| k * tau))?;
        let ff = match design(printed.method, &p) {
            Ok(ff) => ff,
            // a method whose default bounds cannot be met on this plant is reported, not fatal
            Err(e) if e.is_not_applicable() => {
                rows.push(TableRow {
                    printed,
                    outcome: TableOutcome::Refused(e.to_string()),
                });
                continue;
            }
            Err(FfError::Internal(m)) => {
                return Err(FfError::Internal(format!("{}: {m}", printed.method.name())));
            }
            Err(e) => {
                return Err(FfError::InvalidArgument(format!(
                    "{}: {e}",
                    printed.method.name()
                )));
            }
        };
        let tr = simulate(&p, &ff, &SimOptions::with_feedback(feedback))?;
        let m = metrics(&p, &tr);
        let max_error = m.table_error(printed.method);
        rows.push(TableRow {
            printed,
            outcome: TableOutcome::Ran {
                max_error,
                preactuation_time: ff.preactuation_time,
            },
        });
    }
    Ok(Tables {
        ts: base.ts(),
        tau,
        rows,
    })
}

/// What [`TablesReport::note`] says of the printed figures.
pub const TABLES_NOTE: &str = "the dissertation's figures come from its identified 6th-order model (Fig. 4.1), which it does not print";

/// `nmp tables` / `nmp.tables`: Tables 9.1-9.3 on one plant ([`tables`]), in the loop with the
/// automatic PID at the default phase margin or the user's controller.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TablesRequest {
    /// Plant (default `stage-case8`; it needs an unstable zero, for τ), reference, sampling
    /// period.
    #[serde(flatten)]
    pub setup: Setup,
    /// The user's controller (`None`: the automatic PID at the default phase margin).
    pub controller: Option<ControllerSource>,
}

/// The result of a [`TablesRequest`].
#[derive(Debug, Clone)]
pub struct Tabulated {
    /// The record (the `tables` contract).
    pub report: TablesReport,
    /// The rows as computed.
    pub tables: Tables,
    /// The plant and reference.
    pub setup: Resolved,
}

impl TablesRequest {
    /// Runs the tables: the plant is refused without an unstable zero before the feedback is
    /// designed.
    pub fn run(&self) -> Result<Tabulated, crate::Error> {
        let setup = self.setup.resolve(Some(DEFAULT_PLANT))?;
        let base = setup.problem(None)?;
        if base.dominant_time_constant().is_none() {
            return Err(no_unstable_zero(&base).into());
        }
        let fb = FeedbackSettings {
            controller: self.controller.clone(),
            phase_margin: DEFAULT_PHASE_MARGIN_DEG,
        }
        .design(&setup.plant, base.ts())?;
        let tables = tables(&base, &fb)?;
        let report = TablesReport {
            plant: setup.plant.name().to_string(),
            traj: setup.traj.clone(),
            ts: tables.ts,
            tau: tables.tau,
            rows: tables
                .rows
                .iter()
                .map(|r| TableRecord::new(r, tables.tau))
                .collect(),
            note: TABLES_NOTE,
        };
        Ok(Tabulated {
            report,
            tables,
            setup,
        })
    }
}

/// The record of `nmp tables --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TablesReport {
    /// The plant's name.
    pub plant: String,
    /// The reference's spec.
    pub traj: String,
    /// The sampling period used \[s\].
    pub ts: f64,
    /// τ, the time constant of the slowest unstable zero \[s\].
    pub tau: f64,
    /// One row per row of Tables 9.1-9.3.
    pub rows: Vec<TableRecord>,
    /// Where the printed figures come from ([`TABLES_NOTE`]).
    pub note: &'static str,
}

/// One row of a [`TablesReport`]: the printed row and ours, or why the method was refused.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableRecord {
    /// `"9.1"`, `"9.2"` or `"9.3"`.
    pub table: &'static str,
    /// The method.
    pub method: Method,
    /// The printed largest error \[m\].
    pub dissertation_max_error: f64,
    /// Why the method does not apply with the row's settings (absent where it ran).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
    /// Our run (absent where refused).
    #[serde(flatten)]
    pub ran: Option<TableRun>,
}

/// Our run of a row of Tables 9.1-9.3 beside the printed columns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableRun {
    /// Our largest error ([`crate::sim::Metrics::table_error`]).
    pub max_error: f64,
    /// `(ours - printed) / printed`.
    pub difference_relative: f64,
    /// The preactuation used \[s\].
    pub preactuation_time: f64,
    /// The same in units of τ.
    pub preactuation_tau: f64,
    /// The printed preview column.
    pub preview: &'static str,
    /// The printed preactuation column.
    pub preactuation: &'static str,
    /// The printed perfect-tracking column.
    pub perfect_tracking: &'static str,
}

impl TableRecord {
    /// The record of `row`, τ being `tau`.
    pub fn new(row: &TableRow, tau: f64) -> Self {
        let d = &row.printed;
        let (refused, ran) = match &row.outcome {
            TableOutcome::Refused(why) => (Some(why.clone()), None),
            TableOutcome::Ran {
                max_error,
                preactuation_time,
            } => (
                None,
                Some(TableRun {
                    max_error: *max_error,
                    difference_relative: (max_error - d.max_error) / d.max_error,
                    preactuation_time: *preactuation_time,
                    preactuation_tau: preactuation_time / tau,
                    preview: d.preview,
                    preactuation: d.preactuation,
                    perfect_tracking: d.perfect_tracking,
                }),
            ),
        };
        TableRecord {
            table: d.table,
            method: d.method,
            dissertation_max_error: d.max_error,
            refused,
            ran,
        }
    }
}

/// The refusal of a plant without an unstable zero.
fn no_unstable_zero(base: &Problem) -> FfError {
    FfError::InvalidArgument(format!(
        "{} has no unstable zero: Chapter 9's tables need one (for τ)",
        base.plant().name()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};

    #[test]
    fn a_plant_without_unstable_zeros_is_refused_and_the_printed_rows_are_all_there() {
        let plant = crate::plants::from_spec("ch6").unwrap();
        let r = crate::traj::default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let fb = design_pid(&plant, p.ts(), DEFAULT_PHASE_MARGIN_DEG).unwrap();
        let e = tables(&p, &fb).unwrap_err();
        assert!(e.to_string().contains("no unstable zero"), "{e}");
        for t in ["9.1", "9.2", "9.3"] {
            assert!(TABLES_9.iter().any(|r| r.table == t));
        }
        assert_eq!(TABLES_9.len(), 11);
        let e = TablesRequest {
            setup: Setup::on("ch6"),
            ..Default::default()
        }
        .run()
        .unwrap_err();
        assert!(e.to_string().contains("no unstable zero"), "{e}");
    }

    /// A refused row carries `refused` and none of a run's keys; a row that ran the reverse.
    #[test]
    fn a_refused_row_has_only_its_keys() {
        let printed = TABLES_9[0];
        let refused = TableRecord::new(
            &TableRow {
                printed,
                outcome: TableOutcome::Refused("no".into()),
            },
            0.01,
        );
        let v = serde_json::to_value(&refused).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert_eq!(
            keys,
            ["dissertation_max_error", "method", "refused", "table"]
        );
        let ran = TableRecord::new(
            &TableRow {
                printed,
                outcome: TableOutcome::Ran {
                    max_error: 2.0 * printed.max_error,
                    preactuation_time: 0.02,
                },
            },
            0.01,
        );
        let v = serde_json::to_value(&ran).unwrap();
        assert!(v.get("refused").is_none());
        assert_eq!(v["difference_relative"], 1.0);
        assert_eq!(v["preactuation_tau"], 2.0);
        assert_eq!(v["method"], printed.method.name());
    }
}
