//! Chapter 2: PPTC against the classic single-rate inverses on the fine stage (Table 2.2, Table
//! 1.1, Figs. 2.5-2.18).

use super::page::{
    BodeCurve, Chapter, Curve, Plot, ReportRow, Scale, TS, margins_text, trace_figures,
};
use crate::Error;
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use crate::ff::{Method, Problem, design, stateref::StableInverse};
use crate::plants::from_spec;
use crate::printed::{TABLE_2_2_EXPERIMENT, TABLE_2_2_SIM, table_1_1};
use crate::sim::{SimOptions, metrics, simulate};

/// Chapter 2's experiments: the Bode plot of the eight cases (2.41)-(2.56) (Fig. 2.7), Table
/// 2.2 on case 8 with its traces (Figs. 2.8-2.15), Table 1.1, the z-plane of case 8 (Fig. 2.18)
/// and the state trajectory by stable inversion (Figs. 2.5-2.6).
pub fn chapter2() -> Result<Chapter, Error> {
    let mut sec = Chapter::new(
        "ch2",
        "Chapter 2: PPTC against the classic single-rate inverses",
        "The eight fine-stage cases (2.41)-(2.56) and the comparison of Table 2.2 on case 8 (two unstable zeros): the dissertation's 1.6 mm step in 50 ms (degree 15), Tu = 400 µs, the PID designed for 37° phase margin. The dissertation's Table 2.2 comes from its identified 8th-order model, which it does not print; ours from the printed 5th-order case 8.",
    );
    // Fig. 2.7: Bode plot of the eight cases
    let freqs = crate::lti::logspace(1.0, 1000.0, 300);
    let mut curves = Vec::new();
    for k in 1..=8 {
        let p = from_spec(&format!("stage-case{k}"))?;
        let g: Vec<_> = freqs
            .iter()
            .map(|f| p.tf().freq_response(std::f64::consts::TAU * f))
            .collect();
        curves.push(BodeCurve::of_response(
            format!("case {k}"),
            freqs.clone(),
            &g,
        ));
    }
    sec.figure(
        "fig2_7_bode_cases.svg",
        "Fig. 2.7: Bode plot of the eight cases (2.41)-(2.56).",
        Plot::Bode {
            title: "Eight cases of the fine stage".into(),
            curves,
        },
    );
    // Table 2.2
    let plant = from_spec("stage-case8")?;
    let r = crate::traj::default_step();
    let p = Problem::new(&plant, &r, TS, None)?;
    let fb = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG)?;
    let mut rows = Vec::new();
    let mut ffs = Vec::new();
    for (m, diss) in TABLE_2_2_SIM {
        let ff = design(m, &p)?;
        let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb))?;
        let x = metrics(&p, &tr);
        rows.push(ReportRow::new(
            "2.2",
            &format!("{} max |e| (simulation)", m.name()),
            Some(diss),
            Some(x.table_error(m)),
            "m",
            "dissertation: identified 8th-order model (not printed); ours: case 8 (2.56)",
        ));
        ffs.push(ff);
    }
    sec.table("Table 2.2: largest tracking error in simulation", rows);
    let hw = "experiment on the dissertation's hardware: not reproducible by simulation";
    let exp = TABLE_2_2_EXPERIMENT
        .iter()
        .map(|(m, v)| {
            ReportRow::new(
                "2.2",
                &format!("{} max |e| (experiment)", m.name()),
                Some(*v),
                None,
                "m",
                hw,
            )
        })
        .collect();
    sec.table("Table 2.2: experiment row", exp);
    // Table 1.1: zeros of the Euler-Frobenius polynomials
    let mut ef = Vec::new();
    for (r, want) in table_1_1() {
        let mut z: Vec<f64> = crate::lti::c2d::euler_frobenius(r)?
            .roots()?
            .iter()
            .map(|z| z.re)
            .collect();
        z.sort_by(|a, b| a.total_cmp(b));
        for (k, (w, o)) in want.iter().zip(&z).enumerate() {
            ef.push(ReportRow::new(
                "1.1",
                &format!("relative order {r}: zero {}", k + 1),
                Some(*w),
                Some(*o),
                "",
                "limit of the discretization zeros for T → 0",
            ));
        }
    }
    sec.table("Table 1.1: zeros of the Euler-Frobenius polynomials", ef);
    let zd = crate::lti::c2d_zoh_zpk(&plant.tf().to_zpk()?, TS)?;
    let pts = |v: &[num_complex::Complex64]| v.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>();
    sec.figure(
        "fig2_18_pole_zero.svg",
        "Fig. 2.18 style: poles and zeros of case 8 sampled with ZOH at 400 µs (the unstable intrinsic zeros outside the unit circle, and the discretization zeros).",
        Plot::PoleZero {
            title: "stage-case8, ZOH at 400 µs".into(),
            poles: pts(zd.poles()),
            zeros: pts(zd.zeros()),
        },
    );
    trace_figures(&mut sec, &p, &ffs, &fb, "fig2_8", "Figs. 2.8-2.15: ")?;
    // the state trajectory by stable inversion and time-axis reversal (2.28): x_ccf = [x1, x1', …]
    let n = plant.order();
    let inv = StableInverse::new(plant.tf(), n)?;
    let (t0, h, len) = (-0.2, 2e-4, 2251);
    let grid = inv.evaluate(&r, t0, h, len, n)?;
    let t: Vec<f64> = (0..len).map(|k| grid.time(k)).collect();
    let mut xs = Vec::new();
    for j in 0..n {
        let v: Vec<f64> = (0..len).map(|k| grid.at(k)[j]).collect();
        let peak = v
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        xs.push(Curve::new(
            format!("x{} / {:.2e}", j + 1, peak),
            t.clone(),
            v.iter().map(|x| x / peak).collect(),
        ));
    }
    sec.figure(
        "fig2_5_state_trajectory.svg",
        "Figs. 2.5-2.6: the state trajectory of case 8 by stable inversion with time-axis reversal (2.28), each state scaled by its peak: it starts before the motion (preactuation) because of the unstable zeros.",
        Plot::lines(
            "State trajectory, stage-case8",
            "time [s]",
            "x_i / max |x_i|",
            xs,
            (Scale::Linear, Scale::Linear),
        ),
    );
    sec.text(format!(
        "PID: {}, gain margin {:.1} dB.",
        margins_text(&fb),
        fb.margins.gain_margin_db.unwrap_or(f64::NAN)
    ));
    // Table 2.2's method order is the registry's: a method added there shows up here
    debug_assert!(TABLE_2_2_SIM.iter().all(|(m, _)| Method::ALL.contains(m)));
    Ok(sec)
}
