//! The edges (issue 36): inputs that would run away are refused before anything is allocated or
//! looped over, tables and trials that do not fit are refused with both ranges, a command that
//! fails leaves no file, and what users read has no float noise. Each test names the item.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn nmp_in(dir: &Path, args: &[&str]) -> (Output, Duration) {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_nmp"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the nmp binary runs");
    (out, t.elapsed())
}

/// Exit 2 with one line on stderr within `within`; returns the line.
fn refused_in(dir: &Path, args: &[&str], within: Duration) -> String {
    let (out, took) = nmp_in(dir, args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(took <= within, "{args:?} took {took:?}: {err}");
    err
}

fn ok_in(dir: &Path, args: &[&str]) -> String {
    let (out, _) = nmp_in(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

const SECOND: Duration = Duration::from_secs(1);
/// A refusal's bound where a test machine is loaded: the checks themselves take milliseconds.
const SOON: Duration = Duration::from_secs(3);

/// A PPTC table and its trial on stage-case8 in `dir` (`ff.csv`, `trial.csv`).
fn table_and_trial(dir: &Path) {
    ok_in(
        dir,
        &[
            "design",
            "--plant",
            "stage-case8",
            "--method",
            "pptc",
            "--out",
            "ff.csv",
        ],
    );
    ok_in(
        dir,
        &[
            "simulate",
            "--plant",
            "stage-case8",
            "--ff",
            "ff.csv",
            "--out",
            "trial.csv",
        ],
    );
}

/// The first `rows` data rows of a CSV (after `skip` data rows), with its header.
fn cut_csv(src: &Path, dst: &Path, skip: usize, rows: usize) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let body: Vec<&str> = lines.skip(skip).take(rows).collect();
    std::fs::write(dst, format!("{header}\n{}\n", body.join("\n"))).unwrap();
}

/// Item 1: a trial window of 2.5e12 samples is refused by the sample budget before anything
/// is allocated (it aborted on a 20 TB allocation), and so is one of 2.5e8 (38 s and 15.6 GB
/// before); a start after the table is refused, not ignored (item 5).
#[test]
fn item1_a_trial_window_goes_through_the_sample_budget_first() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "wn=3%",
        "--samples",
        "2",
        "--trials",
        "1",
        "--trial-start",
    ];
    for t in ["-1e9", "-100000"] {
        let args: Vec<&str> = base.iter().copied().chain([t]).collect();
        let e = refused_in(dir.path(), &args, SOON);
        assert!(e.contains("--trial-start") && e.contains("budget"), "{e}");
    }
    let args: Vec<&str> = base.iter().copied().chain(["1e9"]).collect();
    let e = refused_in(dir.path(), &args, SOON);
    assert!(e.contains("--trial-start") && e.contains("after"), "{e}");
}

/// Item 2: sampling periods beyond the move or beyond what e^{σT} of the unstable zeros holds
/// are refused at once with one message naming the bound (1e50 spun without end, 1e100 said
/// "state-space entry is not finite").
#[test]
fn item2_a_sampling_period_is_checked_once_against_the_plant_and_the_move() {
    let dir = tempfile::tempdir().unwrap();
    for (method, ts) in [
        ("pptc", "1e50"),
        ("pptc", "1e40"),
        ("pptc", "1e30"),
        ("zpetc", "1e100"),
        ("zpetc", "1e20"),
        ("pptc", "0.06"),
    ] {
        let e = refused_in(
            dir.path(),
            &[
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                method,
                "--ts",
                ts,
            ],
            SOON,
        );
        assert!(e.contains("--ts") && e.contains("at most 0.05 s"), "{e}");
    }
    let e = refused_in(
        dir.path(),
        &[
            "export",
            "--plant",
            "stage-case8",
            "--method",
            "pptc",
            "--ts",
            "1e300",
            "--out",
            "design",
        ],
        SOON,
    );
    assert!(e.contains("--ts"), "{e}");
    // a long move: the unstable zero's exponent binds (e^{250 T} beyond T = 2.8 s)
    let e = refused_in(
        dir.path(),
        &[
            "simulate",
            "--plant",
            "stage-case8",
            "--method",
            "zpetc",
            "--traj",
            "step:height=1e-3,duration=100",
            "--ts",
            "3",
        ],
        SOON,
    );
    assert!(e.contains("e^(s Ts)") && e.contains("2.8 s"), "{e}");
    assert!(listing(dir.path()).is_empty());
}

