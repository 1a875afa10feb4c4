//! Feedforward tables as files: what `nmp design --out` writes and `simulate --ff`, `export
//! --ff` and `learn` read ([`FeedforwardTable`]), and a trial measured on the machine
//! ([`MeasuredTrial`]).

use super::error::FfError;
use super::feedforward::{Diagnostics, Feedforward};
use super::method::Method;

/// A feedforward table on the samples: what `nmp design --out` writes (`t,u,y_nominal`), and
/// what the learning from a measured trial writes for the next one.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedforwardTable {
    /// The first sample's index (`t = k0 Ts`).
    pub k0: i64,
    /// The sampling period \[s\].
    pub ts: f64,
    /// The feedforward input at each sample (held after the last).
    pub u: Vec<f64>,
    /// The nominal output the feedback tracks (held after the last).
    pub y_nominal: Vec<f64>,
}

/// The first sample index of the times `t` at period `ts`, refused unless they are the samples
/// `k0, k0 + 1, …` (within 1e-6 of a period) and finite.
fn sample_times(t: &[f64], ts: f64, source: &str) -> Result<i64, FfError> {
    let bad = |m: String| FfError::InvalidArgument(format!("{source}: {m}"));
    let Some(&t0) = t.first() else {
        return Err(bad("no samples".into()));
    };
    let k0 = (t0 / ts).round();
    for (i, &ti) in t.iter().enumerate() {
        let want = (k0 + i as f64) * ts;
        if !ti.is_finite() || (ti - want).abs() > 1e-6 * ts {
            return Err(bad(format!(
                "line {}: t = {ti} s is not the sample {} of Ts = {ts} s (t = {want} s): the times must be the samples one after another",
                i + 2,
                k0 as i64 + i as i64
            )));
        }
    }
    Ok(k0 as i64)
}

/// The largest magnitude a value of a table or a trial may have, the bound of every record
/// ([`crate::ident::MAX_VALUE`]): beyond it its square (the norms of the learning law, the RMS of
/// the metrics) overflows double precision, and no actuator or sensor gives such a number.
pub const MAX_TABLE_VALUE: f64 = crate::ident::MAX_VALUE;

/// Refuses a trial that does not cover the feedforward's samples exactly from its first one to
/// its last (a trial stopped mid-move, one started late or early, a single row: the next
/// table would be cut to the trial, or hold values the trial never measured), with both ranges.
pub fn check_coverage(
    ff: &FeedforwardTable,
    trial: &MeasuredTrial,
    ff_path: &std::path::Path,
    trial_path: &std::path::Path,
) -> Result<(), FfError> {
    let ff_last = ff.k0 + ff.u.len() as i64 - 1;
    let trial_last = trial.k0 + trial.error.len() as i64 - 1;
    if trial.k0 == ff.k0 && trial_last >= ff_last {
        return Ok(());
    }
    let range = |k0: i64, last: i64, n: usize| {
        format!(
            "t = {} to {} s ({})",
            crate::fmt::seconds(k0 as f64 * ff.ts),
            crate::fmt::seconds(last as f64 * ff.ts),
            crate::fmt::count(n, "sample", "samples")
        )
    };
    let why = if trial.k0 != ff.k0 {
        "a trial starts on the feedforward's first sample"
    } else {
        "a trial covers the feedforward to its last sample (a run stopped mid-move cannot say what the rest of the table did)"
    };
    Err(FfError::InvalidArgument(format!(
        "the trial '{}' covers {}, the feedforward '{}' {}: {why}",
        trial_path.display(),
        range(trial.k0, trial_last, trial.error.len()),
        ff_path.display(),
        range(ff.k0, ff_last, ff.u.len()),
    )))
}

impl FeedforwardTable {
    /// Reads `t,u,y_nominal` (the CSV of `nmp design --out`) at period `ts`; the record
    /// refuses a value that is not finite or beyond [`MAX_TABLE_VALUE`], naming its line.
    pub fn from_csv_str(text: &str, source: &str, ts: f64) -> Result<Self, crate::Error> {
        let rec = crate::ident::Record::from_csv_str(text, source)?;
        let col = |name: &str| -> Result<Vec<f64>, crate::Error> { Ok(rec.column(name)?.to_vec()) };
        let t = col("t")?;
        Ok(FeedforwardTable {
            k0: sample_times(&t, ts, source)?,
            ts,
            u: col("u")?,
            y_nominal: col("y_nominal")?,
        })
    }

