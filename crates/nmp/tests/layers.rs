//! The library's layers look only down: no module imports one above it (no cycle), read from
//! the `crate::…` paths of each top-level module's non-test source: plain paths
//! (`crate::a::x`, `crate::a`) and grouped imports (`use crate::{a, b::{x, y}}`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, lowest first; a module may use those before it in this list. The applications
/// of Chapters 7 and 8 (`pneumatic`, `acoustic`) sit above the general layers they use and
/// below the studies.
const LAYERS: [&str; 15] = [
    "stats",
    "fmt",
    "linalg",
    "poly",
    "lti",
    "delay",
    "plants",
    "traj",
    "control",
    "ff",
    "sim",
    "robust",
    "pneumatic",
    "acoustic",
    "study",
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

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The leading identifier of `s` (after whitespace).
fn ident(s: &str) -> &str {
    let s = s.trim_start();
    &s[..s.find(|c: char| !is_ident(c)).unwrap_or(s.len())]
}

/// The first segments of the items of a group `{…}` whose text after the `{` is `group`:
/// `a, b::{x, y}, c::z}` gives `a`, `b`, `c` (commas inside nested groups are not item ends).
fn group_items(group: &str) -> Vec<&str> {
    let mut items = Vec::new();
    let (mut depth, mut start) = (0usize, 0usize);
    for (i, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => {
                items.push(ident(&group[start..i]));
                break;
            }
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(ident(&group[start..i]));
                start = i + 1;
            }
            _ => {}
        }
    }
    items.into_iter().filter(|s| !s.is_empty()).collect()
}

/// The names that follow `crate::` in `code`: the first segment of each path (`crate::a::x`,
/// `crate::a`, also in doc links), and of each item of a grouped import (`use crate::{a,
/// b::{x, y}}`). `my_crate::` is not `crate::`.
fn crate_names(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut from = 0;
    while let Some(k) = code[from..].find("crate::") {
        let start = from + k;
        let after = start + "crate::".len();
        from = after;
        if code[..start].chars().next_back().is_some_and(is_ident) {
            continue;
        }
        let rest = &code[after..];
        match rest.strip_prefix('{') {
            Some(group) => out.extend(group_items(group).into_iter().map(String::from)),
            None => {
                let name = ident(rest);
                if !name.is_empty() {
                    out.insert(name.to_string());
                }
            }
        }
    }
    out
}

#[test]
fn the_parser_reads_paths_and_grouped_imports() {
    let code = "use crate::lti::{Tf, logspace};\n\
                use crate::{delay, sim::{self, SimOptions}, ff::{Method, design}};\n\
                use crate::{\n    plants::{Plant, from_spec},\n    traj,\n};\n\
                /// See [`crate::study`].\n\
                fn f() -> crate::Error { my_crate::poly::x(); pub(crate) fn g() {} }\n";
    let names = crate_names(code);
    let expect: BTreeSet<String> = [
        "lti", "delay", "sim", "ff", "plants", "traj", "study", "Error",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    assert_eq!(names, expect);
    assert_eq!(group_items(" a::{x, y}, b , c::z }"), ["a", "b", "c"]);
}

#[test]
fn every_top_level_module_has_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if name == "lib" || !(path.is_dir() || path.extension().is_some_and(|e| e == "rs")) {
            continue;
        }
        assert!(
            LAYERS.contains(&name.as_str()),
            "src/{name} is not in LAYERS: its imports would go unchecked"
        );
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
            let names = crate_names(code);
            for (other_rank, other) in LAYERS.iter().enumerate() {
                if other_rank > rank && names.contains(*other) {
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
