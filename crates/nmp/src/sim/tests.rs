use super::*;
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use crate::ff::{Method, design};
use crate::lti::LtiError;
use crate::lti::{Continuous, Ss, ZohSimulator};
use crate::plants::from_spec;
use crate::traj::default_step;
use nalgebra::DVector;
use nmp_rt::{Biquad, cascade_step};

const HEIGHT: f64 = 1.6e-3;

fn run(spec: &str, method: Method) -> (Metrics, Feedforward) {
    let plant = from_spec(spec).unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let ff = design(method, &p).unwrap();
    let fb = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let opts = SimOptions {
        feedback: Some(&fb),
        ..Default::default()
    };
    let tr = simulate(&p, &ff, &opts).unwrap();
    (metrics(&p, &tr), ff)
}

#[test]
fn pptc_closed_loop_is_exact_and_the_feedback_stays_silent() {
    for spec in [
        "stage-case1",
        "stage-case2",
        "stage-case3",
        "stage-case4",
        "stage-case5",
        "stage-case6",
        "stage-case7",
        "stage-case8",
        "gantry:lm=0.3",
    ] {
        let (m, _) = run(spec, Method::Pptc);
        assert!(
            m.max_error_frames <= 1e-10 * HEIGHT,
            "{spec}: frames {:e}",
            m.max_error_frames
        );
        assert!(
            m.max_abs_feedback <= 1e-9 * m.max_abs_input,
            "{spec}: feedback {:e} of {:e}",
            m.max_abs_feedback,
            m.max_abs_input
        );
    }
}

#[test]
fn table_2_2_on_stage_case8() {
    let get = |m| run("stage-case8", m).0;
    let fb = get(Method::FbOnly);
    let npzi = get(Method::Npzi);
    let zpetc = get(Method::Zpetc);
    let zmetc = get(Method::Zmetc);
    let cpmi = get(Method::Cpmi);
    let pptc = get(Method::Pptc);
    // the approximate inverses and FB only miss by at least 1 % of the move
    for (name, m) in [
        ("fb-only", &fb),
        ("npzi", &npzi),
        ("zpetc", &zpetc),
        ("zmetc", &zmetc),
    ] {
        assert!(
            m.max_error_samples >= 0.01 * HEIGHT,
            "{name}: {:e}",
            m.max_error_samples
        );
    }
    // ZPETC < NPZI < ZMETC < FB only (Table 2.2, simulation row)
    assert!(zpetc.max_error_samples < npzi.max_error_samples);
    assert!(npzi.max_error_samples < zmetc.max_error_samples);
    assert!(zmetc.max_error_samples < fb.max_error_samples);
    // CPMI: the half-sample delay of the hold times the peak velocity, 20.0 µm in Table 2.2
    let v_peak = HEIGHT / 0.05 * 51480.0 / 16384.0;
    assert!((cpmi.max_error_samples - v_peak * 200e-6).abs() <= 0.05 * v_peak * 200e-6);
    assert!(
        (cpmi.max_error_samples - 20.0e-6).abs() <= 0.05 * 20.0e-6,
        "{:e}",
        cpmi.max_error_samples
    );
    // PPTC: the ripple on the samples between frames, 0.00491 µm in Table 2.2
    assert!(
        (pptc.max_error_between_frames - 0.00491e-6).abs() <= 0.05 * 0.00491e-6,
        "{:e}",
        pptc.max_error_between_frames
    );
    // CPMI's error is more than 100 times PPTC's intersample error
    assert!(cpmi.max_error_samples >= 100.0 * pptc.max_error_intersample);
}

#[test]
fn shifting_cpmi_does_not_make_it_exact() {
    let (shifted, ff) = run("stage-case8", Method::CpmiShifted);
    let (pptc, _) = run("stage-case8", Method::Pptc);
    let (cpmi, _) = run("stage-case8", Method::Cpmi);
    assert!(ff.shift.is_some());
    // the best shift helps a lot, but the samples are not exact as PPTC's frames are
    assert!(shifted.max_error_samples < 0.01 * cpmi.max_error_samples);
    assert!(shifted.max_error_frames > 1e4 * pptc.max_error_frames);
    assert!(shifted.max_error_intersample > pptc.max_error_intersample);
}

