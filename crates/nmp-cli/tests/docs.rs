//! Every ```console block of README.md and docs/src/ runs here and its output is compared with
//! what the page shows (trycmd's Markdown cases: `$ nmp …` lines, then the expected output,
//! stdout and stderr together; `? 2` for an expected exit code; `...` and `[..]` elide), so a
//! page cannot keep an output the code no longer gives.
//!
//! The pages' commands are written as a user runs them, from the repository's root. Each page
//! runs in a scratch directory of its own that holds links to the repository's entries
//! (`crates`, `examples`, …), so its paths resolve as in a clone and the files it writes (a
//! fitted `rig.toml`, plots) land in the scratch directory, not in the working tree. Each page
//! runs in a child process of the test (the working directory is a process's), as many at a
//! time as there are cores; the blocks of one page run in order, so a page can use a file an
//! earlier block wrote.
//!
//! `TRYCMD=overwrite cargo test --release -p nmp-cli --test docs` rewrites the outputs in the
//! pages from the current binary (then read the diff before committing it).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// README.md and every Markdown page under docs/src, sorted.
fn pages(root: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    let mut out = vec![root.join("README.md")];
    walk(&root.join("docs/src"), &mut out);
    out.sort();
    out
}

/// A scratch directory with a link to each of the repository's top-level entries.
fn scratch(root: &Path) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(root).unwrap() {
        let e = e.unwrap();
        let name = e.file_name();
        // the build's own directory and git's stay out of the pages' reach
        if name == "target" || name == ".git" {
            continue;
        }
        std::os::unix::fs::symlink(e.path(), dir.path().join(&name)).unwrap();
    }
    dir
}

/// Runs one page's console blocks in the working directory (the child's side of
/// [`console_blocks_of_the_pages`]).
fn run_page(page: &Path) {
    trycmd::TestCases::new()
        .register_bin("nmp", trycmd::cargo::cargo_bin!("nmp"))
        .register_bin("cat", Path::new("/bin/cat"))
        .register_bin("cp", Path::new("/bin/cp"))
        .case(page)
        .run();
}

/// Every page with a console block, each in a child process of this test binary (this test
/// alone, `NMP_DOCS_PAGE` naming the page) whose working directory is the page's scratch
/// directory: the pages run side by side, as many at a time as there are cores.
#[test]
fn console_blocks_of_the_pages() {
    if let Some(page) = std::env::var_os("NMP_DOCS_PAGE") {
        run_page(Path::new(&page));
        return;
    }
    let root = root();
    let exe = std::env::current_exe().unwrap();
    let todo: Vec<PathBuf> = pages(&root)
        .into_iter()
        .filter(|p| std::fs::read_to_string(p).unwrap().contains("```console"))
        .collect();
    assert!(!todo.is_empty(), "no page with a console block");
    let at_once = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut failed = Vec::new();
    for batch in todo.chunks(at_once) {
        let running: Vec<_> = batch
            .iter()
            .map(|page| {
                let dir = scratch(&root);
                let child = std::process::Command::new(&exe)
                    .args(["--exact", "console_blocks_of_the_pages", "--nocapture"])
                    .env("NMP_DOCS_PAGE", page)
                    .current_dir(dir.path())
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap();
                (page, dir, child)
            })
            .collect();
        for (page, _dir, child) in running {
            let out = child.wait_with_output().unwrap();
            if !out.status.success() {
                eprintln!("{}", String::from_utf8_lossy(&out.stdout));
                eprintln!("{}", String::from_utf8_lossy(&out.stderr));
                failed.push(page.strip_prefix(&root).unwrap().display().to_string());
            }
        }
    }
    assert!(
        failed.is_empty(),
        "pages whose console blocks no longer give the output they show: {}\n\
         (TRYCMD=overwrite cargo test --release -p nmp-cli --test docs rewrites them)",
        failed.join(", ")
    );
}

/// The lines of a page outside its fenced code blocks.
fn prose(text: &str) -> Vec<&str> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            out.push(line);
        }
    }
    out
}

/// GitHub's anchor of a heading (mdBook's is the same for these pages): lower case, the
/// characters other than letters, digits, spaces, `-` and `_` dropped, spaces made `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a page's headings.
fn anchors(text: &str) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    let mut out = Vec::new();
    for line in prose(text) {
        if let Some(h) = line.strip_prefix('#') {
            let s = slug(h.trim_start_matches('#'));
            let n = seen.iter().filter(|x| **x == s).count();
            seen.push(s.clone());
            out.push(if n == 0 { s } else { format!("{s}-{n}") });
        }
    }
    out
}

/// The targets of the Markdown links `[text](target)` of a line.
fn links(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        let after = &rest[i + 2..];
        match after.find(')') {
            Some(j) => {
                out.push(after[..j].to_string());
                rest = &after[j..];
            }
            None => break,
        }
    }
    out
}

#[test]
fn links_between_the_pages_resolve() {
    let root = root();
    let mut broken = Vec::new();
    for page in pages(&root) {
        let text = std::fs::read_to_string(&page).unwrap();
        let name = page.strip_prefix(&root).unwrap().display().to_string();
        for line in prose(&text) {
            for target in links(line) {
                if target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                let (file, anchor) = match target.split_once('#') {
                    Some((f, a)) => (f, Some(a)),
                    None => (target.as_str(), None),
                };
                let path = if file.is_empty() {
                    page.clone()
                } else {
                    page.parent().unwrap().join(file)
                };
                if !path.exists() {
                    broken.push(format!("{name}: {target} (no such file)"));
                    continue;
                }
                if let Some(a) = anchor
                    && path.extension().is_some_and(|x| x == "md")
                {
                    let there = std::fs::read_to_string(&path).unwrap();
                    if !anchors(&there).iter().any(|h| h == a) {
                        broken.push(format!("{name}: {target} (no such heading)"));
                    }
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

/// The top-level keys of the JSON records the snapshot tests hold are each listed (a bullet
/// `` - `key` ``) in their section of docs/src/reference/json.md, and the section lists no
/// top-level key the records lack.
#[test]
fn json_reference_names_every_key() {
    let root = root();
    let text = std::fs::read_to_string(root.join("docs/src/reference/json.md")).unwrap();
    let snapshots = root.join("crates/nmp-cli/tests/snapshots");
    let mut problems = Vec::new();
    let mut checked = 0;
    for section in text.split("\n## ").skip(1) {
        let Some(marker) = section
            .lines()
            .find_map(|l| l.trim().strip_prefix("<!-- snapshot: "))
        else {
            continue;
        };
        let names: Vec<&str> = marker
            .trim_end_matches("-->")
            .split(',')
            .map(str::trim)
            .collect();
        let mut record_keys = std::collections::BTreeSet::new();
        for n in &names {
            let path = snapshots.join(format!("{n}.stdout"));
            let json = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let v: serde_json::Value = serde_json::from_str(&json).unwrap();
            record_keys.extend(v.as_object().unwrap().keys().cloned());
        }
        let listed: std::collections::BTreeSet<String> = section
            .lines()
            .filter_map(|l| l.strip_prefix("- `"))
            .filter_map(|l| l.split('`').next())
            .map(|k| k.trim_end_matches("[]").to_string())
            .collect();
        let title = section.lines().next().unwrap_or_default();
        for k in record_keys.difference(&listed) {
            problems.push(format!("{title}: `{k}` is in the record, not on the page"));
        }
        for k in listed.difference(&record_keys) {
            problems.push(format!("{title}: `{k}` is on the page, not in the record"));
        }
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} sections with a snapshot");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
