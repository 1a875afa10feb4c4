//! End-to-end tests of the `nmp` binary: contracts, exit codes, files.

use serde_json::Value;
use std::process::{Command, Output};

fn nmp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmp"))
        .args(args)
        .output()
        .expect("the nmp binary runs")
}

fn json(args: &[&str]) -> Value {
    let out = nmp(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// Exit code 2, exactly one line on stderr, no panic.
fn assert_bad_input(args: &[&str]) -> String {
    let out = nmp(args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

fn pairs(v: &Value) -> Vec<(f64, f64)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

#[test]
fn plant_json_contract() {
    let v = json(&[
        "plant",
        "--plant",
        "stage-case8",
        "--ts",
        "400e-6",
        "--json",
    ]);
    let c = &v["continuous"];
    let zeros = pairs(&c["zeros"]);
    assert_eq!(zeros.len(), 2);
    assert!((zeros[0].0 - 140.0).abs() < 1e-9 && (zeros[1].0 - 250.0).abs() < 1e-9);
    assert_eq!(pairs(&c["poles"]).len(), 5);
    assert!((c["gain"].as_f64().unwrap() - 470.0).abs() < 1e-9);
    let d = &v["discrete"];
    assert_eq!(d["ts"].as_f64().unwrap(), 400e-6);
    assert_eq!(pairs(&d["zeros"]).len(), 4);
    assert_eq!(pairs(&d["poles"]).len(), 5);
    let g = d["gain"].as_f64().unwrap();
    assert!((g - 2.213e-9).abs() < 0.05 * 2.213e-9, "{g}");
    assert_eq!(d["unstable_zeros"].as_array().unwrap().len(), 3);
    assert_eq!(d["discretization_zeros"].as_array().unwrap().len(), 2);
    assert_eq!(d["intrinsic_zeros"].as_array().unwrap().len(), 2);
    // without --ts there is no discrete part
    let v = json(&["plant", "--plant", "ch6", "--json"]);
    assert!(v.get("discrete").is_none());
    assert!(v["continuous"]["dc_gain"].is_null());
    assert_eq!(v["continuous"]["integrators"].as_u64(), Some(1));
}

#[test]
fn plant_text_output_names_the_zero_kinds() {
    let out = nmp(&["plant", "--plant", "stage-case8", "--ts", "400e-6"]);
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("discretization") && s.contains("intrinsic") && s.contains("UNSTABLE"));
}

#[test]
fn bad_inputs_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_string_lossy().to_string()
    };
    let improper = write("improper.toml", "num = [1.0, 2.0, 3.0]\nden = [1.0, 1.0]\n");
    let zero_num = write("zero.toml", "num = [0.0]\nden = [1.0, 1.0]\n");
    let empty_num = write("empty.toml", "num = []\nden = [1.0, 1.0]\n");
    let nan = write("nan.toml", "num = [1.0]\nden = [1.0, nan]\n");
    let common = write("common.toml", "num = [1.0, 1.0]\nden = [1.0, 3.0, 2.0]\n");
    let malformed = write("malformed.toml", "num = [1.0\n");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["plant", "--plant", "stage-case9"], "unknown plant"),
        (vec!["plant", "--plant", "stage-case8", "--ts", "0"], "--ts"),
        (
            vec!["plant", "--plant", "stage-case8", "--ts", "-4e-4"],
            "--ts",
        ),
        (
            vec!["plant", "--plant", "stage-case8", "--ts", "nan"],
            "--ts",
        ),
        (vec!["plant", "--plant", "gantry:height=1"], "no parameter"),
        (vec!["plant", "--plant", &improper], "improper"),
        (vec!["plant", "--plant", &zero_num], "zero"),
        (vec!["plant", "--plant", &empty_num], "empty"),
        (vec!["plant", "--plant", &nan], "not finite"),
        (vec!["plant", "--plant", &common], "irreducible"),
        (vec!["plant", "--plant", &malformed], "malformed TOML"),
        (
            vec!["plant", "--plant", "/no/such/plant.toml"],
            "cannot read",
        ),
        (vec!["plant"], "--plant"),
        (vec!["frobnicate"], "frobnicate"),
    ];
    for (args, needle) in cases {
        let err = assert_bad_input(&args);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn bode_writes_csv_and_svg_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("b.csv");
    let svg = dir.path().join("b.svg");
    for p in [&csv, &svg] {
        let out = nmp(&[
            "bode",
            "--plant",
            "stage-case8",
            "--ts",
            "400e-6",
            "--points",
            "50",
            "--out",
            p.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "freq_hz,magnitude_db,phase_deg,magnitude_db_discrete,phase_deg_discrete"
    );
    assert_eq!(lines.count(), 50);
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.starts_with("<svg") && s.contains("</svg>") && s.contains("polyline"));
    // only the two outputs: no temporary files left
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);

    let d = dir.path().join("d.csv");
    // --fmax equal to --fmin is refused
    assert!(
        assert_bad_input(&[
            "bode",
            "--plant",
            "ch6",
            "--fmin",
            "10",
            "--fmax",
            "10",
            "--out",
            d.to_str().unwrap()
        ])
        .contains("--fmax")
    );
}

#[test]
fn bode_delay_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let read = |name: &str, delay: &str| -> f64 {
        let p = dir.path().join(name);
        let out = nmp(&[
            "bode",
            "--plant",
            "ch6",
            "--delay",
            delay,
            "--fmin",
            "1",
            "--fmax",
            "2",
            "--points",
            "2",
            "--out",
            p.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let t = std::fs::read_to_string(p).unwrap();
        t.lines()
            .nth(1)
            .unwrap()
            .split(',')
            .nth(2)
            .unwrap()
            .parse()
            .unwrap()
    };
    let without = read("a.csv", "0");
    let with = read("b.csv", "0.01");
    let expect = -(2.0 * std::f64::consts::PI * 1.0 * 0.01f64).to_degrees();
    assert!(
        (with - without - expect).abs() < 1e-6,
        "{with} {without} {expect}"
    );
}

#[test]
fn bode_output_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/dir/b.svg");
    let err = assert_bad_input(&["bode", "--plant", "ch6", "--out", missing.to_str().unwrap()]);
    assert!(err.contains("does not exist"), "{err}");
    let wrong = dir.path().join("b.png");
    assert!(
        assert_bad_input(&["bode", "--plant", "ch6", "--out", wrong.to_str().unwrap()])
            .contains(".csv or .svg")
    );
    let ok = dir.path().join("b.svg");
    assert!(
        assert_bad_input(&[
            "bode",
            "--plant",
            "ch6",
            "--delay",
            "-1",
            "--out",
            ok.to_str().unwrap()
        ])
        .contains("--delay")
    );
    assert!(
        assert_bad_input(&["bode", "--plant", "nope", "--out", ok.to_str().unwrap()])
            .contains("unknown plant")
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written on failure"
    );
}

#[test]
fn plants_lists_the_library() {
    let out = nmp(&["plants"]);
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    for name in [
        "stage-case1",
        "stage-case8",
        "stage-physical",
        "gantry",
        "ch6",
        "test10",
        "test24",
        "order12",
    ] {
        assert!(s.contains(name));
    }
    // the embedded test plants need no source tree
    let v = json(&["plant", "--plant", "test16", "--json"]);
    assert_eq!(v["continuous"]["order"], 16, "{v}");
}

