//! Plants behind an input delay: the exact ZOH simulation of the modified z-transform against
//! an independent fine-grid simulation, the discrete zeros with the delay, and the feedforward
//! designs on a whole-sample delay, which must give the delay-free design's output at the same
//! samples.

use nmp::ff::{Method, Problem, design};
use nmp::lti::{Ss, ZohSimulator, c2d_zoh_zpk_delayed};
use nmp::plants::from_spec;
use nmp::sim::{SimOptions, metrics, simulate};
use nmp::traj::default_step;

/// The delayed plant simulated on a grid of `T/M` where the delay is a whole number of fine
/// steps: the held input shifted by the delay, exact ZOH at the fine period.
fn fine_reference(
    ss: &Ss<nmp::Continuous>,
    ts: f64,
    delay_steps: usize,
    m: usize,
    u: &[f64],
) -> Vec<f64> {
    let sim = ZohSimulator::new(ss, ts / m as f64, 1).unwrap();
    let fine: Vec<f64> = (0..u.len() * m)
        .map(|j| {
            if j < delay_steps {
                0.0
            } else {
                u[(j - delay_steps) / m]
            }
        })
        .collect();
    let y = sim.simulate(&fine, None).unwrap().samples;
    (0..u.len()).map(|k| y[k * m]).collect()
}

#[test]
fn the_delayed_zoh_matches_a_fine_grid_simulation_with_the_input_shifted() {
    let plant = from_spec("stage-case8").unwrap();
    let ss = plant.realization().unwrap();
    let ts = 4e-4;
    let m = 40;
    let u: Vec<f64> = (0..400)
        .map(|k| ((k as f64) * 0.07).sin() + if k > 50 { 1.0 } else { 0.0 })
        .collect();
    for steps in [3usize, 13, 40, 57, 95] {
        let delay = ts * steps as f64 / m as f64;
        let sim = ZohSimulator::with_delay(&ss, ts, 8, delay).unwrap();
        let got = sim.simulate(&u, None).unwrap();
        let want = fine_reference(&ss, ts, steps, m, &u);
        let scale = want.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for (k, (g, w)) in got.samples.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-9 * scale,
                "delay {steps}/{m} T, sample {k}: {g:e} against {w:e}"
            );
        }
        // the intersample grid of 8 points per sample against the fine grid (every 5th fine step)
        let fine = ZohSimulator::new(&ss, ts / m as f64, 1).unwrap();
        let held: Vec<f64> = (0..u.len() * m)
            .map(|j| if j < steps { 0.0 } else { u[(j - steps) / m] })
            .collect();
        let yf = fine.simulate(&held, None).unwrap().samples;
        for k in 0..u.len() {
            for j in 0..8 {
                let g = got.intersample[k * 8 + j];
                let w = yf[k * m + j * 5];
                assert!(
                    (g - w).abs() <= 1e-9 * scale,
                    "delay {steps}/{m} T, sample {k}.{j}"
                );
            }
        }
    }
}

#[test]
fn whole_sample_delays_discretize_to_poles_at_the_origin_and_fractions_add_a_zero() {
    let plant = from_spec("stage-case8").unwrap();
    let ts = 4e-4;
    let plain = nmp::lti::c2d_zoh_zpk(plant.zpk(), ts).unwrap();
    let whole = c2d_zoh_zpk_delayed(plant.zpk(), ts, 3.0 * ts).unwrap();
    assert_eq!(whole.zeros(), plain.zeros());
    assert_eq!(whole.poles().len(), plain.poles().len() + 3);
    let frac = c2d_zoh_zpk_delayed(plant.zpk(), ts, 1.5 * ts).unwrap();
    assert_eq!(frac.zeros().len(), plain.zeros().len() + 1);
    assert_eq!(frac.poles().len(), plain.poles().len() + 2);
    // its response is the exact delayed model's (the fine-grid one, independent)
    let ss = plant.realization().unwrap();
    let sim = ZohSimulator::with_delay(&ss, ts, 1, 1.5 * ts).unwrap();
    let (phi, gamma, c, d) = sim.matrices();
    let dss = Ss::new(
        phi.clone(),
        gamma.clone(),
        c.clone(),
        d,
        nmp::Discrete::new(ts).unwrap(),
    )
    .unwrap();
    for w in [10.0, 300.0, 3000.0] {
        let a = frac.freq_response(w);
        let b = dss.freq_response(w);
        assert!((a / b - 1.0).norm() < 1e-8, "{w}: {a} against {b}");
    }
}

