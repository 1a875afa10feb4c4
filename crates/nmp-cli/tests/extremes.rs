//! The property of issue 36: every numeric option of every command (the list
//! `tests/numeric_options.txt`, which a unit test of the binary holds equal to the commands'
//! options), given an extreme value (0, negative, 1e-300, 1e300, NaN, inf) and random
//! magnitudes from a fixed seed, ends in exit 0 or 2, never 1 or a signal, and writes no file
//! when it exits 2. A refusal comes within 5 s; a run that goes through within 5 s or twice the
//! command's own run on its base arguments and a second (`nmp pneumatic` designs its loops for
//! 5-6 s whatever the option), so that what is bounded is running away, not a command's size.
//!
//! The long exploration: `NMP_EXTREMES_RANDOM=50 NMP_EXTREMES_SEED=7 cargo test --release -p
//! nmp-cli --test extremes` draws 50 random values an option (CI draws 1, seed 1).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A refusal's bound (the checks take milliseconds), and the least bound of a run that goes
/// through (the base arguments below are sized to be quick).
const LIMIT: Duration = Duration::from_secs(5);

const EXTREMES: [&str; 7] = ["0", "-1", "1e-300", "1e300", "NaN", "inf", "-inf"];

/// The arguments each command runs with besides the option tried: valid, fast, and with an
/// output file where the command writes one (so that "nothing written" is checked).
fn base(command: &str) -> Vec<&'static str> {
    match command {
        "plant" => vec!["--plant", "stage-case8", "--ts", "4e-4"],
        "bode" => vec!["--plant", "stage-case8", "--out", "b.csv", "--points", "50"],
        "simulate" => vec![
            "--plant",
            "stage-case8",
            "--method",
            "pptc",
            "--out",
            "s.csv",
        ],
        "design" => vec![
            "--plant",
            "stage-case8",
            "--method",
            "pptc",
            "--out",
            "d.csv",
        ],
        "export" => vec![
            "--plant",
            "stage-case8",
            "--method",
            "pptc",
            "--out",
            "exported",
        ],
        "compare" => vec!["--methods", "pptc,zpetc"],
        "sweep" => vec!["--methods", "pptc-truncated", "--preactuation", "1:2:2"],
        "robust" => vec![
            "--perturb",
            "wn=3%",
            "--samples",
            "3",
            "--seed",
            "1",
            "--methods",
            "pptc,zpetc",
        ],
        "learn" => vec![
            "--plant",
            "stage-case8",
            "--perturb",
            "wn=3%",
            "--samples",
            "2",
            "--trials",
            "1",
        ],
        "frf" => vec![
            "--data",
            "data.csv",
            "--input",
            "iq",
            "--output",
            "theta_load",
            "--out",
            "f.csv",
        ],
        "fit" => vec!["--frf", "frf.csv", "--max-order", "2", "--out", "fit.toml"],
        "advise" => vec!["--plant", "stage-case8"],
        _ => vec![],
    }
}

/// A counter-based generator (splitmix64), so that the draws do not depend on the order the
/// threads take the cases in.
fn draw(seed: u64, i: u64) -> u64 {
    let mut z = seed
        .wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A random magnitude 10^U(-300, 300) with a random sign, or a small whole number.
fn random_value(seed: u64, i: u64) -> String {
    let a = draw(seed, 2 * i);
    let b = draw(seed, 2 * i + 1);
    let u = (a >> 11) as f64 / (1u64 << 53) as f64;
    match b % 4 {
        0 => format!("{}", b % 7),
        1 => format!("-{:e}", 10f64.powf(600.0 * u - 300.0)),
        _ => format!("{:e}", 10f64.powf(600.0 * u - 300.0)),
    }
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A scratch directory with the inputs the base arguments read.
fn scratch(inputs: &Path) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(inputs).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
    }
    dir
}

