//! The robustness study's acceptance case, timed: stage-case8 at 400 µs, the eight methods of
//! `nmp robust`'s default, every pole and zero natural frequency off by up to ±3 % (uniform),
//! 500 samples, seed 1, on 1 and on 2 threads.
//!
//! `cargo run --release --example bench_robust` prints the table, checks that the two thread
//! counts give the same figures bit for bit and that PPTC's median is below ZPETC's, and prints
//! as its last line JSON with `seconds_1_thread`, `seconds_2_threads` (the study alone: the
//! designs and the 500 x 8 runs with their stability checks) and `bit_identical`.

use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use nmp::ff::{Method, Problem};
use nmp::plants::from_spec;
use nmp::plants::perturb::{Distribution, Perturbation};
use nmp::robust::{RobustSettings, Robustness, robust};
use nmp::study::report::robustness::ROBUST_METHODS;
use nmp::traj::default_step;
use std::time::Instant;

fn main() {
    let plant = from_spec("stage-case8").expect("built-in plant");
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).expect("problem");
    let fb = design_pid(&plant, p.ts(), DEFAULT_PHASE_MARGIN_DEG).expect("pid");
    let settings = RobustSettings {
        perturbation: Perturbation::parse("wn=3%").expect("spec"),
        distribution: Distribution::Uniform,
        samples: 500,
        seed: 1,
        quantization: 0.0,
        noise_rms: 0.0,
        max_seconds: f64::INFINITY,
    };
    let timed = |threads: usize| -> (Robustness, f64) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let t = Instant::now();
        let out = pool
            .install(|| robust(&p, &ROBUST_METHODS, &fb, None, &settings, &|| {}))
            .expect("study");
        (out, t.elapsed().as_secs_f64())
    };
    let (one, t1) = timed(1);
    let (two, t2) = timed(2);
    let bits = |r: &Robustness| {
        r.methods
            .iter()
            .flat_map(|m| {
                m.errors
                    .iter()
                    .chain([&m.median, &m.p90, &m.p99, &m.max, &m.rms_feedback])
                    .map(|v| v.to_bits())
            })
            .collect::<Vec<_>>()
    };
    let identical = bits(&one) == bits(&two);
    println!(
        "{:<10} {:>12} {:>12} {:>12} {:>12} {:>9}",
        "method", "median [m]", "p90 [m]", "p99 [m]", "max [m]", "unstable"
    );
    for m in &one.methods {
        println!(
            "{:<10} {:>12.4e} {:>12.4e} {:>12.4e} {:>12.4e} {:>9.3}",
            m.method.name(),
            m.median,
            m.p90,
            m.p99,
            m.max,
            m.unstable_fraction
        );
    }
    let med = |m: Method| one.method(m).map_or(f64::NAN, |x| x.median);
    let pptc_below_zpetc = med(Method::Pptc) < med(Method::Zpetc);
    assert!(identical, "1 and 2 threads differ");
    assert!(pptc_below_zpetc, "PPTC's median is not below ZPETC's");
    println!(
        "{{\"samples\": 500, \"methods\": 8, \"seconds_1_thread\": {t1:.3}, \"seconds_2_threads\": {t2:.3}, \"bit_identical\": {identical}, \"pptc_median_below_zpetc\": {pptc_below_zpetc}}}"
    );
}
