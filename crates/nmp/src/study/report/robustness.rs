//! The robustness study's page (`nmp robust --report`) and the report's section on it: the
//! table of percentiles, the error distribution per method as box plots, and the sensitivity
//! curves ([`crate::robust`]).

use super::page::{BoxStats, Chapter, Curve, Plot, ReportRow, Scale, TS};
use crate::Error;
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use crate::ff::{Method, Problem};
use crate::plants::perturb::{Distribution, Perturbation};
use crate::printed::TABLE_2_2_EXPERIMENT;
use crate::robust::{
    RobustSettings, Robustness, Sensitivity, SweepGrid, SweepParameter, robust, sensitivity,
};

/// The eight methods of the report's robustness section: `nmp robust`'s default.
pub use crate::robust::DEFAULT_METHODS as ROBUST_METHODS;

/// Appends the table of percentiles of `r` and its box plot (files `{prefix}_box.svg`);
/// `dissertation(method)` gives a printed value to put beside the median, with `note`.
pub fn add_robustness(
    sec: &mut Chapter,
    prefix: &str,
    what: &str,
    r: &Robustness,
    units: (&str, &str),
    dissertation: &dyn Fn(Method) -> Option<f64>,
    note: &str,
) {
    let (out, inp) = units;
    let mut rows = Vec::new();
    for m in &r.methods {
        let name = m.method.name();
        let d = dissertation(m.method);
        rows.push(ReportRow::new(
            "robust",
            &format!("{name}: median of the largest error"),
            d,
            Some(m.median),
            out,
            if d.is_some() { note } else { "" },
        ));
        for (q, v) in [
            ("90th percentile", m.p90),
            ("99th percentile", m.p99),
            ("maximum", m.max),
        ] {
            rows.push(ReportRow::new(
                "robust",
                &format!("{name}: {q}"),
                None,
                Some(v).filter(|v| v.is_finite()),
                out,
                "",
            ));
        }
        rows.push(ReportRow::new(
            "robust",
            &format!("{name}: median of the largest error at the frames"),
            None,
            Some(m.median_at_frames).filter(|v| v.is_finite()),
            out,
            "",
        ));
        rows.push(ReportRow::new(
            "robust",
            &format!("{name}: unstable fraction"),
            None,
            Some(m.unstable_fraction),
            "",
            "excluded from the percentiles",
        ));
        rows.push(ReportRow::new(
            "robust",
            &format!("{name}: RMS of the feedback input"),
            None,
            Some(m.rms_feedback).filter(|v| v.is_finite()),
            inp,
            "",
        ));
    }
    sec.table(
        format!(
            "{what}: {} samples, seed {}; the largest error on the samples of each run",
            r.settings.samples, r.settings.seed
        ),
        rows,
    );
    sec.figure(
        format!("{prefix}_box.svg"),
        format!(
            "{what}: distribution of the largest error per method (box: quartiles and median; whiskers: minimum and maximum; marks: 90th and 99th percentiles; {} % of the loops unstable, left out)",
            100.0 * r.methods.first().map_or(0.0, |m| m.unstable_fraction)
        ),
        Plot::Boxes {
            title: what.to_string(),
            y_label: format!("largest |e| [{out}]"),
            boxes: r
                .methods
                .iter()
                .map(|m| BoxStats::of(m.method.name(), &m.errors))
                .collect(),
            scale: Scale::Log,
        },
    );
}

/// Appends the sensitivity curves of `s` (file `{prefix}_sensitivity.svg`).
pub fn add_sensitivity(sec: &mut Chapter, prefix: &str, what: &str, s: &Sensitivity, unit: &str) {
    let (scale, x_label) = if s.parameter.is_delay() {
        (1e6, "extra delay [µs]")
    } else {
        (100.0, "deviation [%]")
    };
    let x: Vec<f64> = s.values.iter().map(|v| v * scale).collect();
    let unstable = s.stable.iter().filter(|st| !**st).count();
    sec.figure(
        format!("{prefix}_sensitivity.svg"),
        format!(
            "{what}: the largest error on the samples against the mismatch, per method ({unstable} of {} points unstable, left out)",
            s.values.len()
        ),
        Plot::lines(
            what,
            x_label,
            &format!("largest |e| [{unit}]"),
            s.curves
                .iter()
                .map(|c| Curve::new(c.method.name(), x.clone(), c.max_error.clone()))
                .collect(),
            (Scale::Linear, Scale::Log),
        ),
    );
}

/// The page of one robustness study (`nmp robust --report`).
pub fn robustness_page(
    p: &Problem,
    r: Option<&Robustness>,
    s: Option<&Sensitivity>,
    perturbation_spec: &str,
) -> Chapter {
    let units = p.plant().units();
    let mut sec = Chapter::new(
        "robust",
        "Robustness: model mismatch, quantization and noise",
        format!(
            "{}: every method designed on the nominal model and run in the 2-DOF loop on perturbed plants ({perturbation_spec}); sensor quantization {} and noise {} RMS.",
            p.plant().name(),
            r.map_or(0.0, |r| r.settings.quantization),
            r.map_or(0.0, |r| r.settings.noise_rms),
        ),
    );
    if let Some(r) = r {
        add_robustness(
            &mut sec,
            "robust",
            perturbation_spec,
            r,
            (&units.output, &units.input),
            &|_| None,
            "",
        );
    }
    if let Some(s) = s {
        add_sensitivity(&mut sec, "robust", "sensitivity", s, &units.output);
    }
    sec
}

