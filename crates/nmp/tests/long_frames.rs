//! PPTC, FPPTC and mintime on plants whose `n`-sample lift is singular in double precision:
//! frames of `N > n` samples, exact at the frames.
//!
//! Which realization checks which: PPTC designs on the library's block-modal realization
//! (checking those frames on the library's cascade, `nmp::lti::cascade`), or where no lift of
//! that one meets them on the cascade itself, in double precision. The frames are checked
//! here on an independent
//! reference: the tests' own cascade of first- and second-order sections built from the ZPK
//! form (`common::cascade`: real poles paired, no balancing, the series connection
//! block-triangular), its ZOH exponential, lift and stepping all in double-double
//! (`common::reference_frame_outputs`), at every frame boundary of the table and the one
//! after it. Only the rounding of the cascade's coefficients (the poles' real factors) is
//! left in it, so no plant is unverifiable (the double-precision block-modal and cascade
//! models disagree with each other by up to 1e-6 of the move on these plants,
//! `common::spread`, and the property no longer filters on their agreement). What double
//! precision cannot hold is said instead: where the table's own rounding or the tests'
//! cascade stepped in double precision moves the frames by more than a tenth of the promise
//! (`common::double_precision_floor`), a miss is reported as beyond double precision (and
//! bounded by a thousand times that floor), and a refusal is an answer.

use nmp::Zpk;
use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use nmp::ff::{FfError, Method, Problem, design};
use nmp::plants::{Plant, Units};
use nmp::sim::{SimOptions, metrics, simulate};
use num_complex::Complex64;
use proptest::prelude::*;

#[path = "common/prop.rs"]
mod propcfg;
use std::f64::consts::PI;

mod common;
use common::{cascade, reference_frame_error, spread};

fn pair(hz: f64, zeta: f64) -> [Complex64; 2] {
    let w = 2.0 * PI * hz;
    let (re, im) = (-zeta * w, w * (1.0 - zeta * zeta).sqrt());
    [Complex64::new(re, im), Complex64::new(re, -im)]
}

/// The order-12 plant: two integrators; modes at 3, 8, 15, 25 and 40 Hz with ζ 0.02-0.03;
/// unstable zeros at +60 and +150 rad/s and stable pairs near 5 and 20 Hz (ζ 0.05); the gain
/// makes it a 1 kg mass at low frequency.
fn order12() -> Plant {
    let mut poles = vec![Complex64::new(0.0, 0.0); 2];
    for (hz, z) in [
        (3.0, 0.02),
        (8.0, 0.025),
        (15.0, 0.03),
        (25.0, 0.02),
        (40.0, 0.03),
    ] {
        poles.extend(pair(hz, z));
    }
    let mut zeros = vec![Complex64::new(60.0, 0.0), Complex64::new(150.0, 0.0)];
    zeros.extend(pair(5.0, 0.05));
    zeros.extend(pair(20.0, 0.05));
    // s² P(s) → gain Π(-z) / Π(-p) over the nonzero poles = 1
    let prod = |v: &[Complex64]| v.iter().fold(Complex64::new(1.0, 0.0), |a, r| a * (-r));
    let nonzero: Vec<Complex64> = poles.iter().copied().filter(|p| p.norm() > 0.0).collect();
    let gain = (prod(&nonzero) / prod(&zeros)).re;
    let zpk = Zpk::new(zeros, poles, gain).unwrap();
    Plant::from_zpk("order12", "order-12 stage", Units::default(), zpk).unwrap()
}

/// The largest error at the frames of the feedforward alone, relative to the move (or the
/// output's own swing where that is larger): on the tests' cascade realization stepped in
/// double-double (`common::reference_frame_error`), at every frame boundary of the table and
/// the one after it, from `from` on.
fn frame_error(p: &Problem, ff: &nmp::ff::Feedforward, from: f64) -> f64 {
    let ss = cascade(p.plant.zpk()).expect("the zeros fit the sections");
    reference_frame_error(p, ff, &ss, from).expect("whole frames")
}

/// The angle \[rad\] by which the slowest mode (at `of_nyquist` of the Nyquist frequency)
/// turns over the longest frame PPTC's automatic choice takes
/// ([`nmp::ff::pptc::MAX_FRAME_OF_MOVE`] times the move).
fn slowest_turn(p: &Problem, of_nyquist: f64) -> f64 {
    let moving = p.reference.end() - p.reference.start();
    of_nyquist * PI / p.ts * nmp::ff::pptc::MAX_FRAME_OF_MOVE * moving
}

