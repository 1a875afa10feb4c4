//! The sampled ZPK model (`lti::c2d_zoh_zpk`: the interpolated numerator, its zeros polished on
//! the sampled cascade realization) and the ZPETC design that starts from it, timed on
//! `stage-case8` and the 12th-order stage at 400 µs: the median of 201 calls each, in µs.
//! `cargo run --release -p nmp --example bench_c2d`.

use nmp::ff::{Method, Problem, design};
use std::time::Instant;

fn median_us(mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..201)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() -> Result<(), nmp::Error> {
    for name in ["stage-case8", "order12"] {
        let plant = nmp::plants::from_spec(name)?;
        let spec = nmp::traj::step_spec_for_order(nmp::traj::DEFAULT_STEP_SPEC, plant.order());
        let r = nmp::traj::from_spec(&spec)?;
        let p = Problem::new(&plant, &r, 400e-6, None)?;
        let c2d = median_us(|| {
            std::hint::black_box(nmp::lti::c2d_zoh_zpk(plant.zpk(), 400e-6).expect("c2d"));
        });
        let zpetc = median_us(|| {
            std::hint::black_box(design(Method::Zpetc, &p).expect("zpetc"));
        });
        println!("{name}: c2d_zoh_zpk {c2d:.1} µs, ZPETC design {zpetc:.1} µs");
    }
    Ok(())
}
