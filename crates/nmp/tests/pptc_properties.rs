//! PPTC is exact at every frame on random plants: order 3-8, real and complex zeros in both
//! half-planes (kept off the imaginary axis), stable poles.

use nmp::Zpk;
use nmp::ff::{Method, Problem, design};
use nmp::lti::{Ss, ZohSimulator};
use nmp::plants::{Plant, Units};
use nmp::traj::default_step;
use num_complex::Complex64;
use proptest::prelude::*;

/// A root of modulus 10^m: real (sign) or a conjugate pair with damping ζ.
#[derive(Debug, Clone)]
enum Root {
    Real(f64, bool),
    Pair(f64, f64, bool),
}

fn expand(roots: &[Root], force_stable: bool) -> Vec<Complex64> {
    let mut v = Vec::new();
    for r in roots {
        match *r {
            Root::Real(m, neg) => {
                let x = 10f64.powf(m);
                v.push(Complex64::new(
                    if neg || force_stable { -x } else { x },
                    0.0,
                ));
            }
            Root::Pair(m, zeta, neg) => {
                let w = 10f64.powf(m);
                let re = zeta * w * if neg || force_stable { -1.0 } else { 1.0 };
                let im = w * (1.0 - zeta * zeta).sqrt();
                v.push(Complex64::new(re, im));
                v.push(Complex64::new(re, -im));
            }
        }
    }
    v
}

fn root() -> impl Strategy<Value = Root> {
    prop_oneof![
        (1.0f64..3.5, any::<bool>()).prop_map(|(m, s)| Root::Real(m, s)),
        (1.0f64..3.5, 0.1f64..0.9, any::<bool>()).prop_map(|(m, z, s)| Root::Pair(m, z, s)),
    ]
}

fn degree(v: &[Root]) -> usize {
    v.iter()
        .map(|r| if matches!(r, Root::Real(..)) { 1 } else { 2 })
        .sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn pptc_is_exact_at_every_frame(
        poles in prop::collection::vec(root(), 2..6).prop_filter("order 3-8", |v| (3..=8).contains(&degree(v))),
        zeros in prop::collection::vec(root(), 0..4),
    ) {
        let p = expand(&poles, true);
        let z = expand(&zeros, false);
        prop_assume!(z.len() < p.len());
        let zpk = Zpk::new(z, p, 1.0).unwrap();
        let dc = zpk.eval(Complex64::new(0.0, 0.0)).re;
        let zpk = Zpk::new(zpk.zeros().to_vec(), zpk.poles().to_vec(), 1.0 / dc).unwrap();
        let plant = match Plant::from_zpk("random", "random", Units::default(), zpk) {
            Ok(p) => p,
            Err(_) => return Ok(()), // a zero landed on a pole
        };
        let r = default_step();
        let problem = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let ff = design(Method::Pptc, &problem).unwrap();
        let sim = ZohSimulator::new(&Ss::from_tf(plant.tf()).unwrap(), 400e-6, 1).unwrap();
        let y = sim.simulate(&ff.u, None).unwrap().samples;
        let n = ff.frame_samples;
        let mut worst: f64 = 0.0;
        for (i, yk) in y.iter().enumerate().step_by(n) {
            worst = worst.max((r.eval(ff.time(i), 0) - yk).abs());
        }
        prop_assert!(worst <= 1e-9 * 1.6e-3, "frame error {:e} (cond {:e})", worst, ff.lifted_condition_number.unwrap());
    }
}
