//! One version: the workspace's. The Python package takes its version from the bindings'
//! crate (maturin, `dynamic = ["version"]` in pyproject.toml), which is outside the workspace
//! and so cannot inherit it: this test keeps the two equal and pyproject.toml free of a
//! version of its own.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn the_python_package_has_the_workspaces_version() {
    let py = std::fs::read_to_string(root().join("crates/nmp-py/Cargo.toml")).unwrap();
    let version = py
        .lines()
        .find_map(|l| l.strip_prefix("version = "))
        .map(|v| v.trim().trim_matches('"'))
        .expect("crates/nmp-py/Cargo.toml names its version");
    assert_eq!(version, env!("CARGO_PKG_VERSION"));
    let project = std::fs::read_to_string(root().join("pyproject.toml")).unwrap();
    assert!(
        project.contains("dynamic = [\"version\"]")
            && !project.lines().any(|l| l.starts_with("version =")),
        "pyproject.toml must take its version from the crate"
    );
}