/// Item 3: a noise that would overflow the update is a bad input with its bound, and so is a
/// 1e308 entry of a table, on every path that reads one.
#[test]
fn item3_values_that_would_overflow_are_refused_with_their_bound() {
    let dir = tempfile::tempdir().unwrap();
    let e = refused_in(
        dir.path(),
        &[
            "learn",
            "--plant",
            "stage-case8",
            "--perturb",
            "wn=3%",
            "--samples",
            "2",
            "--trials",
            "1",
            "--noise",
            "1e300",
        ],
        SOON,
    );
    assert!(e.contains("--noise") && e.contains("1e149"), "{e}");
    table_and_trial(dir.path());
    let ff = std::fs::read_to_string(dir.path().join("ff.csv")).unwrap();
    let mut lines: Vec<String> = ff.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[101].split(',').map(str::to_string).collect();
    cells[1] = "1e308".into();
    lines[101] = cells.join(",");
    std::fs::write(dir.path().join("big.csv"), lines.join("\n") + "\n").unwrap();
    let before = listing(dir.path());
    for args in [
        vec!["simulate", "--plant", "stage-case8", "--ff", "big.csv"],
        vec![
            "learn",
            "--plant",
            "stage-case8",
            "--ff",
            "big.csv",
            "--trial",
            "trial.csv",
            "--out",
            "next.csv",
        ],
        vec![
            "export",
            "--plant",
            "stage-case8",
            "--ff",
            "big.csv",
            "--out",
            "design",
        ],
    ] {
        let e = refused_in(dir.path(), &args, SOON);
        assert!(
            e.contains("big.csv: line 102, column 'u': 1e308 is beyond"),
            "{e}"
        );
    }
    assert_eq!(listing(dir.path()), before);
}

/// Item 4: a trial that stops mid-move, a one-row trial and one that starts late are refused
/// with both ranges, and no next table is written.
#[test]
fn item4_a_trial_must_cover_the_feedforward() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    table_and_trial(d);
    cut_csv(&d.join("trial.csv"), &d.join("t50.csv"), 0, 50);
    cut_csv(&d.join("trial.csv"), &d.join("t1.csv"), 0, 1);
    cut_csv(&d.join("trial.csv"), &d.join("late.csv"), 10, 100_000);
    let before = listing(d);
    for (trial, why) in [
        ("t50.csv", "to its last sample"),
        ("t1.csv", "to its last sample"),
        ("late.csv", "first sample"),
    ] {
        let e = refused_in(
            d,
            &[
                "learn",
                "--plant",
                "stage-case8",
                "--ff",
                "ff.csv",
                "--trial",
                trial,
                "--out",
                "next.csv",
            ],
            SOON,
        );
        assert!(
            e.contains(why) && e.contains("t = -0.214 to 0.2496 s (1160 samples)"),
            "{e}"
        );
    }
    assert_eq!(listing(d), before);
    // the whole trial is taken
    let out = ok_in(
        d,
        &[
            "learn",
            "--plant",
            "stage-case8",
            "--ff",
            "ff.csv",
            "--trial",
            "trial.csv",
            "--out",
            "next.csv",
        ],
    );
    assert!(
        out.contains("1160 samples from t = -0.214 s") && out.contains("input weight 0)"),
        "{out}"
    );
}

