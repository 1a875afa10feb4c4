//! PPTC design for stage-case8 over 250 000 samples, nmp against the crate `dsmc` 0.27
//! (`LiftedDiscretizedSystem::calculate_ptc_input_for_reference_output`) on the same plant,
//! move, preactuation and sample grid, side by side in one run.
//!
//! `cargo run --release --example bench_pptc` prints the timings and, as its last line, JSON
//! with `nmp_seconds`, `dsmc_seconds`, `ratio` (dsmc over nmp) and
//! `max_input_difference_relative` (the two input sequences must agree), and the frame errors
//! of both inputs on an exact ZOH simulation of the plant. The two differ most at the end of the
//! move, where the monomial form of the degree-15 polynomial (which dsmc evaluates) loses about
//! ten digits (see `nmp::traj::PiecewisePolynomial`); the frame errors tell which input tracks.
//!
//! Each library runs once untimed, then 11 times; the medians are reported, with the minor page
//! faults per run (`nmp_page_faults`, `dsmc_page_faults`). The design returns two 2 MB tables
//! (the input and the nominal output): freed before the next design (`nmp_seconds_freed_first`,
//! `nmp_page_faults_freed_first`), glibc's allocator trims them back to the kernel and the next
//! design page-faults them in again, which on a virtual machine costs more than the design's
//! arithmetic (2-3 µs per 4 KiB page on the development VM). That was the "four times slower"
//! of the PPTC design: its arithmetic did not change.

use dsmc::feedforward::ptc::LiftedDiscretizedSystem;
use dsmc::laplace_transform::PiecewisePolynomial as DsmcPiecewise;
use dsmc::{Continuous as DsmcContinuous, Polynomial, StateSpace, TransferFunction};
use nmp::ff::{Method, Problem, design};
use nmp::lti::{Ss, ZohSimulator};
use nmp::plants::from_spec;
use nmp::traj::PiecewisePolynomial;
use std::time::Instant;

const SAMPLES: usize = 250_000;
const TS: f64 = 400e-6;
const HEIGHT: f64 = 1.6e-3;
const DURATION: f64 = 0.05;
const REPEATS: usize = 11;

/// Minor page faults of this process so far (`/proc/self/stat`, field 10); `None` off Linux.
fn minor_faults() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // the command name (field 2) may hold spaces: count from the closing parenthesis
    let rest = &stat[stat.rfind(')')? + 2..];
    rest.split_whitespace().nth(7)?.parse().ok()
}

/// Runs `f` once untimed (the heap grows to its working size), then `REPEATS` times: the median
/// time in seconds, the minor page faults per timed run and the last result. Each result is
/// freed after the next one is made, outside the timing. (Freed before it, glibc's allocator
/// returns the multi-megabyte table to the kernel whenever the freed top of the heap exceeds its
/// trim threshold, and the next design page-faults it back: see `timed_freed_first`.)
fn timed<T>(mut f: impl FnMut() -> T) -> (f64, Option<f64>, T) {
    let mut last = f();
    let mut times = Vec::with_capacity(REPEATS);
    let faults0 = minor_faults();
    for _ in 0..REPEATS {
        let t = Instant::now();
        let out = f();
        times.push(t.elapsed().as_secs_f64());
        // the previous result is freed outside the timing, as a caller's loop would
        drop(std::mem::replace(&mut last, out));
    }
    let faults = faults0
        .zip(minor_faults())
        .map(|(a, b)| (b - a) as f64 / REPEATS as f64);
    (median(times), faults, last)
}