#[test]
fn pptc_equals_ptc_without_unstable_zeros() {
    for spec in [
        "stage-case1",
        "stage-case2",
        "stage-case3",
        "stage-case4",
        "ch6",
    ] {
        let plant = from_spec(spec).unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let a = design(Method::Pptc, &p).unwrap();
        let b = design(Method::Ptc, &p).unwrap();
        assert_eq!(a.k0, b.k0, "{spec}");
        assert_eq!(a.preactuation_time, 0.0);
        let umax = a.u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (x, y) in a.u.iter().zip(&b.u) {
            assert!((x - y).abs() <= 1e-12 * umax, "{spec}");
        }
    }
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    assert!(matches!(
        design(Method::Ptc, &p),
        Err(FfError::UnstableZerosForPtc { count: 2 })
    ));
}

#[test]
fn wrong_error_makes_the_feedback_track() {
    // Fig. 2.23: with e = r - y the feedback reacts to the approximate inverse's error
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let ff = design(Method::Zpetc, &p).unwrap();
    let fb = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let right = metrics(
        &p,
        &simulate(&p, &ff, &SimOptions::with_feedback(&fb)).unwrap(),
    );
    let wrong = metrics(
        &p,
        &simulate(
            &p,
            &ff,
            &SimOptions {
                feedback: Some(&fb),
                error_mode: ErrorMode::Reference,
                ..Default::default()
            },
        )
        .unwrap(),
    );
    assert!(right.max_abs_feedback == 0.0);
    assert!(wrong.max_abs_feedback > 0.0);
}

#[test]
fn model_mismatch_wakes_the_feedback() {
    let plant = from_spec("stage-case8").unwrap();
    let truth = from_spec("stage-physical:lfx=0.30,lm=-0.090").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let ff = design(Method::Pptc, &p).unwrap();
    let fb = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let tr = simulate(
        &p,
        &ff,
        &SimOptions {
            feedback: Some(&fb),
            true_plant: Some(&truth),
            ..Default::default()
        },
    )
    .unwrap();
    let m = metrics(&p, &tr);
    assert!(m.max_abs_feedback > 1e-6 * m.max_abs_input);
    assert!(m.max_error_frames > 1e-10 * HEIGHT);
}

fn run_with(spec: &str, method: Method, pre: Option<f64>) -> (Metrics, Feedforward) {
    let plant = from_spec(spec).unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, pre).unwrap();
    let ff = design(method, &p).unwrap();
    let fb = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb)).unwrap();
    (metrics(&p, &tr), ff)
}

#[test]
fn fpptc_is_exact_after_its_finite_preactuation() {
    for spec in ["stage-case8", "stage-case6", "stage-case7", "gantry:lm=0.3"] {
        let (m, ff) = run_with(spec, Method::Fpptc, None);
        assert!(
            m.max_error_after_preactuation <= 1e-10 * HEIGHT,
            "{spec}: {:e}",
            m.max_error_after_preactuation
        );
        assert!(
            m.max_error_samples > 1e-7 * HEIGHT,
            "{spec}: the preactuation is not free"
        );
        // 2.4 τ of the dominant unstable zero, to the nearest frame
        let tau = 1.0
            / from_spec(spec)
                .unwrap()
                .zpk()
                .zeros()
                .iter()
                .filter(|z| z.re > 0.0)
                .map(|z| z.re)
                .fold(f64::INFINITY, f64::min);
        assert!(
            (ff.preactuation_time - 2.4 * tau).abs() <= 0.5 * 5.0 * 400e-6 + 1e-12,
            "{spec}: {}",
            ff.preactuation_time
        );
    }
}

