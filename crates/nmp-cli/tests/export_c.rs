//! `nmp export` to C, end to end: the design is exported, `examples/c/closed_loop.c` is built
//! with the system C compiler (`cc`, or `$CC`) against the nmp-c static library, run, and its
//! CSV compared with `nmp simulate --out` on the same inputs (at most 1e-12 of the move on
//! every column) and, at full precision, with the library's trace (bit for bit: the C loop
//! steps the same `nmp-rt` blocks in the same order). Also: bad input at the C boundary
//! (`crates/nmp-c/tests/c/bad_input.c`), the refusals of `nmp export`, and the capacities of
//! `nmp.h` against the library's.
//!
//! The static library is built by a nested `cargo build --release -p nmp-c` into its own
//! target directory (`<target>/nmp-c-test`): a nested cargo on the test's own target directory
//! could wait for the lock of the `cargo test` that runs it, and its own directory also works
//! under nextest. It takes nmp-rt and libm only: seconds.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const NMP: &str = env!("CARGO_BIN_EXE_nmp");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The release static library of nmp-c, built once per test process.
fn staticlib() -> &'static Path {
    static LIB: OnceLock<PathBuf> = OnceLock::new();
    LIB.get_or_init(|| {
        // target/release/nmp -> target
        let target = Path::new(NMP)
            .parent()
            .and_then(Path::parent)
            .expect("the nmp binary lies in <target>/<profile>/");
        let dir = target.join("nmp-c-test");
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let out = Command::new(cargo)
            .args([
                "build",
                "--release",
                "--quiet",
                "-p",
                "nmp-c",
                "--manifest-path",
            ])
            .arg(root().join("Cargo.toml"))
            .env("CARGO_TARGET_DIR", &dir)
            .output()
            .expect("cargo runs");
        assert!(
            out.status.success(),
            "cargo build -p nmp-c failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let lib = dir.join("release/libnmp_c.a");
        assert!(lib.is_file(), "{} was not built", lib.display());
        lib
    })
}

