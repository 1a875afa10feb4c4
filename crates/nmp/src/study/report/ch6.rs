//! Chapter 6: multirate feedforward in modal form (Tables 6.1-6.2, Figs. 6.2-6.7) and its
//! accuracy against the plant order on the embedded high-order test plants.

use super::page::{Chapter, Curve, Plot, ReportRow, Scale, TS, trace_figures};
use crate::Error;
use crate::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use crate::ff::{Method, Problem, design};
use crate::plants::from_spec;
use crate::printed::{TABLE_6_1, TABLE_6_2};
use crate::sim::{SimOptions, metrics, simulate};

/// The condition numbers of the CCF and modal lifts (Table 6.2) and the modal route's error on
/// `ch6` (6.34)-(6.35), case 8 and `test10`-`test24`; Table 6.1 and the traces of Figs. 6.2-6.7
/// on `ch6`.
pub fn chapter6() -> Result<Chapter, Error> {
    let mut sec = Chapter::new(
        "ch6",
        "Chapter 6: multirate feedforward in modal form",
        "The 4th-order example ch6 (6.34)-(6.35) at 400 µs, and the high-order test plants test10-24 of the plant library (examples/test10-24.toml).",
    );
    let mut rows = Vec::new();
    let plants = ["ch6".to_string(), "stage-case8".to_string()]
        .into_iter()
        .chain([10, 12, 16, 20, 24].iter().map(|n| format!("test{n}")));
    let mut orders = Vec::new();
    let mut errs = Vec::new();
    for spec in plants {
        let plant = from_spec(&spec)?;
        let traj = crate::traj::step_spec_for_order(crate::traj::DEFAULT_STEP_SPEC, plant.order());
        let r = crate::traj::from_spec(&traj)?;
        let p = Problem::new(&plant, &r, TS, None)?;
        let name = plant.name().to_string();
        let ccf = design(Method::MrffCcf, &p);
        let modal = design(Method::MrffModal, &p)?;
        let cond_ccf = ccf.as_ref().ok().and_then(|f| f.lifted_condition_number);
        let printed = name == "ch6";
        let (dc, dm) = if printed {
            (Some(TABLE_6_2.0), Some(TABLE_6_2.1))
        } else {
            (None, None)
        };
        let note = if printed {
            "Table 6.2"
        } else {
            "not in the dissertation"
        };
        rows.push(ReportRow::new(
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
        rows.push(ReportRow::new(
            "6.2",
            &format!("{name}: modal lift condition number"),
            dm,
            modal.lifted_condition_number,
            "",
            note,
        ));
        if plant.order() >= 5 {
            let pp = design(Method::Pptc, &p)?;
            let tp = simulate(&p, &pp, &SimOptions::default())?;
            rows.push(ReportRow::new(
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
        let tr = simulate(&p, &modal, &SimOptions::default())?;
        let e2 = tr.max_error_every(2);
        rows.push(ReportRow::new(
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
    sec.table("Tables 6.1-6.2 and accuracy against order", rows);
    // ch6: Table 6.1 and the traces of Figs. 6.2-6.7 from the same three designs
    let ch6 = from_spec("ch6")?;
    let r6 = crate::traj::default_step();
    let p6 = Problem::new(&ch6, &r6, TS, None)?;
    let fb6 = design_pid(&ch6, TS, DEFAULT_PHASE_MARGIN_DEG)?;
    let mut t61 = Vec::new();
    let mut ffs = Vec::new();
    for (m, d) in TABLE_6_1 {
        let ff = design(m, &p6)?;
        let tr = simulate(&p6, &ff, &SimOptions::default())?;
        let x = metrics(&p6, &tr);
        let note =
            "the dissertation's move is not stated with its scale; compare ratios between rows";
        for (what, diss, ours) in [
            ("every T_u", d[0], x.max_error_samples),
            ("every 4 T_u", d[1], tr.max_error_every(4)),
            ("intersample", d[2], x.max_error_intersample),
        ] {
            t61.push(ReportRow::new(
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
    sec.table("Table 6.1 on ch6", t61);
    trace_figures(
        &mut sec,
        &p6,
        &ffs,
        &fb6,
        "fig6_ch6",
        "Figs. 6.2-6.7 on ch6: ",
    )?;
    sec.figure(
        "fig6_order.svg",
        "The modal route's error every 2 samples against the plant order (1.6 mm step).",
        Plot::lines(
            "mrff-modal accuracy against order",
            "plant order",
            "max |r - y| every 2 T_u [m]",
            vec![Curve::new("mrff-modal", orders, errs)],
            (Scale::Linear, Scale::Log),
        ),
    );
    Ok(sec)
}
