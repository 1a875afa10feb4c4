//! The report's pages on learning from trials ([`super::super::learn`]): the page of one
//! study (`nmp learn --report DIR`) and the section "Learning from trials" of `nmp reproduce`
//! ([`chapter_learning`]).

use super::page::{Chapter, Curve, Plot, ReportRow, Scale};
use crate::Error;
use crate::ff::Method;
use crate::study::learn::{LearnReport, LearnRequest};
use crate::study::request::{DesignRequest, PlantSource};

/// The curves of the largest error against the trial: the median over the plants, and its
/// spread (90th percentile and largest), labelled after `label`.
fn error_curves(label: &str, r: &LearnReport, spread: bool) -> Vec<Curve> {
    let x: Vec<f64> = r.trials.iter().map(|t| t.trial as f64).collect();
    let mut out = vec![Curve::new(
        format!("{label} median"),
        x.clone(),
        r.trials.iter().map(|t| t.median_max_error).collect(),
    )];
    if spread {
        out.push(Curve::new(
            format!("{label} 90th percentile"),
            x.clone(),
            r.trials.iter().map(|t| t.p90_max_error).collect(),
        ));
        out.push(Curve::new(
            format!("{label} largest"),
            x.clone(),
            r.trials.iter().map(|t| t.max_max_error).collect(),
        ));
        out.push(Curve::new(
            format!("{label} median, intersample"),
            x,
            r.trials
                .iter()
                .map(|t| t.median_max_error_intersample)
                .collect(),
        ));
    }
    out
}

/// The page of one learning study (`nmp learn --report DIR`): the largest error against the
/// trial (median and spread over the plants), the errors of the first and last trial on the
/// median plant (with `traces`), and the notes.
pub fn learning_page(r: &LearnReport, unit: &str) -> Chapter {
    let last = r.trials.len().saturating_sub(1);
    let mut sec = Chapter::new(
        "learn",
        "Learning from trials",
        format!(
            "{} on {} ({}), Ts = {} s: {} trials of {} samples from t = {:.4} s on {} plant(s), law {} (change weight {:e}, input weight {:e}, gain {}); sensor noise {:e} RMS, step {:e}. One-trial amplification over the plants {:.4} (largest at {:.1} Hz){}; monotone {:.1} %, diverged {:.1} %.",
            r.method,
            r.plant,
            r.traj,
            r.ts,
            last,
            r.trial_samples,
            r.trial_start,
            r.samples,
            r.law,
            r.weights.change_weight,
            r.weights.input_weight,
            r.weights.learning_gain,
            r.noise,
            r.quantization,
            r.contraction,
            r.contraction_hz,
            match (r.frf_contraction, r.frf_contraction_hz) {
                (Some(c), Some(hz)) =>
                    format!(", on the measured loop {c:.4} (largest at {hz:.1} Hz)"),
                _ => String::new(),
            },
            100.0 * r.monotone_fraction,
            100.0 * r.diverged_fraction,
        ),
    );
    for n in &r.notes {
        sec.text(format!("Note: {n}"));
    }
    let row = |q: &str, v: f64| ReportRow::new("learn", q, None, Some(v), unit, "");
    if let (Some(a), Some(b)) = (r.trials.first(), r.trials.last()) {
        sec.table(
            "The largest true error over the plants, before learning and after the last trial",
            vec![
                row(
                    "median of the largest error on the samples, trial 0",
                    a.median_max_error,
                ),
                row(
                    &format!("median of the largest error on the samples, trial {last}"),
                    b.median_max_error,
                ),
                row(
                    &format!("largest error on the samples, worst plant, trial {last}"),
                    b.max_max_error,
                ),
                row(
                    &format!("median of the largest error on the intersample grid, trial {last}"),
                    b.median_max_error_intersample,
                ),
            ],
        );
    }
    sec.figure(
        "learn_error_per_trial.svg",
        "The largest true error against the trial: the median over the plants, its 90th percentile and the worst plant on the samples, and the median on the intersample grid",
        Plot::lines(
            "Largest error against the trial",
            "trial",
            &format!("max |r - y| [{unit}]"),
            error_curves("error", r, true),
            (Scale::Linear, Scale::Log),
        ),
    );
    if let Some(t) = &r.traces {
        sec.figure(
            "learn_error_first_last.svg",
            format!(
                "The true error |r - y| on the samples of trial 0 and trial {last}, on the median plant (draw {}; exact zeros left out of the log scale)",
                t.plant
            ),
            Plot::lines(
                "Error of the first and the last trial",
                "t [s]",
                &format!("|r - y| [{unit}]"),
                vec![
                    Curve::new("trial 0", t.t.clone(), t.first.iter().map(|e| e.abs()).collect()),
                    Curve::new(
                        format!("trial {last}"),
                        t.t.clone(),
                        t.last.iter().map(|e| e.abs()).collect(),
                    ),
                ],
                (Scale::Linear, Scale::Log),
            ),
        );
    }
    sec
}

