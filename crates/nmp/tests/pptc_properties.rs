//! PPTC is exact at every frame on random plants (checked on the cascade realization of
//! `common`, independent of the design's): order 3-8, real and complex zeros in both
//! half-planes (kept off the imaginary axis), stable poles from 10 to 3000 rad/s. A lifted
//! matrix too ill-conditioned for double precision (slow poles at high order: the conditioning
//! grows like `(|p| T_u)^{1-n}`) must be refused with its condition number, never inverted into
//! a wrong answer. The error is measured against the move, or against the output's own swing
//! where that is larger: with slow unstable zeros and a fast move the anti-causal preactuation
//! swings far beyond the move (a double pair at 10 rad/s with damping 0.1 reaches 450 m for a
//! 1.6 mm step), and double precision is then relative to that swing. Complex zeros keep a
//! damping of at least 0.3.

use nmp::Zpk;
use nmp::ff::{Method, Problem, design};
use nmp::lti::ZohSimulator;
use nmp::plants::{Plant, Units};
use nmp::traj::default_step;
use num_complex::Complex64;
use proptest::prelude::*;

#[path = "common/prop.rs"]
mod propcfg;

mod common;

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

fn root(min_damping: f64) -> impl Strategy<Value = Root> {
    prop_oneof![
        (1.0f64..3.5, any::<bool>()).prop_map(|(m, s)| Root::Real(m, s)),
        (1.0f64..3.5, min_damping..0.9, any::<bool>()).prop_map(|(m, z, s)| Root::Pair(m, z, s)),
    ]
}

fn degree(v: &[Root]) -> usize {
    v.iter()
        .map(|r| if matches!(r, Root::Real(..)) { 1 } else { 2 })
        .sum()
}

proptest! {
    #![proptest_config(propcfg::prop_config(40))]

    #[test]
    fn pptc_is_exact_at_every_frame(
        poles in prop::collection::vec(root(0.1), 2..6).prop_filter("order 3-8", |v| (3..=8).contains(&degree(v))),
        zeros in prop::collection::vec(root(0.3), 0..4),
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
        // exact, or refused with the condition number: never a silently wrong answer
        let ff = match design(Method::Pptc, &problem) {
            Ok(ff) => ff,
            Err(nmp::ff::FfError::SingularLiftedMatrix { condition }) => {
                prop_assert!(condition > 1e15 || !condition.is_finite());
                return Ok(());
            }
            Err(e @ nmp::ff::FfError::IllConditionedFrames { .. }) => {
                return Err(TestCaseError::fail(format!("refused although its modes are within reach: {e}")));
            }
            Err(e) => return Err(TestCaseError::fail(e.to_string())),
        };
        let Some(truth) = common::cascade(plant.zpk()) else { return Ok(()) };
        // unverifiable where two independent realizations disagree by more than 1e-10
        prop_assume!(common::spread(&problem, &ff) <= 1e-10);
        let sim = ZohSimulator::new(&truth, 400e-6, 1).unwrap();
        let y = sim.simulate(&ff.u, None).unwrap().samples;
        let n = ff.frame_samples;
        let mut worst: f64 = 0.0;
        for (i, yk) in y.iter().enumerate().step_by(n) {
            worst = worst.max((r.eval(ff.time(i), 0) - yk).abs());
        }
        // relative to the move, or to the output's own swing where the anti-causal
        // preactuation makes it larger than the move (slow unstable zeros, fast move)
        let swing = y.iter().fold(1.6e-3f64, |m, v| m.max(v.abs()));
        prop_assert!(worst <= 1e-9 * swing, "frame error {:e} of a swing {:e} (cond {:e})", worst, swing, ff.lifted_condition_number.unwrap());
    }
}