/// As [`timed`], with each result freed before the next run: the median time and the minor page
/// faults per run.
fn timed_freed_first<T>(mut f: impl FnMut() -> T) -> (f64, Option<f64>) {
    drop(f());
    let mut times = Vec::with_capacity(REPEATS);
    let faults0 = minor_faults();
    for _ in 0..REPEATS {
        let t = Instant::now();
        let out = f();
        times.push(t.elapsed().as_secs_f64());
        drop(out);
    }
    let faults = faults0
        .zip(minor_faults())
        .map(|(a, b)| (b - a) as f64 / REPEATS as f64);
    (median(times), faults)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let plant = from_spec("stage-case8").expect("built-in plant");
    let n = plant.order();
    let r = PiecewisePolynomial::step(HEIGHT, DURATION, 15, 0.0).expect("valid step");

    // nmp's default preactuation (truncation below 1e-12 of the move), used by both
    let probe = Problem::new(&plant, &r, TS, None).expect("problem");
    let t_pa = design(Method::Pptc, &probe)
        .expect("pptc")
        .preactuation_time();
    let frames_pa = (t_pa / (n as f64 * TS)).round() as i64;
    let frames = (SAMPLES / n) as i64;
    let problem = Problem::new(&plant, &r, TS, Some(t_pa))
        .expect("problem")
        .with_t_stop((frames - frames_pa) as f64 * n as f64 * TS)
        .expect("a window past the move");

    let (nmp_s, nmp_faults, ff) = timed(|| design(Method::Pptc, &problem).expect("pptc"));
    let u_nmp = ff.into_u();
    let (nmp_freed_s, nmp_freed_faults) =
        timed_freed_first(|| design(Method::Pptc, &problem).expect("pptc"));
    assert_eq!(u_nmp.len(), SAMPLES, "nmp table length");

    // dsmc: the same plant, the move starting at t = t_pa on its time axis t = k Ts
    let num = plant.tf().num().coeffs_descending();
    let den = plant.tf().den().coeffs_descending();
    let tf =
        TransferFunction::<f64, DsmcContinuous>::from_polynomials(Polynomial(num), Polynomial(den));
    let ccf = StateSpace::normalized_controllable_canonical(&tf).expect("dsmc realization");
    let y_d: DsmcPiecewise<f64> =
        dsmc::trajectory::smoothstep::piecewise(HEIGHT, DURATION, t_pa, 7);
    let (dsmc_s, dsmc_faults, u_dsmc) = timed(|| {
        let lifted = LiftedDiscretizedSystem::new(&ccf, TS).expect("dsmc lift");
        lifted
            .calculate_ptc_input_for_reference_output(&y_d, SAMPLES)
            .expect("dsmc ptc")
    });
    let umax = u_nmp.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = u_nmp
        .iter()
        .zip(&u_dsmc)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f64, f64::max)
        / umax;
    // both inputs on the exact ZOH plant (an independent realization): the error at the frames
    let sim = ZohSimulator::new(&Ss::from_tf(plant.tf()).expect("realization"), TS, 1)
        .expect("simulator");
    let k0 = -((t_pa / TS).round() as i64);
    let frame_error = |u: &[f64]| -> f64 {
        let y = sim.simulate(u, None).expect("simulation").samples;
        (0..y.len())
            .step_by(n)
            .map(|i| (r.eval((k0 + i as i64) as f64 * TS, 0) - y[i]).abs())
            .fold(0.0, f64::max)
            / HEIGHT
    };
    let e_nmp = frame_error(&u_nmp);
    let e_dsmc = frame_error(&u_dsmc);
    // where the two differ most
    let (k_max, _) = u_nmp
        .iter()
        .zip(&u_dsmc)
        .map(|(a, b)| (a - b).abs())
        .enumerate()
        .fold((0, 0.0), |m, (k, d)| if d > m.1 { (k, d) } else { m });
    let faults = |f: Option<f64>| f.map_or("null".to_string(), |f| format!("{f:.0}"));
    println!(
        "stage-case8, {SAMPLES} samples at Ts = {TS} s, preactuation {t_pa} s, median of {REPEATS}"
    );
    println!(
        "  nmp  PPTC design: {:.3} ms ({:.1} ns per sample)",
        nmp_s * 1e3,
        nmp_s / SAMPLES as f64 * 1e9
    );
    println!(
        "  nmp  the same, each design freed before the next: {:.3} ms, {} page faults per design",
        nmp_freed_s * 1e3,
        faults(nmp_freed_faults)
    );
    println!(
        "  dsmc PTC input:   {:.3} ms ({:.1} ns per sample)",
        dsmc_s * 1e3,
        dsmc_s / SAMPLES as f64 * 1e9
    );
    println!(
        "  inputs agree to {diff:.3e} of the peak input ({} and {} samples)",
        u_nmp.len(),
        u_dsmc.len()
    );
    println!(
        "  largest difference at t = {:.4} s",
        (k0 + k_max as i64) as f64 * TS
    );
    println!(
        "  largest error at the frames, relative to the move: nmp {e_nmp:.3e}, dsmc {e_dsmc:.3e}"
    );
    println!(
        "  minor page faults per design: nmp {}, dsmc {}",
        faults(nmp_faults),
        faults(dsmc_faults)
    );
    println!(
        "{{\"nmp_seconds\": {nmp_s:e}, \"dsmc_seconds\": {dsmc_s:e}, \"ratio\": {:.3}, \"max_input_difference_relative\": {diff:e}, \"nmp_frame_error_relative\": {e_nmp:e}, \"dsmc_frame_error_relative\": {e_dsmc:e}, \"nmp_page_faults\": {}, \"dsmc_page_faults\": {}, \"nmp_seconds_freed_first\": {nmp_freed_s:e}, \"nmp_page_faults_freed_first\": {}}}",
        dsmc_s / nmp_s,
        faults(nmp_faults),
        faults(dsmc_faults),
        faults(nmp_freed_faults)
    );
}
