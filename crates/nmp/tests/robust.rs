//! The robustness study (`nmp::robust`): a zero perturbation reproduces `compare`, a
//! sample equals `simulate` on its perturbed plant, the figures do not depend on the thread
//! count, PPTC beats ZPETC under 3 % frequency mismatch, and a sensor sets PPTC's floor.

use nmp::control::design_pid;
use nmp::ff::{Method, Problem};
use nmp::plants::from_spec;
use nmp::plants::perturb::{Deviation, Distribution, Perturbation};
use nmp::robust::{RobustSettings, SweepGrid, SweepParameter, robust, sensitivity};
use nmp::sim::{SimOptions, metrics, simulate};
use nmp::traj::default_step;

const EIGHT: [Method; 8] = nmp::robust::DEFAULT_METHODS;

fn settings(spec: &str, samples: usize, seed: u64) -> RobustSettings {
    RobustSettings {
        perturbation: Perturbation::parse(spec).unwrap(),
        distribution: Distribution::Uniform,
        samples,
        seed,
        quantization: 0.0,
        noise_rms: 0.0,
        max_seconds: f64::INFINITY,
    }
}

#[test]
fn a_zero_perturbation_reproduces_compare_bit_for_bit() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 4e-4, None).unwrap();
    let fb = design_pid(&plant, p.ts(), 37.0).unwrap();
    let cmp = nmp::sim::compare::compare(&p, &EIGHT, &fb, None).unwrap();
    let s = settings("gain=0%,wn=0,zeta=0%,delay=0:0", 3, 1);
    let out = robust(&p, &EIGHT, &fb, None, &s, &|| {}).unwrap();
    assert_eq!(out.methods.len(), 8);
    assert!(out.unstable_samples.is_empty());
    for (row, m) in cmp.rows.iter().zip(&out.methods) {
        assert_eq!(row.ff.method(), m.method);
        let e = row.metrics.max_error_samples;
        for &x in &m.errors {
            assert_eq!(x.to_bits(), e.to_bits(), "{}", m.method.name());
        }
        for v in [m.median, m.p90, m.p99, m.max, m.nominal] {
            assert_eq!(v.to_bits(), e.to_bits(), "{}", m.method.name());
        }
        assert_eq!(
            m.median_at_frames.to_bits(),
            row.metrics.max_error_frames.to_bits()
        );
        assert_eq!(m.unstable_fraction, 0.0);
    }
}

#[test]
fn a_sample_equals_simulate_on_its_perturbed_plant() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 4e-4, None).unwrap();
    let fb = design_pid(&plant, p.ts(), 37.0).unwrap();
    let mut s = settings("gain=5%,wn=3%,zeta=30%,delay=0:200e-6", 4, 9);
    s.noise_rms = 2e-9;
    s.quantization = 1e-9;
    let methods = [Method::Zpetc, Method::Pptc];
    let out = robust(&p, &methods, &fb, None, &s, &|| {}).unwrap();
    let i = 2usize;
    let dev = Deviation::draw(&plant, &s.perturbation, s.distribution, s.seed, i as u64);
    assert!(dev.gain != 0.0 && dev.delay > 0.0 && dev.delay < 200e-6);
    let truth = dev.apply(&plant).unwrap();
    assert!(nmp::control::stabilizes(&truth, p.ts(), &fb).unwrap());
    for m in &out.methods {
        let ff = nmp::ff::design(m.method, &p).unwrap();
        let opts = SimOptions {
            feedback: Some(&fb),
            true_plant: Some(&truth),
            sensor: Some(nmp::sim::Sensor {
                quantization: 1e-9,
                noise_rms: 2e-9,
                seed: 9,
                stream: i as u64,
            }),
            ..Default::default()
        };
        let tr = simulate(&p, &ff, &opts).unwrap();
        // the largest error from the trace by hand: the measured output is whole encoder steps
        let by_hand =
            tr.y.iter()
                .zip(&tr.r)
                .map(|(y, r)| (r - y).abs())
                .fold(0.0, f64::max);
        assert!(
            tr.y.iter()
                .all(|y| ((y / 1e-9) - (y / 1e-9).round()).abs() < 1e-6)
        );
        assert_eq!(
            m.errors[i].to_bits(),
            by_hand.to_bits(),
            "{}",
            m.method.name()
        );
        assert_eq!(
            metrics(&p, &tr).max_error_samples.to_bits(),
            by_hand.to_bits()
        );
        // the perturbed plant moves the error away from the nominal one
        assert!((m.errors[i] - m.nominal).abs() > 1e-3 * m.nominal);
    }
}