    /// The samples it covers, as times: `[first, last]` \[s\].
    pub fn range(&self) -> (f64, f64) {
        (
            self.k0 as f64 * self.ts,
            (self.k0 + self.u.len() as i64 - 1) as f64 * self.ts,
        )
    }

    /// Reads the file of [`FeedforwardTable::from_csv_str`].
    pub fn from_path(path: &std::path::Path, ts: f64) -> Result<Self, crate::Error> {
        Self::from_csv_str(&read(path)?, &path.display().to_string(), ts)
    }

    /// The table of a design.
    pub fn of(ff: &Feedforward) -> Self {
        FeedforwardTable {
            k0: ff.k0(),
            ts: ff.ts(),
            u: ff.u().to_vec(),
            y_nominal: ff.y_nominal().to_vec(),
        }
    }

    /// The input at sample `k`: 0 before the table, the last value after.
    pub fn u_at(&self, k: i64) -> f64 {
        hold(&self.u, k - self.k0)
    }

    /// The nominal output at sample `k`: 0 before the table, the last value after.
    pub fn y_nominal_at(&self, k: i64) -> f64 {
        hold(&self.y_nominal, k - self.k0)
    }

    /// The table as a [`Feedforward`] labelled `method`: single-rate (the frames it was designed on are
    /// not in the file), its preactuation time how far its first sample lies before `t = 0`.
    pub fn feedforward(&self, method: Method) -> Result<Feedforward, FfError> {
        Feedforward::new(
            method,
            self.ts,
            self.k0,
            self.u.clone(),
            *self.u.last().unwrap_or(&0.0),
            self.y_nominal.clone(),
            // a table carries no frames; its preactuation is how far it starts before t = 0
            Diagnostics::single_rate((-(self.k0 as f64) * self.ts).max(0.0), 0),
        )
    }

    /// Its rows `[t, u, y_nominal]`.
    pub fn rows(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..self.u.len()).map(|i| {
            [
                (self.k0 + i as i64) as f64 * self.ts,
                self.u[i],
                self.y_nominal[i],
            ]
        })
    }
}

/// A file's text, refused with its path where it cannot be read.
pub(crate) fn read(path: &std::path::Path) -> Result<String, crate::Error> {
    std::fs::read_to_string(path).map_err(|e| {
        FfError::InvalidArgument(format!("cannot read '{}': {e}", path.display())).into()
    })
}

fn hold(v: &[f64], i: i64) -> f64 {
    if i < 0 {
        0.0
    } else {
        v.get(i as usize)
            .copied()
            .unwrap_or_else(|| *v.last().unwrap_or(&0.0))
    }
}

/// A measured trial: the error `r - y` at the samples from `k0`, from a CSV with `t` and
/// `error` (what `nmp simulate --out` writes), or `t` and `y` (the error then against `r` if
/// given, else against the reference of the request).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredTrial {
    /// The first sample's index.
    pub k0: i64,
    /// The error at each sample.
    pub error: Vec<f64>,
}

impl MeasuredTrial {
    /// Reads the trial at period `ts`; `reference(t)` gives `r` where the file has only `y`.
    pub fn from_csv_str(
        text: &str,
        source: &str,
        ts: f64,
        reference: &dyn Fn(f64) -> f64,
    ) -> Result<Self, crate::Error> {
        let rec = crate::ident::Record::from_csv_str(text, source)?;
        let t = rec.column("t")?.to_vec();
        let k0 = sample_times(&t, ts, source)?;
        let error = match rec.column("error") {
            Ok(e) => e.to_vec(),
            Err(_) => {
                let y = rec.column("y").map_err(|_| {
                    FfError::InvalidArgument(format!(
                        "{source}: a trial needs a column 'error' (r - y) or 'y'"
                    ))
                })?;
                match rec.column("r") {
                    Ok(r) => r.iter().zip(y).map(|(r, y)| r - y).collect(),
                    Err(_) => t.iter().zip(y).map(|(&t, y)| reference(t) - y).collect(),
                }
            }
        };
        // `r` and `y` within the record's bound, their difference is finite
        Ok(MeasuredTrial { k0, error })
    }
}