#[test]
fn table_3_1_ordering() {
    // t_pa = 2.4 τ (to the frame): FPPTC < truncated PPTC < TSA on stage-case8. On the gantry
    // (8 frames, 16 ms) FPPTC is still far best, but TSA (162 µm) beats truncated PPTC
    // (181 µm): the CLI reports that the ordering does not hold there.
    let get = |spec, m| run_with(spec, m, None).0.max_error_samples;
    let (f, p, t) = (
        get("stage-case8", Method::Fpptc),
        get("stage-case8", Method::PptcTruncated),
        get("stage-case8", Method::Tsa),
    );
    assert!(
        f < p && p < t,
        "stage-case8: fpptc {f:e}, truncated pptc {p:e}, tsa {t:e}"
    );
    let (f, p, t) = (
        get("gantry:lm=0.3", Method::Fpptc),
        get("gantry:lm=0.3", Method::PptcTruncated),
        get("gantry:lm=0.3", Method::Tsa),
    );
    assert!(
        f < 0.2 * p && f < 0.2 * t,
        "gantry: fpptc {f:e}, truncated pptc {p:e}, tsa {t:e}"
    );
}

#[test]
fn truncated_pptc_error_falls_exponentially_with_the_preactuation() {
    let tau = 1.0 / 140.0;
    let pts: Vec<(f64, f64)> = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        .iter()
        .map(|k| {
            let (m, ff) = run_with("stage-case8", Method::PptcTruncated, Some(k * tau));
            (ff.preactuation_time / tau, m.max_error_samples.ln())
        })
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    // the truncated part decays like e^{-t/τ} (Section 3.4 fits 0.94 per τ on its stage)
    assert!((-1.1..-0.8).contains(&slope), "slope {slope}");
    for w in pts.windows(2) {
        assert!(w[1].1 < w[0].1);
    }
}

#[test]
fn fpptc_refuses_a_preactuation_below_one_frame() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, Some(1e-4)).unwrap();
    let e = design(Method::Fpptc, &p).unwrap_err().to_string();
    assert!(e.contains("too short for FPPTC"), "{e}");
}

fn run_constrained(
    spec: &str,
    method: Method,
    pre: Option<f64>,
    c: crate::ff::optimal::Constraints,
    obj: crate::ff::optimal::Objective,
) -> Result<(Metrics, Feedforward, Trace, Problem<'static>), FfError> {
    let plant: &'static crate::plants::Plant = Box::leak(Box::new(from_spec(spec).unwrap()));
    let r: &'static crate::traj::PiecewisePolynomial = Box::leak(Box::new(default_step()));
    let p = Problem::new(plant, r, 400e-6, pre)
        .unwrap()
        .with_constraints(c)?
        .with_objective(obj);
    let ff = design(method, &p)?;
    let fb = design_pid(plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb)).unwrap();
    Ok((metrics(&p, &tr), ff, tr, p))
}

#[test]
fn mintime_is_minimal_exact_after_preactuation_and_within_its_bounds() {
    use crate::ff::optimal::{Constraints, Objective};
    let umax = 98.0;
    let c = Constraints {
        umax: Some(umax),
        umin: Some(-umax),
        ymin: Some(-5e-5),
        ..Default::default()
    };
    let (m, ff, tr, _) =
        run_constrained("stage-case8", Method::Mintime, None, c, Objective::Einf).unwrap();
    assert!(
        m.max_error_after_preactuation <= 1e-10 * HEIGHT,
        "{:e}",
        m.max_error_after_preactuation
    );
    assert!(
        m.max_abs_input <= umax * (1.0 + 1e-6),
        "{}",
        m.max_abs_input
    );
    // the output bound holds on the intersample grid (the whole window)
    let ymin = tr.y_fine.iter().fold(f64::INFINITY, |a, v| a.min(*v));
    assert!(ymin >= -5e-5 - 1e-6 * HEIGHT, "{ymin:e}");
    // one frame less is infeasible
    let tr_frame = 5.0 * 400e-6;
    let frames = (ff.preactuation_time / tr_frame).round();
    let shorter = run_constrained(
        "stage-case8",
        Method::Mintime,
        Some((frames - 1.0) * tr_frame),
        c,
        Objective::Einf,
    );
    assert!(
        matches!(shorter, Err(FfError::Infeasible(_))),
        "{:?}",
        shorter.map(|x| x.1.preactuation_time)
    );
    assert!(ff.notes[0].contains("infeasible"));
}

