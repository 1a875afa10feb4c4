//! Timing of the constrained regenerations (Chapters 4-5) on 5th-order plants: one solve of
//! mintime at a fixed preactuation, the whole bisection to the minimal preactuation, and
//! optmrff. `cargo run --release --example bench_mintime` prints a line per plant and, last,
//! JSON with the slowest figures (`single_solve_seconds`, `bisection_seconds`,
//! `optmrff_seconds`).

use nmp::ff::{Method, Problem, design};
use nmp::plants::from_spec;
use nmp::traj::default_step;
use std::time::Instant;

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(v);
    }
    (best, out.expect("at least one run"))
}

fn main() {
    let r = default_step();
    let (mut single_max, mut bisect_max, mut opt_max) = (0.0f64, 0.0f64, 0.0f64);
    for spec in ["stage-case8", "stage-case6", "gantry:lm=0.3"] {
        let plant = from_spec(spec).expect("plant");
        let base = Problem::new(&plant, &r, 400e-6, None).expect("problem");
        let tau = base.dominant_time_constant().expect("unstable zero");
        let fixed = Problem {
            preactuation: Some(2.4 * tau),
            ..base.clone()
        };
        let (single, ff) = best_of(3, || design(Method::Mintime, &fixed));
        let (bisect, ffb) = best_of(3, || design(Method::Mintime, &base));
        let (opt, fo) = best_of(3, || design(Method::Optmrff, &base));
        let ffb = ffb.expect("mintime");
        println!(
            "{spec:<14} order {}: one solve at 2.4 τ {:.1} ms ({}), bisection {:.1} ms (minimal {:.4} s), optmrff {:.1} ms ({})",
            plant.order(),
            single * 1e3,
            if ff.is_ok() { "feasible" } else { "infeasible" },
            bisect * 1e3,
            ffb.preactuation_time,
            opt * 1e3,
            if fo.is_ok() {
                "feasible"
            } else {
                "infeasible with the default bound"
            }
        );
        single_max = single_max.max(single);
        bisect_max = bisect_max.max(bisect);
        opt_max = opt_max.max(opt);
    }
    println!(
        "{{\"single_solve_seconds\": {single_max:e}, \"bisection_seconds\": {bisect_max:e}, \"optmrff_seconds\": {opt_max:e}}}"
    );
}
