//! The loop the Python package's benchmark times (`python/examples/bench_design.py`), in Rust:
//! PPTC designed on `stage-case8` for the default step at 400 µs, `N` times (default 1000), each
//! call from the plant spec on as `nmp.design("stage-case8", "pptc")` does it. Prints the
//! seconds per call. `cargo run --release -p nmp --example bench_design [N]`.

use nmp::ff::{Method, Problem, design};
use nmp::study::contract::Limits;
use std::time::Instant;

fn one() -> Result<usize, nmp::Error> {
    let plant = nmp::plants::from_spec("stage-case8")?;
    let spec = nmp::traj::step_spec_for_order(nmp::traj::DEFAULT_STEP_SPEC, plant.order());
    let r = nmp::traj::from_spec(&spec)?;
    let mut p = Problem::new(&plant, &r, 400e-6, None)?;
    Limits::default().apply(&mut p)?;
    Ok(design(Method::Pptc, &p)?.u().len())
}

fn main() -> Result<(), nmp::Error> {
    let n: usize = match std::env::args().nth(1) {
        Some(a) => a.parse().map_err(|_| {
            nmp::Error::Ff(nmp::ff::FfError::InvalidArgument(format!(
                "the count must be a positive integer, got '{a}'"
            )))
        })?,
        None => 1000,
    };
    let mut samples = one()?; // warm-up
    let t0 = Instant::now();
    for _ in 0..n {
        samples = std::hint::black_box(one()?);
    }
    let per = t0.elapsed().as_secs_f64() / n.max(1) as f64;
    println!(
        "rust: {n} PPTC designs on stage-case8 ({samples} samples each): {per:.6e} s per call"
    );
    Ok(())
}