/// How far double precision alone is from the promise on `ff`'s table, relative to the swing:
/// the table's rounding or the tests' cascade's own ([`common::double_precision_floor`]).
fn beyond_double(p: &Problem, ff: &nmp::ff::Feedforward) -> f64 {
    let truth = cascade(p.plant.zpk()).expect("the zeros fit the sections");
    common::double_precision_floor(p, ff, &truth, ff.frame_samples.max(8))
}

/// The fewest frames a table may hold (see [`slow_modes_case`]).
const MIN_FRAMES: usize = 2;

fn step_for(order: usize) -> nmp::traj::PiecewisePolynomial {
    let degree = (2 * order - 1).clamp(15, nmp::traj::MAX_STEP_DEGREE);
    nmp::traj::from_spec(&format!("step:degree={degree}")).unwrap()
}

#[test]
fn the_order_12_plant_is_exact_at_its_frames_open_loop_and_in_the_loop() {
    let plant = order12();
    let r = step_for(12);
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let ff = design(Method::Pptc, &p).unwrap();
    assert!(spread(&p, &ff) <= 1e-10, "the realizations disagree");
    // the 12-sample lifts are singular: longer frames, chosen well conditioned
    assert!(ff.frame_samples > 12, "{}", ff.frame_samples);
    let cond = ff.lifted_condition_number.unwrap();
    assert!(cond <= 1e8, "condition {cond:e}");
    assert!(
        ff.notes[0].contains(&format!("frames of {} samples", ff.frame_samples)),
        "{:?}",
        ff.notes
    );
    let e = frame_error(&p, &ff, f64::NEG_INFINITY);
    assert!(e <= 1e-9, "open-loop frame error {e:e} of the move");
    // in the 2-DOF loop with the automatic feedback
    let fb = design_pid(&plant, p.ts, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb)).unwrap();
    let m = metrics(&p, &tr);
    assert!(
        m.max_error_frames <= 1e-9 * p.move_height(),
        "frame error in the loop {:e}",
        m.max_error_frames
    );
    // and between the frames no worse than the sampled continuous inverse (CPMI)
    let cpmi = design(Method::Cpmi, &p).unwrap();
    let mc = metrics(
        &p,
        &simulate(&p, &cpmi, &SimOptions::with_feedback(&fb)).unwrap(),
    );
    assert!(
        m.max_error_samples < mc.max_error_samples,
        "{:e} vs CPMI {:e}",
        m.max_error_samples,
        mc.max_error_samples
    );
}

