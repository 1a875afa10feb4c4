//! The automatic feedback on random stage-like plants (orders 2-12, 0-2 integrators, modes
//! 1-1000 Hz with ζ 0.003-0.3, 0-3 unstable zeros): designed for every one of them (the best
//! reachable margins where the requested ones cannot be had, said in the notes), stable, and
//! PPTC exact at the frames (≤ 1e-9 of the move) or refused with a condition number.

use nmp::Zpk;
use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use nmp::ff::{FfError, Method, Problem, design};
use nmp::plants::{Plant, Units};
use num_complex::Complex64;
use proptest::prelude::*;

#[path = "common/prop.rs"]
mod propcfg;

mod common;

const TS: f64 = 400e-6;

fn plant(
    integrators: usize,
    modes: &[(f64, f64)],
    unstable: &[f64],
    real_pole: Option<f64>,
) -> Option<Plant> {
    let mut poles = vec![Complex64::new(0.0, 0.0); integrators];
    for &(hz, z) in modes {
        let w = 2.0 * std::f64::consts::PI * hz;
        let re = -z * w;
        let im = w * (1.0 - z * z).sqrt();
        poles.push(Complex64::new(re, im));
        poles.push(Complex64::new(re, -im));
    }
    if let Some(p) = real_pole {
        poles.push(Complex64::new(-p, 0.0));
    }
    while poles.len() < unstable.len() + 1 || poles.len() < 2 {
        poles.push(Complex64::new(-3000.0 - 700.0 * poles.len() as f64, 0.0));
    }
    let zeros: Vec<Complex64> = unstable.iter().map(|z| Complex64::new(*z, 0.0)).collect();
    let zpk = Zpk::new(zeros, poles, 1.0).ok()?;
    Plant::from_zpk("random stage", "random stage", Units::default(), zpk).ok()
}

/// The property below on one plant, from the strategy's raw values (frequencies and the real
/// pole as decimal logarithms of Hz and rad/s), so that a case proptest finds is written out
/// as a named test.
fn feedback_case(
    integrators: usize,
    modes: &[(f64, f64)],
    unstable: &[f64],
    real_pole: Option<f64>,
) -> Result<Outcome, TestCaseError> {
    let modes: Vec<(f64, f64)> = modes.iter().map(|(m, z)| (10f64.powf(*m), *z)).collect();
    let unstable: Vec<f64> = unstable.iter().map(|m| 10f64.powf(*m)).collect();
    let Some(plant) = plant(
        integrators,
        &modes,
        &unstable,
        real_pole.map(|m| 10f64.powf(m)),
    ) else {
        return Ok(Outcome::NoPlant);
    };
    prop_assume!(plant.order() <= 12);
    let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG);
    prop_assert!(fb.is_ok(), "order {}: {}", plant.order(), fb.unwrap_err());
    let fb = fb.unwrap();
    prop_assert!(fb.margins_met || !fb.notes.is_empty());
    let degree = (2 * plant.order() - 1).max(15);
    let r = nmp::traj::from_spec(&format!("step:degree={degree}")).unwrap();
    let p = Problem::new(&plant, &r, TS, None).unwrap();
    match design(Method::Pptc, &p) {
        Ok(ff) => {
            let Some(truth) = common::cascade(plant.zpk()) else {
                return Ok(Outcome::NoCascade);
            };
            // every frame boundary of the table, the one after its last sample included, on the
            // double-double ZOH of the tests' own cascade: independent of the library's
            // realizations and of double-precision stepping (which, where the block-modal
            // output cancels, cannot tell 1e-9 of the move)
            let e = common::reference_frame_error(&p, &ff, &truth, f64::NEG_INFINITY);
            prop_assert!(e.is_some(), "the table is not whole frames");
            let e = e.unwrap();
            prop_assert!(
                e <= 1e-9,
                "order {}, {}-sample frames: frame error {:e} of the swing",
                plant.order(),
                ff.frame_samples(),
                e
            );
            Ok(Outcome::Exact(e))
        }
        Err(e @ FfError::IllConditionedFrames { .. }) => Err(TestCaseError::fail(format!(
            "order {}: refused although its modes are above 1e-4 of the Nyquist frequency: {e}",
            plant.order()
        ))),
        Err(e) => Err(TestCaseError::fail(format!("order {}: {e}", plant.order()))),
    }
}

/// What [`feedback_case`] found.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// The strategy's values make no plant.
    NoPlant,
    /// PPTC designed; the zeros do not fit the cascade realization that checks it.
    NoCascade,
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
            Outcome::Exact(_) => "exact",
        }
    }
}