#[test]
fn mintime_needs_less_preactuation_than_truncated_pptc_for_the_same_error() {
    use crate::ff::optimal::{Constraints, Objective};
    // u_max = PPTC's peak input (the default bound)
    let (m, ff, _, _) = run_constrained(
        "stage-case8",
        Method::Mintime,
        None,
        Constraints::default(),
        Objective::Einf,
    )
    .unwrap();
    let target = m.max_error_samples;
    let tr_frame = 5.0 * 400e-6;
    let needed = (1..80)
        .map(|f| f as f64 * tr_frame)
        .find(|&t| {
            run_with("stage-case8", Method::PptcTruncated, Some(t))
                .0
                .max_error_samples
                <= target
        })
        .expect("truncated PPTC reaches the bound eventually");
    assert!(
        ff.preactuation_time < needed,
        "mintime {} s vs truncated PPTC {} s for {target:e}",
        ff.preactuation_time,
        needed
    );
}

#[test]
fn optmrff_beats_zpetc_in_error_and_zmetc_in_undershoot() {
    use crate::ff::optimal::{Constraints, Objective};
    let zpetc = run_with("stage-case8", Method::Zpetc, None).0;
    let zmetc = run_with("stage-case8", Method::Zmetc, None).0;
    // (5.5): least input steps with bounds on u (ZPETC's peak), the undershoot and the error
    let c = Constraints {
        umax: Some(zpetc.max_abs_input),
        umin: Some(-zpetc.max_abs_input),
        ymin: Some(-0.9 * zmetc.undershoot),
        emax: Some(0.9 * zpetc.max_error_samples),
        emin: Some(-0.9 * zpetc.max_error_samples),
        ..Default::default()
    };
    let (m, ff, _, _) =
        run_constrained("stage-case8", Method::Optmrff, None, c, Objective::Du).unwrap();
    assert_eq!(ff.preactuation_time, 0.0);
    assert_eq!(ff.k0, 0);
    assert!(
        m.max_error_after_motion <= 1e-10 * HEIGHT,
        "{:e}",
        m.max_error_after_motion
    );
    assert!(
        m.max_error_samples < zpetc.max_error_samples,
        "{:e} vs {:e}",
        m.max_error_samples,
        zpetc.max_error_samples
    );
    assert!(
        m.undershoot < zmetc.undershoot,
        "{:e} vs {:e}",
        m.undershoot,
        zmetc.undershoot
    );
    // the default objective (‖e‖∞ with ZPETC's input bound) is far better than ZPETC
    let (d, _, _, _) = run_constrained(
        "stage-case8",
        Method::Optmrff,
        None,
        Constraints::default(),
        Objective::Einf,
    )
    .unwrap();
    assert!(d.max_error_samples < 0.5 * zpetc.max_error_samples);
}

#[test]
fn infeasible_constraints_are_a_typed_error() {
    use crate::ff::optimal::{Constraints, Objective};
    let c = Constraints {
        umax: Some(1.0),
        umin: Some(-1.0),
        ..Default::default()
    };
    let e = run_constrained("stage-case8", Method::Optmrff, None, c, Objective::Einf).unwrap_err();
    assert!(matches!(e, FfError::Infeasible(_)), "{e}");
    let bad = Constraints {
        umax: Some(1.0),
        umin: Some(2.0),
        ..Default::default()
    };
    assert!(matches!(
        run_constrained("stage-case8", Method::Mintime, None, bad, Objective::Einf),
        Err(FfError::InvalidArgument(_))
    ));
}

#[test]
fn table_6_1_findings_on_ch6() {
    let plant = from_spec("ch6").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let run = |m| {
        let ff = design(m, &p).unwrap();
        let tr = simulate(&p, &ff, &SimOptions::default()).unwrap();
        (metrics(&p, &tr), tr.max_error_every(4), ff)
    };
    let (approx, _, _) = run(Method::Mrff2ndApprox);
    let (ccf, ccf4, ffc) = run(Method::MrffCcf);
    let (modal, _, ffm) = run(Method::MrffModal);
    assert_eq!(ffc.frame_samples, 4);
    assert_eq!(ffm.frame_samples, 2);
    // the second-order approximation is far off; CCF exact every 4 T_u; modal better between
    assert!(
        approx.max_error_samples > 0.1 * HEIGHT,
        "{:e}",
        approx.max_error_samples
    );
    assert!(ccf4 <= 1e-10 * HEIGHT, "{ccf4:e}");
    assert!(
        modal.max_error_intersample < ccf.max_error_intersample,
        "{:e} vs {:e}",
        modal.max_error_intersample,
        ccf.max_error_intersample
    );
    assert!(modal.max_error_samples < ccf.max_error_samples);
    // Table 6.2
    assert!((ffm.lifted_condition_number.unwrap() - 5.00e3).abs() < 0.02 * 5.00e3);
    assert!((ffc.lifted_condition_number.unwrap() - 1.36e11).abs() < 0.02 * 1.36e11);
}

