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
use nmp::plants::{Plant, Units};
use nmp::traj::default_step;
use num_complex::Complex64;
use proptest::prelude::*;

#[path = "common/prop.rs"]
mod propcfg;

mod common;

/// A root of modulus 10^m: real (sign) or a conjugate pair with damping ζ.
#[derive(Debug, Clone, PartialEq)]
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

/// The property below on one plant, from the strategy's values, so that a case proptest finds
/// is written out as a named test.
fn pptc_case(poles: &[Root], zeros: &[Root]) -> Result<Outcome, TestCaseError> {
    let p = expand(poles, true);
    let z = expand(zeros, false);
    prop_assume!(z.len() < p.len());
    let zpk = Zpk::new(z, p, 1.0).unwrap();
    let dc = zpk.eval(Complex64::new(0.0, 0.0)).re;
    let zpk = Zpk::new(zpk.zeros().to_vec(), zpk.poles().to_vec(), 1.0 / dc).unwrap();
    let plant = match Plant::from_zpk("random", "random", Units::default(), zpk) {
        Ok(p) => p,
        Err(_) => return Ok(Outcome::NoPlant), // a zero landed on a pole
    };
    let r = default_step();
    let problem = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let Some(truth) = common::cascade(plant.zpk()) else {
        return Ok(Outcome::NoCascade);
    };
    // where two independent realizations (the cascade, the plant's own) disagree on the
    // response to the continuous inverse's input by more than a tenth of the promise, double
    // precision cannot tell whether frames are met (zeros far below the poles: the output is a
    // sum of terms far larger than itself); there a refusal is an answer too
    let probe = common::spread(&problem, &design(Method::Cpmi, &problem).unwrap());
    // exact, or refused with the condition number: never a silently wrong answer
    let ff = match design(Method::Pptc, &problem) {
        Ok(ff) => ff,
        Err(nmp::ff::FfError::SingularLiftedMatrix { condition }) => {
            prop_assert!(condition > 1e15 || !condition.is_finite());
            return Ok(Outcome::Refused);
        }
        Err(nmp::ff::FfError::IllConditionedFrames { .. }) if probe > 1e-10 => {
            return Ok(Outcome::Unverifiable);
        }
        Err(e @ nmp::ff::FfError::IllConditionedFrames { .. }) => {
            return Err(TestCaseError::fail(format!(
                "refused although its modes are within reach (realizations agree to {probe:.1e}): {e}"
            )));
        }
        Err(e) => return Err(TestCaseError::fail(e.to_string())),
    };
    // every frame boundary of the table (and the one after it) on the double-double ZOH of the
    // tests' cascade, relative to the move or to the output's own swing where the anti-causal
    // preactuation makes it larger (slow unstable zeros, fast move): independent of the
    // library's realizations and of double-precision stepping
    let e = common::reference_frame_error(&problem, &ff, &truth, f64::NEG_INFINITY);
    prop_assert!(e.is_some(), "the table is not whole frames");
    let e = e.unwrap();
    prop_assert!(
        e <= 1e-9,
        "frame error {:e} of the swing (cond {:e})",
        e,
        ff.lifted_condition_number().unwrap()
    );
    Ok(Outcome::Exact(e))
}

/// What [`pptc_case`] found.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// A zero landed on a pole.
    NoPlant,
    /// The zeros do not fit the cascade realization that checks PPTC.
    NoCascade,
    /// Refused: the lifted matrix numerically singular.
    Refused,
    /// The realizations disagree by more than 1e-10 and PPTC refused.
    Unverifiable,
    /// Exact at the frames on the cascade's double-double reference: the frame error relative
    /// to the swing.
    Exact(f64),
}

impl Outcome {
    /// Its name in the tally.
    fn name(&self) -> &'static str {
        match self {
            Outcome::NoPlant => "no plant",
            Outcome::NoCascade => "no cascade",
            Outcome::Refused => "refused (singular lift)",
            Outcome::Unverifiable => "unverifiable (realizations disagree)",
            Outcome::Exact(_) => "exact",
        }
    }
}

/// The least share of exact answers among the cases: measured 100 % (43 of 43 cases, the regressions replayed included) on the CI seed's
/// 40 cases; a change that refused plants it answers today fails.
const MIN_EXACT_SHARE: f64 = 0.9;

/// The cases drawn (`PROPTEST_CASES` overrides); at least half must make a plant.
const CASES: usize = 40;

#[test]
fn pptc_is_exact_at_every_frame() {
    let config = propcfg::prop_config(CASES as u32);
    let drawn = config.cases as usize;
    let counts = propcfg::tally(
        config,
        file!(),
        (
            prop::collection::vec(root(0.1), 2..6)
                .prop_filter("order 3-8", |v| (3..=8).contains(&degree(v))),
            prop::collection::vec(root(0.3), 0..4),
        ),
        |(poles, zeros)| {
            let outcome = pptc_case(&poles, &zeros)?;
            eprintln!("{poles:?} {zeros:?}: {outcome:?}");
            Ok(outcome.name())
        },
    );
    propcfg::require_exact(&counts, MIN_EXACT_SHARE, drawn);
}

/// Found by 1000 random cases (issue 24): five unstable zeros at 10-28 rad/s below poles at
/// 74-2000 rad/s. The cascade and the plant's own realization disagree by 1.3e-9 of the move on
/// the continuous inverse's response, and every lift misses its own frames by 1.2e-9-1.3e-9
/// whatever its condition number (3.7e6 down to 98): the output is a sum of terms far larger
/// than itself, which double precision cannot resolve to 1e-9. PPTC refused it then; since its
/// tables are checked and refined in double-double (`ff::refine`) it meets the frames, to
/// 5.2e-13 of the swing on the cascade's double-double reference.
#[test]
fn five_slow_unstable_zeros_are_met_not_designed_wrong() {
    let outcome = pptc_case(
        &[
            Root::Pair(2.221915315190052, 0.1, false),
            Root::Pair(1.867092732927164, 0.6693832051081375, false),
            Root::Pair(3.300624751519149, 0.35381021467909785, false),
            Root::Real(2.3271302864389196, false),
        ],
        &[
            Root::Pair(1.358053556734398, 0.3, false),
            Root::Pair(1.4509563385679904, 0.3, false),
            Root::Real(1.0, false),
        ],
    )
    .unwrap();
    let Outcome::Exact(e) = outcome else {
        panic!("not checked: {outcome:?}")
    };
    assert!(e <= 1e-9, "frame error {e:e}");
}