#[test]
fn simulate_json_contract() {
    let v = json(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--method",
        "pptc",
        "--json",
    ]);
    for key in [
        "method",
        "ts",
        "frame_samples",
        "preactuation_time",
        "max_error_frames",
        "max_error_samples",
        "max_error_intersample",
        "max_error_after_preactuation",
        "max_abs_input",
        "max_abs_feedback",
        "lifted_condition_number",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["method"], "pptc");
    assert_eq!(v["ts"].as_f64(), Some(400e-6));
    assert_eq!(v["frame_samples"].as_u64(), Some(5));
    assert!(v["preactuation_time"].as_f64().unwrap() > 0.0);
    assert!(v["max_error_frames"].as_f64().unwrap() <= 1e-10 * 1.6e-3);
    assert!(v["max_abs_feedback"].as_f64().unwrap() <= 1e-9 * v["max_abs_input"].as_f64().unwrap());
    assert!(v["lifted_condition_number"].as_f64().unwrap() > 1.0);
    // single-rate methods have no lifted model
    let z = json(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--method",
        "zpetc",
        "--json",
    ]);
    assert!(z["lifted_condition_number"].is_null());
    assert_eq!(z["frame_samples"].as_u64(), Some(1));
}

#[test]
fn simulate_writes_traces_and_design_writes_the_feedforward() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    let fine = dir.path().join("fine.csv");
    let out = nmp(&[
        "simulate",
        "--plant",
        "stage-case6",
        "--method",
        "cpmi",
        "--out",
        trace.to_str().unwrap(),
        "--out-intersample",
        fine.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = std::fs::read_to_string(&trace).unwrap();
    assert!(t.starts_with("t,r,y,y_nominal,u_ff,u_fb,u,error\n"));
    let f = std::fs::read_to_string(&fine).unwrap();
    assert!(f.lines().count() > 20 * (t.lines().count() - 1));
    let ff = dir.path().join("ff.csv");
    let out = nmp(&[
        "design",
        "--plant",
        "stage-case8",
        "--method",
        "pptc",
        "--out",
        ff.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&ff).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,u,y_nominal"));
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(first[0] < 0.0, "PPTC preactuates: {first:?}");
}

#[test]
fn compare_reproduces_table_2_2_by_default() {
    let v = json(&["compare", "--json"]);
    assert_eq!(v["plant"], "stage-case8");
    assert_eq!(v["table_2_2_ordering"]["holds"], true);
    let methods = v["methods"].as_array().unwrap();
    let get = |name: &str| methods.iter().find(|m| m["method"] == name).unwrap();
    let cpmi = get("cpmi")["max_error_samples"].as_f64().unwrap();
    assert!((cpmi - 20.0e-6).abs() < 0.05 * 20.0e-6);
    let pptc = get("pptc")["max_error_between_frames"].as_f64().unwrap();
    assert!((pptc - 0.00491e-6).abs() < 0.05 * 0.00491e-6);
    assert_eq!(v["skipped"][0]["method"], "ptc");
    assert_eq!(v["table_3_1_ordering"]["holds"], true);
    let g = json(&[
        "compare",
        "--plant",
        "gantry:lm=0.3",
        "--methods",
        "fpptc,pptc-truncated,tsa",
        "--json",
    ]);
    let verdict = g["table_3_1_ordering"]["verdict"].as_str().unwrap();
    assert!(g["table_3_1_ordering"]["holds"].is_boolean() && !verdict.is_empty());
    let text = String::from_utf8_lossy(&nmp(&["compare"]).stdout).to_string();
    assert!(text.contains("Table 2.2") && text.contains("holds"));
}

#[test]
fn cases_report_section_2_5() {
    let v = json(&["cases", "--json"]);
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 8);
    for c in cases {
        assert!(
            c["max_error_frames"].as_f64().unwrap() <= 1e-10 * 1.6e-3,
            "{c}"
        );
        let zeros = c["zeros"].as_array().unwrap();
        let unstable = zeros.iter().any(|z| z[0].as_f64().unwrap() > 0.0);
        assert_eq!(
            c["preactuation_time"].as_f64().unwrap() > 0.0,
            unstable,
            "{c}"
        );
    }
    assert!(cases[1]["postactuation_time"].as_f64().unwrap() > 0.0);
    assert_eq!(cases[7]["postactuation_time"].as_f64().unwrap(), 0.0);
}

#[test]
fn method_and_reference_errors_exit_2() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["simulate", "--plant", "stage-case8", "--method", "magic"],
            "unknown method",
        ),
        (
            vec!["simulate", "--plant", "stage-case8", "--method", "ptc"],
            "use pptc",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--traj",
                "step:degree=3",
            ],
            "continuous derivatives",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--traj",
                "ramp",
            ],
            "unknown reference",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--preactuation",
                "-1",
            ],
            "preactuation",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--ts",
                "0",
            ],
            "sampling period",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--phase-margin",
                "120",
            ],
            "phase margin",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--until",
                "0.01",
            ],
            "--until",
        ),
        (vec!["compare", "--methods", "npzi,nope"], "unknown method"),
        (
            vec!["simulate", "--plant", "ch6", "--method", "pptc-modal"],
            "use pptc",
        ),
        (
            vec!["design", "--plant", "ch6:x=1", "--method", "pptc"],
            "no parameter",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "fpptc",
                "--preactuation",
                "1e-4",
            ],
            "too short for FPPTC",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "mintime",
                "--umax",
                "1",
            ],
            "infeasible",
        ),
        (
            vec![
                "design",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--out",
                "/nonexistent/dir/ff.csv",
            ],
            "does not exist",
        ),
        (
            vec!["reproduce", "--quiet", "--out", "/proc/nmp-report"],
            "--out '/proc/nmp-report': cannot write into '/proc'",
        ),
    ];
    for (args, needle) in cases {
        let err = assert_bad_input(&args);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn wave_reports_modes_and_the_filter_error() {
    let v = json(&["wave", "--length", "1.2", "--position", "0.12", "--json"]);
    let f = v["resonances_hz"].as_array().unwrap();
    assert_eq!(f.len(), 3);
    // k c0/(2L)
    for (k, fk) in f.iter().enumerate() {
        let want = (k + 1) as f64 * 343.4 / 2.4;
        assert!((fk.as_f64().unwrap() - want).abs() < 1e-9 * want, "{fk}");
    }
    assert!(v["wcf_max_gain_error_db"].as_f64().unwrap() < 0.1);
    assert!(v["wcf_max_phase_error_deg"].as_f64().unwrap() < 1.0);
    assert!(assert_bad_input(&["wave", "--k1", "1.5"]).contains("k1"));
    // Fig. 8.14(b) at the experiments' sensor position: each peak brought down by tens of dB
    let v = json(&["wave", "--length", "2.2", "--position", "0.22", "--json"]);
    let r = v["peak_removal_db"].as_array().unwrap();
    assert_eq!(r.len(), 3);
    for (x, want) in r.iter().zip([36.7, 41.4, 42.1]) {
        assert!((x.as_f64().unwrap() - want).abs() < 0.2, "{r:?}");
    }
    let v = json(&["wave", "--points", "50", "--json"]);
    let r = v["response"].as_array().unwrap();
    assert_eq!(r.len(), 50);
    assert!((r[0]["hz"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((r[0]["shaped_deg"].as_f64().unwrap() + 90.0).abs() < 1e-6);
    // the discrete-time loop: three modes attenuated, traces on request
    let a = v["mode_attenuation_db"].as_array().unwrap();
    assert_eq!(a.len(), 3);
    assert!(a.iter().all(|x| x.as_f64().unwrap() >= 20.0), "{a:?}");
    assert!(v["step_response"].is_null());
    let v = json(&["wave", "--traces", "--crossover", "0.5", "--json"]);
    assert!((v["pressure_loop"]["crossover_hz"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert_eq!(v["step_response"].as_array().unwrap().len(), 2000);
    assert_eq!(v["error_spectrum"].as_array().unwrap().len(), 500);
    assert!(assert_bad_input(&["wave", "--crossover", "400"]).contains("crossover"));
}

#[test]
fn the_default_step_is_smooth_enough_for_a_16th_order_plant() {
    let plant = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/test16.toml");
    let v = json(&[
        "simulate",
        "--plant",
        plant,
        "--method",
        "mrff-modal",
        "--json",
    ]);
    assert!(
        v["traj"].as_str().unwrap().contains("degree=31"),
        "{}",
        v["traj"]
    );
    // a reference the user gave is kept, and refused when too rough (2.28)
    let err = assert_bad_input(&[
        "simulate",
        "--plant",
        plant,
        "--method",
        "mrff-modal",
        "--traj",
        "step:degree=15",
    ]);
    assert!(err.contains("continuous derivatives"), "{err}");
}

#[test]
fn sweep_reports_the_truncation_curve_and_its_fit() {
    let v = json(&["sweep", "--preactuation", "1:6:6", "--json"]);
    assert!((v["tau"].as_f64().unwrap() - 1.0 / 140.0).abs() < 1e-9);
    let methods = v["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 4);
    let pptc = methods
        .iter()
        .find(|m| m["method"] == "pptc-truncated")
        .unwrap();
    let slope = pptc["fit"]["slope_per_tau"].as_f64().unwrap();
    assert!((-1.1..-0.8).contains(&slope), "{slope}");
    assert_eq!(pptc["max_error"].as_array().unwrap().len(), 6);
    // a window too short for the minimum-time design is a gap (null), not a failed sweep
    let v = json(&[
        "sweep",
        "--methods",
        "mintime",
        "--preactuation",
        "0.2:3:2",
        "--json",
    ]);
    let e = v["methods"][0]["max_error"].as_array().unwrap();
    assert!(e[0].is_null(), "{e:?}");
    assert!(e[1].as_f64().unwrap() < 1e-4, "{e:?}");
    assert!(assert_bad_input(&["sweep", "--preactuation", "3:1:4"]).contains("FROM"));
    assert!(assert_bad_input(&["sweep", "--plant", "stage-case1"]).contains("no unstable zero"));
    assert!(
        assert_bad_input(&[
            "simulate",
            "--plant",
            "stage-case8",
            "--method",
            "fpptc",
            "--preactuation",
            "1e-4"
        ])
        .contains("too short")
    );
}

#[test]
fn tables_and_constrained_methods() {
    let v = json(&["tables", "--json"]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 11);
    let get = |m: &str| {
        rows.iter().find(|r| r["method"] == m).unwrap()["max_error"]
            .as_f64()
            .unwrap()
    };
    assert!(get("fpptc") < get("pptc-truncated") && get("pptc-truncated") < get("tsa"));
    assert!(get("optmrff") < get("zpetc"));
    let m = json(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--method",
        "mintime",
        "--umax",
        "98",
        "--json",
    ]);
    assert_eq!(m["feasible"], true);
    let t = m["minimal_preactuation_time"].as_f64().unwrap();
    assert!(t > 0.0 && t < 0.05, "{t}");
    assert!(m["max_abs_input"].as_f64().unwrap() <= 98.0 * (1.0 + 1e-6));
    assert!(m["max_error_after_preactuation"].as_f64().unwrap() <= 1e-10 * 1.6e-3);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "optmrff",
                "--umax",
                "1",
            ],
            "infeasible",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--preactuation",
                "1e9",
            ],
            "beyond the budget",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--until",
                "1e6",
            ],
            "20.0 GB",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--traj",
                "step:height=1e300",
            ],
            "overflows",
        ),
        (
            // PPTC's own input after t = 0 breaks the bound: refused at once, naming its peak
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "mintime",
                "--umax",
                "1e-300",
            ],
            "reaches 9.7188e1",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "mintime",
                "--umin",
                "5",
                "--umax",
                "1",
            ],
            "empty",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "mintime",
                "--objective",
                "e7",
            ],
            "objective",
        ),
        (vec!["tables", "--plant", "stage-case1"], "no unstable zero"),
    ];
    for (args, needle) in cases {
        let err = assert_bad_input(&args);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn mrff_json_contract() {
    let v = json(&["mrff", "--plant", "ch6", "--json"]);
    let r = v["realizations"].as_array().unwrap();
    assert_eq!(r[0]["name"], "ccf");
    assert_eq!(r[0]["frame_samples"].as_u64(), Some(4));
    assert!((r[0]["condition_number"].as_f64().unwrap() - 1.36e11).abs() < 0.02 * 1.36e11);
    assert_eq!(r[1]["name"], "modal");
    assert_eq!(r[1]["frame_samples"].as_u64(), Some(2));
    assert!((r[1]["condition_number"].as_f64().unwrap() - 5.00e3).abs() < 0.02 * 5.00e3);
    assert_eq!(v["table_6_1"].as_array().unwrap().len(), 3);
}

#[test]
fn mrff_on_high_order_plants_reports_the_singular_ccf_lift() {
    for (n, degree) in [(10, "19"), (12, "23")] {
        let plant = format!("{}/../../examples/test{n}.toml", env!("CARGO_MANIFEST_DIR"));
        let traj = format!("step:degree={degree}");
        let v = json(&["mrff", "--plant", &plant, "--traj", &traj, "--json"]);
        let r = v["realizations"].as_array().unwrap();
        assert!(
            r[0]["condition_number"].is_null() && r[0]["singular"] == true,
            "{n}: {}",
            r[0]
        );
        assert!(r[1]["condition_number"].as_f64().unwrap() < 1e5, "{n}");
        let t = v["table_6_1"].as_array().unwrap();
        assert!(
            t[1]["refused"]
                .as_str()
                .unwrap()
                .contains("condition number")
        );
        // not exact (one mode is matched), but within 1e-5 of the move
        assert!(
            t[2]["max_error_samples"].as_f64().unwrap() < 1e-5 * 1.6e-3,
            "{n}: {}",
            t[2]
        );
    }
}

#[test]
fn compare_survives_a_method_whose_bounds_are_infeasible() {
    // with the default bounds both constrained methods are feasible on the gantry (optmrff
    // needs a peak input of 9.05e-6 against ZPETC's 2.69e-5)
    let v = json(&["compare", "--plant", "gantry:lm=0.3", "--json"]);
    for m in ["mintime", "optmrff"] {
        assert!(
            v["methods"]
                .as_array()
                .unwrap()
                .iter()
                .any(|r| r["method"] == m),
            "{m}: {}",
            v["skipped"]
        );
    }
    // below those peaks they are proven infeasible, and reported beside the table
    let v = json(&[
        "compare",
        "--plant",
        "gantry:lm=0.3",
        "--umax",
        "5e-6",
        "--json",
    ]);
    let skipped = v["skipped"].as_array().unwrap();
    for m in ["mintime", "optmrff"] {
        assert!(
            skipped
                .iter()
                .any(|s| s["method"] == m && s["reason"].as_str().unwrap().contains("infeasible")),
            "{m}: {skipped:?}"
        );
    }
    assert!(
        v["methods"]
            .as_array()
            .unwrap()
            .iter()
            .any(|m| m["method"] == "fpptc")
    );
    let c1 = json(&[
        "compare",
        "--plant",
        "stage-case1",
        "--methods",
        "fpptc,pptc-truncated,tsa",
        "--json",
    ]);
    assert!(
        c1["table_3_1_ordering"]["verdict"]
            .as_str()
            .unwrap()
            .contains("not applicable")
    );
}

#[test]
fn pneumatic_reports_the_contract_keys() {
    let v = json(&["pneumatic", "--json"]);
    for c in ["conv", "prop"] {
        for k in ["bandwidth_hz", "phase_margin_deg", "gain_margin_db"] {
            assert!(v["pressure_loop"][c][k].as_f64().is_some(), "{c}.{k}");
        }
    }
    let bw = |c: &str| v["pressure_loop"][c]["bandwidth_hz"].as_f64().unwrap();
    assert!(bw("prop") >= 2.5 * bw("conv"));
    let err = |c: &str| v["scan"][c]["max_error"].as_f64().unwrap();
    for c in ["conv", "prop", "prop2"] {
        assert!(v["scan"][c]["rms_error"].as_f64().unwrap() > 0.0);
    }
    assert!(err("conv") > err("prop") && err("prop") > err("prop2"));
    let smith = v["disturbance_offset"]["smith"].as_f64().unwrap();
    let modified = v["disturbance_offset"]["modified_smith"].as_f64().unwrap();
    // 10 ms × 10 kPa/s
    assert!((smith - 100.0).abs() < 0.1, "{smith}");
    assert!(modified.abs() < 1e-6, "{modified}");
    // Fig. 7.4: 10 ms from valve command to pressure, in all
    let d = v["valve_step"]["apparent_delay_s"].as_f64().unwrap();
    assert!((d - 10e-3).abs() <= 0.5e-3, "{d}");
    // the printed crossovers beside ours
    assert_eq!(
        v["dissertation"]["pressure_loop"]["conv"]["phase_margin_hz"],
        6.9
    );
    assert!(
        v["pressure_loop"]["conv"]["phase_margin_hz"]
            .as_f64()
            .is_some()
    );
    assert!(assert_bad_input(&["pneumatic", "--delay=-1"]).contains("delay"));
    assert!(assert_bad_input(&["pneumatic", "--delay=2e-3"]).contains("low-pass"));
    assert!(assert_bad_input(&["pneumatic", "--velocity", "1"]).contains("stroke"));
}

#[test]
fn reproduce_refuses_an_unusable_output_path_before_computing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("taken");
    std::fs::write(&file, b"x").unwrap();
    let err = assert_bad_input(&["reproduce", "--quiet", "--out", file.to_str().unwrap()]);
    assert!(err.contains("not a directory"), "{err}");
    // nothing written beside it
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn advise_follows_chapter_9_and_checks_the_limits() {
    let v = json(&["advise", "--plant", "stage-case8", "--json"]);
    assert_eq!(v["recommendation"], "pptc");
    let v = json(&[
        "advise",
        "--plant",
        "stage-case8",
        "--preactuation-budget",
        "0",
        "--json",
    ]);
    assert_eq!(v["guide"], "optmrff");
    assert_eq!(v["recommendation"], "optmrff");
    let v = json(&[
        "advise",
        "--plant",
        "stage-case8",
        "--preactuation-budget",
        "0.02",
        "--json",
    ]);
    assert_eq!(v["recommendation"], "fpptc");
    let c = v["candidates"].as_array().unwrap();
    assert!(c.iter().all(|c| c["max_error"].as_f64().is_some()));
    // an error bound FPPTC misses hands the recommendation to the best candidate that meets it
    let fp = c.iter().find(|c| c["method"] == "fpptc").unwrap()["max_error"]
        .as_f64()
        .unwrap();
    let best = c
        .iter()
        .filter(|c| c["meets_limits"].as_bool().unwrap())
        .map(|c| c["max_error"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    if best < fp {
        let e = format!("{}", 0.5 * (best + fp));
        let v = json(&[
            "advise",
            "--plant",
            "stage-case8",
            "--preactuation-budget",
            "0.02",
            "--emax",
            &e,
            "--json",
        ]);
        assert_ne!(v["recommendation"], "fpptc");
        assert!(v["reason"].as_str().unwrap().contains("does not meet"));
    }
    assert!(
        assert_bad_input(&[
            "advise",
            "--plant",
            "stage-case8",
            "--preactuation-budget=-1"
        ])
        .contains("budget")
    );
}

#[test]
fn compare_writes_a_report_page() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("page");
    let o = nmp(&[
        "compare",
        "--methods",
        "pptc,zpetc",
        "--report",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("compare_errors.svg") && html.contains("pptc"));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    // the default setup puts Table 2.2's figure beside ours
    assert!(
        rows.iter()
            .all(|r| r["dissertation"].as_f64().is_some() && r["ours"].as_f64().is_some())
    );
    assert!(out.join("compare_inputs.svg").exists());
}

#[test]
fn help_texts_list_every_method_of_the_registry() {
    for cmd in ["simulate", "design", "compare"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_nmp"))
            .args([cmd, "--help"])
            .output()
            .unwrap();
        let help = String::from_utf8_lossy(&out.stdout);
        for m in nmp::ff::Method::ALL {
            assert!(help.contains(m.name()), "{cmd} --help lacks {}", m.name());
        }
    }
}

#[test]
fn a_mass_gets_its_feedback_and_exact_pptc() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mass.toml");
    std::fs::write(
        &path,
        "name = \"mass\"\nnum = [1.0]\nden = [2.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let v = json(&[
        "simulate",
        "--plant",
        path.to_str().unwrap(),
        "--method",
        "pptc",
        "--json",
    ]);
    let fb = &v["feedback"];
    assert!(fb["phase_margin_deg"].as_f64().unwrap() >= 36.0, "{fb}");
    assert!(fb["gain_margin_db"].as_f64().unwrap() >= 6.0, "{fb}");
    assert_eq!(fb["margins_met"], true);
    assert!(
        v["max_error_frames"].as_f64().unwrap() <= 1e-9 * 1.6e-3,
        "{v}"
    );
}

#[test]
fn a_controller_file_closes_the_loop_or_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("pid.toml");
    std::fs::write(
        &good,
        "[pid]\nkp = 5000.0\nki = 10000.0\nkd = 30.0\ntau_d = 1e-3\n",
    )
    .unwrap();
    let v = json(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--method",
        "pptc",
        "--controller",
        good.to_str().unwrap(),
        "--json",
    ]);
    let gm = v["feedback"]["gain_margin_db"].as_f64().unwrap();
    let hz = v["feedback"]["phase_crossover_hz"].as_f64().unwrap();
    assert!(
        (gm - 10.35).abs() < 0.02 && (hz - 13.38).abs() < 0.02,
        "{}",
        v["feedback"]
    );
    assert!(
        v["feedback"]["source"]
            .as_str()
            .unwrap()
            .contains("pid.toml")
    );
    let c = json(&[
        "compare",
        "--methods",
        "pptc,zpetc",
        "--controller",
        good.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        c["feedback"]["source"]
            .as_str()
            .unwrap()
            .contains("pid.toml"),
        "{}",
        c["feedback"]
    );
    let hot = dir.path().join("hot.toml");
    std::fs::write(
        &hot,
        "[pid]\nkp = 1e4\nki = 2e4\nkd = 200.0\ntau_d = 2e-3\n",
    )
    .unwrap();
    let e = assert_bad_input(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--method",
        "pptc",
        "--controller",
        hot.to_str().unwrap(),
    ]);
    assert!(e.contains("unstable") && e.contains("|z|"), "{e}");
}