#[test]
fn a_16th_order_plant_is_refused_by_the_ccf_route_and_kept_conditioned_by_the_modal_one() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/test16.toml");
    let plant = from_spec(dir.to_str().unwrap()).unwrap();
    assert_eq!(plant.order(), 16);
    let r = crate::traj::from_spec("step:degree=31").unwrap();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    // the 16-sample CCF lift is refused with its conditioning (mrff-ccf needs that route)
    let e = design(Method::MrffCcf, &p).unwrap_err();
    assert!(matches!(e, FfError::SingularLiftedMatrix { .. }), "{e}");
    assert!(e.to_string().contains("condition number"));
    // PPTC goes through the full-order lift in modal coordinates instead, and is exact at
    // the frames on the true plant (measured 1.8e-16 m for the 1.6 mm move)
    let ff = design(Method::Pptc, &p).unwrap();
    assert!(
        ff.notes.iter().any(|n| n.contains("modal coordinates")),
        "{:?}",
        ff.notes
    );
    assert!(ff.lifted_condition_number.unwrap() < 1e10);
    let tr = simulate(&p, &ff, &SimOptions::default()).unwrap();
    let x = metrics(&p, &tr);
    assert!(
        x.max_error_frames <= 1e-10 * HEIGHT,
        "{:e}",
        x.max_error_frames
    );
    // the modal route keeps a 2×2 lift with a moderate condition number
    let ff = design(Method::MrffModal, &p).unwrap();
    assert!(ff.lifted_condition_number.unwrap() < 1e5);
    // but it is exact for the selected mode only: PPTC through it would miss the frames by
    // far more than 1e-8 of the move, so pptc-modal refuses with the measured error
    let e = design(Method::PptcModal, &p).unwrap_err();
    match e {
        FfError::InexactModalFrames {
            error,
            height,
            ccf_condition,
        } => {
            assert!(error > 1e-8 * height, "{error} vs {height}");
            // the README's figure: 2.46e-6 of the move (8.1e-4 before the step's centred
            // expansion: most of that miss was the reference's own rounding)
            assert!(
                (error / height - 2.46e-6).abs() < 0.05e-6,
                "{}",
                error / height
            );
            assert!(ccf_condition.is_none());
        }
        e => panic!("{e}"),
    }
    // and the default degree-15 step is refused for a 16th-order plant (2.28)
    let p15 = Problem::new(&plant, Box::leak(Box::new(default_step())), 400e-6, None).unwrap();
    assert!(matches!(
        design(Method::PptcModal, &p15),
        Err(FfError::Traj(_))
    ));
}

