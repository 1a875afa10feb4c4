//! A command's outputs are one transaction, so that a failing command leaves nothing behind:
//! - before the work starts, every output path is checked ([`check_file`], [`check_dir`]): its
//!   parent directory must exist and take a new file (one rule for files and directories: a
//!   missing parent is refused, never created; a directory output itself is created), the path
//!   must not be of the other kind, and no two outputs may share a path;
//! - when everything is computed, [`Outputs::commit`] writes every file to a temporary name
//!   beside its target (a directory to a staging directory) and renames them into place only
//!   when all were written; a failure removes what was staged and changes nothing.

use crate::error::{CliError, CliResult};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The directory that holds `path` (`.` for a bare name).
fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A temporary name beside `path`: `.NAME.PID.tmp` in its directory.
fn staging_name(path: &Path) -> CliResult<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| CliError::input(format!("'{}' is not a file path", path.display())))?;
    Ok(parent_of(path).join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Checks that `dir` exists and takes a new file (by creating and removing one).
fn check_parent(path: &Path, flag: &str) -> CliResult {
    let dir = parent_of(path);
    if !dir.is_dir() {
        return Err(CliError::input(format!(
            "{flag} '{}': directory '{}' does not exist",
            path.display(),
            dir.display()
        )));
    }
    let probe = dir.join(format!(".nmp-probe.{}.tmp", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(CliError::input(format!(
            "{flag} '{}': cannot write into '{}': {e}",
            path.display(),
            dir.display()
        ))),
    }
}

/// Checks, before any work, that the file output `path` of `flag` can be written.
pub fn check_file(path: &Path, flag: &str) -> CliResult {
    staging_name(path)?;
    if path.is_dir() {
        return Err(CliError::input(format!(
            "{flag} '{}' is a directory: give a file path",
            path.display()
        )));
    }
    check_parent(path, flag)
}

/// Checks, before any work, that the directory output `path` of `flag` can be written (it is
/// created if missing; its parent must exist).
pub fn check_dir(path: &Path, flag: &str) -> CliResult {
    staging_name(path)?;
    if path.exists() && !path.is_dir() {
        return Err(CliError::input(format!(
            "{flag} '{}' exists and is not a directory",
            path.display()
        )));
    }
    check_parent(path, flag)
}

/// Checks every output of a command before its work starts: `(path, flag, is_directory)`, the
/// absent ones skipped; refused where two share a path.
pub fn check_outputs(outputs: &[(Option<&Path>, &str, bool)]) -> CliResult {
    let given: Vec<(&Path, &str, bool)> = outputs
        .iter()
        .filter_map(|&(p, f, d)| p.map(|p| (p, f, d)))
        .collect();
    for (i, &(p, f, d)) in given.iter().enumerate() {
        if let Some(&(_, g, _)) = given[..i].iter().find(|(q, _, _)| same_path(q, p)) {
            return Err(CliError::input(format!(
                "{g} and {f} both name '{}': give each output its own path",
                p.display()
            )));
        }
        if d {
            check_dir(p, f)?;
        } else {
            check_file(p, f)?;
        }
    }
    Ok(())
}

fn same_path(a: &Path, b: &Path) -> bool {
    a == b
        || matches!(
            (std::path::absolute(a), std::path::absolute(b)),
            (Ok(x), Ok(y)) if x == y
        )
}

enum Pending {
    File {
        path: PathBuf,
        bytes: Vec<u8>,
    },
    Dir {
        path: PathBuf,
        what: String,
        files: Vec<(String, Vec<u8>)>,
    },
}

/// The outputs of one command, written together by [`Outputs::commit`].
#[derive(Default)]
pub struct Outputs {
    pending: Vec<Pending>,
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the file `path` with `bytes`.
    pub fn file(&mut self, path: &Path, bytes: impl Into<Vec<u8>>) {
        self.pending.push(Pending::File {
            path: path.to_path_buf(),
            bytes: bytes.into(),
        });
    }

    /// Adds the directory `path` (`what` names it in errors: "report directory") with `files`
    /// (names relative to it, no subdirectories): they replace the files of those names, the
    /// directory's other files are left alone.
    pub fn dir(&mut self, path: &Path, what: &str, files: Vec<(String, Vec<u8>)>) {
        self.pending.push(Pending::Dir {
            path: path.to_path_buf(),
            what: what.to_string(),
            files,
        });
    }

    /// Writes everything: each output staged under a temporary name first, then all renamed
    /// into place; where staging fails, what was staged is removed and nothing changes.
    pub fn commit(self) -> CliResult {
        let mut staged: Vec<(PathBuf, &Pending)> = Vec::new();
        let mut failure = None;
        for p in &self.pending {
            match stage(p) {
                Ok(tmp) => staged.push((tmp, p)),
                Err(e) => {
                    failure = Some(e);
                    break;
                }
            }
        }
        if let Some(e) = failure {
            for (tmp, p) in &staged {
                remove_staged(tmp, p);
            }
            return Err(e);
        }
        for (tmp, p) in &staged {
            if let Err(e) = install(tmp, p) {
                remove_staged(tmp, p);
                return Err(e);
            }
        }
        Ok(())
    }
}

fn stage(p: &Pending) -> CliResult<PathBuf> {
    match p {
        Pending::File { path, bytes } => {
            check_file(path, "output")?;
            let tmp = staging_name(path)?;
            let r = (|| -> std::io::Result<()> {
                let mut f = std::fs::File::create(&tmp)?;
                f.write_all(bytes)?;
                f.sync_all()
            })();
            r.map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                CliError::input(format!("cannot write '{}': {e}", path.display()))
            })?;
            Ok(tmp)
        }
        Pending::Dir { path, what, files } => {
            check_dir(path, what)?;
            let tmp = staging_name(path)?;
            let r = (|| -> std::io::Result<()> {
                std::fs::create_dir_all(&tmp)?;
                for (f, bytes) in files {
                    std::fs::write(tmp.join(f), bytes)?;
                }
                Ok(())
            })();
            r.map_err(|e| {
                let _ = std::fs::remove_dir_all(&tmp);
                CliError::input(format!(
                    "cannot create the {what} '{}': {e}",
                    path.display()
                ))
            })?;
            Ok(tmp)
        }
    }
}