/// Runs one case: `None` where it holds, else what went wrong. `allowed` bounds a run that
/// goes through.
fn case(
    inputs: &Path,
    command: &str,
    flag: &str,
    value: &str,
    allowed: Duration,
) -> Option<String> {
    let dir = scratch(inputs);
    let before = listing(dir.path());
    let mut args: Vec<String> = vec![command.to_string()];
    let b = base(command);
    let mut i = 0;
    while i < b.len() {
        // the option tried replaces the base's value of the same option
        if b[i] == flag {
            i += 2;
            continue;
        }
        args.push(b[i].to_string());
        i += 1;
    }
    args.push(flag.to_string());
    args.push(value.to_string());
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_nmp"))
        .current_dir(dir.path())
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > allowed {
            let _ = child.kill();
            let _ = child.wait();
            return Some(format!("{args:?}: still running after {allowed:?}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    let took = start.elapsed();
    match status.code() {
        Some(0) => None,
        Some(2) if took > LIMIT => Some(format!("{args:?}: refused after {took:?} ({err})")),
        Some(2) => {
            let after = listing(dir.path());
            if after != before {
                Some(format!("{args:?}: exit 2 left {after:?} ({err})"))
            } else if err.trim_end().lines().count() != 1 {
                Some(format!("{args:?}: exit 2 without one line: {err}"))
            } else {
                None
            }
        }
        code => Some(format!("{args:?}: exit {code:?}: {err}")),
    }
}

/// The inputs: the measured rig's record and its FRF (from `nmp frf`).
fn inputs() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/multisine_a_4periods.csv");
    std::fs::copy(&data, dir.path().join("data.csv")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_nmp"))
        .current_dir(dir.path())
        .args([
            "frf",
            "--data",
            "data.csv",
            "--input",
            "iq",
            "--output",
            "theta_load",
            "--out",
            "frf.csv",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

#[test]
fn every_numeric_option_takes_extreme_values_without_running_away() {
    let listed = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/numeric_options.txt"),
    )
    .unwrap();
    let options: Vec<(String, String)> = listed
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (c, f) = l.split_once(' ').unwrap();
            (c.to_string(), f.to_string())
        })
        .collect();
    assert!(options.len() > 20, "{} options", options.len());
    let randoms: u64 = std::env::var("NMP_EXTREMES_RANDOM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let seed: u64 = std::env::var("NMP_EXTREMES_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut cases: Vec<(String, String, String)> = Vec::new();
    for (k, (c, f)) in options.iter().enumerate() {
        for v in EXTREMES {
            cases.push((c.clone(), f.clone(), v.to_string()));
        }
        for j in 0..randoms {
            cases.push((
                c.clone(),
                f.clone(),
                random_value(seed, k as u64 * 1000 + j),
            ));
        }
    }
    let inputs = inputs();
    let inputs: PathBuf = inputs.path().to_path_buf();
    // each command's own time on its base arguments
    let mut allowed: std::collections::BTreeMap<String, Duration> = Default::default();
    for (c, _) in &options {
        if allowed.contains_key(c) {
            continue;
        }
        let dir = scratch(&inputs);
        let t = Instant::now();
        let out = Command::new(env!("CARGO_BIN_EXE_nmp"))
            .current_dir(dir.path())
            .arg(c)
            .args(base(c))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{c} {:?}: {}",
            base(c),
            String::from_utf8_lossy(&out.stderr)
        );
        allowed.insert(
            c.clone(),
            LIMIT.max(2 * t.elapsed() + Duration::from_secs(1)),
        );
    }
    let next = Mutex::new(0usize);
    let failures = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(2)
        .clamp(1, 4);
    let started = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = {
                        let mut n = next.lock().unwrap();
                        let i = *n;
                        *n += 1;
                        i
                    };
                    let Some((c, f, v)) = cases.get(i) else {
                        break;
                    };
                    if let Some(e) = case(&inputs, c, f, v, allowed[c]) {
                        failures.lock().unwrap().push(e);
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    println!(
        "{} cases ({} options, {} extremes and {randoms} random values each, seed {seed}) in {:.1} s: {} failed",
        cases.len(),
        options.len(),
        EXTREMES.len(),
        started.elapsed().as_secs_f64(),
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
