//! Output files are written atomically: to a temporary file beside the target, then renamed, so
//! that a failing command never leaves a half-written file behind.

use crate::error::{CliError, CliResult};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `contents` to `path` atomically.
pub fn write_atomic(path: &Path, contents: &[u8]) -> CliResult {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(CliError::input(format!(
            "cannot write '{}': directory '{}' does not exist",
            path.display(),
            dir.display()
        )));
    }
    let name = path
        .file_name()
        .ok_or_else(|| CliError::input(format!("'{}' is not a file path", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(CliError::input(format!(
            "cannot write '{}': {e}",
            path.display()
        )));
    }
    Ok(())
}

/// Writes the files `files` (names relative to `dir`, no subdirectories) into the directory
/// `dir` (`what` names it in errors: "report directory") as one step: everything goes into a staging directory beside `dir` first, and only when
/// every file is written are they renamed into place (the whole directory, if it is new). A
/// failed run leaves neither a half-written file nor a partial directory; the files of `dir` that
/// `files` does not name are left alone.
pub fn write_dir_atomic(dir: &Path, what: &str, files: &[(String, Vec<u8>)]) -> CliResult {
    let name = dir
        .file_name()
        .ok_or_else(|| CliError::input(format!("'{}' is not a directory path", dir.display())))?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let cannot = |e: std::io::Error| {
        CliError::input(format!("cannot create the {what} '{}': {e}", dir.display()))
    };
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!(
            "the {what} '{}' exists and is not a directory",
            dir.display()
        )));
    }
    if !parent.is_dir() {
        std::fs::create_dir_all(&parent).map_err(cannot)?;
    }
    let stage = parent.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let staged = (|| -> std::io::Result<()> {
        std::fs::create_dir_all(&stage)?;
        for (f, bytes) in files {
            std::fs::write(stage.join(f), bytes)?;
        }
        if dir.is_dir() {
            for (f, _) in files {
                std::fs::rename(stage.join(f), dir.join(f))?;
            }
            std::fs::remove_dir(&stage)
        } else {
            std::fs::rename(&stage, dir)
        }
    })();
    if let Err(e) = staged {
        let _ = std::fs::remove_dir_all(&stage);
        return Err(cannot(e));
    }
    Ok(())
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
}