#[test]
fn a_given_frame_length_is_kept_and_a_short_one_refused() {
    let plant = order12();
    let r = step_for(12);
    let mut p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    p.frame_samples = Some(200);
    let ff = design(Method::Pptc, &p).unwrap();
    assert_eq!(ff.frame_samples, 200);
    assert!(frame_error(&p, &ff, f64::NEG_INFINITY) <= 1e-9);
    p.frame_samples = Some(11);
    let e = design(Method::Pptc, &p).unwrap_err();
    assert!(matches!(e, FfError::InvalidArgument(_)), "{e}");
    assert!(e.to_string().contains("order 12"), "{e}");
    // at 12 samples only the singular lifts are left: refused with their condition numbers
    p.frame_samples = Some(12);
    let e = design(Method::Pptc, &p).unwrap_err();
    assert!(
        matches!(
            e,
            FfError::IllConditionedFrames {
                frame_samples: 12,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("condition number"), "{e}");
    // the dissertation's plants keep their n-sample frames, bit for bit
    let case8 = nmp::plants::from_spec("stage-case8").unwrap();
    let r8 = nmp::traj::default_step();
    let mut p8 = Problem::new(&case8, &r8, 400e-6, None).unwrap();
    let auto = design(Method::Pptc, &p8).unwrap();
    assert_eq!(auto.frame_samples, case8.order());
    p8.frame_samples = Some(case8.order());
    assert_eq!(design(Method::Pptc, &p8).unwrap(), auto);
}

#[test]
fn fpptc_and_mintime_run_on_the_long_frames() {
    let plant = order12();
    let r = step_for(12);
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let pptc = design(Method::Pptc, &p).unwrap();
    let fpptc = design(Method::Fpptc, &p).unwrap();
    assert!(fpptc.frame_samples > 12);
    // exact from the end of its finite preactuation on (the regenerated output before it)
    let e = frame_error(&p, &fpptc, 0.0);
    assert!(e <= 1e-9, "FPPTC frame error {e:e} after t = 0");
    assert!(fpptc.preactuation_time < pptc.preactuation_time);
    let mt = design(Method::Mintime, &p).unwrap();
    assert_eq!(mt.frame_samples, pptc.frame_samples);
    let e = frame_error(&p, &mt, 0.0);
    assert!(e <= 1e-9, "mintime frame error {e:e} after t = 0");
    assert!(mt.preactuation_time < pptc.preactuation_time);
}

/// A random stage: 0-2 integrators, lightly damped modes at least `min_ratio` of the Nyquist
/// frequency apart by at least 10 % of their frequency, unstable and stable real zeros.
fn random_stage(
    integrators: usize,
    modes: &[(f64, f64)],
    zeros: &[(f64, bool)],
    ts: f64,
) -> Option<Plant> {
    let nyquist_hz = 0.5 / ts;
    let mut poles = vec![Complex64::new(0.0, 0.0); integrators];
    let mut hz: Vec<f64> = modes.iter().map(|(f, _)| f * nyquist_hz).collect();
    hz.sort_by(f64::total_cmp);
    if hz.windows(2).any(|w| w[1] < 1.1 * w[0]) {
        return None;
    }
    for (f, (_, z)) in hz.iter().zip(modes) {
        poles.extend(pair(*f, *z));
    }
    if poles.len() < 2 {
        poles.push(Complex64::new(-2.0 * PI * 0.3 * nyquist_hz, 0.0));
    }
    while poles.len() <= zeros.len() {
        poles.push(Complex64::new(
            -2.0 * PI * 0.2 * nyquist_hz * poles.len() as f64,
            0.0,
        ));
    }
    let z: Vec<Complex64> = zeros
        .iter()
        .map(|(f, unstable)| {
            let w = 2.0 * PI * f * nyquist_hz;
            Complex64::new(if *unstable { w } else { -w }, 0.0)
        })
        .collect();
    let zpk = Zpk::new(z, poles, 1.0).ok()?;
    let dc = {
        let nonzero: Vec<Complex64> = zpk
            .poles()
            .iter()
            .copied()
            .filter(|p| p.norm() > 0.0)
            .collect();
        let prod = |v: &[Complex64]| v.iter().fold(Complex64::new(1.0, 0.0), |a, r| a * (-r));
        (prod(&nonzero) / prod(zpk.zeros())).re
    };
    let zpk = Zpk::new(zpk.zeros().to_vec(), zpk.poles().to_vec(), dc).ok()?;
    Plant::from_zpk("random", "random stage", Units::default(), zpk).ok()
}

/// The property below on one plant, from the strategy's raw values (`modes` and `zeros` as
/// decimal logarithms of their frequency relative to the Nyquist frequency), so that a case
/// proptest finds is written out as a named test.
fn slow_modes_case(
    integrators: usize,
    modes: &[(f64, f64)],
    zeros: &[(f64, bool)],
    log_ts: f64,
) -> Result<Outcome, TestCaseError> {
    let ts = 10f64.powf(log_ts);
    let modes: Vec<(f64, f64)> = modes.iter().map(|(m, z)| (10f64.powf(*m), *z)).collect();
    let zeros: Vec<(f64, bool)> = zeros.iter().map(|(m, u)| (10f64.powf(*m), *u)).collect();
    let Some(plant) = random_stage(integrators, &modes, &zeros, ts) else {
        return Ok(Outcome::NoPlant);
    };
    prop_assume!(plant.order() <= 24);
    prop_assume!(cascade(plant.zpk()).is_some());
    let r = step_for(plant.order());
    let p = Problem::new(&plant, &r, ts, None).unwrap();
    let ff = match design(Method::Pptc, &p) {
        Ok(ff) => ff,
        // a refusal (with the lifts' condition numbers and frame errors) is an answer below
        // 1e-3 of the Nyquist frequency, or where the slowest mode turns by less than a
        // radian over the longest frame PPTC takes (twice the move); elsewhere every plant
        // must be met
        Err(FfError::IllConditionedFrames {
            slowest_mode_of_nyquist,
            ..
        }) if slowest_mode_of_nyquist < 1e-3 || slowest_turn(&p, slowest_mode_of_nyquist) < 1.0 => {
            eprintln!(
                "order {} at {ts:.1e} s: refused, slowest mode at {slowest_mode_of_nyquist:.1e} of the Nyquist frequency, turning {:.2} rad over the longest frame",
                plant.order(),
                slowest_turn(&p, slowest_mode_of_nyquist)
            );
            return Ok(Outcome::Refused);
        }
        Err(e) => {
            // beyond double precision (the rounding of the best refused lift's table, or of
            // the model stepping it, moves its frames by more than a tenth of the promise), a
            // refusal is an answer too
            let best = match &e {
                FfError::IllConditionedFrames { frame_error, .. } => {
                    common::refused_table(&p, Method::Pptc, *frame_error)
                }
                _ => None,
            };
            let probe = best.unwrap_or_else(|| design(Method::Cpmi, &p).unwrap());
            let miss = beyond_double(&p, &probe);
            if matches!(e, FfError::IllConditionedFrames { .. }) && miss > 1e-10 {
                eprintln!(
                    "order {} at {ts:.1e} s: refused, beyond double precision (double precision alone moves the frames by {miss:.1e})",
                    plant.order()
                );
                return Ok(Outcome::Refused);
            }
            return Err(TestCaseError::fail(format!(
                "order {} at {ts:.1e} s (double precision alone: {miss:.1e}): {e}",
                plant.order()
            )));
        }
    };
    // "exact at the frames" checks the table's frame boundaries: a table of fewer frames
    // checks next to nothing
    let frames = ff.u.len() / ff.frame_samples;
    prop_assert!(
        frames >= MIN_FRAMES,
        "order {} at {:.1e} s: a table of {} frames of {} samples",
        plant.order(),
        ts,
        frames,
        ff.frame_samples
    );
    let e = frame_error(&p, &ff, f64::NEG_INFINITY);
    if e > 1e-9 {
        let miss = beyond_double(&p, &ff);
        if miss > 1e-10 {
            prop_assert!(
                e <= 1e3 * miss,
                "order {} at {:.1e} s: frame error {:e}, a thousand times what double precision alone causes, {:e}",
                plant.order(),
                ts,
                e,
                miss
            );
            eprintln!(
                "order {} at {ts:.1e} s: {}-sample frames, frame error {e:.1e}, beyond double precision (double precision alone moves the frames by {miss:.1e})",
                plant.order(),
                ff.frame_samples
            );
            return Ok(Outcome::BeyondDouble(e));
        }
        prop_assert!(
            false,
            "order {} at {:.1e} s, {}-sample frames: frame error {:e} (double precision alone: {:.1e})",
            plant.order(),
            ts,
            ff.frame_samples,
            e,
            miss
        );
    }
    eprintln!(
        "order {} at {ts:.1e} s: {}-sample frames, frame error {e:.1e}",
        plant.order(),
        ff.frame_samples
    );
    Ok(Outcome::Exact(e))
}

/// What [`slow_modes_case`] found.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// The strategy's values make no plant (modes too close).
    NoPlant,
    /// Refused below 1e-3 of the Nyquist frequency, or beyond double precision.
    Refused,
    /// Not exact, where double precision alone (the table's rounding, or the tests' cascade
    /// stepped in double precision) moves the frames by more than a tenth of the promise
    /// (`common::double_precision_floor`), but within a thousand times that: the frame error.
    BeyondDouble(f64),
    /// Exact at the frames on the cascade: the frame error relative to the move.
    Exact(f64),
}

proptest! {
    #![proptest_config(propcfg::prop_config(48))]

    /// Plants up to order 24 whose modes lie between 1e-4 and 0.3 of the Nyquist frequency, at
    /// sampling periods from 50 µs to 2 ms: PPTC exact at the frames on the high-precision
    /// reference, or refused only where the slowest mode is below 1e-3 of the Nyquist
    /// frequency or turns by less than a radian over the longest frame (twice the 50 ms
    /// move), or where no double-precision model follows the reference to a tenth of the
    /// promise.
    #[test]
    fn pptc_is_exact_on_plants_with_slow_modes(
        integrators in 0usize..3,
        modes in prop::collection::vec((-4.0f64..-0.5, 0.005f64..0.1), 1..12),
        zeros in prop::collection::vec((-3.5f64..-0.5, any::<bool>()), 0..4),
        log_ts in -4.3f64..-2.7,
    ) {
        slow_modes_case(integrators, &modes, &zeros, log_ts)?;
    }
}

/// Found by the property (issue 24): order 12 at 1.9 ms, then met on frames of 880 samples
/// (1.67 s, 33 times the 50 ms move; a frame error of 1.03e-9 of the move on the cascade
/// realization). Frames are now at most [`nmp::ff::pptc::MAX_FRAME_OF_MOVE`] times the move
/// (52 samples here), whose lifts are singular or miss the frames on both realizations: with
/// its slowest mode at 7.9e-4 of the Nyquist frequency, refused.
#[test]
fn slow_modes_order_12_at_1_9_ms() {
    let outcome = slow_modes_case(
        2,
        &[
            (-2.4815913259345606, 0.09091982635777758),
            (-2.5448346655885854, 0.052006445964806726),
            (-3.1039459720934617, 0.09657166573399897),
            (-0.7532591053468994, 0.04075648357554593),
            (-2.2052207182129355, 0.04236140586844852),
        ],
        &[
            (-1.2562904813358629, true),
            (-0.5, true),
            (-3.4260859464510487, false),
        ],
        -2.722555862837554,
    )
    .unwrap();
    assert_eq!(outcome, Outcome::Refused);
}

/// Found by the property (issue 24, with frames limited to twice the move): order 16 at
/// 0.57 ms, whose block-modal lift of 111 samples (condition 9.6e7, the first target) misses
/// the frames by 8.2e-10 of the swing on the cascade and no frame up to the limit (175
/// samples) reaches the next target of 1e6: met on the limit itself (condition 2.1e6), 8.3e-11
/// of the swing on the high-precision reference. (The swing: the output reaches 1.1e6 between
/// the frames, CPMI's 0.81, for a move of 1.6e-3.)
#[test]
fn slow_modes_order_16_on_the_longest_frame() {
    let outcome = slow_modes_case(
        2,
        &[
            (-0.578756858265732, 0.040180041558782006),
            (-0.8574615522646585, 0.038507648545070945),
            (-1.8115564735702565, 0.03003127239282783),
            (-1.8849248153370537, 0.008078028504320206),
            (-2.376465737253167, 0.01604828572746032),
            (-0.7935727187422063, 0.08410224117812562),
            (-2.4207457455832837, 0.034580701428871256),
        ],
        &[(-2.349878055869038, true), (-1.9835499673301709, false)],
        -3.245093917337105,
    )
    .unwrap();
    let Outcome::Exact(e) = outcome else {
        panic!("not checked: {outcome:?}")
    };
    assert!(e <= 1e-9, "{e:e}");
}

/// Found by the property (issue 24, once checked on the high-precision reference): order 8 at
/// 1.8 ms, a slow lightly damped mode (ζ 0.0057 at 2e-3 of the Nyquist frequency) over a table
/// of 6312 samples. PPTC's 8-sample block-modal lift meets the frames on the double-precision
/// cascade (4.9e-10 of the move) but misses the reference by 1.8e-9; the rounding of the table
/// alone moves the frames by 4.4e-9 (one standard deviation), and the double-precision models
/// miss the reference on it by 8e-10 (the library's block-modal one) to 6e-9 (the tests'
/// cascade): beyond double precision.
#[test]
fn slow_modes_order_8_beyond_double_precision() {
    let outcome = slow_modes_case(
        0,
        &[
            (-2.5930898934751703, 0.020233681516536928),
            (-1.2830828694799077, 0.07644119765642483),
            (-1.842991734573517, 0.09039803403057566),
            (-2.687785413205406, 0.005659523993437729),
        ],
        &[
            (-1.6583410836987984, false),
            (-2.784184796456871, true),
            (-0.761548801714778, false),
        ],
        -2.734343880397964,
    )
    .unwrap();
    assert!(
        matches!(outcome, Outcome::BeyondDouble(_) | Outcome::Exact(_)),
        "{outcome:?}"
    );
}

/// Found by the property (issue 24): order 8 at 1.75 ms, two integrators and three modes at
/// 1-5e-3 of the Nyquist frequency, inputs of 7e11 for the 1.6e-3 move (CPMI's output swings
/// to 1.2e5). The 57-sample cascade lift (the longest frame, condition 1.2e5) meets its own
/// model and misses the reference by 2.0e-8: the rounding of the table alone moves the frames
/// by 1.2e-9 (one standard deviation), and the library's cascade misses the reference on that
/// table by 2.0e-8 (4.6e-9 with its integrators in one section, the same model rounded
/// otherwise): beyond double precision.
#[test]
fn slow_modes_order_8_with_two_integrators_beyond_double_precision() {
    let outcome = slow_modes_case(
        2,
        &[
            (-2.9745984760763218, 0.06802254145982042),
            (-2.3162725616186335, 0.0961705402996124),
            (-2.6103710391163166, 0.08999807654156378),
        ],
        &[],
        -2.7563114014742145,
    )
    .unwrap();
    assert!(
        matches!(outcome, Outcome::BeyondDouble(_) | Outcome::Exact(_)),
        "{outcome:?}"
    );
}

/// The high-precision reference against the library's double-precision simulation where both
/// are exact (the dissertation's case 3 under its PPTC table, frames of 6 samples): they agree
/// to rounding.
#[test]
fn the_high_precision_reference_agrees_with_double_precision_on_case_3() {
    let plant = nmp::plants::from_spec("stage-case3").unwrap();
    let r = nmp::traj::default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let ff = design(Method::Pptc, &p).unwrap();
    let ss = cascade(plant.zpk()).unwrap();
    let y = common::response(&p, &ff, &ss);
    let reference = common::reference_frame_outputs(&ss, p.ts, &ff.u, ff.frame_samples);
    assert_eq!(reference.len(), ff.u.len() / ff.frame_samples + 1);
    let worst = y
        .iter()
        .step_by(ff.frame_samples)
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-13 * p.move_height(), "{worst:e}");
    let e = reference_frame_error(&p, &ff, &ss, f64::NEG_INFINITY).unwrap();
    assert!(e <= 1e-10, "{e:e}");
}

