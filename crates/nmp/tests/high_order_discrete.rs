//! The single-rate inverses of a 12th-order stage with slow modes (two integrators, modes at
//! 3-40 Hz, 400 µs) stay bounded: their filters run as cascades of sections from their roots.

use nmp::ff::{Method, Problem, design};
use nmp::sim::{SimOptions, metrics, simulate};

const TS: f64 = 400e-6;

#[test]
fn single_rate_inverses_stay_bounded() {
    let plant = nmp::plants::from_spec("order12").unwrap();
    let r = nmp::traj::from_spec("step:degree=23").unwrap();
    let p = Problem::new(&plant, &r, TS, None).unwrap();
    for m in [Method::Npzi, Method::Zpetc, Method::Zmetc, Method::Tsa] {
        let ff = design(m, &p).unwrap();
        let tr = simulate(&p, &ff, &SimOptions::default()).unwrap();
        let e = metrics(&p, &tr).max_error_samples;
        // they are approximate inverses: errors of the size of the move, not 1e9 m
        assert!(e.is_finite() && e < 20.0 * 1.6e-3, "{}: {e:e}", m.name());
    }
}
