//! Chapter 9's comparison (Tables 9.1-9.3) computed on one of our plants.

use super::printed::{TABLES_9, Table9Row};
use crate::control::PidDesign;
use crate::ff::{FfError, Problem, design};
use crate::sim::{SimOptions, metrics, simulate};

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
    let tau = base.dominant_time_constant().ok_or_else(|| {
        FfError::InvalidArgument(format!(
            "{} has no unstable zero: Chapter 9's tables need one (for τ)",
            base.plant.name()
        ))
    })?;
    let mut rows = Vec::with_capacity(TABLES_9.len());
    for printed in TABLES_9 {
        let p = Problem {
            preactuation: printed.preactuation_taus.map(|k| k * tau),
            ..base.clone()
        };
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
        ts: base.ts,
        tau,
        rows,
    })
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
        let fb = design_pid(&plant, p.ts, DEFAULT_PHASE_MARGIN_DEG).unwrap();
        let e = tables(&p, &fb).unwrap_err();
        assert!(e.to_string().contains("no unstable zero"), "{e}");
        for t in ["9.1", "9.2", "9.3"] {
            assert!(TABLES_9.iter().any(|r| r.table == t));
        }
        assert_eq!(TABLES_9.len(), 11);
    }
}