/// Builds `source` with the design directory `design` (if any) on the include path.
fn compile(source: &Path, design: Option<&Path>, exe: &Path) {
    let cc = std::env::var_os("CC").unwrap_or_else(|| "cc".into());
    let mut cmd = Command::new(&cc);
    cmd.args(["-O2", "-std=c99", "-Wall", "-Werror", "-I"])
        .arg(root().join("crates/nmp-c/include"));
    if let Some(d) = design {
        cmd.arg("-I").arg(d);
    }
    cmd.arg(source)
        .arg(staticlib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(exe);
    let out = cmd.output().unwrap_or_else(|e| {
        panic!(
            "the C compiler {cc:?} cannot be run ({e}): install one (apt-get install gcc; .ci/run does)"
        )
    });
    assert!(
        out.status.success(),
        "{cc:?} failed on {}:\n{}",
        source.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn nmp(args: &[&str]) -> std::process::Output {
    Command::new(NMP).args(args).output().expect("nmp runs")
}

type Table = (Vec<String>, Vec<Vec<String>>);

fn read_csv(text: &str) -> Table {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

const COLUMNS: [&str; 8] = ["t", "r", "y", "y_nominal", "u_ff", "u_fb", "u", "error"];

/// Exports `flags`, runs the C loop and `nmp simulate --out` and the library's simulation on
/// them, and compares: at most 1e-12 of each column's scale, and bit for bit with the library.
fn compare(name: &str, flags: &[&str], controller: Option<&Path>) {
    let dir = tempfile::tempdir().unwrap();
    let design = dir.path().join("design");
    let mut args: Vec<String> = flags.iter().map(|s| s.to_string()).collect();
    if let Some(c) = controller {
        args.push("--controller".into());
        args.push(c.display().to_string());
    }
    let argv = |cmd: &str, extra: &[&str]| {
        let mut v = vec![cmd.to_string()];
        v.extend(args.iter().cloned());
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let export = argv("export", &["--out", design.to_str().unwrap()]);
    let out = nmp(&export.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        out.status.success(),
        "{name}: nmp export failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(design.join("nmp_design.h").is_file() && design.join("design.json").is_file());
    let sim_csv = dir.path().join("sim.csv");
    let simulate = argv("simulate", &["--out", sim_csv.to_str().unwrap()]);
    let out = nmp(&simulate.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{name}: nmp simulate failed");

    let exe = dir.path().join("loop");
    compile(
        &root().join("examples/c/closed_loop.c"),
        Some(&design),
        &exe,
    );
    let run = Command::new(&exe).output().expect("the loop runs");
    assert!(
        run.status.success(),
        "{name}: the C loop failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (c_header, c_rows) = read_csv(&String::from_utf8(run.stdout).unwrap());
    let (s_header, s_rows) = read_csv(&std::fs::read_to_string(&sim_csv).unwrap());
    assert_eq!(c_header, COLUMNS);
    assert_eq!(s_header, COLUMNS);
    assert_eq!(c_rows.len(), s_rows.len(), "{name}: the same samples");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(design.join("design.json")).unwrap())
            .unwrap();
    let reference: Vec<f64> = json["run"]["reference"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let step = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(step > 0.0);

    // against the CLI's CSV (%.15e: 16 significant digits). Each column over its scale: the
    // output columns (r, y, y_nominal, error) over the move, the inputs (u_ff, u_fb, u) over
    // the largest |u_ff| (the move's input: a move in m and an input in N do not compare), t
    // over the run's duration
    let column = |rows: &[Vec<String>], j: usize| -> Vec<f64> {
        rows.iter().map(|r| r[j].parse().unwrap()).collect()
    };
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let u_scale = peak(&column(&s_rows, 4));
    let t = column(&s_rows, 0);
    let duration = t[t.len() - 1] - t[0];
    let scale = [duration, step, step, step, u_scale, u_scale, u_scale, step];
    let mut worst = [0.0f64; 8];
    let mut printed_alike = [true; 8];
    for (c, s) in c_rows.iter().zip(&s_rows) {
        for j in 0..8 {
            let (a, b): (f64, f64) = (c[j].parse().unwrap(), s[j].parse().unwrap());
            worst[j] = worst[j].max((a - b).abs() / scale[j]);
            printed_alike[j] &= format!("{a:.15e}") == s[j];
        }
    }
    // against the library's trace at full precision (the C side prints %.17g: exact)
    let library = library_trace(flags, controller);
    let mut bits_alike = [true; 8];
    assert_eq!(library.len(), c_rows.len());
    for (c, l) in c_rows.iter().zip(&library) {
        for j in 0..8 {
            let a: f64 = c[j].parse().unwrap();
            bits_alike[j] &= a.to_bits() == l[j].to_bits() || (a == 0.0 && l[j] == 0.0);
        }
    }
    println!("{name}: {} samples, move {step:e}", c_rows.len());
    for j in 0..8 {
        println!(
            "  {:10} max |C - simulate --out| / scale {:9.3e}  printed alike {}  bit-identical to the library {}",
            COLUMNS[j], worst[j], printed_alike[j], bits_alike[j]
        );
    }
    for j in 0..8 {
        assert!(
            worst[j] <= 1e-12,
            "{name}: column {} differs by {:e} of its scale",
            COLUMNS[j],
            worst[j]
        );
        assert!(
            bits_alike[j],
            "{name}: column {} is not bit-identical",
            COLUMNS[j]
        );
    }
}

/// The library's trace of the same run, as the rows of `nmp simulate --out`.
fn library_trace(flags: &[&str], controller: Option<&Path>) -> Vec<[f64; 8]> {
    use nmp::study::request::{ControllerSource, SimulateRequest};
    let value = |f: &str| {
        flags
            .iter()
            .position(|a| *a == f)
            .map(|i| flags[i + 1].to_string())
    };
    let mut req = SimulateRequest::default();
    req.design.setup = nmp::study::request::Setup::on(value("--plant").unwrap().as_str());
    req.design.method = value("--method").unwrap();
    req.feedback_settings.controller = controller.map(|c| ControllerSource::File(c.into()));
    req.keep_trace = true;
    let tr = req.run().unwrap().trace.unwrap();
    (0..tr.y.len()).map(|i| tr.row(i)).collect()
}

#[test]
fn pptc_on_stage_case8_in_c_is_the_simulation() {
    compare(
        "stage-case8 pptc",
        &["--plant", "stage-case8", "--method", "pptc"],
        None,
    );
}

#[test]
fn zpetc_on_the_gantry_in_c_is_the_simulation() {
    compare(
        "gantry:lm=0.3 zpetc",
        &["--plant", "gantry:lm=0.3", "--method", "zpetc"],
        None,
    );
}

#[test]
fn a_controller_file_in_c_is_the_simulation() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("pid.toml");
    std::fs::write(
        &file,
        "[pid]\nkp = 5000.0\nki = 10000.0\nkd = 30.0\ntau_d = 1e-3\n[[lowpass]]\nhz = 300.0\nzeta = 0.7\n[[notch]]\nhz = 120.0\ndepth_db = 30.0\nwidth = 0.3\n",
    )
    .unwrap();
    compare(
        "stage-case8 pptc, PID + low-pass + notch",
        &["--plant", "stage-case8", "--method", "pptc"],
        Some(&file),
    );
}

#[test]
fn bad_input_at_the_c_boundary_returns_status_codes() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("bad_input");
    compile(&root().join("crates/nmp-c/tests/c/bad_input.c"), None, &exe);
    let out = Command::new(&exe).output().expect("runs");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "ok");
}

#[test]
fn export_refuses_what_c_cannot_run_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let delayed = dir.path().join("delayed.toml");
    // stage-case8 with a 12 ms input delay: 30 samples of delay beside 5 states at 400 µs
    std::fs::write(
        &delayed,
        "num = [470.0, -183300.0, 16450000.0]\nden = [1.0, 10108.0, 1095175.0, 152715500.0, 9678100000.0, 231000000000.0]\ndelay = 0.012\n",
    )
    .unwrap();
    let out_dir = dir.path().join("out");
    let o = out_dir.to_str().unwrap();
    for (args, says) in [
        (
            vec!["--plant", "stage-case8", "--method", "fb-only"],
            "no feedforward table",
        ),
        (
            vec!["--plant", delayed.to_str().unwrap(), "--method", "zpetc"],
            "NMP_MAX_ORDER",
        ),
    ] {
        let mut argv = vec!["export"];
        argv.extend(args);
        argv.extend(["--out", o]);
        let out = nmp(&argv);
        assert_eq!(out.status.code(), Some(2), "{argv:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(!out_dir.exists(), "nothing written");
    }
}

#[test]
fn the_header_capacities_are_the_libraries() {
    let h = std::fs::read_to_string(root().join("crates/nmp-c/include/nmp.h")).unwrap();
    let define = |name: &str| -> usize {
        h.lines()
            .find_map(|l| l.strip_prefix(&format!("#define {name} ")))
            .unwrap_or_else(|| panic!("{name} in nmp.h"))
            .trim()
            .parse()
            .unwrap()
    };
    assert_eq!(
        define("NMP_MAX_ORDER"),
        nmp::study::export::C_MAX_ORDER,
        "nmp::study::export::C_MAX_ORDER"
    );
    assert_eq!(
        define("NMP_MAX_SECTIONS"),
        nmp::study::export::C_MAX_SECTIONS
    );
    assert_eq!(define("NMP_MAX_SECTIONS"), nmp::sim::RUNTIME_SECTIONS);
}

#[test]
fn the_c_bench_builds() {
    // examples/c/bench_step.c is run by hand (README of nmp-c); built here so that it keeps up
    // with the header
    let dir = tempfile::tempdir().unwrap();
    compile(
        &root().join("examples/c/bench_step.c"),
        None,
        &dir.path().join("bench_step"),
    );
}
