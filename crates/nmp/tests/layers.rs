//! The library's layers look only down: no module imports one above it (no cycle), read from
//! the `crate::…` paths of each top-level module's non-test source.

use std::collections::BTreeMap;
use std::path::Path;

/// The layers, lowest first; a module may use those before it in this list.
const LAYERS: [&str; 10] = [
    "linalg", "poly", "lti", "delay", "plants", "traj", "control", "ff", "sim", "study",
];

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            out.push(path);
        }
    }
}

#[test]
fn modules_import_only_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut uses: BTreeMap<&str, Vec<(String, &str)>> = BTreeMap::new();
    for (rank, m) in LAYERS.iter().enumerate() {
        let mut files = Vec::new();
        let dir = src.join(m);
        if dir.is_dir() {
            sources(&dir, &mut files);
        } else {
            files.push(src.join(format!("{m}.rs")));
        }
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            // the test module of a file may use anything
            let code = text.split("#[cfg(test)]").next().unwrap();
            for (other_rank, other) in LAYERS.iter().enumerate() {
                if other_rank > rank && code.contains(&format!("crate::{other}::")) {
                    uses.entry(m)
                        .or_default()
                        .push((f.display().to_string(), other));
                }
            }
        }
    }
    assert!(
        uses.is_empty(),
        "modules importing a layer above them: {uses:?}"
    );
}
