//! The weightings of `nmp fit` compared on held-out lines (the figures of `nmp::ident`'s module
//! docs): the measured rig's load and motor sides, and synthetic lines of known models
//! whose noise grows towards the band's ends (as a measured rig's does).
//!
//! ```text
//! cargo run --release -p nmp --example fit_weights [PATH/TO/multisine_a.csv]
//! ```

use nmp::ident::{FitData, FitOptions, FrfOptions, Record, Weighting, fit, frf};
use nmp::lti::{Continuous, Zpk};
use num_complex::Complex64;
use std::f64::consts::TAU;

fn c(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

/// A deterministic normal generator (SplitMix64, Box-Muller).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (TAU * self.uniform()).cos()
    }
}

fn pair(hz: f64, zeta: f64) -> [Complex64; 2] {
    let w = TAU * hz;
    let wd = w * (1.0 - zeta * zeta).sqrt();
    [c(-zeta * w, wd), c(-zeta * w, -wd)]
}

/// Lines 11-250 Hz of `truth` behind `delay`: a period-to-period noise of 1 % stated with the
/// lines, and an unstated distortion of `distortion(f)` (relative RMS) on top.
fn synthetic(truth: &Zpk<Continuous>, delay: f64, distortion: &dyn Fn(f64) -> f64) -> FitData {
    let mut rng = Rng(3);
    let hz: Vec<f64> = (11..=250).map(f64::from).collect();
    let response = hz
        .iter()
        .map(|&f| {
            let g = truth.freq_response(TAU * f) * c(0.0, -TAU * f * delay).exp();
            let s = (0.01f64.powi(2) + distortion(f).powi(2)).sqrt() / 2f64.sqrt();
            g * (1.0 + c(s * rng.normal(), s * rng.normal()))
        })
        .collect();
    FitData {
        std_relative: Some(vec![0.01; hz.len()]),
        hz,
        response,
    }
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/fditools-multisine/multisine_a.csv"
        )
        .into()
    });
    let mut cases: Vec<(String, FitData)> = Vec::new();
    match Record::from_path(std::path::Path::new(&path)) {
        Ok(rec) => {
            let fs = rec.sampling_frequency().unwrap().unwrap();
            for out in ["theta_load", "theta_motor"] {
                let m = frf(
                    rec.column("iq").unwrap(),
                    rec.column(out).unwrap(),
                    fs,
                    &FrfOptions::default(),
                )
                .unwrap();
                cases.push((format!("rig, iq to {out}"), FitData::from_frf(&m)));
            }
        }
        Err(e) => eprintln!("the measured rig left out: {e}"),
    }
    let stage = Zpk::new(
        vec![],
        [pair(76.0, 0.02).to_vec(), vec![c(0.0, 0.0), c(0.0, 0.0)]].concat(),
        -2e7,
    )
    .unwrap();
    let collocated = Zpk::new(
        pair(54.0, 0.02).to_vec(),
        [
            pair(76.0, 0.02).to_vec(),
            vec![c(-TAU * 2.0, 0.0), c(0.0, 0.0)],
        ]
        .concat(),
        3e3,
    )
    .unwrap();
    // the distortion grows towards the band's ends, as the rig's scatter does
    let ends = |f: f64| 0.02 + 0.15 * ((f / 60.0).ln().abs() / (250.0f64 / 60.0).ln()).powi(2);
    cases.push((
        "rigid body + 76 Hz + 100 µs, distortion at the ends".into(),
        synthetic(&stage, 1e-4, &ends),
    ));
    cases.push((
        "viscous body + 54/76 Hz, distortion at the ends".into(),
        synthetic(&collocated, 0.0, &ends),
    ));
    println!(
        "{:<52} {:>9} {:>9} {:>9}   (median relative error on held-out lines, 4-fold)",
        "case", "total", "spread", "uniform"
    );
    for (name, data) in &cases {
        let scores: Vec<String> = [Weighting::Total, Weighting::Spread, Weighting::Uniform]
            .iter()
            .map(|&w| {
                let f = fit(
                    data,
                    &FitOptions {
                        weighting: w,
                        ..FitOptions::default()
                    },
                );
                match f {
                    Ok(f) => format!("{:.4}", f.holdout_median_relative_error.unwrap_or(f64::NAN)),
                    Err(e) => format!("({e})"),
                }
            })
            .collect();
        println!(
            "{name:<52} {:>9} {:>9} {:>9}",
            scores[0], scores[1], scores[2]
        );
    }
}