/// The least share of exact answers among the cases: measured 100 % (16 of 16) on the CI seed's
/// 12 cases; a change that stopped answering plants it answers today fails.
const MIN_EXACT_SHARE: f64 = 0.9;

/// The cases drawn (`PROPTEST_CASES` overrides); at least half must make a plant.
const CASES: usize = 12;

#[test]
fn feedback_is_designed_and_pptc_is_exact_or_refused() {
    let config = propcfg::prop_config(CASES as u32);
    let drawn = config.cases as usize;
    let counts = propcfg::tally(
        config,
        file!(),
        (
            0usize..3,
            prop::collection::vec((0.0f64..3.0, 0.003f64..0.3), 0..5),
            prop::collection::vec(1.5f64..3.5, 0..4),
            prop::option::of(0.5f64..3.0),
        ),
        |(integrators, modes, unstable, real_pole)| {
            Ok(feedback_case(integrators, &modes, &unstable, real_pole)?.name())
        },
    );
    propcfg::require_exact(&counts, MIN_EXACT_SHARE, drawn);
}

/// Found by the property (issue 24): an order-9 plant (two integrators, modes at 1.05, 4.75 and
/// 831 Hz, a real pole at 5.3 rad/s) that PPTC refused: "the best lift (frames of 2029
/// samples, condition number 9.984e1) misses them by 6.1e-10 of the move".
/// Its block-modal output cancels (its partial fractions' terms 2.5e6 times the plant at
/// 100 rad/s): met since the lifts' tables are refined in double-double (`ff::refine`).
#[test]
fn slow_modes_and_a_real_pole_at_order_9() {
    let outcome = feedback_case(
        2,
        &[
            (0.6770794496346031, 0.2296365586278785),
            (0.021811589631422643, 0.2620311620501797),
            (2.9199579483795173, 0.16648864768175153),
        ],
        &[],
        Some(0.7265246042437312),
    )
    .unwrap();
    let Outcome::Exact(e) = outcome else {
        panic!("not checked: {outcome:?}")
    };
    eprintln!("frame error {e:.1e} of the swing");
}

/// Found by the property's 1000 random cases (issue 24): an order-6 plant, three modes of
/// ζ 0.003 at 1.0-1.2 Hz and an unstable real zero at 31.6 rad/s, on which the automatic PID
/// design refused ("no PID crossover between 0.013 and 104.167 Hz gives a stable loop with 37°
/// phase margin and 6 dB gain margin"). Two causes: the search's lowest corner (1e-5 of the
/// Nyquist frequency) lay above the band where these peaks can be held, and the controllers
/// of corners that low (poles within 1e-5 of z = 1) were judged on the companion form of their
/// expanded polynomial, whose eigenvalues no longer placed them (unstable at every gain). The
/// design now goes below its band where nothing there is stable (`control::design_pid`),
/// discretizes root by root (`lti::tustin_zpk`) and judges the sections that run; a 60-digit
/// check of the closed loop's poles agrees (`scripts/clpoles.py`).
#[test]
fn three_lightly_damped_modes_near_1_hz_and_an_unstable_zero() {
    let outcome = feedback_case(
        0,
        &[
            (0.07579032174163042, 0.003),
            (0.05743401540822008, 0.003),
            (0.0, 0.003),
        ],
        &[1.5],
        None,
    )
    .unwrap();
    assert!(matches!(outcome, Outcome::Exact(_)), "{outcome:?}");
}

/// Found by the property's 1000 random cases (issue 24, after the order-6 case was fixed): an
/// all-pole plant of order 11 (two integrators, modes at 1, 8.1, 24 and 134 Hz, a real pole at
/// 17 rad/s) on which the PID design refused in the whole band. Its sampled ZPK model was
/// wrong: the largest discretization zero came out at -9.8e8 instead of -1932, and the response
/// 5e5 times too small, so the gain of every candidate was off by as much. The zeros are now
/// also started at their Euler-Frobenius limits (`lti::c2d_zoh_zpk`).
#[test]
fn an_all_pole_plant_of_relative_degree_11() {
    let outcome = feedback_case(
        2,
        &[
            (0.9092350701209675, 0.27258131551796105),
            (1.3840380303500712, 0.1046880834650574),
            (2.126800976955486, 0.15890372109224435),
            (0.0, 0.2968476305864921),
        ],
        &[],
        Some(1.2388618400083098),
    )
    .unwrap();
    assert!(matches!(outcome, Outcome::Exact(_)), "{outcome:?}");
}