/// The report's robustness section: stage-case8 at 400 µs, the eight methods of Table 2.2 and
/// the constrained ones designed on (2.56) and run on plants whose every pole and zero natural
/// frequency is off by up to 3 % (500 samples, seed 1); the same with the sensor of a
/// realistic stage (1 nm encoder step, 2 nm RMS noise), which sets PPTC's floor; and the
/// sensitivity to the resonance's frequency (the second pole group, 104.9 rad/s) from -10 % to
/// +10 %. Table 2.2's experiment row stands beside the medians: what the measured stage shows.
pub fn chapter_robustness() -> Result<Chapter, Error> {
    let plant = crate::plants::stage_case(8)?;
    let r = crate::traj::default_step();
    let p = Problem::new(&plant, &r, TS, None)?;
    let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG)?;
    let mut settings = RobustSettings {
        perturbation: Perturbation::parse("wn=3%")?,
        distribution: Distribution::Uniform,
        samples: 500,
        seed: 1,
        quantization: 0.0,
        noise_rms: 0.0,
        max_seconds: f64::INFINITY,
    };
    let mut sec = Chapter::new(
        "robust",
        "Robustness: model mismatch, quantization and noise",
        "In simulation PPTC is exact; on the dissertation's stage it tracks to 41.1 µm against 0.00491 µm simulated, and CPMI to 72.3 µm against 20.0 (Table 2.2). The feedforward of every method is designed on stage-case8 (2.56) and run in the 2-DOF loop with the nominal PID on perturbed plants: every pole and zero natural frequency off by up to ±3 % (uniform, each on its own draw), 500 samples, seed 1 (nmp robust --plant stage-case8 --perturb wn=3% --samples 500 --seed 1).",
    );
    let exp = |m: Method| {
        TABLE_2_2_EXPERIMENT
            .iter()
            .find(|(x, _)| *x == m)
            .map(|(_, v)| *v)
    };
    let note = "dissertation: measured on its stage (Table 2.2, experiment row)";
    let mismatch = robust(&p, &ROBUST_METHODS, &fb, None, &settings, &|| {})?;
    add_robustness(
        &mut sec,
        "robust_wn3",
        "wn ±3 %",
        &mismatch,
        ("m", "N"),
        &exp,
        note,
    );
    settings.quantization = 1e-9;
    settings.noise_rms = 2e-9;
    let sensor = robust(&p, &ROBUST_METHODS, &fb, None, &settings, &|| {})?;
    sec.text("The same plants measured by a realistic stage's sensor: a 1 nm encoder step and 2 nm RMS white noise. The feedback acts on the reading and the error is the reading's: PPTC's error at the frames, zero on the model, is now the noise's few sigma, not zero (nmp robust ... --quantization 1e-9 --noise 2e-9).");
    add_robustness(
        &mut sec,
        "robust_wn3_sensor",
        "wn ±3 %, 1 nm step, 2 nm RMS noise",
        &sensor,
        ("m", "N"),
        &exp,
        note,
    );
    settings.perturbation = Perturbation::default();
    let floor = robust(&p, &[Method::Pptc], &fb, None, &settings, &|| {})?;
    if let Some(m) = floor.methods.first() {
        sec.table(
            "PPTC's floor: the nominal plant measured by the sensor (500 noise streams)",
            vec![
                ReportRow::new(
                    "robust",
                    "pptc: median of the largest error at the frames, sensor",
                    None,
                    Some(m.median_at_frames),
                    "m",
                    "zero without the sensor (0.16 fm); 2 nm RMS noise over the frames of the run, read in whole 1 nm steps",
                ),
                ReportRow::new(
                    "robust",
                    "pptc: median of the largest error on the samples, sensor",
                    None,
                    Some(m.median),
                    "m",
                    "4.91 nm without the sensor (the ripple between frames, Table 2.2)",
                ),
            ],
        );
    }
    settings.quantization = 0.0;
    settings.noise_rms = 0.0;
    let values: Vec<f64> = (0..21).map(|i| -0.1 + 0.01 * i as f64).collect();
    let sens = sensitivity(
        &p,
        &ROBUST_METHODS,
        &fb,
        None,
        &SweepGrid {
            parameter: SweepParameter::PoleWn(2),
            values,
        },
        &settings,
        &|| {},
    )?;
    add_sensitivity(
        &mut sec,
        "robust_resonance",
        "resonance frequency (pole2.wn, 104.9 rad/s)",
        &sens,
        "m",
    );
    Ok(sec)
}
