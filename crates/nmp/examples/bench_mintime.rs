//! Timing of the constrained regenerations (Chapters 4-5): one solve of mintime at a fixed
//! preactuation (2.4 τ), the whole search for the minimal preactuation, optmrff, optmrff with
//! bounds on the undershoot, the stroke and the error band (intersample rows), and the refusal
//! of a bound that PPTC's input after t = 0 already breaks. Goals: a constrained solve under
//! 100 ms, a search under 2 s, a refusal under 1 s.
//!
//! `cargo run --release -p nmp --example bench_mintime` prints a line per plant and, last, JSON
//! with the slowest figures (`single_solve_seconds`, `bisection_seconds`, `optmrff_seconds`,
//! `optmrff_bounded_seconds`, `refusal_seconds`).

use nmp::ff::optimal::Constraints;
use nmp::ff::{FfError, Method, Problem, design};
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

fn verdict(r: &Result<nmp::ff::Feedforward, FfError>) -> String {
    match r {
        Ok(ff) => format!("feasible, preactuation {:.4} s", ff.preactuation_time()),
        Err(FfError::Infeasible(_)) => "infeasible (proven)".into(),
        Err(e) => format!("error: {e}"),
    }
}

fn main() {
    let r = default_step();
    let mut worst = [0.0f64; 5];
    for spec in ["stage-case8", "stage-case6", "gantry:lm=0.3"] {
        let plant = from_spec(spec).expect("plant");
        let base = Problem::new(&plant, &r, 400e-6, None).expect("problem");
        let tau = base.dominant_time_constant().expect("unstable zero");
        let fixed = base
            .clone()
            .with_preactuation(Some(2.4 * tau))
            .expect("a preactuation");
        let (single, ff) = best_of(3, || design(Method::Mintime, &fixed));
        let (bisect, ffb) = best_of(3, || design(Method::Mintime, &base));
        let (opt, fo) = best_of(3, || design(Method::Optmrff, &base));
        let peak = |f: &Result<nmp::ff::Feedforward, FfError>| {
            f.as_ref()
                .map(|f| f.u().iter().fold(0.0f64, |m, v| m.max(v.abs())))
                .unwrap_or(1.0)
        };
        let bounded = base
            .clone()
            .with_constraints(Constraints {
                umax: Some(1.5 * peak(&fo)),
                umin: Some(-1.5 * peak(&fo)),
                ymin: Some(-1e-4),
                ymax: Some(1.7e-3),
                emax: Some(1e-3),
                emin: Some(-1e-3),
            })
            .expect("bounds");
        let (opt_b, fob) = best_of(3, || design(Method::Optmrff, &bounded));
        let tiny = base
            .clone()
            .with_constraints(Constraints {
                umax: Some(1e-300),
                umin: Some(-1e-300),
                ..Default::default()
            })
            .expect("bounds");
        let (refuse, fr) = best_of(3, || design(Method::Mintime, &tiny));
        println!(
            "{spec:<14} order {}: one solve at 2.4 τ {:.1} ms ({}); search {:.1} ms ({}); optmrff {:.1} ms ({}); optmrff with y/e bounds {:.1} ms ({}); u_max = 1e-300 refused in {:.2} ms ({})",
            plant.order(),
            single * 1e3,
            verdict(&ff),
            bisect * 1e3,
            verdict(&ffb),
            opt * 1e3,
            verdict(&fo),
            opt_b * 1e3,
            verdict(&fob),
            refuse * 1e3,
            verdict(&fr),
        );
        for (w, v) in worst.iter_mut().zip([single, bisect, opt, opt_b, refuse]) {
            *w = w.max(v);
        }
    }
    println!(
        "{{\"single_solve_seconds\": {:e}, \"bisection_seconds\": {:e}, \"optmrff_seconds\": {:e}, \"optmrff_bounded_seconds\": {:e}, \"refusal_seconds\": {:e}}}",
        worst[0], worst[1], worst[2], worst[3], worst[4]
    );
}