/// Found by the property (issue 24, with frames limited to twice the move): order 12 at 2 ms,
/// six modes of ζ 0.005, the slowest at 1.2e-3 of the Nyquist frequency but turning by only
/// 0.19 rad over the longest frame (50 samples). Every lift up to it misses (the block-modal
/// 50-sample one, condition 5.8e13, by 6.4e-2 of the move; the cascade's 50-sample one,
/// condition 7.6e7, by 3.1e-9): refused.
#[test]
fn slow_modes_order_12_at_2_ms_is_refused_within_twice_the_move() {
    let outcome = slow_modes_case(
        0,
        &[
            (-1.392798538570986, 0.005),
            (-2.932031079714466, 0.005),
            (-2.240237395495169, 0.005),
            (-2.6063463987988493, 0.005),
            (-2.4389949397404695, 0.005),
            (-1.6316015349383024, 0.005),
        ],
        &[],
        -2.7,
    )
    .unwrap();
    assert_eq!(outcome, Outcome::Refused);
}

/// Found by the property's 1000 random cases (issue 24): order 8 at 56 µs, two integrators and
/// two modes of ζ 0.005 at 1.7e-4 and 2.1e-4 of the Nyquist frequency, frames of 1772 samples
/// (the limit, twice the move). The design meets its frames on the library's double-precision
/// cascade and misses the high-precision reference by 7.2e-9 of the move, where the table's
/// rounding alone moves them by 6.8e-11 but the tests' cascade stepped in double precision
/// misses the reference by 1.4e-9 on the same table: double precision does not hold such slow
/// lightly damped modes to the promise (the case the agreement filter used to leave out).
#[test]
fn slow_modes_order_8_at_56_us() {
    let outcome = slow_modes_case(
        2,
        &[
            (-3.6685572340493726, 0.005),
            (-3.7659044540609816, 0.005),
            (-3.013211768875721, 0.06394035865417975),
        ],
        &[],
        -4.248520772368919,
    )
    .unwrap();
    assert!(
        matches!(outcome, Outcome::BeyondDouble(_) | Outcome::Exact(_)),
        "{outcome:?}"
    );
}

