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

/// Pretty JSON on stdout.
pub fn print_json(v: &serde_json::Value) -> CliResult {
    let s = serde_json::to_string_pretty(v)
        .map_err(|e| CliError::Internal(format!("JSON encoding failed: {e}")))?;
    println!("{s}");
    Ok(())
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
