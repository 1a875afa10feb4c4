//! Chapter 7: the pneumatic scan stage and the modified Smith predictor (Fig. 7.4, Tables
//! 7.1-7.3, Figs. 7.7, 7.10, 7.12).

use super::page::{BodeCurve, Chapter, Curve, Plot, ReportRow, Scale};
use crate::Error;
use crate::delay::smith::Predictor;
use crate::pneumatic::{
    FIG_7_4_DELAY, ScanSpec, StageParams, TABLE_7_1, TABLE_7_2, configurations, scan, valve_step,
};
use crate::printed::TABLE_7_3;
use num_complex::Complex64;
use std::f64::consts::TAU;

/// Chapter 7 on our model of the stage (the parameters the text does not give are documented in
/// [`crate::pneumatic`]).
pub fn chapter7() -> Result<Chapter, Error> {
    let mut sec = Chapter::new(
        "ch7",
        "Chapter 7: pneumatic scan stage and the modified Smith predictor",
        "Our model of the stage (parameters the text does not give are documented in nmp::pneumatic); the dissertation's figures are measurements on its hardware.",
    );
    let p = StageParams::default();
    let cfgs = configurations(&p)?;
    let spec = ScanSpec::default();
    let hw = "dissertation: measured on the hardware";
    let mut rows = vec![];
    // Fig. 7.4: valve command to chamber pressure
    let step = valve_step(&p, 0.2, 0.06)?;
    rows.push(ReportRow::new(
        "Fig. 7.4",
        "delay from valve command to pressure (asymptotic ramp)",
        Some(FIG_7_4_DELAY),
        Some(step.apparent_delay_s),
        "s",
        "ours: the valve low-pass of (8.29) behind a 6.21 ms pure delay, stepped in continuous time",
    ));
    sec.figure(
        "fig7_4_valve_step.svg",
        "Fig. 7.4: chamber 1's pressure after the supply valve command steps to 20 % at t = 0 (stage held at the centre); the asymptote of the ramp crosses the start at the apparent delay (10.00 ms).",
        Plot::lines(
            "Valve step response",
            "time [ms]",
            "P - P_set [kPa]",
            vec![
                Curve::new(
                    "pressure",
                    step.t.iter().map(|t| t * 1e3).collect(),
                    step.p.iter().map(|v| (v - p.set_pressure) * 1e-3).collect(),
                ),
                Curve::new(
                    "asymptotic ramp",
                    vec![step.apparent_delay_s * 1e3, 60.0],
                    vec![0.0, step.ramp_pa_per_s * (0.06 - step.apparent_delay_s) * 1e-3],
                ),
            ],
            (Scale::Linear, Scale::Linear),
        ),
    );
    for (c, d) in cfgs.iter().zip(&TABLE_7_1) {
        let name = c.name;
        let l = &c.pressure_loop;
        for (what, printed, ours, unit, note) in [
            (
                "gain crossover of the phase margin",
                d.phase_margin_hz,
                l.phase_margin_hz,
                "Hz",
                "the design target",
            ),
            (
                "phase crossover of the gain margin",
                d.gain_margin_hz,
                l.gain_margin_hz,
                "Hz",
                "with 10 ms from command to pressure the phase crosses -180° lower than on the hardware",
            ),
            (
                "pressure loop -90° bandwidth",
                d.bandwidth_hz,
                l.bandwidth_hz,
                "Hz",
                hw,
            ),
            (
                "phase margin",
                d.phase_margin_deg,
                l.phase_margin_deg,
                "deg",
                "the design target",
            ),
            (
                "gain margin",
                d.gain_margin_db,
                l.gain_margin_db,
                "dB",
                "the printed margin is the target; ours is the most any PI + lead gives at the printed crossover",
            ),
        ] {
            rows.push(ReportRow::new(
                "7.1",
                &format!("{name}: {what}"),
                Some(printed),
                Some(ours),
                unit,
                note,
            ));
        }
    }
    for (c, d) in cfgs.iter().zip(&TABLE_7_2) {
        let name = c.name;
        let l = &c.position_loop;
        let crossover_note = match name {
            "conv" => {
                "out of reach at 22° behind our 8 Hz pressure loop: the highest crossover with the printed gain margin"
            }
            "prop" => "Conv's controller on the faster pressure loop",
            _ => "the design target",
        };
        for (what, printed, ours, unit, note) in [
            (
                "position gain crossover",
                d.phase_margin_hz,
                l.phase_margin_hz,
                "Hz",
                crossover_note,
            ),
            (
                "position phase margin",
                d.phase_margin_deg,
                l.phase_margin_deg,
                "deg",
                hw,
            ),
            (
                "position gain margin",
                d.gain_margin_db,
                l.gain_margin_db,
                "dB",
                hw,
            ),
            (
                "position -90° bandwidth",
                d.bandwidth_hz,
                l.bandwidth_hz,
                "Hz",
                hw,
            ),
        ] {
            rows.push(ReportRow::new(
                "7.2",
                &format!("{name}: {what}"),
                Some(printed),
                Some(ours),
                unit,
                note,
            ));
        }
    }
    // Fig. 7.10: the pressure loop of Conv and Prop
    let freqs = crate::lti::logspace(0.1, 200.0, 400);
    let mut loops = Vec::new();
    for c in cfgs.iter().take(2) {
        let g: Vec<Complex64> = freqs
            .iter()
            .map(|f| c.pressure_response(&p.valve, Complex64::new(0.0, TAU * f)))
            .collect();
        loops.push(BodeCurve::of_response(c.name, freqs.clone(), &g));
    }
    sec.figure(
        "fig7_10_pressure_loop.svg",
        "Fig. 7.10: Bode plot of the pressure loop f̂/f_ref (7.10), Conv and Prop (with the modified Smith predictor).",
        Plot::Bode {
            title: "Pressure loop f̂/f_ref".into(),
            curves: loops,
        },
    );
    let mut errors = Vec::new();
    for (c, d) in cfgs.iter().zip(&TABLE_7_3) {
        let run = scan(&p, c, &spec)?;
        rows.push(ReportRow::new(
            "7.3",
            &format!("{}: maximum tracking error", c.name),
            Some(d.max_error),
            Some(run.max_error),
            "m",
            hw,
        ));
        rows.push(ReportRow::new(
            "7.3",
            &format!("{}: standard deviation of the error", c.name),
            Some(d.std_error),
            Some(run.std_error),
            "m",
            hw,
        ));
        let e: Vec<f64> = run
            .x_ref
            .iter()
            .zip(&run.x)
            .map(|(r, x)| (r - x) * 1e6)
            .collect();
        errors.push(Curve::new(
            c.name,
            run.t.iter().step_by(4).copied().collect(),
            e.iter().step_by(4).copied().collect(),
        ));
    }
    sec.table("Fig. 7.4 and Tables 7.1-7.3", rows);
    let notes: Vec<String> = cfgs
        .iter()
        .flat_map(|c| c.notes.iter().map(move |n| format!("{}, {n}", c.name)))
        .collect();
    sec.text(format!(
        "How the designs met the printed targets (the printed phase margin at the printed crossover, the largest gain margin there): {}.",
        notes.join("; ")
    ));
    // Fig. 7.7: Nyquist diagram of the pressure loop with the PI of 14 Hz nominal bandwidth,
    // without and with the modified Smith predictor (K = 0.4)
    let wc = TAU * 14.0;
    let pred = Predictor::modified(0.4);
    let mut nyq = Vec::new();
    for (name, with) in [
        ("without predictor", false),
        ("modified Smith predictor, K = 0.4", true),
    ] {
        let (mut re, mut im) = (Vec::new(), Vec::new());
        for f in crate::lti::logspace(2.0, 300.0, 1500) {
            let s = Complex64::new(0.0, TAU * f);
            let c = crate::acoustic::pi_lead(wc, 1.0, s);
            let g = p.valve.response(s)
                + if with {
                    pred.response(s)
                } else {
                    Complex64::new(0.0, 0.0)
                };
            let l = c * g;
            // the neighbourhood of -1 (the low-frequency branch runs off to -∞)
            if l.norm() <= 3.0 {
                re.push(l.re);
                im.push(l.im);
            }
        }
        nyq.push(Curve::new(name, re, im));
    }
    let circle: Vec<f64> = (0..=200).map(|k| TAU * k as f64 / 200.0).collect();
    nyq.push(Curve::new(
        "unit circle",
        circle.iter().map(|a| a.cos()).collect(),
        circle.iter().map(|a| a.sin()).collect(),
    ));
    nyq.push(Curve::new("-1", vec![-1.05, -0.95], vec![0.0, 0.0]));
    sec.figure(
        "fig7_7_nyquist.svg",
        "Fig. 7.7: Nyquist diagram of the pressure loop (where |L| ≤ 3, up to 300 Hz) with a PI of 14 Hz nominal bandwidth, ω_c (s + ω_c/4)/s, on our plant (10 ms from command to pressure), without and with the modified Smith predictor (K = 0.4, ε = 2π rad/s, τ_n = 10 ms); the predictor pulls the curve away from -1.",
        Plot::lines("Pressure loop, PI at 14 Hz", "Re L", "Im L", nyq, (Scale::Linear, Scale::Linear)),
    );
    sec.figure(
        "fig7_12_scan_error.svg",
        "Fig. 7.12(d): tracking error of the scan, Conv, Prop and Prop2.",
        Plot::lines(
            "Scan tracking error",
            "time [s]",
            "x_ref - x [µm]",
            errors,
            (Scale::Linear, Scale::Linear),
        ),
    );
    Ok(sec)
}
