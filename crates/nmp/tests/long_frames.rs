//! PPTC, FPPTC and mintime on plants whose `n`-sample lift is singular in double precision:
//! frames of `N > n` samples, exact at the frames. Checked on an independent realization: a
//! cascade of first- and second-order sections built from the ZPK form (each section in its own
//! canonical form, the series connection block-triangular), stepped by its exact ZOH.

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
use common::{cascade, response, spread};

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

/// The largest error at the frames of the feedforward alone on the cascade realization,
/// relative to the move (or the output's own swing where that is larger).
fn frame_error(p: &Problem, ff: &nmp::ff::Feedforward, from: f64) -> f64 {
    let ss = cascade(p.plant().zpk()).expect("the zeros fit the sections");
    let y = response(p, ff, &ss);
    let worst = y
        .iter()
        .enumerate()
        .step_by(ff.frame_samples())
        .filter(|(i, _)| ff.time(*i) >= from - 1e-12)
        .map(|(i, yk)| (p.reference().eval(ff.time(i), 0) - yk).abs())
        .fold(0.0, f64::max);
    let swing = y.iter().fold(p.move_height(), |m, v| m.max(v.abs()));
    worst / swing
}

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
    assert!(ff.frame_samples() > 12, "{}", ff.frame_samples());
    let cond = ff.lifted_condition_number().unwrap();
    assert!(cond <= 1e8, "condition {cond:e}");
    assert!(
        ff.notes()[0].contains(&format!("frames of {} samples", ff.frame_samples())),
        "{:?}",
        ff.notes()
    );
    let e = frame_error(&p, &ff, f64::NEG_INFINITY);
    assert!(e <= 1e-9, "open-loop frame error {e:e} of the move");
    // in the 2-DOF loop with the automatic feedback
    let fb = design_pid(&plant, p.ts(), DEFAULT_PHASE_MARGIN_DEG).unwrap();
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
    let mut p = Problem::new(&plant, &r, 400e-6, None)
        .unwrap()
        .with_frame_samples(Some(200));
    let ff = design(Method::Pptc, &p).unwrap();
    assert_eq!(ff.frame_samples(), 200);
    assert!(frame_error(&p, &ff, f64::NEG_INFINITY) <= 1e-9);
    p = p.with_frame_samples(Some(11));
    let e = design(Method::Pptc, &p).unwrap_err();
    assert!(matches!(e, FfError::InvalidArgument(_)), "{e}");
    assert!(e.to_string().contains("order 12"), "{e}");
    // at 12 samples only the singular lifts are left: refused with their condition numbers
    p = p.with_frame_samples(Some(12));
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
    let p8 = Problem::new(&case8, &r8, 400e-6, None).unwrap();
    let auto = design(Method::Pptc, &p8).unwrap();
    assert_eq!(auto.frame_samples(), case8.order());
    let p8 = p8.with_frame_samples(Some(case8.order()));
    assert_eq!(design(Method::Pptc, &p8).unwrap(), auto);
}

#[test]
fn fpptc_and_mintime_run_on_the_long_frames() {
    let plant = order12();
    let r = step_for(12);
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let pptc = design(Method::Pptc, &p).unwrap();
    let fpptc = design(Method::Fpptc, &p).unwrap();
    assert!(fpptc.frame_samples() > 12);
    // exact from the end of its finite preactuation on (the regenerated output before it)
    let e = frame_error(&p, &fpptc, 0.0);
    assert!(e <= 1e-9, "FPPTC frame error {e:e} after t = 0");
    assert!(fpptc.preactuation_time() < pptc.preactuation_time());
    let mt = design(Method::Mintime, &p).unwrap();
    assert_eq!(mt.frame_samples(), pptc.frame_samples());
    let e = frame_error(&p, &mt, 0.0);
    assert!(e <= 1e-9, "mintime frame error {e:e} after t = 0");
    assert!(mt.preactuation_time() < pptc.preactuation_time());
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
    // how far two independent realizations (the cascade, the block-modal one) stepped in
    // double precision disagree on the response to the continuous inverse's input: no
    // longer a filter (plants where it passed a tenth of the promise, lightly damped modes
    // far below the sampling rate, were left out while the frames were checked in double
    // precision), only said in a failure
    let probe = spread(&p, &design(Method::Cpmi, &p).unwrap());
    let ff = match design(Method::Pptc, &p) {
        Ok(ff) => ff,
        // below 1e-3 of the Nyquist frequency a refusal (with the lifts' condition numbers
        // and frame errors) is an answer; above it, every plant must be met
        Err(FfError::IllConditionedFrames {
            slowest_mode_of_nyquist,
            ..
        }) if slowest_mode_of_nyquist < 1e-3 => {
            eprintln!(
                "order {} at {ts:.1e} s: refused, slowest mode at {slowest_mode_of_nyquist:.1e} of the Nyquist frequency",
                plant.order()
            );
            return Ok(Outcome::Refused);
        }
        Err(e) => {
            return Err(TestCaseError::fail(format!(
                "order {} at {ts:.1e} s (realizations agree to {probe:.1e}): {e}",
                plant.order()
            )));
        }
    };
    // every frame boundary of the table (and the one after it) on the double-double ZOH of the
    // tests' cascade: PPTC's long frames excite what the probe may not, where double-precision
    // stepping of two independent realizations disagrees by more than the promise (3.6e-9 on
    // the order-12 plant at 1.9 ms below), and the reference does not
    let e =
        common::reference_frame_error(&p, &ff, &cascade(plant.zpk()).unwrap(), f64::NEG_INFINITY);
    prop_assert!(e.is_some(), "the table is not whole frames");
    let e = e.unwrap();
    prop_assert!(
        e <= 1e-9,
        "order {} at {:.1e} s, {}-sample frames: frame error {:e}",
        plant.order(),
        ts,
        ff.frame_samples(),
        e
    );
    eprintln!(
        "order {} at {ts:.1e} s: {}-sample frames, frame error {e:.1e}",
        plant.order(),
        ff.frame_samples()
    );
    Ok(Outcome::Exact(e))
}

