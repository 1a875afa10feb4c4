//! `nmp reproduce`: every experiment of the dissertation our models can reproduce, as an HTML
//! report with SVG plots (`index.html`), the table figures as JSON (`results.json`) and a
//! terminal summary.
//!
//! Each table row has the dissertation's value beside ours and their difference; where the
//! dissertation's figure comes from a model it does not print (the identified 8th- and
//! 6th-order stage models, the measured pneumatic and acoustic hardware), the row says so.

use crate::error::{CliError, CliResult};
use crate::plot::{Scale, Series, lines_svg};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use nmp::ff::{Method, Problem, design};
use nmp::plants::from_spec;
use nmp::sim::{SimOptions, metrics, simulate};
use serde::Serialize;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `nmp reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output directory (created if missing; its index.html, results.json and figures are
    /// replaced).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// No progress bar and no summary.
    #[arg(long)]
    pub quiet: bool,
}

/// One row of a reproduced table.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// Table or figure of the dissertation.
    pub table: String,
    /// What is compared.
    pub quantity: String,
    /// The dissertation's value, if it prints one for a model we have.
    pub dissertation: Option<f64>,
    /// Ours.
    pub ours: Option<f64>,
    /// Unit of both.
    pub unit: String,
    /// `(ours - dissertation)/dissertation`.
    pub difference_relative: Option<f64>,
    /// Why a value is missing, or what the comparison means.
    pub note: String,
}

fn row(
    table: &str,
    quantity: &str,
    diss: Option<f64>,
    ours: Option<f64>,
    unit: &str,
    note: &str,
) -> TableRow {
    let difference_relative = match (diss, ours) {
        (Some(d), Some(o)) if d != 0.0 => Some((o - d) / d),
        _ => None,
    };
    TableRow {
        table: table.into(),
        quantity: quantity.into(),
        dissertation: diss,
        ours,
        unit: unit.into(),
        difference_relative,
        note: note.into(),
    }
}

enum Block {
    Text(String),
    Table(String, Vec<TableRow>),
    Figure(String, String),
}

struct Section {
    id: &'static str,
    title: &'static str,
    blocks: Vec<Block>,
}

struct Report {
    sections: Vec<Section>,
    figures: Vec<(String, String)>,
}

impl Report {
    fn figure(
        &mut self,
        sec: &mut Section,
        file: &str,
        caption: &str,
        svg: Result<String, String>,
    ) -> CliResult {
        let svg = svg.map_err(|e| CliError::Internal(format!("plot {file}: {e}")))?;
        self.figures.push((file.to_string(), svg));
        sec.blocks
            .push(Block::Figure(file.to_string(), caption.to_string()));
        Ok(())
    }
}

fn err(e: impl std::fmt::Display) -> CliError {
    CliError::Internal(e.to_string())
}

const TS: f64 = 400e-6;

fn chapter2(rep: &mut Report) -> CliResult<Section> {
    let mut sec = Section {
        id: "ch2",
        title: "Chapter 2: PPTC against the classic single-rate inverses",
        blocks: vec![Block::Text(
            "The eight fine-stage cases (2.41)-(2.56) and the comparison of Table 2.2 on case 8 (two unstable zeros): the dissertation's 1.6 mm step in 50 ms (degree 15), Tu = 400 µs, the PID designed for 37° phase margin. The dissertation's Table 2.2 comes from its identified 8th-order model, which it does not print; ours from the printed 5th-order case 8.".into(),
        )],
    };
    // Fig. 2.7: Bode magnitude of the eight cases
    let freqs = nmp::lti::logspace(1.0, 1000.0, 300);
    let mut series = Vec::new();
    for k in 1..=8 {
        let p = from_spec(&format!("stage-case{k}")).map_err(err)?;
        let mag: Vec<f64> = freqs
            .iter()
            .map(|f| {
                20.0 * p
                    .tf()
                    .freq_response(2.0 * std::f64::consts::PI * f)
                    .norm()
                    .log10()
            })
            .collect();
        series.push(Series::new(format!("case {k}"), freqs.clone(), mag));
    }
    rep.figure(
        &mut sec,
        "fig2_7_bode_cases.svg",
        "Fig. 2.7: gain of the eight cases (2.41)-(2.56).",
        lines_svg(
            "Eight cases of the fine stage",
            "frequency [Hz]",
            "gain [dB]",
            &series,
            (Scale::Log, Scale::Linear),
        ),
    )?;
    // Table 2.2
    let plant = from_spec("stage-case8").map_err(err)?;
    let r = nmp::traj::default_step();
    let p = Problem::new(&plant, &r, TS, None).map_err(err)?;
    let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG).map_err(err)?;
    let mut rows = Vec::new();
    let mut ffs = Vec::new();
    for (m, diss) in super::sim::TABLE_2_2_SIM {
        let ff = design(m, &p).map_err(err)?;
        let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb)).map_err(err)?;
        let x = metrics(&p, &tr);
        let ours = if m == Method::Pptc {
            x.max_error_between_frames
        } else {
            x.max_error_samples
        };
        rows.push(row(
            "2.2",
            &format!("{} max |e| (simulation)", m.name()),
            Some(diss),
            Some(ours),
            "m",
            "dissertation: identified 8th-order model (not printed); ours: case 8 (2.56)",
        ));
        ffs.push(ff);
    }
    sec.blocks.push(Block::Table(
        "Table 2.2: largest tracking error in simulation".into(),
        rows.clone(),
    ));
    let hw = "experiment on the dissertation's hardware: not reproducible by simulation";
    let exp: Vec<TableRow> = [
        ("fb-only", 1580e-6),
        ("npzi", 1020e-6),
        ("zmetc", 1300e-6),
        ("zpetc", 631e-6),
        ("cpmi", 72.3e-6),
        ("pptc", 41.1e-6),
    ]
    .iter()
    .map(|(m, v)| {
        row(
            "2.2",
            &format!("{m} max |e| (experiment)"),
            Some(*v),
            None,
            "m",
            hw,
        )
    })
    .collect();
    sec.blocks
        .push(Block::Table("Table 2.2: experiment row".into(), exp));
    // Table 1.1: zeros of the Euler-Frobenius polynomials
    let mut ef = Vec::new();
    let printed: [(usize, Vec<f64>); 3] = [
        (2, vec![-1.0]),
        (3, vec![-2.0 - 3f64.sqrt(), 1.0 / (-2.0 - 3f64.sqrt())]),
        (
            4,
            vec![
                -5.0 - 2.0 * 6f64.sqrt(),
                -1.0,
                1.0 / (-5.0 - 2.0 * 6f64.sqrt()),
            ],
        ),
    ];
    for (r, want) in printed {
        let mut z: Vec<f64> = nmp::lti::c2d::euler_frobenius(r)
            .map_err(err)?
            .roots()
            .map_err(err)?
            .iter()
            .map(|z| z.re)
            .collect();
        z.sort_by(|a, b| a.total_cmp(b));
        for (k, (w, o)) in want.iter().zip(&z).enumerate() {
            ef.push(row(
                "1.1",
                &format!("relative order {r}: zero {}", k + 1),
                Some(*w),
                Some(*o),
                "",
                "limit of the discretization zeros for T → 0",
            ));
        }
    }
    sec.blocks.push(Block::Table(
        "Table 1.1: zeros of the Euler-Frobenius polynomials".into(),
        ef,
    ));
    let zd = nmp::lti::c2d_zoh_zpk(&plant.tf().to_zpk().map_err(err)?, TS).map_err(err)?;
    let pts = |v: &[num_complex::Complex64]| v.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>();
    rep.figure(&mut sec, "fig2_18_pole_zero.svg", "Fig. 2.18 style: poles and zeros of case 8 sampled with ZOH at 400 µs (the unstable intrinsic zeros outside the unit circle, and the discretization zeros).",
        crate::plot::pole_zero_svg("stage-case8, ZOH at 400 µs", &pts(zd.poles()), &pts(zd.zeros())))?;
    trace_figures(rep, &mut sec, &p, &ffs, &fb, "fig2_8", "Figs. 2.8-2.15: ")?;
    // the state trajectory by stable inversion and time-axis reversal (2.28): x_ccf = [x1, x1', …]
    let n = plant.order();
    let inv = nmp::ff::stateref::StableInverse::new(plant.tf(), n).map_err(err)?;
    let (t0, h) = (-0.2, 2e-4);
    let len = 2251;
    let grid = inv.evaluate(&r, t0, h, len, n).map_err(err)?;
    let t: Vec<f64> = (0..len).map(|k| grid.time(k)).collect();
    let mut xs = Vec::new();
    for j in 0..n {
        let v: Vec<f64> = (0..len).map(|k| grid.at(k)[j]).collect();
        let peak = v
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        xs.push(Series::new(
            format!("x{} / {:.2e}", j + 1, peak),
            t.clone(),
            v.iter().map(|x| x / peak).collect(),
        ));
    }
    rep.figure(&mut sec, "fig2_5_state_trajectory.svg", "Figs. 2.5-2.6: the state trajectory of case 8 by stable inversion with time-axis reversal (2.28), each state scaled by its peak: it starts before the motion (preactuation) because of the unstable zeros.",
        lines_svg("State trajectory, stage-case8", "time [s]", "x_i / max |x_i|", &xs, (Scale::Linear, Scale::Linear)))?;
    sec.blocks.push(Block::Text(format!(
        "PID: {:.1}° phase margin at {:.2} Hz, gain margin {:.1} dB.",
        fb.margins.phase_margin_deg.unwrap_or(f64::NAN),
        fb.margins.gain_crossover_rad_s.unwrap_or(f64::NAN) / (2.0 * std::f64::consts::PI),
        fb.margins.gain_margin_db.unwrap_or(f64::NAN)
    )));
    Ok(sec)
}

fn chapter3to5(rep: &mut Report) -> CliResult<Section> {
    let mut sec = Section {
        id: "ch3",
        title: "Chapters 3-5 and 9: finite preactuation, minimum time, no preactuation",
        blocks: vec![Block::Text("Tables 9.1-9.3 on stage-case8 (the dissertation's figures come from its identified 6th-order model of Fig. 4.1, which it does not print), and the largest error against the preactuation time (Figs. 3.7, 9.1).".into())],
    };
    let plant = from_spec("stage-case8").map_err(err)?;
    let r = nmp::traj::default_step();
    let (_, tau, rows) = super::tables::table_rows(&plant, &r, TS, None)?;
    let mut out = Vec::new();
    for v in &rows {
        let name = v["method"].as_str().unwrap_or("").to_string();
        let t = format!(
            "9.{}",
            v["table"].as_str().unwrap_or("?").trim_start_matches("9.")
        );
        let diss = v["dissertation_max_error"].as_f64();
        match v["refused"].as_str() {
            Some(why) => out.push(row(
                &t,
                &format!("{name} max |e|"),
                diss,
                None,
                "m",
                &format!("refused on our model: {why}"),
            )),
            None => out.push(row(
                &t,
                &format!("{name} max |e|"),
                diss,
                v["max_error"].as_f64(),
                "m",
                &format!(
                    "preactuation {:.2} τ; dissertation: identified 6th-order model (not printed)",
                    v["preactuation_tau"].as_f64().unwrap_or(f64::NAN)
                ),
            )),
        }
    }
    sec.blocks.push(Block::Table("Tables 9.1-9.3".into(), out));
    // Table 3.1: the finite-preactuation methods at 2.4 τ
    {
        let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG).map_err(err)?;
        let base = Problem::new(&plant, &r, TS, None).map_err(err)?;
        let mut t31 = Vec::new();
        for (m, sim, exp) in [
            (Method::PptcTruncated, 68.9e-6, 65.9e-6),
            (Method::Tsa, 173e-6, 129e-6),
            (Method::Fpptc, 45.4e-6, 43.6e-6),
        ] {
            let p = Problem {
                preactuation: Some(2.4 * tau),
                ..base.clone()
            };
            let ours = design(m, &p).ok().and_then(|ff| {
                simulate(&p, &ff, &SimOptions::with_feedback(&fb))
                    .ok()
                    .map(|tr| metrics(&p, &tr).max_error_samples)
            });
            t31.push(row("3.1", &format!("{} max |e| at 2.4 τ (simulation)", m.name()), Some(sim), ours, "m",
                "dissertation: identified 8th-order model (not printed); its window 0.04-0.06 s, ours the whole run"));
            t31.push(row(
                "3.1",
                &format!("{} max |e| at 2.4 τ (experiment)", m.name()),
                Some(exp),
                None,
                "m",
                "experiment on the dissertation's hardware",
            ));
        }
        sec.blocks.push(Block::Table(
            "Table 3.1: finite preactuation at 2.4 τ".into(),
            t31,
        ));
    }
    // truncation curves
    let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG).map_err(err)?;
    let base = Problem::new(&plant, &r, TS, None).map_err(err)?;
    let grid: Vec<f64> = (1..=12).map(|k| 0.5 * k as f64).collect();
    let mut series = Vec::new();
    for m in [
        Method::PptcTruncated,
        Method::CpmiTruncated,
        Method::Tsa,
        Method::Fpptc,
    ] {
        use rayon::prelude::*;
        let pts: Vec<(f64, f64)> = grid
            .par_iter()
            .filter_map(|&k| {
                let p = Problem {
                    preactuation: Some(k * tau),
                    ..base.clone()
                };
                let ff = design(m, &p).ok()?;
                let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb)).ok()?;
                Some((k, metrics(&p, &tr).max_error_samples))
            })
            .collect();
        series.push(Series::new(
            m.name(),
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
        ));
    }
    rep.figure(
        &mut sec,
        "fig3_7_truncation.svg",
        "Figs. 3.7 and 9.1: largest tracking error against the preactuation time, in units of τ.",
        lines_svg(
            "Error against preactuation, stage-case8",
            "preactuation [τ]",
            "max |r - y| [m]",
            &series,
            (Scale::Linear, Scale::Log),
        ),
    )?;
    // the minimum-time input against PPTC's (Figs. 4.3-4.9)
    let mut useries = Vec::new();
    for m in [Method::Pptc, Method::Mintime, Method::Fpptc] {
        let p = base.for_method(m, Some(2.4 * tau));
        if let Ok(ff) = design(m, &p) {
            let t: Vec<f64> = (0..ff.u.len())
                .map(|i| (ff.k0 + i as i64) as f64 * TS)
                .collect();
            useries.push(Series::new(m.name(), t, ff.u.clone()));
        }
    }
    rep.figure(&mut sec, "fig4_3_inputs.svg", "Figs. 3.8, 4.3-4.9: feedforward inputs of PPTC (infinite preactuation), minimum-time preactuation under PPTC's peak input, and FPPTC at 2.4 τ.",
        lines_svg("Feedforward inputs, stage-case8", "time [s]", "u_ff [N]", &useries, (Scale::Linear, Scale::Linear)))?;
    Ok(sec)
}

fn chapter6(rep: &mut Report) -> CliResult<Section> {
    let mut sec = Section {
        id: "ch6",
        title: "Chapter 6: multirate feedforward in modal form",
        blocks: vec![Block::Text("The 4th-order example ch6 (6.34)-(6.35) at 400 µs, and the high-order test plants examples/test10-24.toml.".into())],
    };
    let mut rows = Vec::new();
    // the test plants are built into the library: an installed binary needs no source tree
    let plants = ["ch6".to_string(), "stage-case8".to_string()]
        .into_iter()
        .chain([10, 12, 16, 20, 24].iter().map(|n| format!("test{n}")));
    let mut orders = Vec::new();
    let mut errs = Vec::new();
    for spec in plants {
        let plant = from_spec(&spec).map_err(err)?;
        let traj = super::sim::traj_for(super::sim::DEFAULT_TRAJ, plant.order());
        let r = nmp::traj::from_spec(&traj).map_err(err)?;
        let p = Problem::new(&plant, &r, TS, None).map_err(err)?;
        let name = plant.name().to_string();
        let ccf = design(Method::MrffCcf, &p);
        let modal = design(Method::MrffModal, &p).map_err(err)?;
        let cond_ccf = ccf.as_ref().ok().and_then(|f| f.lifted_condition_number);
        let (dc, dm) = if name == "ch6" {
            (Some(1.36e11), Some(5.00e3))
        } else {
            (None, None)
        };
        let note = if name == "ch6" {
            "Table 6.2"
        } else {
            "not in the dissertation"
        };
        rows.push(row(
            "6.2",
            &format!(
                "{name} (order {}): CCF lift condition number",
                plant.order()
            ),
            dc,
            cond_ccf,
            "",
            if cond_ccf.is_none() {
                "numerically singular (beyond 1e16): mrff-ccf refuses, pptc goes through the full-order modal lift"
            } else {
                note
            },
        ));
        rows.push(row(
            "6.2",
            &format!("{name}: modal lift condition number"),
            dm,
            modal.lifted_condition_number,
            "",
            note,
        ));
        if plant.order() >= 5 {
            let pp = design(Method::Pptc, &p).map_err(err)?;
            let tp = simulate(&p, &pp, &SimOptions::default()).map_err(err)?;
            rows.push(row(
                "6.2",
                &format!(
                    "{name}: pptc frame error ({})",
                    if cond_ccf.is_some() {
                        "CCF lift"
                    } else {
                        "full-order modal lift"
                    }
                ),
                None,
                Some(metrics(&p, &tp).max_error_frames),
                "m",
                "PPTC through the best-conditioned lift that is solvable",
            ));
        }
        let tr = simulate(&p, &modal, &SimOptions::default()).map_err(err)?;
        let e2 = tr.max_error_every(2);
        rows.push(row(
            "6.1",
            &format!("{name}: mrff-modal error every 2 samples"),
            None,
            Some(e2),
            "m",
            "Table 6.1 uses a different move scale; ours for the 1.6 mm step",
        ));
        orders.push(plant.order() as f64);
        errs.push(e2);
    }
    sec.blocks.push(Block::Table(
        "Tables 6.1-6.2 and accuracy against order".into(),
        rows,
    ));
    // ch6: Table 6.1 and the traces of Figs. 6.2-6.7 from the same three designs
    let ch6 = from_spec("ch6").map_err(err)?;
    let r6 = nmp::traj::default_step();
    let p6 = Problem::new(&ch6, &r6, TS, None).map_err(err)?;
    let fb6 = design_pid(&ch6, TS, DEFAULT_PHASE_MARGIN_DEG).map_err(err)?;
    let mut t61 = Vec::new();
    let mut ffs = Vec::new();
    for (m, d) in [
        (Method::Mrff2ndApprox, [208e-6, 208e-6, 208e-6]),
        (Method::MrffCcf, [0.937e-9, 1.88e-13, 331e-9]),
        (Method::MrffModal, [0.299e-9, 7.03e-11, 214e-9]),
    ] {
        let ff = design(m, &p6).map_err(err)?;
        let tr = simulate(&p6, &ff, &SimOptions::default()).map_err(err)?;
        let x = metrics(&p6, &tr);
        let note =
            "the dissertation's move is not stated with its scale; compare ratios between rows";
        for (what, diss, ours) in [
            ("every T_u", d[0], x.max_error_samples),
            ("every 4 T_u", d[1], tr.max_error_every(4)),
            ("intersample", d[2], x.max_error_intersample),
        ] {
            t61.push(row(
                "6.1",
                &format!("{}: {what}", m.name()),
                Some(diss),
                Some(ours),
                "m",
                note,
            ));
        }
        ffs.push(ff);
    }
    sec.blocks
        .push(Block::Table("Table 6.1 on ch6".into(), t61));
    trace_figures(
        rep,
        &mut sec,
        &p6,
        &ffs,
        &fb6,
        "fig6_ch6",
        "Figs. 6.2-6.7 on ch6: ",
    )?;
    rep.figure(
        &mut sec,
        "fig6_order.svg",
        "The modal route's error every 2 samples against the plant order (1.6 mm step).",
        lines_svg(
            "mrff-modal accuracy against order",
            "plant order",
            "max |r - y| every 2 T_u [m]",
            &[Series::new("mrff-modal", orders, errs)],
            (Scale::Linear, Scale::Log),
        ),
    )?;
    Ok(sec)
}

fn chapter7(rep: &mut Report) -> CliResult<Section> {
    use nmp::delay::pneumatic::{
        ScanSpec, StageParams, TABLE_7_1, TABLE_7_2, TABLE_7_3, configurations, scan, valve_step,
    };
    use nmp::delay::smith::{FIG_7_4_DELAY, Predictor};
    use num_complex::Complex64;
    let mut sec = Section {
        id: "ch7",
        title: "Chapter 7: pneumatic scan stage and the modified Smith predictor",
        blocks: vec![Block::Text("Our model of the stage (parameters the text does not give are documented in nmp::delay::pneumatic); the dissertation's figures are measurements on its hardware.".into())],
    };
    let p = StageParams::default();
    let cfgs = configurations(&p).map_err(err)?;
    let spec = ScanSpec::default();
    let hw = "dissertation: measured on the hardware";
    let mut rows = vec![];
    // Fig. 7.4: valve command to chamber pressure
    let step = valve_step(&p, 0.2, 0.06).map_err(err)?;
    rows.push(row(
        "Fig. 7.4",
        "delay from valve command to pressure (asymptotic ramp)",
        Some(FIG_7_4_DELAY),
        Some(step.apparent_delay_s),
        "s",
        "ours: the valve low-pass of (8.29) behind a 6.21 ms pure delay, stepped in continuous time",
    ));
    rep.figure(
        &mut sec,
        "fig7_4_valve_step.svg",
        "Fig. 7.4: chamber 1's pressure after the supply valve command steps to 20 % at t = 0 (stage held at the centre); the asymptote of the ramp crosses the start at the apparent delay (10.00 ms).",
        lines_svg(
            "Valve step response",
            "time [ms]",
            "P - P_set [kPa]",
            &[
                Series::new(
                    "pressure",
                    step.t.iter().map(|t| t * 1e3).collect(),
                    step.p.iter().map(|v| (v - p.set_pressure) * 1e-3).collect(),
                ),
                Series::new(
                    "asymptotic ramp",
                    vec![step.apparent_delay_s * 1e3, 60.0],
                    vec![0.0, step.ramp_pa_per_s * (0.06 - step.apparent_delay_s) * 1e-3],
                ),
            ],
            (Scale::Linear, Scale::Linear),
        ),
    )?;
    for (c, d) in cfgs.iter().zip(&TABLE_7_1) {
        rows.push(row(
            "7.1",
            &format!("{}: gain crossover of the phase margin", c.name),
            Some(d.phase_margin_hz),
            Some(c.pressure_loop.phase_margin_hz),
            "Hz",
            "the design target",
        ));
        rows.push(row(
            "7.1",
            &format!("{}: phase crossover of the gain margin", c.name),
            Some(d.gain_margin_hz),
            Some(c.pressure_loop.gain_margin_hz),
            "Hz",
            "with 10 ms from command to pressure the phase crosses -180° lower than on the hardware",
        ));
        rows.push(row(
            "7.1",
            &format!("{}: pressure loop -90° bandwidth", c.name),
            Some(d.bandwidth_hz),
            Some(c.pressure_loop.bandwidth_hz),
            "Hz",
            hw,
        ));
        rows.push(row(
            "7.1",
            &format!("{}: phase margin", c.name),
            Some(d.phase_margin_deg),
            Some(c.pressure_loop.phase_margin_deg),
            "deg",
            "the design target",
        ));
        rows.push(row(
            "7.1",
            &format!("{}: gain margin", c.name),
            Some(d.gain_margin_db),
            Some(c.pressure_loop.gain_margin_db),
            "dB",
            "the printed margin is the target; ours is the most any PI + lead gives at the printed crossover",
        ));
    }
    for (c, d) in cfgs.iter().zip(&TABLE_7_2) {
        rows.push(row(
            "7.2",
            &format!("{}: position gain crossover", c.name),
            Some(d.phase_margin_hz),
            Some(c.position_loop.phase_margin_hz),
            "Hz",
            if c.name == "conv" {
                "out of reach at 22° behind our 8 Hz pressure loop: the highest crossover with the printed gain margin"
            } else if c.name == "prop" {
                "Conv's controller on the faster pressure loop"
            } else {
                "the design target"
            },
        ));
        let (pm, gm, bw) = (d.phase_margin_deg, d.gain_margin_db, d.bandwidth_hz);
        rows.push(row(
            "7.2",
            &format!("{}: position phase margin", c.name),
            Some(pm),
            Some(c.position_loop.phase_margin_deg),
            "deg",
            hw,
        ));
        rows.push(row(
            "7.2",
            &format!("{}: position gain margin", c.name),
            Some(gm),
            Some(c.position_loop.gain_margin_db),
            "dB",
            hw,
        ));
        rows.push(row(
            "7.2",
            &format!("{}: position -90° bandwidth", c.name),
            Some(bw),
            Some(c.position_loop.bandwidth_hz),
            "Hz",
            hw,
        ));
    }
    let freqs = nmp::lti::logspace(0.1, 200.0, 400);
    let mut gain = Vec::new();
    for c in cfgs.iter().take(2) {
        let g: Vec<f64> = freqs
            .iter()
            .map(|f| {
                20.0 * c
                    .pressure_response(
                        &p.valve,
                        num_complex::Complex64::new(0.0, 2.0 * std::f64::consts::PI * f),
                    )
                    .norm()
                    .log10()
            })
            .collect();
        gain.push(Series::new(c.name, freqs.clone(), g));
    }
    rep.figure(&mut sec, "fig7_10_pressure_loop.svg", "Fig. 7.10: gain of the pressure loop f̂/f_ref (7.10), Conv and Prop (with the modified Smith predictor).",
        lines_svg("Pressure loop f̂/f_ref", "frequency [Hz]", "gain [dB]", &gain, (Scale::Log, Scale::Linear)))?;
    let mut series = Vec::new();
    for (c, d) in cfgs.iter().zip(&TABLE_7_3) {
        let (mx, sd) = (d.max_error, d.std_error);
        let run = scan(&p, c, &spec).map_err(err)?;
        rows.push(row(
            "7.3",
            &format!("{}: maximum tracking error", c.name),
            Some(mx),
            Some(run.max_error),
            "m",
            hw,
        ));
        rows.push(row(
            "7.3",
            &format!("{}: standard deviation of the error", c.name),
            Some(sd),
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
        series.push(Series::new(
            c.name,
            run.t.iter().step_by(4).copied().collect(),
            e.iter().step_by(4).copied().collect(),
        ));
    }
    sec.blocks
        .push(Block::Table("Fig. 7.4 and Tables 7.1-7.3".into(), rows));
    let notes: Vec<String> = cfgs
        .iter()
        .flat_map(|c| c.notes.iter().map(move |n| format!("{}, {n}", c.name)))
        .collect();
    sec.blocks.push(Block::Text(format!(
        "How the designs met the printed targets (the printed phase margin at the printed crossover, the largest gain margin there): {}.",
        notes.join("; ")
    )));
    // Fig. 7.7: Nyquist diagram of the pressure loop with the PI of 14 Hz nominal bandwidth,
    // without and with the modified Smith predictor (K = 0.4)
    let wc = 2.0 * std::f64::consts::PI * 14.0;
    let pred = Predictor::modified(0.4);
    let mut nyq = Vec::new();
    for (name, with) in [
        ("without predictor", false),
        ("modified Smith predictor, K = 0.4", true),
    ] {
        let (mut re, mut im) = (Vec::new(), Vec::new());
        for f in nmp::lti::logspace(2.0, 300.0, 1500) {
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            let c = nmp::delay::wave::pi_lead(wc, 1.0, s);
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
        nyq.push(Series::new(name, re, im));
    }
    let circle: Vec<f64> = (0..=200)
        .map(|k| 2.0 * std::f64::consts::PI * k as f64 / 200.0)
        .collect();
    nyq.push(Series::new(
        "unit circle",
        circle.iter().map(|a| a.cos()).collect(),
        circle.iter().map(|a| a.sin()).collect(),
    ));
    nyq.push(Series::new("-1", vec![-1.05, -0.95], vec![0.0, 0.0]));
    rep.figure(
        &mut sec,
        "fig7_7_nyquist.svg",
        "Fig. 7.7: Nyquist diagram of the pressure loop (where |L| ≤ 3, up to 300 Hz) with a PI of 14 Hz nominal bandwidth, ω_c (s + ω_c/4)/s, on our plant (10 ms from command to pressure), without and with the modified Smith predictor (K = 0.4, ε = 2π rad/s, τ_n = 10 ms); the predictor pulls the curve away from -1.",
        lines_svg(
            "Pressure loop, PI at 14 Hz",
            "Re L",
            "Im L",
            &nyq,
            (Scale::Linear, Scale::Linear),
        ),
    )?;
    rep.figure(
        &mut sec,
        "fig7_12_scan_error.svg",
        "Fig. 7.12(d): tracking error of the scan, Conv, Prop and Prop2.",
        lines_svg(
            "Scan tracking error",
            "time [s]",
            "x_ref - x [µm]",
            &series,
            (Scale::Linear, Scale::Linear),
        ),
    )?;
    Ok(sec)
}

fn chapter8(rep: &mut Report) -> CliResult<Section> {
    use nmp::delay::wave::{LoopOptions, WaveModel, WaveParams};
    let mut sec = Section {
        id: "ch8",
        title: "Chapter 8: damped acoustic wave model and wave cancellation filter",
        blocks: vec![Block::Text("Table 8.2's parameters; the frequency responses of (8.25), (8.30), (8.34) and the shaped model, and the discrete-time pressure loop of Fig. 8.15 with and without the filter.".into())],
    };
    let mut rows = Vec::new();
    for l in [2.2, 1.2] {
        let m = WaveModel::new(
            WaveParams {
                length: l,
                ..WaveParams::default()
            },
            0.0,
        )
        .map_err(err)?;
        let resp = m.response(1.0, 500.0, 600).map_err(err)?;
        let f: Vec<f64> = resp.iter().map(|p| p.hz).collect();
        let series = vec![
            Series::new(
                "G_wv (8.25)",
                f.clone(),
                resp.iter().map(|p| p.g_wv_db).collect(),
            ),
            Series::new(
                "plant (8.30)",
                f.clone(),
                resp.iter().map(|p| p.plant_db).collect(),
            ),
            Series::new(
                "C_wcf (8.34)",
                f.clone(),
                resp.iter().map(|p| p.wcf_db).collect(),
            ),
            Series::new(
                "C_wcf G_wv",
                f.clone(),
                resp.iter().map(|p| p.shaped_db).collect(),
            ),
        ];
        let file = format!("fig8_wave_L{}.svg", (l * 10.0) as i32);
        rep.figure(
            &mut sec,
            &file,
            &format!("Figs. 8.5-8.14: gains at L = {l} m, x = 0."),
            lines_svg(
                &format!("Wave model, L = {l} m, x = 0"),
                "frequency [Hz]",
                "gain [dB]",
                &series,
                (Scale::Log, Scale::Linear),
            ),
        )?;
        for (k, md) in m.modes(3).iter().enumerate() {
            let want = (k + 1) as f64 * 343.4 / (2.0 * l);
            rows.push(row(
                "8.3",
                &format!("L = {l} m: mode {} frequency", k + 1),
                Some(want),
                Some(md.damped_hz),
                "Hz",
                "k c0/(2L) of the undamped model",
            ));
        }
    }
    // parameter dependencies (Figs. 8.10-8.13): sensor position, k1, k2
    let gain_of = |params: WaveParams, x: f64| -> CliResult<(Vec<f64>, Vec<f64>)> {
        let m = WaveModel::new(params, x).map_err(err)?;
        let r = m.response(1.0, 500.0, 600).map_err(err)?;
        Ok((
            r.iter().map(|p| p.hz).collect(),
            r.iter().map(|p| p.g_wv_db).collect(),
        ))
    };
    let base = WaveParams::default();
    let mut by_x = Vec::new();
    for frac in [0.0, 0.25, 0.5, 1.0] {
        let (f, g) = gain_of(base, frac * base.length)?;
        by_x.push(Series::new(format!("x = {frac} L"), f, g));
    }
    rep.figure(&mut sec, "fig8_11_position.svg", "Fig. 8.11: the sensor position moves the anti-resonances (L = 2.2 m); at x = L/2 they fall on the odd modes.",
        lines_svg("G_wv against sensor position", "frequency [Hz]", "gain [dB]", &by_x, (Scale::Log, Scale::Linear)))?;
    let mut by_k = Vec::new();
    for (k1, k2) in [
        (0.8, 0.92),
        (0.92, 0.92),
        (0.97, 0.92),
        (0.92, 0.8),
        (0.92, 0.97),
    ] {
        let (f, g) = gain_of(WaveParams { k1, k2, ..base }, 0.25 * base.length)?;
        by_k.push(Series::new(format!("k1 = {k1}, k2 = {k2}"), f, g));
    }
    rep.figure(&mut sec, "fig8_12_damping.svg", "Figs. 8.12-8.13: k1 sets the depth of the resonances, k2 that of the anti-resonances (L = 2.2 m, x = 0.25 L).",
        lines_svg("G_wv against k1 and k2", "frequency [Hz]", "gain [dB]", &by_k, (Scale::Log, Scale::Linear)))?;
    // the experiments' sensor position (Figs. 8.8, 8.17): x = 0.1 L
    let x_exp = 0.1 * WaveParams::default().length;
    let m = WaveModel::new(WaveParams::default(), x_exp).map_err(err)?;
    let lp = m.pressure_loop(&LoopOptions::default()).map_err(err)?;
    for (what, v) in [
        ("without", lp.max_crossover_without_wcf_hz),
        ("with", lp.max_crossover_with_wcf_hz),
    ] {
        rows.push(row(
            "Fig. 8.17",
            &format!("highest PI crossover {what} the WCF (6 dB gain margin)"),
            None,
            v,
            "Hz",
            "the dissertation shows the closed loop only as a figure; PI + lead, L = 2.2 m, x = 0.1 L",
        ));
    }
    for (pr, hw) in m
        .peak_removal(3)
        .iter()
        .zip(nmp::delay::wave::FIG_8_14_D_DB)
    {
        rows.push(row("Fig. 8.14(d)", &format!("mode {} peak brought down to 1/s by the WCF", pr.mode), Some(hw), Some(pr.removal_db), "dB",
            "dissertation: measured shaping on the hardware; ours: Fig. 8.14(b), the filter on the model (8.25) it was built from, x = 0.1 L"));
    }
    for md in &lp.modes {
        rows.push(row("8.5", &format!("mode {}: error-spectrum attenuation in the simulated loop", md.mode), None, Some(md.attenuation_db), "dB",
            "a simulation in which the filter inverts the model it was built from: no hardware counterpart"));
    }
    sec.blocks
        .push(Block::Table("Modes and mode attenuation".into(), rows));
    let every = 10;
    let t: Vec<f64> = lp.t.iter().step_by(every).copied().collect();
    let pick = |v: &[f64]| -> Vec<f64> { v.iter().step_by(every).map(|p| p * 1e-3).collect() };
    rep.figure(&mut sec, "fig8_16_step.svg", "Fig. 8.16: pressure step responses with and without the wave cancellation filter (PI + lead, L = 2.2 m, x = 0.1 L).",
        lines_svg("Pressure step response", "time [s]", "pressure [kPa]", &[
            Series::new("reference", t.clone(), pick(&lp.reference)),
            Series::new("without WCF", t.clone(), pick(&lp.without_wcf)),
            Series::new("with WCF", t, pick(&lp.with_wcf)),
        ], (Scale::Linear, Scale::Linear)))?;
    let f: Vec<f64> = lp.spectrum.iter().map(|p| p.hz).collect();
    rep.figure(
        &mut sec,
        "fig8_16_spectrum.svg",
        "Fig. 8.16(c): spectrum of the pressure error.",
        lines_svg(
            "Pressure error spectrum",
            "frequency [Hz]",
            "|E| [dB re 1 Pa]",
            &[
                Series::new(
                    "without WCF",
                    f.clone(),
                    lp.spectrum.iter().map(|p| p.without_wcf_db).collect(),
                ),
                Series::new(
                    "with WCF",
                    f,
                    lp.spectrum.iter().map(|p| p.with_wcf_db).collect(),
                ),
            ],
            (Scale::Linear, Scale::Linear),
        ),
    )?;
    Ok(sec)
}

/// The tracking-error and input plots of a set of designs on one problem.
fn trace_figures(
    rep: &mut Report,
    sec: &mut Section,
    p: &Problem,
    ffs: &[nmp::ff::Feedforward],
    fb: &nmp::control::PidDesign,
    prefix: &str,
    caption: &str,
) -> CliResult {
    let mut err_series = Vec::new();
    let mut u_series = Vec::new();
    let mut y_series = Vec::new();
    for ff in ffs {
        let tr = simulate(p, ff, &SimOptions::with_feedback(fb)).map_err(err)?;
        let dt = tr.ts / tr.substeps as f64;
        let t: Vec<f64> = (0..tr.y_fine.len())
            .map(|j| tr.k0 as f64 * tr.ts + j as f64 * dt)
            .collect();
        let e: Vec<f64> = tr
            .y_fine
            .iter()
            .zip(&tr.r_fine)
            .map(|(y, r)| (r - y).abs())
            .collect();
        let every = (t.len() / 3000).max(1);
        err_series.push(Series::new(
            ff.method.name(),
            t.iter().step_by(every).copied().collect(),
            e.iter().step_by(every).copied().collect(),
        ));
        if y_series.is_empty() {
            y_series.push(Series::new(
                "reference",
                t.iter().step_by(every).copied().collect(),
                tr.r_fine.iter().step_by(every).copied().collect(),
            ));
        }
        y_series.push(Series::new(
            ff.method.name(),
            t.iter().step_by(every).copied().collect(),
            tr.y_fine.iter().step_by(every).copied().collect(),
        ));
        let tu: Vec<f64> = (0..tr.u_ff.len()).map(|i| tr.time(i)).collect();
        let u: Vec<f64> = tr.u_ff.iter().zip(&tr.u_fb).map(|(a, b)| a + b).collect();
        u_series.push(Series::new(ff.method.name(), tu, u));
    }
    let units = p.plant.units();
    rep.figure(
        sec,
        &format!("{prefix}_outputs.svg"),
        &format!("{caption}reference and output y on the intersample grid, per method."),
        lines_svg(
            &format!("Reference and output, {}", p.plant.name()),
            "time [s]",
            &format!("y [{}]", units.output),
            &y_series,
            (Scale::Linear, Scale::Linear),
        ),
    )?;
    rep.figure(
        sec,
        &format!("{prefix}_errors.svg"),
        &format!(
            "{caption}tracking error |r - y| on the intersample grid, per method (log scale)."
        ),
        lines_svg(
            &format!("Tracking error, {}", p.plant.name()),
            "time [s]",
            &format!("|r - y| [{}]", units.output),
            &err_series,
            (Scale::Linear, Scale::Log),
        ),
    )?;
    rep.figure(
        sec,
        &format!("{prefix}_inputs.svg"),
        &format!("{caption}plant input u = u_ff + u_fb per method."),
        lines_svg(
            &format!("Plant input, {}", p.plant.name()),
            "time [s]",
            &format!("u [{}]", units.input),
            &u_series,
            (Scale::Linear, Scale::Linear),
        ),
    )?;
    Ok(())
}

/// `nmp compare --report DIR`: the comparison's page (table, error and input plots).
pub fn compare_report(
    dir: &Path,
    p: &Problem,
    traj: &str,
    rows: &[super::sim::Row],
    skipped: &[super::sim::Skipped],
    fb: &nmp::control::PidDesign,
    dissertation: &dyn Fn(Method) -> Option<f64>,
) -> CliResult {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!(
            "--report '{}' exists and is not a directory",
            dir.display()
        )));
    }
    let mut rep = Report {
        sections: Vec::new(),
        figures: Vec::new(),
    };
    let mut sec = Section {
        id: "compare",
        title: "Comparison of feedforward methods",
        blocks: vec![Block::Text(format!(
            "{} with {traj}, Tu = {} s, PID feedback: {:.1}° phase margin at {:.2} Hz.",
            p.plant.name(),
            p.ts,
            fb.margins.phase_margin_deg.unwrap_or(f64::NAN),
            fb.margins.gain_crossover_rad_s.unwrap_or(f64::NAN) / (2.0 * std::f64::consts::PI)
        ))],
    };
    let unit = p.plant.units().output.clone();
    let mut table = Vec::new();
    for r in rows {
        let m = r.ff.method;
        table.push(row(
            "compare",
            &format!("{} max |e| at the samples", m.name()),
            dissertation(m),
            Some(r.metrics.max_error_samples),
            &unit,
            &format!(
                "intersample {:.4e}, peak |u| {:.4e}, preactuation {:.4} s",
                r.metrics.max_error_intersample, r.metrics.max_abs_input, r.ff.preactuation_time
            ),
        ));
    }
    for (m, why) in skipped {
        table.push(row(
            "compare",
            &format!("{} (not run)", m.name()),
            None,
            None,
            &unit,
            why,
        ));
    }
    sec.blocks.push(Block::Table(
        "Largest tracking error per method".into(),
        table,
    ));
    let ffs: Vec<nmp::ff::Feedforward> = rows.iter().map(|r| r.ff.clone()).collect();
    trace_figures(&mut rep, &mut sec, p, &ffs, fb, "compare", "")?;
    rep.sections.push(sec);
    let all: Vec<TableRow> = rep
        .sections
        .iter()
        .flat_map(|s| s.blocks.iter())
        .flat_map(|b| match b {
            Block::Table(_, r) => r.clone(),
            _ => Vec::new(),
        })
        .collect();
    write_report(dir, &rep, &all)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x != 0.0 && (x.abs() < 0.1 || x.abs() >= 1e5) => format!("{x:.4e}"),
        Some(x) => format!("{x:.4}"),
        None => "—".into(),
    }
}

fn html(sections: &[Section]) -> String {
    let mut h = String::from(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>nmp reproduce</title>
<style>
body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222;background:#fff}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #bbb;padding:3px 6px}
th{background:#eee}td.n{text-align:right;font-family:monospace;white-space:nowrap}figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}
nav a{margin-right:1em}
</style></head><body>
<h1>nmp: reproducing <em>High-Precision Motion Control for Nonminimum Phase Systems</em></h1>
<p>Generated by <code>nmp reproduce</code>. Every table row puts the dissertation's value beside ours; the note says where the dissertation's figure comes from a model or hardware we do not have.</p>
<nav>"#,
    );
    for s in sections {
        let _ = write!(
            h,
            r##"<a href="#{}">{}</a>"##,
            s.id,
            esc(s.title.split(':').next().unwrap_or(s.title))
        );
    }
    h.push_str("</nav>\n");
    for s in sections {
        let _ = writeln!(h, r#"<section id="{}"><h2>{}</h2>"#, s.id, esc(s.title));
        for b in &s.blocks {
            match b {
                Block::Text(t) => {
                    let _ = writeln!(h, "<p>{}</p>", esc(t));
                }
                Block::Figure(file, cap) => {
                    let _ = writeln!(
                        h,
                        r#"<figure><img src="{file}" alt="{}"><figcaption>{}</figcaption></figure>"#,
                        esc(cap),
                        esc(cap)
                    );
                }
                Block::Table(cap, rows) => {
                    let _ = writeln!(
                        h,
                        "<table><caption>{}</caption><tr><th>table</th><th>quantity</th><th>dissertation</th><th>ours</th><th>unit</th><th>difference</th><th>note</th></tr>",
                        esc(cap)
                    );
                    for r in rows {
                        let diff = r
                            .difference_relative
                            .map(|d| format!("{:+.1} %", 100.0 * d))
                            .unwrap_or_else(|| "—".into());
                        let _ = writeln!(
                            h,
                            r#"<tr><td>{}</td><td>{}</td><td class="n">{}</td><td class="n">{}</td><td>{}</td><td class="n">{}</td><td>{}</td></tr>"#,
                            esc(&r.table),
                            esc(&r.quantity),
                            num(r.dissertation),
                            num(r.ours),
                            esc(&r.unit),
                            diff,
                            esc(&r.note)
                        );
                    }
                    h.push_str("</table>\n");
                }
            }
        }
        h.push_str("</section>\n");
    }
    h.push_str(r#"<script>
window.addEventListener('error', function (e) {
  document.body.setAttribute('data-js-errors', (document.body.getAttribute('data-js-errors') || '') + ' ' + e.message);
});
window.addEventListener('load', function () {
  var imgs = document.querySelectorAll('img');
  var bad = [];
  imgs.forEach(function (i) { if (!i.complete || i.naturalWidth === 0) bad.push(i.getAttribute('src')); });
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-images-failed', bad.join(' '));
});
</script>
</body></html>
"#);
    h
}

/// Builds the whole report in memory.
fn build(progress: &ProgressBar) -> CliResult<(Report, Vec<TableRow>)> {
    let mut rep = Report {
        sections: Vec::new(),
        figures: Vec::new(),
    };
    type Chapter = fn(&mut Report) -> CliResult<Section>;
    let chapters: [(&str, Chapter); 5] = [
        ("Chapter 2", chapter2),
        ("Chapters 3-5, 9", chapter3to5),
        ("Chapter 6", chapter6),
        ("Chapter 7", chapter7),
        ("Chapter 8", chapter8),
    ];
    for (name, f) in chapters {
        progress.set_message(name);
        let s = f(&mut rep)?;
        rep.sections.push(s);
        progress.inc(1);
    }
    rep.sections.push(Section {
        id: "not-reproduced",
        title: "What is not reproduced",
        blocks: vec![Block::Text(
            "Table 1.2 (plate sizes of display manufacturing) and Table 2.1 (a qualitative comparison of NPZI, ZPETC and ZMETC) hold no experiment; Table 8.1 lists symbols and Table 8.2 the wave-model parameters, which we use as given. Every experimental row (Tables 2.2, 3.1, 7.1-7.3, Fig. 8.14(d)) was measured on the dissertation's hardware, and its simulation rows of Tables 2.2, 3.1 and 9.1-9.3 on identified models it does not print: those rows carry our value on the printed models beside it, with a note.".into(),
        )],
    });
    let rows: Vec<TableRow> = rep
        .sections
        .iter()
        .flat_map(|s| s.blocks.iter())
        .flat_map(|b| match b {
            Block::Table(_, r) => r.clone(),
            _ => Vec::new(),
        })
        .collect();
    Ok((rep, rows))
}

/// Writes the report into `dir` (every file atomically, after everything was computed).
fn write_report(dir: &Path, rep: &Report, rows: &[TableRow]) -> CliResult {
    let results: Value = json!({
        "generated_by": "nmp reproduce",
        "sections": rep.sections.iter().map(|s| json!({"id": s.id, "title": s.title})).collect::<Vec<_>>(),
        "figures": rep.figures.iter().map(|f| f.0.clone()).collect::<Vec<_>>(),
        "rows": rows,
    });
    let text = serde_json::to_string_pretty(&results).map_err(err)?;
    let mut files: Vec<(&str, &[u8])> = rep
        .figures
        .iter()
        .map(|(f, svg)| (f.as_str(), svg.as_bytes()))
        .collect();
    files.push(("results.json", text.as_bytes()));
    let page = html(&rep.sections);
    files.push(("index.html", page.as_bytes()));
    // everything goes into a staging directory beside the target first; only when all files
    // are written are they renamed into place (the whole directory, if it is new), so a failed
    // run leaves neither a half-written file nor a partial report
    let name = dir
        .file_name()
        .ok_or_else(|| CliError::input(format!("'{}' is not a directory path", dir.display())))?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let cannot = |e: std::io::Error| {
        CliError::input(format!(
            "cannot create the report directory '{}': {e}",
            dir.display()
        ))
    };
    if !parent.is_dir() {
        std::fs::create_dir_all(&parent).map_err(cannot)?;
    }
    let stage = parent.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let staged = (|| -> std::io::Result<()> {
        std::fs::create_dir_all(&stage)?;
        for (f, bytes) in &files {
            std::fs::write(stage.join(f), bytes)?;
        }
        if dir.is_dir() {
            for (f, _) in &files {
                std::fs::rename(stage.join(f), dir.join(f))?;
            }
            std::fs::remove_dir(&stage)
        } else {
            std::fs::rename(&stage, dir)
        }
    })();
    if let Err(e) = staged {
        let _ = std::fs::remove_dir_all(&stage);
        return Err(cannot(e));
    }
    Ok(())
}

/// Runs `nmp reproduce`.
pub fn run(a: &ReproduceArgs) -> CliResult {
    // refuse an unusable output path before computing anything
    if a.out.exists() && !a.out.is_dir() {
        return Err(CliError::input(format!(
            "--out '{}' exists and is not a directory",
            a.out.display()
        )));
    }
    let progress = if a.quiet {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new(5);
        pb.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    };
    let start = std::time::Instant::now();
    let (rep, rows) = build(&progress)?;
    progress.finish_and_clear();
    write_report(&a.out, &rep, &rows)?;
    if !a.quiet {
        let compared = rows
            .iter()
            .filter(|r| r.difference_relative.is_some())
            .count();
        println!(
            "nmp reproduce: {} sections, {} figures, {} table rows ({} with the dissertation's value beside ours) in {:.1} s",
            rep.sections.len(),
            rep.figures.len(),
            rows.len(),
            compared,
            start.elapsed().as_secs_f64()
        );
        for r in rows.iter().filter(|r| {
            r.ours.is_some()
                && (r.table == "2.2" || r.table == "7.3" || r.table.starts_with("Fig. 8.14"))
        }) {
            println!(
                "  {:<12} {:<48} dissertation {:>12}  ours {:>12} {}",
                r.table,
                r.quantity,
                num(r.dissertation),
                num(r.ours),
                r.unit
            );
        }
        println!("report: {}", a.out.join("index.html").display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_and_page() {
        let r = row("2.2", "x < y", Some(2.0), Some(3.0), "m", "a & b");
        assert!((r.difference_relative.unwrap() - 0.5).abs() < 1e-15);
        assert!(
            row("2.2", "q", Some(2.0), None, "m", "n")
                .difference_relative
                .is_none()
        );
        let page = html(&[Section {
            id: "s",
            title: "T: t",
            blocks: vec![
                Block::Table("c".into(), vec![r]),
                Block::Figure("f.svg".into(), "cap".into()),
            ],
        }]);
        assert!(page.contains("x &lt; y") && page.contains("a &amp; b"));
        assert!(page.contains(r#"<img src="f.svg""#));
        assert!(page.contains("+50.0 %"));
    }
}