#[test]
fn three_percent_frequency_mismatch_pptc_beats_zpetc_on_any_thread_count() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 4e-4, None).unwrap();
    let fb = design_pid(&plant, p.ts(), 37.0).unwrap();
    let s = settings("wn=3%", 40, 1);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| robust(&p, &EIGHT, &fb, None, &s, &|| {}).unwrap())
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.methods.len(), 8);
    for (a, b) in one.methods.iter().zip(&two.methods) {
        for (x, y) in a.errors.iter().zip(&b.errors) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        for (x, y) in [
            (a.median, b.median),
            (a.p90, b.p90),
            (a.p99, b.p99),
            (a.max, b.max),
            (a.rms_feedback, b.rms_feedback),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        assert!(a.median <= a.p90 && a.p90 <= a.p99 && a.p99 <= a.max);
        // the samples differ: the mismatch spreads the error
        assert!(a.max > a.errors.iter().copied().fold(f64::INFINITY, f64::min));
    }
    let pptc = one.method(Method::Pptc).unwrap();
    let zpetc = one.method(Method::Zpetc).unwrap();
    assert!(
        pptc.median < zpetc.median,
        "PPTC {} vs ZPETC {}",
        pptc.median,
        zpetc.median
    );
    // PPTC's error under mismatch is far above its nominal 4.9 nm
    assert!(pptc.median > 10.0 * pptc.nominal);
    // another seed, other plants
    let other = robust(
        &p,
        &[Method::Pptc],
        &fb,
        None,
        &settings("wn=3%", 40, 2),
        &|| {},
    )
    .unwrap();
    assert_ne!(other.methods[0].median.to_bits(), pptc.median.to_bits());
}

#[test]
fn the_sensor_sets_pptcs_floor() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 4e-4, None).unwrap();
    let fb = design_pid(&plant, p.ts(), 37.0).unwrap();
    let methods = [Method::Pptc];
    let exact = robust(&p, &methods, &fb, None, &settings("wn=0", 8, 1), &|| {}).unwrap();
    // on the model PPTC is exact at the frames
    assert!(exact.methods[0].median_at_frames < 1e-12);
    // quantization alone: at most half a step at the frames, and not zero
    let mut q = settings("wn=0", 8, 1);
    q.quantization = 1e-9;
    let quant = robust(&p, &methods, &fb, None, &q, &|| {}).unwrap();
    let f = quant.methods[0].median_at_frames;
    assert!(f > 1e-11 && f <= 0.5e-9 + 1e-15, "{f}");
    // and 2 nm RMS noise: the frames' largest error is a few sigma of the noise, and it varies
    // from sample to sample (the noise streams differ); the error at the samples rises above
    // the 4.9 nm of the exact sensor
    let mut n = q;
    n.noise_rms = 2e-9;
    let noisy = robust(&p, &methods, &fb, None, &n, &|| {}).unwrap();
    let m = &noisy.methods[0];
    assert!(
        m.median_at_frames > 4e-9 && m.median_at_frames < 10e-9,
        "{}",
        m.median_at_frames
    );
    assert!(m.median > exact.methods[0].median);
    assert!(m.max > m.errors.iter().copied().fold(f64::INFINITY, f64::min));
}

#[test]
fn an_unstable_loop_is_counted_not_dropped_and_a_sweep_is_deterministic() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 4e-4, None).unwrap();
    let fb = design_pid(&plant, p.ts(), 37.0).unwrap();
    // the PID has 6 dB of gain margin: twice the gain or more destabilizes every loop
    let values = [-0.5, 0.0, 1.5];
    let s = settings("", 1, 1);
    let sw = sensitivity(
        &p,
        &[Method::Zpetc, Method::Pptc],
        &fb,
        None,
        &SweepGrid {
            parameter: SweepParameter::Gain,
            values: values.to_vec(),
        },
        &s,
        &|| {},
    )
    .unwrap();
    assert_eq!(sw.stable, vec![true, true, false]);
    assert!(sw.curves[1].max_error[2].is_nan());
    let again = sensitivity(
        &p,
        &[Method::Zpetc, Method::Pptc],
        &fb,
        None,
        &SweepGrid {
            parameter: SweepParameter::Gain,
            values: values.to_vec(),
        },
        &s,
        &|| {},
    )
    .unwrap();
    // NaN marks the unstable point: compared by their bits
    let bits = |s: &nmp::robust::Sensitivity| {
        s.curves
            .iter()
            .flat_map(|c| {
                c.max_error
                    .iter()
                    .chain(&c.rms_feedback)
                    .map(|v| v.to_bits())
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&sw), bits(&again));
    assert_eq!(sw.stable, again.stable);
    // the nominal point of the sweep is the nominal error
    let cmp = nmp::sim::compare::compare(&p, &[Method::Pptc], &fb, None).unwrap();
    assert_eq!(
        sw.curves[1].max_error[1].to_bits(),
        cmp.rows[0].metrics.max_error_samples.to_bits()
    );
    // gain and damping bands wide enough to leave the margins: some loops unstable, reported
    // in the fraction
    let wide = robust(
        &p,
        &[Method::Pptc],
        &fb,
        None,
        &settings("gain=90%,zeta=90%", 60, 3),
        &|| {},
    )
    .unwrap();
    let m = &wide.methods[0];
    assert!(m.unstable_fraction > 0.0 && m.unstable_fraction < 1.0);
    assert_eq!(
        m.unstable_fraction,
        wide.unstable_samples.len() as f64 / 60.0
    );
    assert_eq!(
        m.errors.iter().filter(|e| e.is_nan()).count(),
        wide.unstable_samples.len()
    );
}