/// What [`slow_modes_case`] found.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// The strategy's values make no plant (modes too close).
    NoPlant,
    /// Refused below 1e-3 of the Nyquist frequency.
    Refused,
    /// Exact at the frames on the cascade's double-double reference: the frame error relative
    /// to the move.
    Exact(f64),
}

impl Outcome {
    /// Its name in the tally.
    fn name(&self) -> &'static str {
        match self {
            Outcome::NoPlant => "no plant",
            Outcome::Refused => "refused (below 1e-3 of Nyquist)",
            Outcome::Exact(_) => "exact",
        }
    }
}

/// The least share of exact answers among the cases: measured 100 % (32 of the 54 cases; 22 drew no plant) on the CI seed's
/// 48 cases; a change that refused plants it answers today fails.
const MIN_EXACT_SHARE: f64 = 0.9;

/// The cases drawn (`PROPTEST_CASES` overrides); at least half must make a plant.
const CASES: usize = 48;

/// Plants up to order 24 whose modes lie between 1e-4 and 0.3 of the Nyquist frequency, at
/// sampling periods from 50 µs to 2 ms: PPTC exact at the frames on the cascade realization,
/// or (only where the slowest mode is below 1e-3 of the Nyquist frequency) refused.
#[test]
fn pptc_is_exact_on_plants_with_slow_modes() {
    let config = propcfg::prop_config(CASES as u32);
    let drawn = config.cases as usize;
    let counts = propcfg::tally(
        config,
        file!(),
        (
            0usize..3,
            prop::collection::vec((-4.0f64..-0.5, 0.005f64..0.1), 1..12),
            prop::collection::vec((-3.5f64..-0.5, any::<bool>()), 0..4),
            -4.3f64..-2.7,
        ),
        |(integrators, modes, zeros, log_ts)| {
            Ok(slow_modes_case(integrators, &modes, &zeros, log_ts)?.name())
        },
    );
    propcfg::require_exact(&counts, MIN_EXACT_SHARE, drawn);
}

/// Found by the property (issue 24): order 12 at 1.9 ms, 880-sample frames, a frame error of
/// 1.03e-9 of the move on the cascade realization. Now 320-sample frames refined in
/// double-double (`ff::refine`), checked on the cascade's double-double reference (double
/// stepping of the cascade and of the block-modal realization disagree by 3.6e-9 on them).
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
    let Outcome::Exact(e) = outcome else {
        panic!("not checked: {outcome:?}")
    };
    eprintln!("frame error {e:.1e} of the move");
}

/// Found by the property's 1000 random cases on the issue24-cascade branch (commit d9a9745):
/// order 9 at 150 µs, an integrator and four modes (three at 3-7e-4 of the Nyquist frequency,
/// ζ 0.03-0.08), where that branch's table missed the double-double reference by 6.4e-9 of
/// the move. Met since the frames are checked and refined in double-double (`ff::refine`).
#[test]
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
    assert!(matches!(outcome, Outcome::Exact(_)), "{outcome:?}");
}

/// Found by the property's 1000 random cases on the issue24-cascade branch (commit 524a26e):
/// order 10 at 410 µs, five modes (the slowest at 2.6e-4 of the Nyquist frequency with ζ
/// 0.005) and two unstable real zeros, where that branch's table missed the double-double
/// reference by 1.5e-9 of the move. Met since the frames are checked and refined in
/// double-double (`ff::refine`).
#[test]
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
    assert!(matches!(outcome, Outcome::Exact(_)), "{outcome:?}");
}
