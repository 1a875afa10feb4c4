//! From a measurement to a model: the FRF of periodic data and the parametric fit, checked on
//! synthetic data from known models (the FRF against the sampled model's exact response, the
//! fit's poles and zeros against the truth, an unstable zero included) and on the measured
//! record of `../shared/data/fditools-multisine/`.

use nmp::ident::{
    DelayChoice, FitData, FitOptions, FrfOptions, Integrators, Order, Record, fit, frf,
};
use nmp::lti::{Continuous, Discrete, Zpk, c2d_zoh_zpk};
use num_complex::Complex64;
use std::f64::consts::TAU;

/// A deterministic uniform generator in [-1, 1) (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    /// Approximately standard normal (sum of 12 uniforms).
    fn normal(&mut self) -> f64 {
        (0..12).map(|_| 0.5 * (self.next() + 1.0)).sum::<f64>() - 6.0
    }
}

fn c(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

/// A random-phase multisine on `lines` of a `period`-sample period, `periods` periods.
fn multisine(period: usize, periods: usize, lines: &[usize], rng: &mut Rng) -> Vec<f64> {
    let phases: Vec<f64> = lines
        .iter()
        .map(|_| std::f64::consts::PI * rng.next())
        .collect();
    (0..period * periods)
        .map(|k| {
            lines
                .iter()
                .zip(&phases)
                .map(|(&l, ph)| (TAU * (l * (k % period)) as f64 / period as f64 + ph).cos())
                .sum()
        })
        .collect()
}

/// The ZOH-sampled response of `zpk` to `u` from rest (exact discretization).
fn sampled_response(zpk: &Zpk<Continuous>, ts: f64, u: &[f64]) -> Vec<f64> {
    let ss = nmp::lti::Ss::from_tf(&zpk.to_tf().unwrap()).unwrap();
    let sim = nmp::lti::ZohSimulator::new(&ss, ts, 1).unwrap();
    sim.simulate(u, None).unwrap().samples
}

#[test]
fn the_frf_of_noise_free_periodic_data_is_the_sampled_models_response() {
    let ts = 1e-3;
    let plant = Zpk::new(
        vec![c(150.0, 0.0)],
        vec![c(-20.0, 300.0), c(-20.0, -300.0), c(-80.0, 0.0)],
        -4e5,
    )
    .unwrap();
    let dz: Zpk<Discrete> = c2d_zoh_zpk(&plant, ts).unwrap();
    let (period, periods) = (500, 8);
    let lines: Vec<usize> = (2..=120).step_by(3).collect();
    let mut rng = Rng(7);
    let u = multisine(period, periods, &lines, &mut rng);
    let y = sampled_response(&plant, ts, &u);
    // a little noise so that the spread over periods is defined
    let y: Vec<f64> = y.iter().map(|v| v + 1e-9 * rng.next()).collect();
    let f = frf(
        &u,
        &y,
        1.0 / ts,
        &FrfOptions {
            skip: Some(2),
            ..FrfOptions::default()
        },
    )
    .unwrap();
    assert_eq!(f.period_samples, period, "the period is detected");
    let found: Vec<usize> = f.lines.iter().map(|l| l.line).collect();
    assert_eq!(found, lines, "the excited lines are found");
    for l in &f.lines {
        let want = dz.freq_response(TAU * l.hz);
        let err = (l.response() / want - 1.0).norm();
        assert!(err < 1e-6, "{} Hz: {err:e}", l.hz);
        assert!(l.std_relative < 1e-4);
    }
}

#[test]
fn bad_records_are_refused_with_the_reason() {
    let u: Vec<f64> = (0..1000).map(|k| ((k % 100) as f64 * 0.3).sin()).collect();
    let opts = FrfOptions {
        period: Some(300),
        ..FrfOptions::default()
    };
    let e = frf(&u, &u, 1000.0, &opts).unwrap_err().to_string();
    assert!(e.contains("does not divide"), "{e}");
    let mut bad = u.clone();
    bad[17] = f64::NAN;
    assert!(
        frf(&bad, &u, 1000.0, &FrfOptions::default())
            .unwrap_err()
            .to_string()
            .contains("not finite")
    );
    let zeros = vec![0.0; 1000];
    let e = frf(
        &zeros,
        &u,
        1000.0,
        &FrfOptions {
            period: Some(100),
            ..FrfOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no excited line"), "{e}");
    let rec = Record::from_csv_str("t,a\n0,1\n0.1,2\n", "x.csv").unwrap();
    let e = rec.column("b").unwrap_err().to_string();
    assert!(e.contains("no column 'b'") && e.contains("t, a"), "{e}");
    let e = Record::from_csv_str("t,a\n0,1\n0.1,nan\n", "x.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3") && e.contains("not finite"), "{e}");
    let e = Record::from_csv_str("t,a\n0,1\n0.1,x\n", "x.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a number"), "{e}");
}

/// The roots of `v` matched to `truth` (nearest first), each within `tol` relative.
fn assert_roots_near(what: &str, got: &[Complex64], truth: &[Complex64], tol: f64) {
    assert_eq!(got.len(), truth.len(), "{what}: {got:?} against {truth:?}");
    let mut left: Vec<Complex64> = got.to_vec();
    for t in truth {
        let (i, d) = left
            .iter()
            .enumerate()
            .map(|(i, g)| (i, (g - t).norm() / t.norm().max(1.0)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(
            d < tol,
            "{what}: {t} found as {} ({d:.2e} relative)",
            left[i]
        );
        left.remove(i);
    }
}

#[test]
fn a_fit_of_noisy_data_recovers_poles_and_zeros_an_unstable_zero_included() {
    // a resonance, a real pole, an unstable and a stable zero, one integrator
    let truth = Zpk::new(
        vec![c(60.0, 0.0), c(-400.0, 0.0)],
        vec![
            c(-15.0, 500.0),
            c(-15.0, -500.0),
            c(-150.0, 0.0),
            c(0.0, 0.0),
        ],
        2.5e4,
    )
    .unwrap();
    let mut rng = Rng(11);
    let noise = 0.01;
    let hz: Vec<f64> = (0..200).map(|k| 5.0 * 1.02f64.powi(k)).collect();
    let response: Vec<Complex64> = hz
        .iter()
        .map(|&f| {
            let g = truth.freq_response(TAU * f);
            g * (1.0 + c(noise * rng.normal(), noise * rng.normal()) / 2f64.sqrt())
        })
        .collect();
    let data = FitData {
        hz,
        response,
        std_relative: Some(vec![noise; 200]),
    };
    let f = fit(
        &data,
        &FitOptions {
            integrators: Integrators::Count(1),
            order: Order::Poles(3),
            zeros: Some(2),
            delay: DelayChoice::Fixed(0.0),
            ..FitOptions::default()
        },
    )
    .unwrap();
    let zpk = f.zpk().unwrap();
    // 200 lines at 1 % noise: the parameters to a few tenths of a percent
    assert_roots_near("poles", zpk.poles(), truth.poles(), 0.01);
    assert_roots_near("zeros", zpk.zeros(), truth.zeros(), 0.02);
    assert!(
        (zpk.gain() / truth.gain() - 1.0).abs() < 0.03,
        "{}",
        zpk.gain()
    );
    assert_eq!(f.unstable_zeros.len(), 1);
    assert!((f.unstable_zeros[0][0] - 60.0).abs() < 1.2);
    assert_eq!(f.relative_degree, 2);
    assert_eq!(f.resonances.len(), 1);
    assert!((f.resonances[0].hz - 500.2 / TAU).abs() < 0.5);
    // the residual is the noise: median |e| of a complex Gaussian of 1 % is about 0.83 %
    assert!(f.fit.median_relative_error < 0.012, "{:?}", f.fit);
    // the order is found on held-out lines too, with the same structure's quality
    let auto = fit(
        &data,
        &FitOptions {
            integrators: Integrators::Count(1),
            delay: DelayChoice::Fixed(0.0),
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert!(auto.fit.median_relative_error < 0.013, "{:?}", auto.fit);
    assert!(!auto.candidates.is_empty());
    assert_eq!(auto.resonances.len(), 1, "{:?}", auto.model);
}

#[test]
fn a_delay_is_fitted_with_the_model() {
    let truth = Zpk::new(vec![], vec![c(-30.0, 400.0), c(-30.0, -400.0)], 1.6e5).unwrap();
    let tau = 7e-4;
    let hz: Vec<f64> = (1..150).map(|k| 2.0 * k as f64).collect();
    let response: Vec<Complex64> = hz
        .iter()
        .map(|&f| truth.freq_response(TAU * f) * c(0.0, -TAU * f * tau).exp())
        .collect();
    let data = FitData {
        hz,
        response,
        std_relative: None,
    };
    let f = fit(
        &data,
        &FitOptions {
            integrators: Integrators::Count(0),
            order: Order::Poles(2),
            zeros: Some(0),
            delay: DelayChoice::Fitted,
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert!((f.model.delay - tau).abs() < 1e-8, "{}", f.model.delay);
    assert!(f.fit.max_relative_error < 1e-6, "{:?}", f.fit);
}

fn measured() -> Option<Record> {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        here.join("../../../shared/data/fditools-multisine/multisine_a.csv"),
        std::path::PathBuf::from("/work/shared/data/fditools-multisine/multisine_a.csv"),
    ]
    .iter()
    .find(|p| p.exists())
    .map(|p| Record::from_path(p).unwrap())
}

/// Synthetic lines of `truth` (with `delay`) at 11-250 Hz, every 1 Hz (the rig's lines), with
/// complex Gaussian noise of RMS `noise` relative to the response.
fn synthetic(truth: &Zpk<Continuous>, delay: f64, noise: f64, seed: u64) -> FitData {
    let mut rng = Rng(seed);
    let hz: Vec<f64> = (11..=250).map(f64::from).collect();
    let response = hz
        .iter()
        .map(|&f| {
            let g = truth.freq_response(TAU * f) * c(0.0, -TAU * f * delay).exp();
            g * (1.0 + c(noise * rng.normal(), noise * rng.normal()) / 2f64.sqrt())
        })
        .collect();
    FitData {
        std_relative: Some(vec![noise; hz.len()]),
        hz,
        response,
    }
}

/// Every root but the integrators in the fit's band, and no two closer than 5 %.
fn assert_plausible(f: &nmp::ident::Fit) {
    let (lo, hi) = f.band;
    for r in &f.model.roots {
        assert!(
            r.kind == "integrator" || (lo..=hi).contains(&r.hz),
            "{r:?} outside {lo}-{hi} Hz"
        );
        assert!(r.in_band);
    }
    let zpk = f.zpk().unwrap();
    let free: Vec<Complex64> = zpk
        .poles()
        .iter()
        .copied()
        .filter(|p| p.norm() > 0.0)
        .collect();
    for (i, p) in free.iter().enumerate() {
        for z in zpk.zeros() {
            assert!(
                (p - z).norm() >= 0.05 * p.norm().max(z.norm()),
                "{p} and {z}"
            );
        }
        for o in &free[i + 1..] {
            if o.im != -p.im || p.im == 0.0 {
                assert!(
                    (p - o).norm() >= 0.05 * p.norm().max(o.norm()),
                    "{p} and {o}"
                );
            }
        }
    }
}

/// The plausibility rules must not remove a real unstable zero: a double integrator, a
/// resonance at 80 Hz and a zero at +2π·30 rad/s inside the measured band, 1 % noise, fitted
/// with every setting left to `auto`.
#[test]
fn a_real_unstable_zero_inside_the_band_is_kept() {
    let truth = Zpk::new(
        vec![c(TAU * 30.0, 0.0)],
        vec![
            c(
                -0.02 * TAU * 80.0,
                TAU * 80.0 * (1.0f64 - 0.02f64.powi(2)).sqrt(),
            ),
            c(
                -0.02 * TAU * 80.0,
                -TAU * 80.0 * (1.0f64 - 0.02f64.powi(2)).sqrt(),
            ),
            c(0.0, 0.0),
            c(0.0, 0.0),
        ],
        -3e4,
    )
    .unwrap();
    let noise = 0.01;
    let data = synthetic(&truth, 0.0, noise, 5);
    let f = fit(&data, &FitOptions::default()).unwrap();
    assert_plausible(&f);
    assert_eq!(f.unstable_zeros.len(), 1, "{:?}", f.model.roots);
    let z = f.unstable_zeros[0];
    assert!(
        z[1] == 0.0 && (z[0] / (TAU * 30.0) - 1.0).abs() < 0.02,
        "{z:?}"
    );
    assert_eq!(f.integrators, 2, "{:?}", f.model.roots);
    assert!(
        (f.resonances[0].hz - 80.0).abs() < 0.1,
        "{:?}",
        f.resonances
    );
    // within the noise: the median |e| of a complex Gaussian of RMS 1 % is 0.83 %
    assert!(f.fit.median_relative_error < 0.0105, "{:?}", f.fit);
    assert!(f.holdout_median_relative_error.unwrap() < 0.011);
}

/// A rigid body with a resonance and a delay, and no low zero, is fitted without one.
#[test]
fn a_rigid_body_with_a_resonance_is_fitted_without_a_low_zero() {
    let w = TAU * 76.0;
    let zeta: f64 = 0.02;
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let truth = Zpk::new(
        vec![],
        vec![
            c(-zeta * w, wd),
            c(-zeta * w, -wd),
            c(0.0, 0.0),
            c(0.0, 0.0),
        ],
        -2e7,
    )
    .unwrap();
    let noise = 0.02;
    let data = synthetic(&truth, 1e-4, noise, 9);
    let f = fit(&data, &FitOptions::default()).unwrap();
    assert_plausible(&f);
    assert!(f.model.zeros.is_empty(), "{:?}", f.model.roots);
    assert_eq!(f.relative_degree, 4, "{:?}", f.model.roots);
    assert!((f.model.delay - 1e-4).abs() < 5e-6, "{}", f.model.delay);
    assert!(f.fit.median_relative_error < 0.021, "{:?}", f.fit);
}

/// The weights of `f` come from the structure chosen, and the rounds settled.
fn assert_weights_from_the_chosen(f: &nmp::ident::Fit) {
    let w = f
        .weights_from
        .as_ref()
        .expect("total weights name their structure");
    let chosen = f
        .candidates
        .iter()
        .find(|c| c.chosen)
        .expect("a chosen candidate");
    assert!(w.settled, "{w:?}");
    assert_eq!(
        (w.integrators, w.poles, w.zeros, w.delay),
        (chosen.integrators, chosen.poles, chosen.zeros, chosen.delay),
        "{w:?}"
    );
    assert_eq!(w.history.len(), w.rounds);
    assert!((1..=nmp::ident::MAX_WEIGHT_ROUNDS).contains(&w.rounds));
}

/// A plant with a delay (the motor side's structure: the viscous rigid body, an antiresonance
/// at 54 Hz and a resonance at 76 Hz, 300 µs of delay) and noise of 2 %, fitted with no option:
/// the delay is chosen, not a damped pole pair beyond the lines imitating its phase; the
/// weights come from the structure chosen.
#[test]
fn a_delay_is_chosen_over_a_pole_pair_beyond_the_lines() {
    let pair = |hz: f64, zeta: f64| {
        let w = TAU * hz;
        let wd = w * (1.0 - zeta * zeta).sqrt();
        [c(-zeta * w, wd), c(-zeta * w, -wd)]
    };
    let [z1, z2] = pair(54.0, 0.02);
    let [p1, p2] = pair(76.0, 0.018);
    let truth = Zpk::new(
        vec![z1, z2],
        vec![p1, p2, c(-14.0, 0.0), c(0.0, 0.0)],
        1.2e3,
    )
    .unwrap();
    let tau = 3e-4;
    let data = synthetic(&truth, tau, 0.02, 17);
    let f = fit(&data, &FitOptions::default()).unwrap();
    assert_plausible(&f);
    assert_weights_from_the_chosen(&f);
    assert!((f.model.delay - tau).abs() < 2e-5, "{}", f.model.delay);
    for r in &f.model.roots {
        assert!(r.hz <= 250.0, "{r:?} beyond the highest line");
    }
    assert_eq!(f.resonances.len(), 1, "{:?}", f.resonances);
    assert_eq!(f.antiresonances.len(), 1, "{:?}", f.antiresonances);
    // a structure within one standard error with a root beyond the lines is passed over, and
    // says why
    for c in f.candidates.iter().filter(|c| c.within_one_standard_error) {
        let why = c.tie_break.as_deref().unwrap_or("");
        if c.chosen {
            assert!(why.starts_with("chosen"), "{why}");
        } else if !c.beyond_the_lines.is_empty() {
            assert!(why.contains("beyond the highest line"), "{why}");
        }
    }
    // the pole pair beyond the lines holds out a little better on these lines, within the
    // standard error of the best's median: the tie-break passes it over for the delay
    assert!(
        f.candidates.iter().any(|c| !c.chosen
            && c.within_one_standard_error
            && c.beyond_the_lines
                .iter()
                .any(|r| r.contains("complex pole"))
            && c.tie_break
                .as_deref()
                .is_some_and(|t| t.contains("beyond the highest line"))),
        "{:?}",
        f.candidates
    );
}

#[test]
fn the_measured_rig_load_and_motor_sides() {
    let rec =
        measured().expect("the measured record ../shared/data/fditools-multisine/multisine_a.csv");
    let fs = rec.sampling_frequency().unwrap().unwrap();
    assert_eq!(fs.round(), 2500.0);
    // no option: everything decided from the data
    let opts = FitOptions::default();
    let load = frf(
        rec.column("iq").unwrap(),
        rec.column("theta_load").unwrap(),
        fs,
        &FrfOptions::default(),
    )
    .unwrap();
    assert_eq!(load.lines.len(), 240);
    assert_eq!((load.lines[0].hz, load.lines[239].hz), (11.0, 250.0));
    let f = fit(&FitData::from_frf(&load), &opts).unwrap();
    assert_plausible(&f);
    assert_weights_from_the_chosen(&f);
    // not worse held out than before the weights came from the chosen structure (6.83 %)
    assert!(
        f.holdout_median_relative_error.unwrap() <= 0.0684,
        "{:?}",
        f.holdout_median_relative_error
    );
    assert_eq!(f.relative_degree, 4, "{:?}", f.model);
    assert!(f.fit.median_relative_error <= 0.073, "{:?}", f.fit);
    assert!(!f.uncertainty.is_empty());
    let r = f
        .resonances
        .iter()
        .find(|m| (m.hz - 76.2).abs() <= 0.5)
        .expect("the resonance at 76.2 Hz");
    assert!((0.01..=0.03).contains(&r.zeta), "{r:?}");
    // relative degree 4 sampled at 400 µs: a discretization zero near -5 - 2√6 = -9.9
    // (Table 1.1), outside the unit circle, without the delay
    let dz = c2d_zoh_zpk(&f.zpk().unwrap(), 4e-4).unwrap();
    assert!(
        dz.zeros()
            .iter()
            .any(|z| z.im == 0.0 && (-10.5..=-9.0).contains(&z.re)),
        "{:?}",
        dz.zeros()
    );
    let motor = frf(
        rec.column("iq").unwrap(),
        rec.column("theta_motor").unwrap(),
        fs,
        &FrfOptions::default(),
    )
    .unwrap();
    let f = fit(&FitData::from_frf(&motor), &opts).unwrap();
    assert_plausible(&f);
    assert_weights_from_the_chosen(&f);
    assert!(f.fit.median_relative_error <= 0.038, "{:?}", f.fit);
    // 3.64 % before, with the weights of a pilot of 2 integrators and a damped pair at 953 Hz
    // chosen; the structure chosen with its own weights holds out 3.68 %
    assert!(
        f.holdout_median_relative_error.unwrap() <= 0.037,
        "{:?}",
        f.holdout_median_relative_error
    );
    // no pole beyond the highest line; a zero there only with the note that says why
    for r in f.model.roots.iter().filter(|r| r.hz > 250.0) {
        assert!(!r.kind.ends_with("pole"), "{r:?}");
        assert!(
            f.notes
                .iter()
                .any(|n| n.starts_with("kept beyond the highest line")),
            "{:?}",
            f.notes
        );
    }
    assert!(
        f.antiresonances.iter().any(|m| (m.hz - 54.0).abs() < 3.0),
        "{:?}",
        f.antiresonances
    );
    assert!(
        f.resonances.iter().any(|m| (m.hz - 76.2).abs() <= 0.5),
        "{:?}",
        f.resonances
    );
}

/// The fitted load model had a real pole at -4e-96 rad/s, on whose closed-loop matrix nalgebra's
/// unbounded balancing never returned (the PID design hung); the design must now answer.
#[test]
fn the_pid_design_answers_on_a_fitted_model_with_a_pole_at_minus_4e_96() {
    let text = "zeros = [1.3836690854615057e1]\npoles = [-3.994739136700195e-96, [-9.144652803112532e0, 4.787927446394319e2], [-9.144652803112532e0, -4.787927446394319e2], 0e0, 0e0]\ngain = -2.3352094340555146e7\n";
    let plant = nmp::plants::from_toml_str(text, "load.toml").unwrap();
    // three integrators and a zero at +14 rad/s: no PID at 37°; a verdict, not a hang
    let e = nmp::control::design_pid(&plant, 4e-4, 37.0).unwrap_err();
    assert!(e.to_string().contains("phase margin"), "{e}");
}