#[test]
fn every_method_on_a_whole_sample_delay_gives_the_delay_free_output_at_the_same_samples() {
    let free = from_spec("stage-case8").unwrap();
    let ts = 4e-4;
    let delayed = free.clone().with_delay(3.0 * ts).unwrap();
    let r = default_step();
    let pf = Problem::new(&free, &r, ts, None).unwrap();
    let pd = Problem::new(&delayed, &r, ts, None).unwrap();
    for m in [
        Method::Pptc,
        Method::Zpetc,
        Method::Npzi,
        Method::Cpmi,
        Method::Fpptc,
        Method::Mintime,
        Method::Optmrff,
    ] {
        let ff_free = design(m, &pf.for_method(m, None)).unwrap();
        let ff_del = design(m, &pd.for_method(m, None)).unwrap();
        assert_eq!(ff_del.k0(), ff_free.k0() - 3, "{m:?}");
        let tf = simulate(&pf, &ff_free, &SimOptions::default()).unwrap();
        let td = simulate(&pd, &ff_del, &SimOptions::default()).unwrap();
        let at = |t: &nmp::sim::Trace, k: i64| t.y[(k - t.k0) as usize];
        let h = r.final_value();
        for k in tf.k0.max(td.k0)..tf.k0 + tf.y.len() as i64 {
            let (a, b) = (at(&tf, k), at(&td, k));
            assert!(
                (a - b).abs() <= 1e-12 * h,
                "{m:?} at sample {k}: {a:e} against {b:e}"
            );
        }
        if m == Method::Pptc {
            assert!(metrics(&pd, &td).max_error_frames <= 1e-10 * h);
        }
    }
    // in the loop, the automatic PID is designed on the delayed plant and keeps PPTC exact
    let fb = nmp::control::design_pid(&delayed, ts, 37.0).unwrap();
    let ff = design(Method::Pptc, &pd).unwrap();
    let tr = simulate(&pd, &ff, &SimOptions::with_feedback(&fb)).unwrap();
    assert!(metrics(&pd, &tr).max_error_frames <= 1e-10 * r.final_value());
}

#[test]
fn delays_are_validated_and_fractional_ones_refused_by_the_designs_with_the_reason() {
    let free = from_spec("stage-case8").unwrap();
    assert!(free.clone().with_delay(-1e-3).is_err());
    assert!(free.clone().with_delay(f64::NAN).is_err());
    let p = nmp::plants::from_toml_str(
        "num = [1.0]\nden = [1.0, 2.0, 1.0]\ndelay = 1e-3\n",
        "x.toml",
    )
    .unwrap();
    assert_eq!(p.delay(), 1e-3);
    let e = nmp::plants::from_toml_str("num = [1.0]\nden = [1.0, 1.0]\ndelay = -2\n", "x.toml")
        .unwrap_err();
    assert!(e.to_string().contains("delay"), "{e}");
    let r = default_step();
    let frac = free.with_delay(1.5 * 4e-4).unwrap();
    let p = Problem::new(&frac, &r, 4e-4, None).unwrap();
    for m in [Method::Mintime, Method::Optmrff, Method::PptcModal] {
        let e = design(m, &p.for_method(m, None)).unwrap_err();
        assert!(e.is_not_applicable(), "{m:?}: {e}");
        assert!(e.to_string().contains("1.5000 samples"), "{e}");
    }
}

#[test]
fn the_single_rate_methods_and_cpmi_take_a_fractional_delay() {
    let free = from_spec("stage-case8").unwrap();
    let ts = 4e-4;
    let m = 40;
    let steps = 57; // 1.425 samples
    let delayed = free
        .clone()
        .with_delay(ts * steps as f64 / m as f64)
        .unwrap();
    let r = default_step();
    let pf = Problem::new(&free, &r, ts, None).unwrap();
    let pd = Problem::new(&delayed, &r, ts, None).unwrap();
    let ss = free.realization().unwrap();
    for method in [Method::Zpetc, Method::Npzi, Method::Zmetc, Method::Cpmi] {
        let ff = design(method, &pd).unwrap();
        // the design's nominal output is the delayed plant's (fine-grid simulation, independent)
        let y = fine_reference(&ss, ts, steps, m, ff.u());
        let h = r.final_value();
        for (k, (a, b)) in y.iter().zip(ff.y_nominal()).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * h,
                "{method:?} sample {k}: {a:e} against {b:e}"
            );
        }
        // it reaches the final value, and its error is of the delay-free design's size
        let td = simulate(&pd, &ff, &SimOptions::default()).unwrap();
        let tf = simulate(&pf, &design(method, &pf).unwrap(), &SimOptions::default()).unwrap();
        assert!((td.y.last().unwrap() - h).abs() <= 1e-9 * h, "{method:?}");
        let (ed, ef) = (
            metrics(&pd, &td).max_error_samples,
            metrics(&pf, &tf).max_error_samples,
        );
        assert!(
            ed < 3.0 * ef && ed > ef / 3.0,
            "{method:?}: {ed:e} delayed against {ef:e}"
        );
    }
}