/// The trial the report counts learning trials to: the first whose median largest error on
/// the samples is at most `level`.
fn trials_to(r: &LearnReport, level: f64) -> Option<usize> {
    r.trials
        .iter()
        .find(|t| t.median_max_error <= level)
        .map(|t| t.trial)
}

/// The section "Learning from trials" of `nmp reproduce`: stage-case8 at ±3 % natural
/// frequency (50 plants, seed 1, the automatic PID), ten trials of norm-optimal ILC starting
/// from PPTC, from ZPETC and from no feedforward, each on PPTC's trial window (from `-t_pa`),
/// without and with a 2 nm RMS sensor.
pub fn chapter_learning() -> Result<Chapter, Error> {
    let base = |method: &str, noise: f64, trial_start: Option<f64>| LearnRequest {
        design: DesignRequest {
            setup: crate::study::request::Setup::on(PlantSource::Spec("stage-case8".into())),
            method: method.into(),
            ..Default::default()
        },
        perturb: Some("wn=3%".into()),
        samples: 50,
        seed: 1,
        trials: 10,
        noise,
        trial_start,
        ..Default::default()
    };
    let pptc = base(Method::Pptc.name(), 0.0, None).run()?;
    let start = Some(pptc.trial_start);
    let mut sec = Chapter::new(
        "learning",
        "Learning from trials",
        format!(
            "PPTC is exact on its model, and the model is never exact: on stage-case8 at ±3 % natural frequency its median largest error is {:.3} µm (the Robustness section). A machine that repeats a move learns from its trials (the dissertation's references [123, 124] and the repetitive PTC of Fig. 1.11). Norm-optimal ILC on the nominal 2-DOF loop with the automatic PID, ten trials on 50 plants drawn at ±3 % (seed 1), starting from PPTC's feedforward, from ZPETC's and from none, every start on PPTC's trial window from t = {:.3} s (nmp learn --plant stage-case8 --perturb wn=3% --samples 50 --seed 1 --trials 10 --method M --trial-start {:.3} [--noise 2e-9]). On its own window (from its first sample, -1.6 ms for ZPETC, 0 for none) a start without preactuation stalls near 0.35 mm: the unstable zeros ask for input before the move, which a trial that starts at the move cannot give.",
            pptc.trials[0].median_max_error * 1e6,
            pptc.trial_start,
            pptc.trial_start,
        ),
    );
    let mut curves = Vec::new();
    let mut rows = Vec::new();
    // (start, sensor, trials to 10 nm)
    let mut needed: Vec<(&str, &str, Option<usize>)> = Vec::new();
    for (method, label) in [
        (Method::Pptc, "PPTC"),
        (Method::Zpetc, "ZPETC"),
        (Method::FbOnly, "none"),
    ] {
        let method = method.name();
        for (noise, sensor) in [(0.0, ""), (2e-9, ", 2 nm sensor")] {
            let r = if method == Method::Pptc.name() && noise == 0.0 {
                pptc.clone()
            } else {
                base(method, noise, start).run()?
            };
            let last = r.trials.last().map_or(f64::NAN, |t| t.median_max_error);
            needed.push((label, sensor, trials_to(&r, 1e-8)));
            rows.push(ReportRow::new(
                "learning",
                &format!("from {label}{sensor}: median largest error after 10 trials"),
                None,
                Some(last),
                "m",
                &format!(
                    "trial 0: {:.3e} m; trials to 10 nm: {}; monotone {:.0} %, diverged {:.0} %",
                    r.trials[0].median_max_error,
                    trials_to(&r, 1e-8).map_or("more than 10".into(), |k| k.to_string()),
                    100.0 * r.monotone_fraction,
                    100.0 * r.diverged_fraction
                ),
            ));
            curves.extend(error_curves(&format!("{label}{sensor}"), &r, false));
        }
    }
    sec.table(
        "Learning from trials on stage-case8 at ±3 % wn: the median over 50 plants of the largest true error on the samples",
        rows,
    );
    sec.figure(
        "learning_starts.svg",
        "The median largest error against the trial for each start, without and with the sensor",
        Plot::lines(
            "Learning from PPTC, ZPETC and no feedforward",
            "trial",
            "median max |r - y| [m]",
            curves,
            (Scale::Linear, Scale::Log),
        ),
    );
    let say = |sensor: &str| {
        needed
            .iter()
            .filter(|n| n.1 == sensor)
            .map(|(l, _, k)| {
                format!(
                    "from {l} {}",
                    k.map_or("more than 10".into(), |k| k.to_string())
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    sec.text(format!(
        "Trials to a median of 10 nm: without the sensor {}; with it {}. PPTC's first trial already carries only the mismatch's error, where ZPETC's and the feedback's alone carry the unstable zeros' too; the trials see only the samples, so the intersample error stays above it.",
        say(""),
        say(", 2 nm sensor")
    ));
    Ok(sec)
}