fn install(tmp: &Path, p: &Pending) -> CliResult {
    match p {
        Pending::File { path, .. } => std::fs::rename(tmp, path)
            .map_err(|e| CliError::input(format!("cannot write '{}': {e}", path.display()))),
        Pending::Dir { path, what, files } => {
            let r = if path.is_dir() {
                files
                    .iter()
                    .try_for_each(|(f, _)| std::fs::rename(tmp.join(f), path.join(f)))
                    .and_then(|_| std::fs::remove_dir(tmp))
            } else {
                std::fs::rename(tmp, path)
            };
            r.map_err(|e| {
                CliError::input(format!(
                    "cannot create the {what} '{}': {e}",
                    path.display()
                ))
            })
        }
    }
}

fn remove_staged(tmp: &Path, p: &Pending) {
    match p {
        Pending::File { .. } => {
            let _ = std::fs::remove_file(tmp);
        }
        Pending::Dir { .. } => {
            let _ = std::fs::remove_dir_all(tmp);
        }
    }
}

/// Writes `contents` to `path` atomically (a command with this one output).
pub fn write_atomic(path: &Path, contents: &[u8]) -> CliResult {
    let mut o = Outputs::new();
    o.file(path, contents);
    o.commit()
}

/// Writes the files `files` into the directory `dir` as one step ([`Outputs::dir`]).
pub fn write_dir_atomic(dir: &Path, what: &str, files: &[(String, Vec<u8>)]) -> CliResult {
    let mut o = Outputs::new();
    o.dir(dir, what, files.to_vec());
    o.commit()
}

/// Pretty JSON on stdout.
pub fn print_json(v: &serde_json::Value) -> CliResult {
    let s = serde_json::to_string_pretty(v)
        .map_err(|e| CliError::Internal(format!("JSON encoding failed: {e}")))?;
    println!("{s}");
    Ok(())
}

/// A report as JSON: through [`serde_json::Value`], whose map is sorted, so the keys come out in
/// the same order whatever the order of the report's fields.
pub fn to_json<T: serde::Serialize>(report: &T) -> CliResult<serde_json::Value> {
    serde_json::to_value(report)
        .map_err(|e| CliError::Internal(format!("JSON encoding failed: {e}")))
}

