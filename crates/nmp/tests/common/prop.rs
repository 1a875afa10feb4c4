//! One proptest configuration for every property test: the same cases on every run.
//!
//! `cargo test` draws its cases from a fixed seed ([`CI_SEED`]), so a red run always comes from
//! the code, never from the draw, and two runs check the same plants. To explore:
//!
//! ```text
//! NMP_PROPTEST_SEED=random PROPTEST_CASES=1000 cargo test --release -p nmp --test long_frames
//! NMP_PROPTEST_SEED=12345 cargo test -p nmp --test constrained_oracle
//! ```
//!
//! `NMP_PROPTEST_SEED` is `random` (a fresh seed per run, printed by proptest with a failure)
//! or a number; `PROPTEST_CASES` overrides each property's case count. A case found that way
//! becomes a named test with its plant written out, next to the property.

use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

/// The seed of the deterministic runs.
pub const CI_SEED: u64 = 0x6e6d_7032_3024;

/// The seed in force: [`CI_SEED`] unless `NMP_PROPTEST_SEED` says otherwise.
pub fn seed() -> RngSeed {
    match std::env::var("NMP_PROPTEST_SEED") {
        Ok(s) if s.eq_ignore_ascii_case("random") => RngSeed::Random,
        Ok(s) => RngSeed::Fixed(s.trim().parse().unwrap_or_else(|_| {
            panic!("NMP_PROPTEST_SEED must be `random` or an unsigned integer, got {s:?}")
        })),
        Err(_) => RngSeed::Fixed(CI_SEED),
    }
}

/// `cases` cases (or `PROPTEST_CASES`), from the seed in force, with ChaCha (the same stream
/// on every platform); the regressions files are still replayed first.
pub fn prop_config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: seed(),
        // rejections scale with the cases (long_frames filters plants it cannot check)
        max_global_rejects: cases.saturating_mul(4).max(1024),
        ..Config::default()
    }
}

/// Runs `test` on `config.cases` draws of `strategy` (the regressions file of `source_file`
/// replayed first, as `proptest!` does), counts the outcome each case names, prints the counts
/// and returns them: a property whose cases may end in a proven refusal asserts the share of
/// exact answers from them, so that a change refusing every plant fails.
#[allow(dead_code)] // the properties with refusals tally; the others include this file too
pub fn tally<S: proptest::strategy::Strategy>(
    mut config: Config,
    source_file: &'static str,
    strategy: S,
    test: impl Fn(S::Value) -> Result<&'static str, proptest::test_runner::TestCaseError>,
) -> std::collections::BTreeMap<&'static str, usize> {
    config.source_file = Some(source_file);
    let counts = std::sync::Mutex::new(std::collections::BTreeMap::new());
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let result = runner.run(&strategy, |v| {
        let outcome = test(v)?;
        *counts.lock().unwrap().entry(outcome).or_insert(0) += 1;
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let counts = counts.into_inner().unwrap();
    eprintln!("outcomes: {counts:?}");
    counts
}

/// Fails unless `exact` answers make at least `min_share` of the cases of `counts` that made a
/// plant (those named `no plant`, the strategy's draws that are not one, left out), and unless
/// at least half of the `drawn` cases made one.
#[allow(dead_code)]
pub fn require_exact(
    counts: &std::collections::BTreeMap<&'static str, usize>,
    min_share: f64,
    drawn: usize,
) {
    let plants: usize = counts
        .iter()
        .filter(|(k, _)| **k != "no plant")
        .map(|(_, v)| v)
        .sum();
    let exact = counts.get("exact").copied().unwrap_or(0) as f64 / plants.max(1) as f64;
    assert!(
        exact >= min_share && 2 * plants >= drawn,
        "exact in {:.1} % of {plants} plants, at least {:.1} % of at least {} expected: {counts:?}",
        100.0 * exact,
        100.0 * min_share,
        drawn / 2
    );
}