/// Item 5: `--ff` alone runs the table, labelled `table` with its file; what only a design
/// honours is refused, and so is a reference the table was not made for.
#[test]
fn item5_a_table_runs_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    table_and_trial(d);
    let text = ok_in(d, &["simulate", "--plant", "stage-case8", "--ff", "ff.csv"]);
    assert!(text.starts_with("table ff.csv on stage-case8"), "{text}");
    assert!(
        text.contains("  table: 1160 samples from t = -0.214 s"),
        "{text}"
    );
    let v: Value = serde_json::from_str(&ok_in(
        d,
        &[
            "simulate",
            "--plant",
            "stage-case8",
            "--ff",
            "ff.csv",
            "--json",
        ],
    ))
    .unwrap();
    assert_eq!(v["method"], "table");
    assert_eq!(v["table"], "ff.csv");
    // the table is PPTC's: the same error as the design
    let pptc: Value = serde_json::from_str(&ok_in(
        d,
        &[
            "simulate",
            "--plant",
            "stage-case8",
            "--method",
            "pptc",
            "--json",
        ],
    ))
    .unwrap();
    assert_eq!(v["max_error_samples"], pptc["max_error_samples"]);
    for (extra, what) in [
        (vec!["--method", "fb-only"], "--method"),
        (vec!["--umax", "3"], "--umax"),
        (vec!["--preactuation", "0.1"], "--preactuation"),
        (vec!["--objective", "e2"], "--objective"),
        (vec!["--traj", "step:height=1"], "another move"),
    ] {
        let args: Vec<&str> = ["simulate", "--plant", "stage-case8", "--ff", "ff.csv"]
            .into_iter()
            .chain(extra)
            .collect();
        let e = refused_in(d, &args, SOON);
        assert!(e.contains(what), "{e}");
    }
    // the same on export, whose record says `table`
    ok_in(
        d,
        &[
            "export",
            "--plant",
            "stage-case8",
            "--ff",
            "ff.csv",
            "--out",
            "design",
        ],
    );
    let rec: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("design/design.json")).unwrap())
            .unwrap();
    assert_eq!(rec["method"], "table");
    // design needs a method
    let e = refused_in(d, &["design", "--plant", "stage-case8"], SOON);
    assert!(e.contains("no method given: --method is one of"), "{e}");
}

/// Item 6: the file that is wrong is named, and figures that are not finite are an error.
#[test]
fn item6_messages_name_the_file_that_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/multisine_a_4periods.csv");
    let text = std::fs::read_to_string(&data).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let iq = header.split(',').position(|c| c == "iq").unwrap();
    let scaled: Vec<String> = lines
        .map(|l| {
            let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
            let v: f64 = c[iq].parse().unwrap();
            c[iq] = format!("{:e}", v * 1e306);
            c.join(",")
        })
        .collect();
    std::fs::write(
        d.join("scaled.csv"),
        format!("{header}\n{}\n", scaled.join("\n")),
    )
    .unwrap();
    let data = data.to_str().unwrap();
    // the validation file is named (it printed "median NaN" and exited 0)
    let e = refused_in(
        d,
        &[
            "fit",
            "--data",
            data,
            "--input",
            "iq",
            "--output",
            "theta_load",
            "--validate",
            "scaled.csv",
        ],
        Duration::from_secs(60),
    );
    assert!(e.contains("scaled.csv") && e.contains("column 'iq'"), "{e}");
    // without --period the cause, not "no period found"
    let e = refused_in(
        d,
        &[
            "frf",
            "--data",
            "scaled.csv",
            "--input",
            "iq",
            "--output",
            "theta_load",
        ],
        SOON,
    );
    assert!(e.contains("scaled.csv") && e.contains("beyond"), "{e}");
    let e = refused_in(
        d,
        &[
            "frf",
            "--data",
            data,
            "--input",
            "nope",
            "--output",
            "theta_load",
        ],
        SOON,
    );
    assert!(
        e.contains("multisine_a_4periods.csv: no column 'nope'"),
        "{e}"
    );
}

/// Item 7: a directory given as a plant says so.
#[test]
fn item7_a_directory_is_not_an_unknown_plant() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("adir")).unwrap();
    let e = refused_in(dir.path(), &["plant", "--plant", "adir"], SECOND * 2);
    assert!(e.contains("'adir' is a directory"), "{e}");
}