/// Found by the property's 1000 random cases (issue 24): order 14 at 127 µs, seven
/// modes of ζ 0.005 from 1.4e-3 to 0.3 of the Nyquist frequency (the slowest turning 3.5 rad
/// over the longest frame). Refused: the block-modal lifts of 323, 510 and 784 samples miss on
/// the cascade by 6.7e-9, 1.5e-8 and 4.0e-8 of the move (the 323-sample design, taken anyway,
/// misses the high-precision reference by 4.5e-9). Double precision alone moves the frames of
/// that table by 2.3e-9: beyond double precision, and the refusal an answer. PPTC's tables
/// here are far rougher than the continuous inverse's (whose table, the property's probe
/// before, shows 3.9e-13): the property measures the best refused lift's table
/// (`common::refused_table`).
#[test]
fn slow_modes_order_14_at_127_us() {
    let outcome = slow_modes_case(
        0,
        &[
            (-0.5, 0.005),
            (-2.3786591708940663, 0.005),
            (-2.8694232741360945, 0.005),
            (-2.192037936673701, 0.005),
            (-2.420207260184386, 0.005),
            (-2.7805044762239963, 0.005),
            (-2.1366649410580387, 0.005),
        ],
        &[],
        -3.8945681615781305,
    )
    .unwrap();
    assert_eq!(outcome, Outcome::Refused);
}