#[test]
fn bad_specs_are_refused_with_the_token_named() {
    let e = Perturbation::parse("gain=5%,wn=3x")
        .unwrap_err()
        .to_string();
    assert!(e.contains("'wn=3x'"), "{e}");
    let e = Perturbation::parse("mass=5%").unwrap_err().to_string();
    assert!(e.contains("'mass=5%'") && e.contains("unknown key"), "{e}");
    let e = Perturbation::parse("delay=2e-4:1e-4")
        .unwrap_err()
        .to_string();
    assert!(e.contains("'delay=2e-4:1e-4'"), "{e}");
    let p = Perturbation::parse("gain=5%,wn=0.03,zeta=30%,delay=0:200e-6").unwrap();
    assert_eq!((p.gain, p.wn, p.zeta), (0.05, 0.03, 0.3));
    assert_eq!((p.delay_min, p.delay_max), (0.0, 200e-6));
    assert!(p.check(Distribution::Uniform).is_ok());
    assert!(p.check(Distribution::Normal).is_ok());
    assert!(
        Perturbation::parse("wn=50%")
            .unwrap()
            .check(Distribution::Normal)
            .is_err()
    );
    assert!(SweepParameter::parse("pole2.wn").is_ok());
    assert!(SweepParameter::parse("pole0.wn").is_err());
    let plant = from_spec("stage-case8").unwrap();
    // stage-case8: poles -1e4, two pairs; zeros 140 and 250
    assert!(
        SweepParameter::parse("pole3.wn")
            .unwrap()
            .deviation(&plant, 0.1)
            .is_ok()
    );
    assert!(
        SweepParameter::parse("pole4.wn")
            .unwrap()
            .deviation(&plant, 0.1)
            .is_err()
    );
    assert!(
        SweepParameter::parse("zero2.wn")
            .unwrap()
            .deviation(&plant, 0.1)
            .is_ok()
    );
}

#[test]
fn a_resonance_shift_moves_the_pair_and_keeps_the_rest() {
    let plant = from_spec("stage-case8").unwrap();
    // groups by natural frequency: the 45.8 rad/s pair, the 104.9 rad/s resonance, -1e4
    let d = SweepParameter::PoleWn(2).deviation(&plant, 0.1).unwrap();
    let moved = d.apply(&plant).unwrap();
    let wn = |p: &nmp::Plant| {
        let mut v: Vec<f64> = p.zpk().poles().iter().map(|z| z.norm()).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let (a, b) = (wn(&plant), wn(&moved));
    assert!((b[2] / a[2] - 1.1).abs() < 1e-12 && (b[3] / a[3] - 1.1).abs() < 1e-12);
    assert_eq!((a[0], a[1], a[4]), (b[0], b[1], b[4]));
    assert!((11000f64.sqrt() - a[2]).abs() < 1e-9);
    // damping 30 % up on every pair: natural frequencies kept, conjugates exact
    let z = SweepParameter::Zeta
        .deviation(&plant, 0.3)
        .unwrap()
        .apply(&plant)
        .unwrap();
    for (p0, p1) in plant.zpk().poles().iter().zip(z.zpk().poles()) {
        assert!((p0.norm() - p1.norm()).abs() < 1e-9 * p0.norm());
    }
}

#[test]
fn the_feedback_rms_is_the_traces() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, 4e-4, None).unwrap();
    let fb = design_pid(&plant, p.ts(), 37.0).unwrap();
    let s = settings("gain=5%,wn=3%", 1, 5);
    let out = robust(&p, &[Method::Zpetc], &fb, None, &s, &|| {}).unwrap();
    let truth = Deviation::draw(&plant, &s.perturbation, s.distribution, 5, 0)
        .apply(&plant)
        .unwrap();
    let ff = nmp::ff::design(Method::Zpetc, &p).unwrap();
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
    let rms = (tr.u_fb.iter().map(|u| u * u).sum::<f64>() / tr.u_fb.len() as f64).sqrt();
    let got = out.methods[0].rms_feedback;
    assert!(
        rms > 0.0 && ((got - rms) / rms).abs() < 1e-12,
        "{got} vs {rms}"
    );
}