#[test]
fn long_frames_on_a_plant_whose_n_sample_lift_is_singular() {
    let plant = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/order12.toml");
    let v = json(&["simulate", "--plant", plant, "--method", "pptc", "--json"]);
    let n = v["frame_samples"].as_u64().unwrap();
    assert!(n > 12, "{n}");
    assert!(v["lifted_condition_number"].as_f64().unwrap() <= 1e8);
    assert!(
        v["max_error_frames"].as_f64().unwrap() <= 1e-9 * 1.6e-3,
        "{v}"
    );
    assert!(v["notes"][0].as_str().unwrap().contains("frames of"), "{v}");
    // a given length is kept, also by the methods built on PPTC's table
    for method in ["pptc", "fpptc", "mintime"] {
        let v = json(&[
            "simulate",
            "--plant",
            plant,
            "--method",
            method,
            "--frame-samples",
            "200",
            "--json",
        ]);
        assert_eq!(v["frame_samples"], 200, "{method}");
    }
    let err = assert_bad_input(&[
        "simulate",
        "--plant",
        plant,
        "--method",
        "pptc",
        "--frame-samples",
        "5",
    ]);
    assert!(err.contains("order 12"), "{err}");
    // at 12 samples only the singular lifts are left: refused, with their condition numbers
    let err = assert_bad_input(&[
        "simulate",
        "--plant",
        plant,
        "--method",
        "pptc",
        "--frame-samples",
        "12",
    ]);
    assert!(
        err.contains("condition number") && err.contains("longer frames"),
        "{err}"
    );
}

