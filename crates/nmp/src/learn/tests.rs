//! The learning laws on stage-case8: the Riccati update against the dense lifted one, the
//! monotone error on the model, the inverse in one trial, the error filter, the measured loop.

use super::contraction::contraction_at;
use super::filter::ErrorFilter;
use super::*;
use crate::plants::Plant;

fn model(feedback: bool) -> (Plant, LoopModel) {
    let plant = crate::plants::from_spec("stage-case8").unwrap();
    let fb = crate::control::design_pid(&plant, 400e-6, 37.0).unwrap();
    let m = LoopModel::new(&plant, 400e-6, feedback.then_some(&fb)).unwrap();
    (plant, m)
}

/// The Riccati update equals the dense lifted one on short trials, with and without the
/// feedback, for weights from near-inversion to heavy.
#[test]
fn the_riccati_update_equals_the_dense_lifted_one() {
    for fb in [true, false] {
        let (_, m) = model(fb);
        let n = 240;
        let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.07).sin() * 1e-2).collect();
        let e: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.031).cos() * 1e-6 + 1e-7 * (i as f64 * 1.7).sin())
            .collect();
        for (dw, iw) in [(1e-6, 0.0), (1e-3, 1e-4), (0.0, 1e-2), (1.0, 1.0)] {
            let law = NormOptimal {
                change_weight: dw,
                input_weight: iw,
                error_filter_hz: None,
                learning_gain: 1.0,
            };
            let fast = law.update(&m, &u, &e).unwrap();
            let dense = law.update_dense(&m, &u, &e).unwrap();
            let du: Vec<f64> = dense.iter().zip(&u).map(|(a, b)| a - b).collect();
            let scale = du.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let diff = fast
                .iter()
                .zip(&dense)
                .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
            assert!(
                diff <= 1e-9 * scale,
                "feedback {fb}, weights ({dw}, {iw}): {diff:e} of {scale:e}"
            );
        }
    }
}

/// On the model the error never grows from trial to trial, and on a reachable target it
/// falls to a fraction of a thousandth in eight trials.
#[test]
fn on_the_model_the_error_falls_monotonically() {
    let (_, m) = model(true);
    let n = 600;
    // a target the loop reaches: the response to a smooth input
    let u_true: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            (std::f64::consts::PI * t).sin().powi(4)
        })
        .collect();
    let target = m.response(&u_true);
    let law = NormOptimal {
        change_weight: 1e-6,
        input_weight: 0.0,
        error_filter_hz: None,
        learning_gain: 1.0,
    };
    let mut u = vec![0.0; n];
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let err = |u: &[f64]| -> Vec<f64> {
        let y = m.response(u);
        target.iter().zip(&y).map(|(r, y)| r - y).collect()
    };
    let mut last = norm(&err(&u));
    let first = last;
    for _ in 0..8 {
        let e = err(&u);
        u = law.update(&m, &u, &e).unwrap();
        let now = norm(&err(&u));
        assert!(now <= last * (1.0 + 1e-12), "{now:e} > {last:e}");
        last = now;
    }
    assert!(last < 1e-3 * first, "{last:e} of {first:e}");
}

#[test]
fn the_inverse_law_removes_a_reachable_error_in_one_trial() {
    let (_, model) = model(true);
    let law = default_law(LawKind::Inverse, 0.0);
    // an error the loop can produce: the response to an input that starts after the
    // unreachable first samples and ends before the trial's last ones
    let n = 300;
    let v: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            if (0.2..0.7).contains(&t) {
                (std::f64::consts::TAU * 3.0 * t).sin()
            } else {
                0.0
            }
        })
        .collect();
    let e = model.response(&v);
    let u = vec![0.0; n];
    let next = law.update(&model, &u, &e).unwrap();
    let after: Vec<f64> = e
        .iter()
        .zip(model.response(&next))
        .map(|(e, y)| e - y)
        .collect();
    let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        norm(&after) < 1e-6 * norm(&e),
        "{:e} of the error left",
        norm(&after) / norm(&e)
    );
    // norm-optimal's default leaves more of it: the two laws differ
    let no = default_law(LawKind::NormOptimal, 0.0)
        .update(&model, &u, &e)
        .unwrap();
    let left: Vec<f64> = e
        .iter()
        .zip(model.response(&no))
        .map(|(e, y)| e - y)
        .collect();
    assert!(norm(&left) > 10.0 * norm(&after));
}