/// PPTC, truncated PPTC and FPPTC behind a delay of whole samples and a fraction (the lift of
/// the delayed frames, [`nmp::ff::LiftedPlant::with_delay`]): the design's nominal output is the
/// delayed plant's (an independent fine-grid simulation with the input shifted), PPTC is exact
/// at the frames in the loop with the automatic PID, and the inputs stay the size of the
/// delay-free design's (no growing mode of the carried inputs: at 0.9 of a sample the n-sample
/// lift's would grow by 2.6 per frame, and longer modal frames are taken).
#[test]
fn the_frame_methods_take_a_fractional_delay_exactly() {
    let ts = 4e-4;
    let m = 40;
    let r = default_step();
    let h = r.final_value();
    // two integrators, a lightly damped resonance and an unstable zero: the measured rig's kind
    let rig = nmp::plants::from_toml_str(
        "zeros = [14.0]\npoles = [0.0, 0.0, [-9.1, 479.0], [-9.1, -479.0], 0.0]\ngain = -2.3e7\n",
        "rig.toml",
    )
    .unwrap();
    let plants = [
        ("stage-case8", from_spec("stage-case8").unwrap()),
        ("gantry", from_spec("gantry").unwrap()),
        ("rig", rig),
    ];
    for (name, free) in &plants {
        let pf = Problem::new(free, &r, ts, None).unwrap();
        let u_free = design(Method::Pptc, &pf)
            .unwrap()
            .u()
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let ss = free.realization().unwrap();
        for steps in [5, 20, 36, 52] {
            // 0.125, 0.5, 0.9 and 1.3 samples
            let delayed = free
                .clone()
                .with_delay(ts * steps as f64 / m as f64)
                .unwrap();
            let pd = Problem::new(&delayed, &r, ts, None).unwrap();
            for method in [Method::Pptc, Method::PptcTruncated, Method::Fpptc] {
                let pm = pd.for_method(method, None);
                let ff = design(method, &pm)
                    .unwrap_or_else(|e| panic!("{name} {steps} {method:?}: {e}"));
                let y = fine_reference(&ss, ts, steps, m, ff.u());
                let scale = ff.y_nominal().iter().fold(h, |a, v| a.max(v.abs()));
                for (k, (a, b)) in y.iter().zip(ff.y_nominal()).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-9 * scale,
                        "{name} {steps}/{m} {method:?} sample {k}: {a:e} against {b:e}"
                    );
                }
                if method != Method::Pptc {
                    continue;
                }
                let peak = ff.u().iter().fold(0.0f64, |a, v| a.max(v.abs()));
                assert!(
                    peak <= 1.5 * u_free && peak >= u_free / 1.5,
                    "{name} {steps}/{m}: max |u| {peak:e} against {u_free:e} without the delay"
                );
                // in the loop with the automatic PID (open loop on the rig, whose three
                // integrators make the PID search slow in a test build)
                let fb =
                    (*name != "rig").then(|| nmp::control::design_pid(&delayed, ts, 37.0).unwrap());
                let opts = fb
                    .as_ref()
                    .map_or_else(SimOptions::default, SimOptions::with_feedback);
                let tr = simulate(&pm, &ff, &opts).unwrap();
                let e = metrics(&pm, &tr).max_error_frames;
                assert!(e <= 1e-10 * h, "{name} {steps}/{m}: frame error {e:e}");
                if steps == 36 {
                    assert!(
                        ff.notes().iter().any(|n| n.contains("grow without bound")),
                        "{name}: {:?}",
                        ff.notes()
                    );
                }
            }
        }
    }
    // plain PTC on a plant without unstable zeros, behind 0.3 samples
    let free = from_spec("stage-case1").unwrap();
    let delayed = free.clone().with_delay(0.3 * ts).unwrap();
    let pd = Problem::new(&delayed, &r, ts, None).unwrap();
    let ff = design(Method::Ptc, &pd).unwrap();
    let tr = simulate(&pd, &ff, &SimOptions::default()).unwrap();
    assert!(metrics(&pd, &tr).max_error_frames <= 1e-10 * h);
}