#[test]
fn method_settings_reach_their_methods() {
    let v = json(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--method",
        "fpptc",
        "--redundancy",
        "2",
        "--json",
    ]);
    assert!(v["notes"][0].as_str().unwrap().contains("n_r = 2"), "{v}");
    let err = assert_bad_input(&[
        "simulate",
        "--plant",
        "ch6",
        "--method",
        "mrff-modal",
        "--mode",
        "5",
    ]);
    assert!(err.contains("2 modes"), "{err}");
    // the long help lists every method of the registry with its line
    let out = nmp(&["simulate", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    for info in nmp::ff::METHODS {
        assert!(
            help.contains(info.name) && help.contains(info.summary),
            "{}",
            info.name
        );
    }
}

fn measured_csv() -> Option<String> {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        here.join("../../../shared/data/fditools-multisine/multisine_a.csv"),
        std::path::PathBuf::from("/work/shared/data/fditools-multisine/multisine_a.csv"),
    ]
    .iter()
    .find(|p| p.exists())
    .map(|p| p.display().to_string())
}

#[test]
fn frf_and_fit_contracts_on_the_measured_rig() {
    let data = measured_csv().expect("the measured record of ../shared/data/fditools-multisine");
    let v = json(&[
        "frf",
        "--data",
        &data,
        "--input",
        "iq",
        "--output",
        "theta_load",
        "--json",
    ]);
    assert_eq!(v["fs"], 2500.0);
    assert_eq!(v["period_samples"], 2500);
    assert_eq!(v["periods"], 19);
    let lines = v["lines"].as_array().unwrap();
    assert_eq!(lines.len(), 240);
    for key in [
        "hz",
        "re",
        "im",
        "magnitude_db",
        "phase_deg",
        "std_relative",
    ] {
        assert!(lines[0][key].is_f64(), "{key}");
    }
    let dir = std::env::temp_dir().join(format!("nmp-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let frf_csv = dir.join("frf.csv");
    let model = dir.join("load.toml");
    let out = nmp(&[
        "frf",
        "--data",
        &data,
        "--input",
        "iq",
        "--output",
        "theta_load",
        "--out",
        frf_csv.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    // the fit from the FRF file equals the fit from the data
    let rel = |x: &Value| x["fit"]["median_relative_error"].as_f64().unwrap();
    // no option: the README's plain example
    let from_file = json(&["fit", "--frf", frf_csv.to_str().unwrap(), "--json"]);
    let v = json(&[
        "fit",
        "--data",
        &data,
        "--input",
        "iq",
        "--output",
        "theta_load",
        "--validate",
        &data,
        "--out",
        model.to_str().unwrap(),
        "--json",
    ]);
    for key in ["zeros", "poles", "gain", "delay", "roots"] {
        assert!(!v["model"][key].is_null(), "model.{key}");
    }
    for key in [
        "median_relative_error",
        "p90_relative_error",
        "max_relative_error",
        "holdout_median_relative_error",
    ] {
        assert!(v["fit"][key].is_f64(), "fit.{key}");
    }
    assert_eq!(v["relative_degree"], 4);
    assert!(v["fit"]["median_relative_error"].as_f64().unwrap() <= 0.073);
    // every root but the integrators in the band, each with its frequency and damping
    let (lo, hi) = (
        v["band"]["from_hz"].as_f64().unwrap(),
        v["band"]["to_hz"].as_f64().unwrap(),
    );
    assert_eq!((lo, hi), (11.0 / 20.0, 250.0 * 4.0));
    for r in v["model"]["roots"].as_array().unwrap() {
        let hz = r["hz"].as_f64().unwrap();
        assert!(r["zeta"].is_f64() && r["kind"].is_string());
        assert!(r["in_band"].as_bool().unwrap());
        assert!(r["kind"] == "integrator" || (lo..=hi).contains(&hz), "{r}");
    }
    let w = v["uncertainty"].as_array().unwrap();
    assert!(w.len() >= 4 && w.iter().all(|p| p["hz"].is_f64() && p["relative"].is_f64()));
    // validated on the measurement it was fitted to: its own figures
    let own = v["validation"]["median_relative_error"].as_f64().unwrap();
    assert!((own / rel(&v) - 1.0).abs() < 1e-9, "{own}");
    let r = &v["resonances"][0];
    assert!((r["hz"].as_f64().unwrap() - 76.4).abs() <= 0.5 && r["zeta"].is_f64());
    assert!(v["antiresonances"].is_array());
    assert!(
        (rel(&from_file) / rel(&v) - 1.0).abs() < 1e-6,
        "{} {}",
        rel(&from_file),
        rel(&v)
    );
    // the model file is a plant file, PPTC is exact at its frames, and robust draws plants
    // from the uncertainty it carries
    let m = model.to_str().unwrap();
    let p = json(&["plant", "--plant", m, "--json"]);
    assert_eq!(p["continuous"]["relative_degree"], 4);
    let s = json(&["simulate", "--plant", m, "--method", "pptc", "--json"]);
    let frames = s["max_error_frames"].as_f64().unwrap();
    assert!(s["preactuation_time"].as_f64().unwrap() < 0.01, "{s}");
    assert!(frames < 1e-12 * 1.6e-3, "{frames:e}");
    let r = json(&[
        "robust",
        "--plant",
        m,
        "--perturb",
        "fit",
        "--samples",
        "100",
        "--json",
    ]);
    assert_eq!(r["perturb"]["fit"], true);
    let spread = &r["fit_spread"];
    assert!(spread["gain_sigma"].as_f64().unwrap() > 0.0);
    assert!(
        spread["roots"]
            .as_array()
            .unwrap()
            .iter()
            .any(|g| g["wn_sigma"].as_f64().unwrap() > 0.0)
    );
    assert_eq!(spread["draws"].as_array().unwrap().len(), w.len());
    assert!(r["methods"].as_array().unwrap().len() > 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_measurements_are_refused_and_nothing_is_written() {
    let data = measured_csv().expect("the measured record");
    let dir = std::env::temp_dir().join(format!("nmp-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("frf.csv");
    let o = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec![
                "frf", "--data", &data, "--input", "iq", "--output", "nope", "--out", o,
            ],
            "no column 'nope'",
        ),
        (
            vec![
                "frf",
                "--data",
                &data,
                "--input",
                "iq",
                "--output",
                "theta_load",
                "--period",
                "2400",
                "--out",
                o,
            ],
            "does not divide",
        ),
        (
            vec![
                "fit",
                "--data",
                &data,
                "--input",
                "iq",
                "--output",
                "theta_load",
                "--order",
                "x",
            ],
            "--order",
        ),
    ] {
        let e = assert_bad_input(&args);
        assert!(e.contains(needle), "{args:?}: {e}");
        assert!(!out.exists());
    }
    let nan = dir.join("nan.csv");
    std::fs::write(&nan, "t,u,y\n0,1,2\n0.001,NaN,3\n").unwrap();
    let e = assert_bad_input(&[
        "frf",
        "--data",
        nan.to_str().unwrap(),
        "--input",
        "u",
        "--output",
        "y",
    ]);
    assert!(e.contains("not finite"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn robust_json_contract_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robust");
    let args = [
        "robust",
        "--methods",
        "zpetc,pptc",
        "--perturb",
        "gain=5%,wn=3%,zeta=30%,delay=0:200e-6",
        "--samples",
        "12",
        "--seed",
        "4",
        "--quantization",
        "1e-9",
        "--noise",
        "2e-9",
        "--sweep",
        "pole2.wn:-5%:5%:3",
        "--json",
        "--report",
        out.to_str().unwrap(),
    ];
    let v = json(&args);
    assert_eq!(v["samples"].as_u64(), Some(12));
    assert_eq!(v["seed"].as_u64(), Some(4));
    assert_eq!(v["perturb"]["wn"].as_f64(), Some(0.03));
    assert_eq!(v["perturb"]["distribution"].as_str(), Some("uniform"));
    let methods = v["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    for m in methods {
        for key in ["median", "p90", "p99", "max", "rms_feedback"] {
            assert!(m[key].as_f64().unwrap() > 0.0, "{key}: {m}");
        }
        let f = m["unstable_fraction"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f));
        assert!(m["median"].as_f64() <= m["p90"].as_f64());
        assert!(m["p99"].as_f64() <= m["max"].as_f64());
    }
    assert_eq!(methods[1]["method"].as_str(), Some("pptc"));
    assert_eq!(v["sweep"]["values"].as_array().unwrap().len(), 3);
    // the same seed, the same figures
    assert_eq!(json(&args)["methods"], v["methods"]);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("robust_box.svg") && html.contains("robust_sensitivity.svg"));
    assert!(out.join("robust_box.svg").exists());
}

#[test]
fn robust_refuses_bad_specs_naming_them_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let err = assert_bad_input(&[
        "robust",
        "--perturb",
        "gain=5%,wn=3x",
        "--report",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("'wn=3x'"), "{err}");
    assert!(!out.exists());
    let err = assert_bad_input(&["robust", "--perturb", "wn=3%", "--distribution", "cauchy"]);
    assert!(err.contains("cauchy"), "{err}");
    let err = assert_bad_input(&["robust", "--sweep", "pole9.wn:-5%:5%:3"]);
    assert!(err.contains("pole"), "{err}");
    let err = assert_bad_input(&["robust"]);
    assert!(err.contains("--perturb"), "{err}");
    let err = assert_bad_input(&["robust", "--perturb", "wn=3%", "--samples", "0"]);
    assert!(err.contains("sample"), "{err}");
}

/// A plant file: the gantry model of `examples/gantry-tf.toml` behind `delay` (TOML text).
fn delayed_gantry(dir: &std::path::Path, name: &str, delay: &str) -> String {
    let text = format!(
        "delay = {delay}\nnum = [-5.401056e9, 1.2502896e10, 1.05948480e14]\nden = [1.0, 10007.469, 115480.380058, 407979080.46, 752798800.0, 0.0]\n"
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

/// `delay = 1e6` (seconds) in a plant file ran `nmp simulate` for 55 s into "internal error:
/// capacity overflow": every path that takes the delayed plant refuses it at once, naming its
/// samples and the limit, and writes nothing.
#[test]
fn a_huge_plant_delay_is_refused_at_once_on_every_path() {
    let dir = tempfile::tempdir().unwrap();
    let huge = delayed_gantry(dir.path(), "huge.toml", "1e6");
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    let report = dir.path().join("report");
    let r = report.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["simulate", "--plant", &huge, "--method", "pptc", "--out", o],
            "sample budget of 50000000 samples",
        ),
        (
            vec!["design", "--plant", &huge, "--method", "zpetc", "--out", o],
            "sample budget",
        ),
        (
            vec!["compare", "--plant", &huge, "--methods", "pptc,zpetc"],
            "the simulated loop holds",
        ),
        (
            vec![
                "robust",
                "--plant",
                &huge,
                "--perturb",
                "wn=3%",
                "--samples",
                "4",
                "--report",
                r,
            ],
            "the simulated loop holds",
        ),
        (
            vec!["plant", "--plant", &huge, "--ts", "4e-4"],
            "the sampled delayed model holds",
        ),
    ];
    for (args, needle) in cases {
        let err = assert_bad_input(&args);
        assert!(
            err.contains("input delay of 1e6 s is 2500000000 samples") && err.contains(needle),
            "{args:?}: {err}"
        );
        assert!(!out.exists() && !report.exists(), "{args:?} wrote");
    }
    // the continuous view needs no samples
    assert!(nmp(&["plant", "--plant", &huge]).status.success());
    let vast = delayed_gantry(dir.path(), "vast.toml", "1e300");
    let err = assert_bad_input(&["simulate", "--plant", &vast, "--method", "pptc"]);
    assert!(err.contains("2.500e303 samples"), "{err}");
    for bad in ["inf", "nan", "-1"] {
        let f = delayed_gantry(dir.path(), "bad.toml", bad);
        let err = assert_bad_input(&["simulate", "--plant", &f, "--method", "pptc"]);
        assert!(
            err.contains("finite number of seconds >= 0"),
            "{bad}: {err}"
        );
    }
}

/// A delay of 1 s fits the sample budget but not the simulated loop (48 states): the
/// feedback design, which samples the same loop, refused it at once instead of running its
/// 2505-state model for hours; without feedback the simulation refuses it alike.
#[test]
fn a_delay_longer_than_the_simulated_loop_is_refused_before_the_feedback_design() {
    let dir = tempfile::tempdir().unwrap();
    let long = delayed_gantry(dir.path(), "long.toml", "1.0");
    let out = dir.path().join("trace.csv");
    for extra in [&[][..], &["--no-feedback"][..]] {
        let mut args = vec![
            "simulate",
            "--plant",
            &long,
            "--method",
            "pptc",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let err = assert_bad_input(&args);
        assert!(
            err.contains("is 2500 samples")
                && err.contains("beyond the 43 samples the simulated loop holds"),
            "{err}"
        );
        assert!(!out.exists());
    }
    // the design alone advances the table by the delay's samples
    assert!(
        nmp(&[
            "design",
            "--plant",
            &long,
            "--method",
            "pptc",
            "--out",
            out.to_str().unwrap()
        ])
        .status
        .success()
    );
}

/// `nmp robust --samples 100000000` started a run of about 60 hours without a word: the first
/// samples are timed and a study beyond the time budget is refused with the estimate and the
/// flag that raises the budget; one beyond the most samples a study keeps, with the estimate
/// and that limit. Nothing is written.
#[test]
fn robust_refuses_a_study_beyond_its_time_budget_with_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report");
    let r = report.to_str().unwrap();
    let err = assert_bad_input(&[
        "robust",
        "--perturb",
        "wn=3%",
        "--samples",
        "100000",
        "--max-seconds",
        "1",
        "--report",
        r,
        "--json",
    ]);
    assert!(
        err.contains("the robustness study of 100000 perturbed plants would take about")
            && err.contains("beyond the time budget of 1.0 s")
            && err.contains("--max-seconds "),
        "{err}"
    );
    assert!(!report.exists());
    let err = assert_bad_input(&["robust", "--perturb", "wn=3%", "--samples", "100000000"]);
    assert!(
        err.contains("100000000 perturbed plants would take about")
            && err.contains("at most 1000000")
            && !err.contains("--max-seconds"),
        "{err}"
    );
    let err = assert_bad_input(&["robust", "--perturb", "wn=3%", "--max-seconds", "-5"]);
    assert!(err.contains("time budget (max_seconds)"), "{err}");
    let err = assert_bad_input(&["robust", "--sweep", "gain:-5%:5%:1000000"]);
    assert!(err.contains("from 1 to 100000"), "{err}");
}

/// Negative numbers reach the numeric flags (clap took `-1` for an unknown argument) and are
/// refused with what the domain says.
#[test]
fn negative_numbers_are_refused_by_their_domain_not_by_the_parser() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("model.toml");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["fit", "--delay", "-1", "--out", o],
            "a negative delay (-1 s)",
        ),
        (
            vec!["fit", "--delay", "-1e-3"],
            "a negative delay (-0.001 s)",
        ),
        (vec!["fit", "--order", "-2"], "a negative number of poles"),
        (
            vec!["fit", "--integrators", "-1"],
            "a negative number of integrators",
        ),
        (
            vec!["robust", "--perturb", "wn=3%", "--quantization", "-1"],
            "a negative quantization step",
        ),
        (
            vec!["robust", "--quantization", "-1"],
            "a negative quantization step",
        ),
        (
            vec!["robust", "--perturb", "wn=3%", "--noise", "-1e-9"],
            "a negative noise RMS",
        ),
        (
            vec!["robust", "--perturb", "wn=3%", "--samples", "-1"],
            "a negative count",
        ),
        (
            vec!["robust", "--perturb", "wn=3%", "--seed", "-1"],
            "a negative count",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--mode",
                "-1",
            ],
            "a negative count",
        ),
        (
            vec![
                "simulate",
                "--plant",
                "stage-case8",
                "--method",
                "pptc",
                "--max-samples",
                "-1",
            ],
            "--max-samples must lie in",
        ),
        (
            vec!["wave", "--length", "-1"],
            "chamber length must be positive",
        ),
        (vec!["wave", "--k1", "-0.5"], "k1 must lie in"),
        (vec!["wave", "--modes", "-2"], "a negative count"),
        (vec!["pneumatic", "--delay", "-1"], "valve delay"),
        (
            vec!["pneumatic", "--velocity", "-0.1"],
            "non-negative times and velocity",
        ),
        (vec!["sweep", "--preactuation", "-0.1:0.2:3"], "0 < FROM"),
        (vec!["frf", "--lines", "3,-1"], "a negative count"),
    ];
    for (args, needle) in cases {
        let err = assert_bad_input(&args);
        assert!(
            err.contains(needle) && !err.contains("unexpected argument"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?} wrote");
    }
}

/// `nmp learn`'s contract and the figures the issue asks for: stage-case8 at ±3 % natural
/// frequency, ten trials, without and with a 2 nm sensor.
#[test]
fn learn_json_contract_and_convergence() {
    let base = [
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "wn=3%",
        "--samples",
        "50",
        "--seed",
        "1",
        "--trials",
        "10",
        "--json",
    ];
    let clean = json(&base);
    for key in [
        "trials",
        "monotone_fraction",
        "diverged_fraction",
        "samples",
        "seed",
        "law",
        "contraction",
        "contraction_hz",
    ] {
        assert!(clean.get(key).is_some(), "missing {key}");
    }
    let trials = clean["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 11);
    for key in [
        "trial",
        "median_max_error",
        "p90_max_error",
        "max_max_error",
        "median_max_error_intersample",
        "median_rms_error",
        "max_abs_input",
    ] {
        assert!(trials[10].get(key).is_some(), "trials[].{key}");
    }
    let at = |v: &Value, k: usize, key: &str| v["trials"][k][key].as_f64().unwrap();
    assert!(at(&clean, 0, "median_max_error") > 1e-5);
    assert!(at(&clean, 10, "median_max_error") <= 1e-9, "{clean}");
    assert_eq!(clean["monotone_fraction"], 1.0);
    assert!(clean["contraction"].as_f64().unwrap() < 1.0);
    let noisy = json(&[&base[..], &["--noise", "2e-9"]].concat());
    assert!(at(&noisy, 10, "median_max_error") <= 10e-9, "{noisy}");
    assert!(at(&noisy, 10, "max_max_error") <= 20e-9, "{noisy}");
    assert!(
        at(&noisy, 10, "median_max_error_intersample") <= 20e-9,
        "{noisy}"
    );
    assert_eq!(noisy["diverged_fraction"], 0.0);
    // the gantry: after ten trials at most 1 % of trial 0's median, no divergence
    let g = json(&[
        "learn",
        "--plant",
        "gantry:lm=0.3",
        "--perturb",
        "wn=3%",
        "--samples",
        "20",
        "--trials",
        "10",
        "--json",
    ]);
    assert!(at(&g, 10, "median_max_error") <= 0.01 * at(&g, 0, "median_max_error"));
    assert_eq!(g["diverged_fraction"], 0.0);
    // there the gain 1 would let a trial amplify the error (1.047 at 33 Hz): lowered, said so
    assert!(g["contraction"].as_f64().unwrap() < 1.0, "{g}");
    assert!(g["weights"]["learning_gain"].as_f64().unwrap() < 1.0);
    assert!(!g["notes"].as_array().unwrap().is_empty());
    // refusals before any run
    let e = assert_bad_input(&["learn", "--plant", "stage-case8"]);
    assert!(e.contains("true-plant") || e.contains("perturb"), "{e}");
    let e = assert_bad_input(&[
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "wn=3%",
        "--noise",
        "-1",
    ]);
    assert!(e.contains("noise"), "{e}");
}

/// On the machine: the next feedforward from the one that ran and a measured trial equals the
/// simulation path's trial-1 feedforward (run with `simulate --ff`, it gives the simulation
/// path's trial-1 error); bad trials are refused and nothing is written.
#[test]
fn learn_from_a_measured_trial_round_trip() {
    let dir = std::env::temp_dir().join(format!("nmp-learn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    // the true plant: stage-case8's poles 2 % faster
    std::fs::write(
        p("T.toml"),
        "zeros = [140.0, 250.0]\npoles = [-10200.0, [-42.33, -19.824507560088346], [-42.33, 19.824507560088346], [-12.75, -106.21599455825852], [-12.75, 106.21599455825852]]\ngain = 498.76776\n",
    )
    .unwrap();
    let ok = |args: &[&str]| {
        let out = nmp(args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    ok(&[
        "design",
        "--plant",
        "stage-case8",
        "--method",
        "pptc",
        "--out",
        &p("ff.csv"),
    ]);
    ok(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--true-plant",
        &p("T.toml"),
        "--method",
        "pptc",
        "--out",
        &p("trial.csv"),
    ]);
    let next = json(&[
        "learn",
        "--plant",
        "stage-case8",
        "--ff",
        &p("ff.csv"),
        "--trial",
        &p("trial.csv"),
        "--out",
        &p("next.csv"),
        "--json",
    ]);
    assert!(
        next["predicted_max_error"].as_f64().unwrap()
            < 1e-3 * next["measured_max_error"].as_f64().unwrap()
    );
    let sim = json(&[
        "learn",
        "--plant",
        "stage-case8",
        "--true-plant",
        &p("T.toml"),
        "--trials",
        "1",
        "--json",
    ]);
    let replay = json(&[
        "simulate",
        "--plant",
        "stage-case8",
        "--true-plant",
        &p("T.toml"),
        "--ff",
        &p("next.csv"),
        "--json",
    ]);
    let (a, b) = (
        sim["trials"][1]["max_max_error"].as_f64().unwrap(),
        replay["max_error_samples"].as_f64().unwrap(),
    );
    assert!(a < 0.1 * sim["trials"][0]["max_max_error"].as_f64().unwrap());
    assert!((a - b).abs() <= 1e-9 * a, "{a:e} against {b:e}");
    // refused: times that are not the samples, a missing value, no error column
    let text = std::fs::read_to_string(p("trial.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let shifted: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i == 5 {
                let mut f: Vec<&str> = l.split(',').collect();
                f[0] = "1.2345";
                f.join(",")
            } else {
                l.clone()
            }
        })
        .collect();
    std::fs::write(p("bad_times.csv"), shifted.join("\n")).unwrap();
    lines[7] = lines[7].replacen(',', ",nan,", 1);
    std::fs::write(p("bad_nan.csv"), lines.join("\n")).unwrap();
    std::fs::write(p("bad_cols.csv"), "t,z\n0,1\n0.0004,2\n").unwrap();
    for (file, needle) in [
        ("bad_times.csv", "not the sample"),
        ("bad_nan.csv", ""),
        ("bad_cols.csv", "'error'"),
    ] {
        let out_path = p("never.csv");
        let e = assert_bad_input(&[
            "learn",
            "--plant",
            "stage-case8",
            "--ff",
            &p("ff.csv"),
            "--trial",
            &p(file),
            "--out",
            &out_path,
        ]);
        assert!(e.contains(needle), "{file}: {e}");
        assert!(!std::path::Path::new(&out_path).exists(), "{file}: wrote");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Learning on the measured rig: the model fitted to the first four periods carries its
/// uncertainty, `--perturb fit` draws the plants from it, `--frf` checks the law on the
/// measured loop; the inversion-based law runs beside the default; the page is written; bad
/// settings are refused.
#[test]
fn learn_on_the_fitted_rig_with_its_measured_frf() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/multisine_a_4periods.csv")
        .display()
        .to_string();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let cols = ["--data", &data, "--input", "iq", "--output", "theta_load"];
    json(&[&["frf"][..], &cols, &["--out", &p("frf.csv"), "--json"]].concat());
    json(&[&["fit"][..], &cols, &["--out", &p("rig.toml"), "--json"]].concat());
    let base = [
        "learn",
        "--plant",
        &p("rig.toml"),
        "--perturb",
        "fit",
        "--samples",
        "12",
        "--trials",
        "10",
        "--frf",
        &p("frf.csv"),
        "--json",
    ];
    let v = json(&[&base[..], &["--report", &p("page")]].concat());
    let at = |v: &Value, k: usize| v["trials"][k]["median_max_error"].as_f64().unwrap();
    let frf = v["frf_contraction"].as_f64().expect("frf_contraction");
    assert!(frf < 1.0, "{v}");
    assert!(v["frf_contraction_hz"].as_f64().unwrap() > 0.0);
    assert!(v["contraction"].as_f64().unwrap() >= frf);
    assert!(at(&v, 10) <= 0.01 * at(&v, 0), "{v}");
    assert_eq!(v["diverged_fraction"], 0.0);
    for f in [
        "index.html",
        "learn_error_per_trial.svg",
        "learn_error_first_last.svg",
    ] {
        assert!(dir.path().join("page").join(f).exists(), "{f}");
    }
    let inv = json(&[&base[..], &["--law", "inverse"]].concat());
    assert_eq!(inv["law"], "inverse");
    assert!(at(&inv, 10) <= 0.01 * at(&inv, 0), "{inv}");
    assert_eq!(inv["diverged_fraction"], 0.0);
    // a plant without a measured uncertainty cannot be drawn from it
    let e = assert_bad_input(&[
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "fit",
        "--trials",
        "1",
    ]);
    assert!(e.contains("uncertainty"), "{e}");
    let e = assert_bad_input(&[
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "wn=3%",
        "--error-filter",
        "5000",
    ]);
    assert!(e.contains("Nyquist"), "{e}");
    let e = assert_bad_input(&[
        "learn",
        "--plant",
        "stage-case8",
        "--perturb",
        "wn=3%",
        "--law",
        "magic",
    ]);
    assert!(e.contains("norm-optimal"), "{e}");
}

/// `nmp export --ff`: a feedforward table from a file (here the design's own CSV) is exported
/// as the design is, to the CSV's 16 digits; a learned one the same way.
#[test]
fn export_takes_a_feedforward_table() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let plant = ["--plant", "stage-case8", "--method", "pptc"];
    let out = nmp(&[&["design"][..], &plant, &["--out", &p("ff.csv")]].concat());
    assert!(out.status.success());
    // a table is exported as it is, without --method (its record's method is `table`)
    for (dir, args) in [
        ("plain", plant.to_vec()),
        (
            "table",
            vec!["--plant", "stage-case8", "--ff", &p("ff.csv")],
        ),
    ] {
        let out = nmp(&[&["export"][..], &args, &["--out", &p(dir)]].concat());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let read = |d: &str| -> Value {
        serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(d).join("design.json")).unwrap(),
        )
        .unwrap()
    };
    let (a, b) = (read("plain"), read("table"));
    assert_eq!(
        (a["method"].as_str(), b["method"].as_str()),
        (Some("pptc"), Some("table"))
    );
    let col = |v: &Value, k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (ua, ub) = (col(&a, "u_ff"), col(&b, "u_ff"));
    assert_eq!(ua.len(), ub.len());
    let peak = ua.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (x, y) in ua.iter().zip(&ub) {
        assert!((x - y).abs() <= 1e-15 * peak, "{x} against {y}");
    }
    assert_eq!(a["k0"], b["k0"]);
    let pa = |v: &Value| v["preactuation_time"].as_f64().unwrap();
    assert!(
        (pa(&a) - pa(&b)).abs() < 1e-12,
        "{} against {}",
        pa(&a),
        pa(&b)
    );
    // a table that is not on the samples of --ts is refused, nothing written
    let e = assert_bad_input(
        &[
            &["export", "--plant", "stage-case8"][..],
            &["--ts", "1e-3", "--ff", &p("ff.csv"), "--out", &p("bad")],
        ]
        .concat(),
    );
    assert!(!e.is_empty());
    assert!(!dir.path().join("bad").join("design.json").exists());
}