#[test]
fn the_error_filter_is_zero_phase_with_half_power_at_its_cutoff() {
    let ts = 1e-3;
    let f = ErrorFilter::new(50.0, ts);
    let wc = std::f64::consts::TAU * 50.0 * ts;
    assert!((f.zero_phase_gain(wc) - 0.5).abs() < 1e-12);
    assert!((f.zero_phase_gain(1e-6) - 1.0).abs() < 1e-9);
    // a constant passes unchanged, ends included
    let c = f.zero_phase(&[2.5; 200]);
    assert!(c.iter().all(|v| (v - 2.5).abs() < 1e-12), "{c:?}");
    // a slow sine keeps its phase; one at the cutoff is halved in amplitude
    let sine = |hz: f64| -> Vec<f64> {
        (0..4000)
            .map(|k| (std::f64::consts::TAU * hz * k as f64 * ts).sin())
            .collect()
    };
    for (hz, gain) in [
        (2.0, f.zero_phase_gain(std::f64::consts::TAU * 2.0 * ts)),
        (50.0, 0.5),
    ] {
        let x = sine(hz);
        let y = f.zero_phase(&x);
        // away from the ends, y = gain · x sample by sample (no lag)
        for k in 1000..3000 {
            assert!(
                (y[k] - gain * x[k]).abs() < 1e-3,
                "{hz} Hz, sample {k}: {} against {}",
                y[k],
                gain * x[k]
            );
        }
    }
    // the contraction counts what the filter stops as left alone, not as amplified
    let (_, m) = model(true);
    let law = NormOptimal {
        error_filter_hz: Some(100.0),
        ..default_law(LawKind::NormOptimal, 0.0)
    };
    let (c, _) = contraction(&m, &m, &law);
    assert!(c <= 1.0 + CONTRACTION_SLACK, "{c}");
}

/// The measured loop of an FRF taken from the model plant's own continuous response is the
/// model's sampled loop, to the hold's aliasing: within 1 % up to a tenth of the Nyquist
/// frequency, and the law's amplification on it is the model-on-model one there.
#[test]
fn a_measured_loop_of_the_models_own_response_is_the_model_loop() {
    let plant = crate::plants::from_spec("stage-case8").unwrap();
    let ts = 400e-6;
    let fb = crate::control::design_pid(&plant, ts, 37.0).unwrap();
    let model = LoopModel::new(&plant, ts, Some(&fb)).unwrap();
    let hz: Vec<f64> = (1..=120).map(|k| k as f64 * 1.0).chain([5000.0]).collect();
    let data = crate::ident::FitData {
        response: hz
            .iter()
            .map(|f| plant.tf().freq_response(std::f64::consts::TAU * f))
            .collect(),
        hz: hz.clone(),
        std_relative: None,
    };
    let m = MeasuredLoop::new(&data, &model, Some(&fb)).unwrap();
    assert_eq!(m.above_nyquist, 1);
    assert_eq!(m.w.len(), 120);
    for (k, (g, gm)) in m.model.iter().zip(&m.measured).enumerate() {
        let rel = (g - gm).norm() / g.norm();
        assert!(rel < 1e-2, "{} Hz: {rel:e}", hz[k]);
    }
    let law = default_law(LawKind::NormOptimal, 0.0);
    let (c, _) = m.contraction(&law);
    let (c_model, _) = contraction_at(
        m.w.iter().copied(),
        &m.model,
        &m.model,
        model.gain,
        ts,
        &law,
    );
    assert!(
        c < 1.0 && (c - c_model).abs() < 0.05,
        "{c} against {c_model}"
    );
    // without lines below the Nyquist frequency the check is refused
    let high = crate::ident::FitData {
        hz: vec![2000.0],
        response: vec![num_complex::Complex64::new(1e-9, 0.0)],
        std_relative: None,
    };
    assert!(MeasuredLoop::new(&high, &model, Some(&fb)).is_err());
}

#[test]
fn bad_trials_and_weights_are_refused() {
    let (_, m) = model(true);
    let law = NormOptimal {
        change_weight: 1e-6,
        input_weight: 0.0,
        error_filter_hz: None,
        learning_gain: 1.0,
    };
    assert!(law.update(&m, &[0.0; 3], &[0.0; 2]).is_err());
    assert!(law.update(&m, &[0.0; 3], &[0.0, f64::NAN, 0.0]).is_err());
    let none = NormOptimal {
        change_weight: 0.0,
        input_weight: 0.0,
        error_filter_hz: None,
        learning_gain: 1.0,
    };
    assert!(none.update(&m, &[0.0; 3], &[0.0; 3]).is_err());
}