/// Formats a complex number compactly.
pub fn fmt_complex(re: f64, im: f64) -> String {
    if im == 0.0 {
        format!("{re:.6}")
    } else {
        format!(
            "{re:.6} {} {:.6}j",
            if im < 0.0 { "-" } else { "+" },
            im.abs()
        )
    }
}

/// CSV with a header and rows of numbers (`%.15e`), in memory (written atomically by the caller).
pub fn csv_bytes(header: &[&str], rows: impl Iterator<Item = Vec<f64>>) -> CliResult<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let enc = |e: csv::Error| CliError::Internal(format!("CSV encoding failed: {e}"));
    w.write_record(header).map_err(enc)?;
    for row in rows {
        w.write_record(row.iter().map(|v| format!("{v:.15e}")))
            .map_err(enc)?;
    }
    w.into_inner()
        .map_err(|e| CliError::Internal(format!("CSV encoding failed: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_is_written_whole_or_not_at_all() {
        let base = std::env::temp_dir().join(format!("nmp-out-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let dir = base.join("new").join("report");
        let files = vec![
            ("a.txt".to_string(), b"a".to_vec()),
            ("b.txt".into(), b"b".to_vec()),
        ];
        // one rule for files and directories: a missing parent is refused, not created
        std::fs::create_dir_all(&base).unwrap();
        assert!(write_dir_atomic(&dir, "test directory", &files).is_err());
        assert!(!base.join("new").exists());
        std::fs::create_dir_all(base.join("new")).unwrap();
        write_dir_atomic(&dir, "test directory", &files).unwrap();
        assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"b");
        // into an existing directory: named files replaced, others kept
        std::fs::write(dir.join("keep.txt"), b"k").unwrap();
        write_dir_atomic(
            &dir,
            "test directory",
            &[("a.txt".to_string(), b"A".to_vec())],
        )
        .unwrap();
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"A");
        assert_eq!(std::fs::read(dir.join("keep.txt")).unwrap(), b"k");
        // a file name that cannot be written: nothing changes, no staging directory left
        let bad = vec![
            ("c.txt".to_string(), b"c".to_vec()),
            ("no/such/d.txt".into(), b"d".to_vec()),
        ];
        assert!(write_dir_atomic(&dir, "test directory", &bad).is_err());
        assert!(!dir.join("c.txt").exists());
        let left: Vec<_> = std::fs::read_dir(dir.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left.len(), 1, "{left:?}");
        // a file in the way
        let file = base.join("file");
        std::fs::write(&file, b"x").unwrap();
        assert!(write_dir_atomic(&file, "test directory", &files).is_err());
        std::fs::remove_dir_all(&base).unwrap();
    }

    /// Several outputs are written together or not at all: the second output's failure leaves
    /// the first unwritten, and no temporary file behind.
    #[test]
    fn outputs_are_one_transaction() {
        let base = std::env::temp_dir().join(format!("nmp-tx-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(base.join("sub")).unwrap();
        let mut o = Outputs::new();
        o.file(&base.join("a.csv"), b"a".to_vec());
        // a path whose parent is a file: fails at staging
        std::fs::write(base.join("f"), b"x").unwrap();
        o.file(&base.join("f").join("b.csv"), b"b".to_vec());
        assert!(o.commit().is_err());
        let left: Vec<_> = std::fs::read_dir(&base)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(left.len(), 2, "{left:?}");
        assert!(!base.join("a.csv").exists());
        // the checks before the work: missing parent, a directory as a file, a shared path
        let a = base.join("a.csv");
        let missing = base.join("nodir").join("x.csv");
        let sub = base.join("sub");
        assert!(check_outputs(&[(Some(&a), "--out", false)]).is_ok());
        let e = check_outputs(&[
            (Some(&a), "--out", false),
            (Some(&missing), "--plot", false),
        ])
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("--plot") && e.contains("does not exist"),
            "{e}"
        );
        let e = check_outputs(&[(Some(&sub), "--out", false)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = check_outputs(&[(Some(&a), "--out", false), (Some(&a), "--plot", false)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("both name"), "{e}");
        assert!(check_outputs(&[(Some(Path::new("/proc/rep")), "--report", true)]).is_err());
        std::fs::remove_dir_all(&base).unwrap();
    }
}
