//! Snapshots of every command's text and `--json` output, refusals and exit codes included, on
//! a fixed set of inputs (`tests/snapshots/*.toml`, one case per file, its expected stdout and
//! stderr beside it). Taken before the study layer became typed requests and records (issue
//! 25) and kept unchanged through it: these files, not a manual comparison of binaries, are the
//! proof that the output did not change, and a later change shows its output diff in review.
//!
//! `TRYCMD=overwrite cargo test --release -p nmp-cli --test snapshots` rewrites the expected
//! files from the current binary (then read the diff before committing it).
//!
//! The measured rig of `../shared/data/fditools-multisine` enters through its first four
//! periods (`tests/data/multisine_a_4periods.csv`, the file's first 10 000 samples unchanged,
//! under its MIT licence beside it): what `frf` and `fit` need, not the whole record.

#[test]
fn cli_snapshots() {
    trycmd::TestCases::new()
        .register_bin("nmp", trycmd::cargo::cargo_bin!("nmp"))
        .case("tests/snapshots/*.toml");
}