#[test]
fn pptc_modal_on_ch6_is_refused_with_its_measured_frame_miss() {
    let plant = from_spec("ch6").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    match design(Method::PptcModal, &p).unwrap_err() {
        FfError::InexactModalFrames {
            error,
            height,
            ccf_condition,
        } => {
            // the README's figure: 7.0e-8 of the move; the CCF lift is solvable there
            assert!(
                (error / height - 7.0e-8).abs() < 0.05e-8,
                "{}",
                error / height
            );
            assert!(ccf_condition.is_some_and(|c| c.is_finite()));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn orders_20_and_24_the_modal_lift_stays_conditioned_and_the_ccf_one_is_refused() {
    // (and PPTC through the full-order modal lift is exact at the frames: see the end)
    for (file, order, bound) in [("test20.toml", 20, 1e-7), ("test24.toml", 24, 2e-6)] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples")
            .join(file);
        let plant = from_spec(path.to_str().unwrap()).unwrap();
        assert_eq!(plant.order(), order);
        let spec = format!("step:degree={}", 2 * order - 1);
        let r = Box::leak(Box::new(crate::traj::from_spec(&spec).unwrap()));
        let p = Problem::new(&plant, r, 400e-6, None).unwrap();
        assert!(matches!(
            design(Method::MrffCcf, &p),
            Err(FfError::SingularLiftedMatrix { .. })
        ));
        let ff = design(Method::MrffModal, &p).unwrap();
        assert!(ff.lifted_condition_number.unwrap() < 1e4);
        // the README's figures: 4.1e-8 m (order 20) and 6.5e-7 m (order 24) every 2 samples
        let run = crate::sim::simulate(&p, &ff, &SimOptions::default()).unwrap();
        let e2 = run.max_error_every(2);
        assert!(e2 < bound, "{file}: {e2:e}");
        assert!(e2 > 0.1 * bound, "{file}: {e2:e}");
        // measured 1.5e-16 and 1.1e-15 m for the 1.6 mm move
        let pptc = design(Method::Pptc, &p).unwrap();
        let tr = crate::sim::simulate(&p, &pptc, &SimOptions::default()).unwrap();
        let frames = metrics(&p, &tr).max_error_frames;
        assert!(frames <= 1e-10 * 1.6e-3, "{file}: {frames:e}");
    }
}

/// The simulator before it stepped the runtime blocks (nalgebra state, its own loop): the
/// reference the runtime-block simulation must reproduce.
fn simulate_former(p: &Problem, ff: &Feedforward, opts: &SimOptions) -> Result<Trace, FfError> {
    let plant = opts.true_plant.unwrap_or(p.plant());
    let ss: Ss<Continuous> = plant.realization()?;
    let sim = ZohSimulator::new(&ss, p.ts(), opts.substeps.max(1))?;
    let substeps = sim.substeps();
    let k0 = ff.k0.min(0);
    let k1 = p.sample_ceil(p.t_stop());
    let len = (k1 - k0).max(1) as usize;
    let mut biquads: Vec<Biquad> = opts
        .feedback
        .map(|d| d.sections.iter().map(|s| Biquad::from_array(*s)).collect())
        .unwrap_or_default();
    let mode = if ff.method.feedback_on_reference() {
        ErrorMode::Reference
    } else {
        opts.error_mode
    };
    let mut x = DVector::zeros(sim.order());
    let mut tr = Trace {
        ts: p.ts(),
        k0,
        frame_samples: ff.frame_samples,
        r: Vec::with_capacity(len),
        y: Vec::with_capacity(len),
        y_nominal: Vec::with_capacity(len),
        u_ff: Vec::with_capacity(len),
        u_fb: Vec::with_capacity(len),
        substeps,
        y_fine: Vec::with_capacity(len * substeps),
        r_fine: Vec::with_capacity(len * substeps),
    };
    let y_nom_final = ff.y_nominal.last().copied().unwrap_or(0.0);
    for i in 0..len {
        let k = k0 + i as i64;
        let t = k as f64 * p.ts();
        let r = p.reference().eval(t, 0);
        let y = sim.output(&x, 0.0);
        let yn = if k < ff.k0 {
            0.0
        } else {
            ff.y_nominal
                .get((k - ff.k0) as usize)
                .copied()
                .unwrap_or(y_nom_final)
        };
        let e = match mode {
            ErrorMode::Nominal => yn - y,
            ErrorMode::Reference => r - y,
        };
        let ufb = if opts.feedback.is_some() {
            cascade_step(&mut biquads, e)
        } else {
            0.0
        };
        let uff = ff.input_at(k);
        let u = uff + ufb;
        tr.r.push(r);
        tr.y.push(y + ss.d() * u);
        tr.y_nominal.push(yn);
        tr.u_ff.push(uff);
        tr.u_fb.push(ufb);
        sim.intersample(&x, u, &mut tr.y_fine);
        for j in 0..substeps {
            tr.r_fine.push(
                p.reference()
                    .eval(t + p.ts() * j as f64 / substeps as f64, 0),
            );
        }
        sim.advance(&mut x, u);
    }
    Ok(tr)
}

#[test]
fn the_runtime_blocks_reproduce_the_former_simulator_within_1e_12() {
    let cases: [(&str, &[Method]); 3] = [
        (
            "stage-case8",
            &[Method::Pptc, Method::Zpetc, Method::FbOnly, Method::Cpmi],
        ),
        ("gantry:lm=0.3", &[Method::Pptc, Method::Npzi]),
        ("ch6", &[Method::MrffModal]),
    ];
    for (spec, methods) in cases {
        let plant = from_spec(spec).unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let pid = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
        for &m in methods {
            let ff = design(m, &p).unwrap();
            for opts in [SimOptions::default(), SimOptions::with_feedback(&pid)] {
                let a = simulate(&p, &ff, &opts).unwrap();
                let b = simulate_former(&p, &ff, &opts).unwrap();
                let close = |x: &[f64], y: &[f64], what: &str| {
                    assert_eq!(x.len(), y.len());
                    let scale = y
                        .iter()
                        .fold(0.0f64, |m, v| m.max(v.abs()))
                        .max(f64::MIN_POSITIVE);
                    let worst = x
                        .iter()
                        .zip(y)
                        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                    assert!(
                        worst <= 1e-12 * scale,
                        "{spec} {m:?} {what}: {worst:e} of {scale:e}"
                    );
                };
                close(&a.y, &b.y, "y");
                close(&a.u_fb, &b.u_fb, "u_fb");
                close(&a.u_ff, &b.u_ff, "u_ff");
                close(&a.y_fine, &b.y_fine, "y_fine");
                close(&a.y_nominal, &b.y_nominal, "y_nominal");
            }
        }
    }
}

#[test]
fn pptc_played_by_frames_through_the_lifted_inverse_matches_the_table() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    let ff = design(Method::Pptc, &p).unwrap();
    let n = plant.order();
    let tr = n as f64 * p.ts();
    let inv = crate::ff::StableInverse::with_zeros(plant.tf(), plant.zpk().zeros(), n).unwrap();
    assert_eq!(ff.k0 % n as i64, 0);
    let frames = ff.u.len() / n;
    let grid = inv
        .evaluate(&r, (ff.k0 / n as i64) as f64 * tr, tr, frames + 1, n)
        .unwrap();
    let states: Vec<f64> = (0..=frames).flat_map(|k| grid.at(k).to_vec()).collect();
    let (g_next, g_prev) = crate::ff::LiftedPlant::new(plant.tf(), p.ts())
        .unwrap()
        .playback_gains();
    let mut play =
        nmp_rt::FramePlayback::<5>::new(&states, n, &g_next, &g_prev, ff.u_final).unwrap();
    let peak = ff.u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst =
        ff.u.iter()
            .fold(0.0f64, |m, u| m.max((play.step() - u).abs()));
    // measured 2.0e-9 of the peak input: the explicit inverse's rounding through the lift's
    // conditioning, against the design's own solve with error feedback on the design model
    assert!(worst <= 1e-8 * peak, "{worst:e} of {peak:e}");
}

#[test]
fn streamed_metrics_equal_the_traced_ones_bit_for_bit() {
    use crate::sim::simulate_metrics;
    for (spec, method) in [
        ("stage-case8", Method::Pptc),
        ("stage-case8", Method::Zpetc),
        ("gantry:lm=0.3", Method::Mintime),
        ("ch6", Method::MrffModal),
    ] {
        let plant = from_spec(spec).unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let ff = design(method, &p).unwrap();
        let fb = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
        for opts in [SimOptions::with_feedback(&fb), SimOptions::default()] {
            let traced = metrics(&p, &simulate(&p, &ff, &opts).unwrap());
            let streamed = simulate_metrics(&p, &ff, &opts).unwrap();
            assert_eq!(traced, streamed, "{spec} {method:?}");
        }
    }
}

/// A delay of 1 s is 2500 samples at 400 µs: the runtime plant block holds 48 states, so the
/// simulation and the feedback design (which samples the same loop) refuse it at once, naming
/// the samples and what the loop holds, instead of building 2500-state models first.
#[test]
fn a_delay_longer_than_the_loop_holds_is_refused_by_the_simulation_and_the_feedback() {
    let ts = 400e-6;
    let plant = from_spec("stage-case8").unwrap().with_delay(1.0).unwrap();
    let n = plant.order();
    let e = check_loop_states(&plant, ts).unwrap_err();
    assert!(
        matches!(e, LtiError::DelayTooLong { limit, .. } if limit == RUNTIME_ORDER - n),
        "{e}"
    );
    assert!(e.to_string().contains("2500 samples"), "{e}");
    let e = design_pid(&plant, ts, DEFAULT_PHASE_MARGIN_DEG).unwrap_err();
    assert!(
        matches!(
            e,
            crate::control::ControlError::Lti(LtiError::DelayTooLong { .. })
        ),
        "{e}"
    );
    // the design advances the table by the whole samples; the run refuses the loop
    let r = default_step();
    let p = Problem::new(&plant, &r, ts, None).unwrap();
    let ff = design(Method::Pptc, &p).unwrap();
    for substeps in [0, 4] {
        let opts = SimOptions {
            substeps,
            ..Default::default()
        };
        assert!(matches!(
            simulate(&p, &ff, &opts),
            Err(FfError::Lti(LtiError::DelayTooLong { .. }))
        ));
        assert!(matches!(
            simulate_metrics(&p, &ff, &opts),
            Err(FfError::Lti(LtiError::DelayTooLong { .. }))
        ));
    }
    // a true plant behind the delay, on a delay-free design, alike
    let free = from_spec("stage-case8").unwrap();
    let q = Problem::new(&free, &r, ts, None).unwrap();
    let ff = design(Method::Pptc, &q).unwrap();
    let opts = SimOptions {
        true_plant: Some(&plant),
        ..Default::default()
    };
    assert!(simulate_metrics(&q, &ff, &opts).is_err());
    // the longest delay the loop holds runs
    let held = free
        .clone()
        .with_delay((RUNTIME_ORDER - n) as f64 * ts)
        .unwrap();
    assert!(check_loop_states(&held, ts).is_ok());
    let over = free
        .with_delay((RUNTIME_ORDER - n) as f64 * ts + 0.5 * ts)
        .unwrap();
    assert!(check_loop_states(&over, ts).is_err());
}

/// A scan (up 1 mm, a dwell, back to rest) has no undershoot under PPTC: the return to rest is
/// not an excursion against the move, even where the reference's final value rounds to a tiny
/// negative number (it did: the whole stroke, 1.0000 mm, was reported as undershoot).
#[test]
fn a_scans_return_to_rest_is_not_undershoot() {
    let plant = from_spec("stage-case8").unwrap();
    let h = 1e-3;
    let up = crate::traj::PiecewisePolynomial::step(h, 0.04, 15, 0.0).unwrap();
    let s = up.pieces()[0].clone();
    let down = &(&crate::poly::Poly::constant(h) - &s) - &crate::poly::Poly::constant(5e-13);
    let scan = crate::traj::PiecewisePolynomial::new(
        vec![0.0, 0.04, 0.06, 0.1],
        vec![s, crate::poly::Poly::constant(h), down],
    )
    .unwrap();
    assert!(
        scan.final_value() < 0.0 && scan.extreme() >= h * (1.0 - 1e-12),
        "final {:e}, extreme {:e}",
        scan.final_value(),
        scan.extreme()
    );
    let fb = design_pid(&plant, 400e-6, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let opts = SimOptions {
        feedback: Some(&fb),
        ..Default::default()
    };
    let undershoot = |r: &crate::traj::PiecewisePolynomial| {
        let p = Problem::new(&plant, r, 400e-6, None).unwrap();
        let ff = design(Method::Pptc, &p).unwrap();
        simulate_metrics(&p, &ff, &opts).unwrap().undershoot
    };
    let (u_scan, u_step) = (undershoot(&scan), undershoot(&up));
    assert!(
        u_scan < 0.1 * h,
        "scan undershoot {u_scan:e} of a {h:e} stroke"
    );
    // on the way up the scan is the step: what it dips before the motion, it dips
    assert!(
        u_scan >= u_step * (1.0 - 1e-6),
        "scan {u_scan:e}, step {u_step:e}"
    );
}