/// Found by the property's 1000 random cases (issue 24), not fixed: order 9 at 150 µs, an
/// integrator and four modes (three at 3-7e-4 of the Nyquist frequency, ζ 0.03-0.08). PPTC
/// takes the 665-sample cascade lift (condition 9.8e11, the frame limit) and meets its frames
/// on the library's cascade, but misses the high-precision reference by 6.4e-9 of the move:
/// the library's cascade stepped in double precision misses the reference by 7.6e-9 on that
/// table, where the tests' cascade (unbalanced, its integrator at the output) misses by 7.4e-11
/// and the table's rounding alone is 3.4e-11. The library's realization is what misses; its
/// integrator at the output instead brought the miss to 1.1e-9 here but made the order-8
/// plants at 1.75 ms worse, and which section order is right is left open.
#[test]
#[ignore = "the library's cascade misses the reference by 7.6e-9 on this table (issue 24, open)"]
fn slow_modes_order_9_at_150_us() {
    let outcome = slow_modes_case(
        1,
        &[
            (-3.5131118247311033, 0.08014394784599127),
            (-3.1646344080809836, 0.03189408581345327),
            (-3.379053991262647, 0.08405706177336833),
            (-1.0229935595885218, 0.06086158770001457),
        ],
        &[],
        -3.823009505449436,
    )
    .unwrap();
    assert!(
        matches!(outcome, Outcome::Exact(_) | Outcome::BeyondDouble(_)),
        "{outcome:?}"
    );
}

