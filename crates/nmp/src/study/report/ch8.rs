//! Chapter 8: the damped acoustic wave model of a cylinder and the wave cancellation filter
//! (Figs. 8.5-8.17, Section 8.5).

use super::page::{BodeCurve, Chapter, Curve, Plot, ReportRow, Scale};
use crate::Error;
use crate::acoustic::{LoopOptions, WaveModel, WaveParams, WaveResponse};
use crate::lti::freq::unwrap_deg;
use crate::printed::FIG_8_14_D_DB;

/// A Bode curve of one of the responses of [`WaveModel::response`].
fn wave_curve(
    label: impl Into<String>,
    resp: &[WaveResponse],
    pick: impl Fn(&WaveResponse) -> (f64, f64),
) -> BodeCurve {
    let (db, deg): (Vec<f64>, Vec<f64>) = resp.iter().map(pick).unzip();
    BodeCurve {
        label: label.into(),
        hz: resp.iter().map(|p| p.hz).collect(),
        magnitude_db: db,
        phase_deg: unwrap_deg(&deg),
    }
}

/// Chapter 8 with Table 8.2's parameters: the responses of (8.25), (8.30), (8.34) and the shaped
/// model, their dependence on the sensor position and the damping, and the discrete-time
/// pressure loop of Fig. 8.15 with and without the filter.
pub fn chapter8() -> Result<Chapter, Error> {
    let mut sec = Chapter::new(
        "ch8",
        "Chapter 8: damped acoustic wave model and wave cancellation filter",
        "Table 8.2's parameters; the frequency responses of (8.25), (8.30), (8.34) and the shaped model, and the discrete-time pressure loop of Fig. 8.15 with and without the filter.",
    );
    let mut rows = Vec::new();
    for l in [2.2, 1.2] {
        let m = WaveModel::new(
            WaveParams {
                length: l,
                ..WaveParams::default()
            },
            0.0,
        )?;
        let resp = m.response(1.0, 500.0, 600)?;
        let curves = vec![
            wave_curve("G_wv (8.25)", &resp, |p| (p.g_wv_db, p.g_wv_deg)),
            wave_curve("plant (8.30)", &resp, |p| (p.plant_db, p.plant_deg)),
            wave_curve("C_wcf (8.34)", &resp, |p| (p.wcf_db, p.wcf_deg)),
            wave_curve("C_wcf G_wv", &resp, |p| (p.shaped_db, p.shaped_deg)),
        ];
        sec.figure(
            format!("fig8_wave_L{}.svg", (l * 10.0) as i32),
            format!("Figs. 8.5-8.14: Bode plots at L = {l} m, x = 0."),
            Plot::Bode {
                title: format!("Wave model, L = {l} m, x = 0"),
                curves,
            },
        );
        for (k, md) in m.modes(3).iter().enumerate() {
            let want = (k + 1) as f64 * 343.4 / (2.0 * l);
            rows.push(ReportRow::new(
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
    let g_wv = |label: String, params: WaveParams, x: f64| -> Result<BodeCurve, Error> {
        let r = WaveModel::new(params, x)?.response(1.0, 500.0, 600)?;
        Ok(wave_curve(label, &r, |p| (p.g_wv_db, p.g_wv_deg)))
    };
    let base = WaveParams::default();
    let by_x = [0.0, 0.25, 0.5, 1.0]
        .into_iter()
        .map(|frac| g_wv(format!("x = {frac} L"), base, frac * base.length))
        .collect::<Result<Vec<_>, _>>()?;
    sec.figure(
        "fig8_11_position.svg",
        "Fig. 8.11: the sensor position moves the anti-resonances (L = 2.2 m); at x = L/2 they fall on the odd modes.",
        Plot::Bode {
            title: "G_wv against sensor position".into(),
            curves: by_x,
        },
    );
    let by_k = [
        (0.8, 0.92),
        (0.92, 0.92),
        (0.97, 0.92),
        (0.92, 0.8),
        (0.92, 0.97),
    ]
    .into_iter()
    .map(|(k1, k2)| {
        g_wv(
            format!("k1 = {k1}, k2 = {k2}"),
            WaveParams { k1, k2, ..base },
            0.25 * base.length,
        )
    })
    .collect::<Result<Vec<_>, _>>()?;
    sec.figure(
        "fig8_12_damping.svg",
        "Figs. 8.12-8.13: k1 sets the depth of the resonances, k2 that of the anti-resonances (L = 2.2 m, x = 0.25 L).",
        Plot::Bode {
            title: "G_wv against k1 and k2".into(),
            curves: by_k,
        },
    );
    // the experiments' sensor position (Figs. 8.8, 8.17): x = 0.1 L
    let m = WaveModel::new(WaveParams::default(), 0.1 * base.length)?;
    let lp = m.pressure_loop(&LoopOptions::default())?;
    for (what, v) in [
        ("without", lp.max_crossover_without_wcf_hz),
        ("with", lp.max_crossover_with_wcf_hz),
    ] {
        rows.push(ReportRow::new(
            "Fig. 8.17",
            &format!("highest PI crossover {what} the WCF (6 dB gain margin)"),
            None,
            v,
            "Hz",
            "the dissertation shows the closed loop only as a figure; PI + lead, L = 2.2 m, x = 0.1 L",
        ));
    }
    for (pr, hw) in m.peak_removal(3).iter().zip(FIG_8_14_D_DB) {
        rows.push(ReportRow::new("Fig. 8.14(d)", &format!("mode {} peak brought down to 1/s by the WCF", pr.mode), Some(hw), Some(pr.removal_db), "dB",
            "dissertation: measured shaping on the hardware; ours: Fig. 8.14(b), the filter on the model (8.25) it was built from, x = 0.1 L"));
    }
    for md in &lp.modes {
        rows.push(ReportRow::new("8.5", &format!("mode {}: error-spectrum attenuation in the simulated loop", md.mode), None, Some(md.attenuation_db), "dB",
            "a simulation in which the filter inverts the model it was built from: no hardware counterpart"));
    }
    sec.table("Modes and mode attenuation", rows);
    let every = 10;
    let t: Vec<f64> = lp.t.iter().step_by(every).copied().collect();
    let kpa = |v: &[f64]| -> Vec<f64> { v.iter().step_by(every).map(|p| p * 1e-3).collect() };
    sec.figure(
        "fig8_16_step.svg",
        "Fig. 8.16: pressure step responses with and without the wave cancellation filter (PI + lead, L = 2.2 m, x = 0.1 L).",
        Plot::lines(
            "Pressure step response",
            "time [s]",
            "pressure [kPa]",
            vec![
                Curve::new("reference", t.clone(), kpa(&lp.reference)),
                Curve::new("without WCF", t.clone(), kpa(&lp.without_wcf)),
                Curve::new("with WCF", t, kpa(&lp.with_wcf)),
            ],
            (Scale::Linear, Scale::Linear),
        ),
    );
    let f: Vec<f64> = lp.spectrum.iter().map(|p| p.hz).collect();
    sec.figure(
        "fig8_16_spectrum.svg",
        "Fig. 8.16(c): spectrum of the pressure error.",
        Plot::lines(
            "Pressure error spectrum",
            "frequency [Hz]",
            "|E| [dB re 1 Pa]",
            vec![
                Curve::new(
                    "without WCF",
                    f.clone(),
                    lp.spectrum.iter().map(|p| p.without_wcf_db).collect(),
                ),
                Curve::new(
                    "with WCF",
                    f,
                    lp.spectrum.iter().map(|p| p.with_wcf_db).collect(),
                ),
            ],
            (Scale::Linear, Scale::Linear),
        ),
    );
    Ok(sec)
}