/// Item 8: every output path is checked before the work starts and the outputs are written
/// together: a failing second output leaves no first one; a missing parent is refused on every
/// command alike (export created the whole path).
#[test]
fn item8_a_failing_command_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("adir")).unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/multisine_a_4periods.csv");
    let data = data.to_str().unwrap();
    let before = listing(d);
    for (args, flag) in [
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--out",
                "t1.csv",
                "--out-intersample",
                "nodir/x.csv",
            ],
            "--out-intersample",
        ),
        (
            vec![
                "frf",
                "--data",
                data,
                "--input",
                "iq",
                "--output",
                "theta_load",
                "--out",
                "ok.csv",
                "--plot",
                "adir",
            ],
            "--plot",
        ),
        (
            vec![
                "fit",
                "--data",
                data,
                "--input",
                "iq",
                "--output",
                "theta_load",
                "--out",
                "fitok.toml",
                "--report",
                "/proc/rep",
            ],
            "--report",
        ),
        (
            vec![
                "fit",
                "--data",
                data,
                "--input",
                "iq",
                "--output",
                "theta_load",
                "--out",
                "/nonexistent/dir/fit.toml",
            ],
            "--out",
        ),
        (
            vec![
                "export",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--out",
                "/nonexistent/a/b",
            ],
            "--out",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--out",
                "same.csv",
                "--out-intersample",
                "same.csv",
            ],
            "both name",
        ),
    ] {
        // refused before the work: the fit took 11-18 s before it failed
        let e = refused_in(d, &args, SOON);
        assert!(e.contains(flag), "{e}");
        assert_eq!(listing(d), before, "{args:?}");
    }
    assert!(!Path::new("/nonexistent/a").exists());
}

/// Item 12: what users read: no `\[s\]` in the help, flags named as they are, counts with
/// their number, times without float noise.
#[test]
fn item12_what_users_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for cmd in ["simulate", "learn", "fit", "robust"] {
        let help = ok_in(d, &[cmd, "--help"]);
        assert!(!help.contains("\\["), "{cmd}: {help}");
        assert!(help.contains("[s]") || cmd == "fit", "{cmd}: {help}");
    }
    let base = [
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "wn=3%",
        "--samples",
        "1",
        "--trials",
        "1",
    ];
    let with = |extra: &[&'static str]| -> Vec<&str> {
        base.iter().copied().chain(extra.iter().copied()).collect()
    };
    let e = refused_in(d, &with(&["--law", "foo"]), SOON);
    assert!(e.contains("unknown learning law 'foo' (--law)"), "{e}");
    let e = refused_in(d, &with(&["--error-filter", "0"]), SOON);
    assert!(
        e.contains("--error-filter ") && !e.contains("--error-filter-hz"),
        "{e}"
    );
    let out = ok_in(
        d,
        &["simulate", "--plant", "stage-case8", "--method", "zpetc"],
    );
    assert!(out.contains("  frame: 1 sample; "), "{out}");
    assert!(out.contains("the 6 dB gain margin binds"), "{out}");
    let (o, _) = nmp_in(
        d,
        &[
            "design",
            "--plant",
            "stage-case8",
            "--method",
            "cpmi",
            "--out",
            "c.csv",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("from t = -0.214 s, then u = ") && !err.contains("000000"),
        "{err}"
    );
}

/// Item 13: a study's report page says what study it is, without the dissertation's empty
/// columns.
#[test]
fn item13_a_studys_page_is_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "--plant",
            "stage-case8",
            "--perturb",
            "wn=3%",
            "--samples",
            "2",
            "--trials",
            "2",
            "--report",
            "rep",
        ],
    );
    let page = std::fs::read_to_string(d.join("rep/index.html")).unwrap();
    assert!(page.contains("<title>nmp learn</title>"), "{page}");
    assert!(!page.contains("reproducing") && !page.contains("Generated by <code>nmp reproduce"));
    assert!(!page.contains("<th>dissertation</th>"));
}