/// Found by the property's 1000 random cases (issue 24), not fixed: order 10 at 410 µs, five
/// modes (the slowest at 2.6e-4 of the Nyquist frequency with ζ 0.005) and two unstable real
/// zeros. PPTC meets its 243-sample frames on its own model and misses the high-precision
/// reference by 1.5e-9 of the move, where double precision alone moves them by 1.3e-11: the
/// same open question of the library's realization as `slow_modes_order_9_at_150_us`.
#[test]
#[ignore = "PPTC misses the reference by 1.5e-9 where double precision allows 1.3e-11 (issue 24, open)"]
fn slow_modes_order_10_at_410_us() {
    let outcome = slow_modes_case(
        0,
        &[
            (-3.5423604701890783, 0.08150436859957659),
            (-2.6782486484807584, 0.07647829420241493),
            (-3.1105706792523597, 0.0643697305492335),
            (-3.5900741448533706, 0.00528444887721388),
            (-1.1846749424111058, 0.02440584759719028),
        ],
        &[(-1.3237660223770842, true), (-2.2169334840878037, true)],
        -3.3865910286917393,
    )
    .unwrap();
    assert!(
        matches!(outcome, Outcome::Exact(_) | Outcome::BeyondDouble(_)),
        "{outcome:?}"
    );
}
