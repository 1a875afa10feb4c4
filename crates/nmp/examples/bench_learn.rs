//! The norm-optimal ILC update on a 100 000-sample trial (issue 27's goal: within 1 s): the
//! Riccati recursion of `nmp::study::learn` on stage-case8's loop with the automatic PID.
//!
//! ```text
//! cargo run --release -p nmp --example bench_learn
//! ```

use nmp::learn::{LoopModel, NormOptimal};
use std::time::Instant;

fn main() {
    let plant = nmp::plants::from_spec("stage-case8").unwrap();
    let ts = 400e-6;
    let fb = nmp::control::design_pid(&plant, ts, 37.0).unwrap();
    let model = LoopModel::new(&plant, ts, Some(&fb)).unwrap();
    let n = 100_000;
    let u: Vec<f64> = (0..n).map(|i| (i as f64 * 1e-3).sin()).collect();
    let e: Vec<f64> = (0..n).map(|i| 1e-6 * (i as f64 * 7e-3).cos()).collect();
    let law = NormOptimal {
        change_weight: 1e-10,
        input_weight: 0.0,
        learning_gain: 1.0,
        error_filter_hz: None,
    };
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let next = law.update(&model, &u, &e).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        assert_eq!(next.len(), n);
    }
    println!(
        "norm-optimal update, {n} samples, {} loop states: best of 5 {:.1} ms",
        model.order(),
        best * 1e3
    );
}
