//! `nmp frf` and `nmp fit`: from a periodic measurement to a frequency response and a model
//! ([`nmp::study::frf`], [`nmp::study::fit`]; the estimation and the fit are [`nmp::ident`]'s).

use super::reproduce::add_report;
use crate::error::{CliError, CliResult};
use crate::output::{Outputs, check_outputs, csv_bytes, print_json, to_json};
use crate::plot::{BodeCurve, Curve, Scale, bode_svg, lines_svg};
use clap::Args;
use nmp::fmt::ratio;
use nmp::ident::{Fit, FitData, Frf};
use nmp::study::fit::FitRequest;
use nmp::study::frf::FrfRequest;
use nmp::study::report::{Chapter, Plot, ReportRow};
use num_complex::Complex64;
use std::path::PathBuf;

/// The measurement: a CSV file and the columns of input and output.
#[derive(Args, Debug, Clone)]
pub struct DataArgs {
    /// CSV file with a header row (a time column `t` gives the sampling frequency).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Input column.
    #[arg(long)]
    pub input: Option<String>,
    /// Output column.
    #[arg(long)]
    pub output: Option<String>,
    /// Samples per period (default: detected from the input).
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub period: Option<usize>,
    /// Periods left out at the start, the transient (default 1).
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub skip: Option<usize>,
    /// Sampling frequency \[Hz\] (default: from the column `t`).
    #[arg(long, allow_hyphen_values = true)]
    pub fs: Option<f64>,
    /// The excited lines as a comma-separated list of DFT indices (default: found from the
    /// input spectrum).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub lines: Option<Vec<usize>>,
}

impl DataArgs {
    /// The measurement these flags name.
    pub fn request(&self) -> FrfRequest {
        FrfRequest {
            data: self.data.clone(),
            input: self.input.clone(),
            output: self.output.clone(),
            period: self.period,
            skip: self.skip,
            fs: self.fs,
            lines: self.lines.clone(),
        }
    }
}

/// Arguments of `nmp frf`.
#[derive(Args, Debug)]
pub struct FrfArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the lines as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a Bode plot of the FRF with its noise band and the spectra (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

fn frf_csv(f: &Frf) -> CliResult<Vec<u8>> {
    csv_bytes(
        &[
            "hz",
            "re",
            "im",
            "magnitude_db",
            "phase_deg",
            "std_relative",
            "std_mean_relative",
            "input_amplitude",
            "output_amplitude",
        ],
        f.lines.iter().map(|l| {
            vec![
                l.hz,
                l.re,
                l.im,
                l.magnitude_db,
                l.phase_deg,
                l.std_relative,
                l.std_mean_relative,
                l.input_amplitude,
                l.output_amplitude,
            ]
        }),
    )
}

/// The measured FRF and its band of one standard deviation of the mean, as Bode curves.
fn measured_curves(data: &FitData) -> Vec<BodeCurve> {
    let mut out = vec![BodeCurve::of_response(
        "measured",
        data.hz.clone(),
        &data.response,
    )];
    if let Some(s) = &data.std_relative {
        for (label, sign) in [("measured + σ", 1.0), ("measured - σ", -1.0)] {
            let mut c = out[0].clone();
            c.label = label.into();
            c.magnitude_db = c
                .magnitude_db
                .iter()
                .zip(s)
                .map(|(m, s)| m + 20.0 * (1.0 + sign * s).max(1e-6).log10())
                .collect();
            out.push(c);
        }
    }
    out
}

/// [`measured_curves`] with the model's response on the same lines.
fn measured_and_model(f: &Fit, data: &FitData) -> Vec<BodeCurve> {
    let model: Vec<Complex64> = data.hz.iter().map(|&h| f.response(h)).collect();
    let mut curves = measured_curves(data);
    curves.push(BodeCurve::of_response("model", data.hz.clone(), &model));
    curves
}

/// Runs `nmp frf`.
pub fn run_frf(a: &FrfArgs) -> CliResult {
    check_outputs(&[
        (a.out.as_deref(), "--out", false),
        (a.plot.as_deref(), "--plot", false),
    ])?;
    let study = a.data.request().run()?;
    let (f, input, output) = (&study.frf, &study.input, &study.output);
    let csv = a.out.as_ref().map(|_| frf_csv(f)).transpose()?;
    let svg = match &a.plot {
        Some(_) => {
            let data = FitData::from_frf(f);
            let top = lines_svg(
                &format!("Spectra of {input} and {output}"),
                "frequency [Hz]",
                "amplitude",
                &[
                    Curve::new(
                        input.clone(),
                        (1..f.input_spectrum.len()).map(|k| f.line_hz(k)).collect(),
                        f.input_spectrum[1..].to_vec(),
                    ),
                    Curve::new(
                        output.clone(),
                        (1..f.output_spectrum.len()).map(|k| f.line_hz(k)).collect(),
                        f.output_spectrum[1..].to_vec(),
                    ),
                ],
                (Scale::Log, Scale::Log),
            )
            .map_err(CliError::Internal)?;
            let bode = bode_svg(
                &format!("FRF {input} → {output}, {} lines", f.lines.len()),
                &measured_curves(&data),
            )
            .map_err(CliError::Internal)?;
            Some(stack_svgs(&[bode, top]))
        }
        None => None,
    };
    let mut outputs = Outputs::new();
    if let (Some(p), Some(b)) = (&a.out, csv) {
        outputs.file(p, b);
    }
    if let (Some(p), Some(s)) = (&a.plot, svg) {
        outputs.file(p, s);
    }
    outputs.commit()?;
    if a.json {
        return print_json(&to_json(&study.report)?);
    }
    let mut sr: Vec<f64> = f.lines.iter().map(|l| l.std_relative).collect();
    sr.sort_by(|a, b| a.total_cmp(b));
    println!(
        "FRF {input} → {output}: {} lines from {:.4} to {:.4} Hz, {} periods of {} samples at {} Hz ({} skipped{})",
        f.lines.len(),
        f.lines.first().map_or(f64::NAN, |l| l.hz),
        f.lines.last().map_or(f64::NAN, |l| l.hz),
        f.periods,
        f.period_samples,
        f.fs,
        f.skipped_periods,
        if f.period_detected {
            ", period detected"
        } else {
            ""
        }
    );
    println!(
        "noise of one period relative to |G|: median {}, largest {}",
        ratio(sr[sr.len() / 2]),
        ratio(sr.last().copied().unwrap_or(f64::NAN))
    );
    println!(
        "{:>10} {:>12} {:>10} {:>10}",
        "Hz", "|G| [dB]", "phase", "noise"
    );
    let step = (f.lines.len() / 20).max(1);
    for l in f.lines.iter().step_by(step) {
        println!(
            "{:>10.3} {:>12.3} {:>10.2} {:>10.4}",
            l.hz, l.magnitude_db, l.phase_deg, l.std_relative
        );
    }
    Ok(())
}

/// Two SVG documents one above the other, in one SVG.
fn stack_svgs(parts: &[String]) -> String {
    let size = |s: &str, key: &str| -> f64 {
        s.split(&format!("{key}=\""))
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0)
    };
    let width = parts.iter().map(|p| size(p, "width")).fold(0.0, f64::max);
    let height: f64 = parts.iter().map(|p| size(p, "height")).sum();
    let mut out = format!(
        r#"<svg width="{width}" height="{height}" viewBox="0 0 {width} {height}" xmlns="http://www.w3.org/2000/svg">"#
    );
    let mut y = 0.0;
    for p in parts {
        let body = p
            .split_once('>')
            .map(|(_, rest)| rest.trim_end().trim_end_matches("</svg>"))
            .unwrap_or(p);
        out.push_str(&format!(r#"<g transform="translate(0,{y})">{body}</g>"#));
        y += size(p, "height");
    }
    out.push_str("</svg>\n");
    out
}

/// Arguments of `nmp fit`.
#[derive(Args, Debug)]
pub struct FitArgs {
    /// A measured FRF: the CSV of `nmp frf --out` or the JSON of `nmp frf --json`.
    #[arg(long, conflicts_with = "data")]
    pub frf: Option<PathBuf>,
    #[command(flatten)]
    pub data: DataArgs,
    /// Integrators (poles at the origin): `auto` (from the slope and phase of the lowest lines,
    /// with one integrator fewer and a real pole, the viscous rigid body, as a candidate beside
    /// them) or a count.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub integrators: String,
    /// Poles besides the integrators, or `auto` (chosen on held-out lines).
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub order: String,
    /// Zeros (default: every count up to the poles is tried).
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub zeros: Option<usize>,
    /// The largest number of poles `--order auto` tries.
    #[arg(long, default_value_t = 6, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub max_order: usize,
    /// Input delay: `auto` (fitted where the held-out lines ask for one), `fitted` (always
    /// fitted, >= 0), `samples` (fitted as whole samples of --ts, which the feedforward
    /// designs advance exactly) or seconds (0: none).
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub delay: String,
    /// The band FROM_HZ:TO_HZ every root but the integrators must lie in (default: from 1/20
    /// of the lowest measured line to 4 times the highest).
    #[arg(long, value_name = "FROM_HZ:TO_HZ", allow_hyphen_values = true, value_parser = parse_band)]
    pub band: Option<[f64; 2]>,
    /// How the lines are weighted: `total` (the spread over periods and the nonlinear
    /// distortion, from the residuals' scatter over neighbouring lines), `spread` (over
    /// periods alone) or `uniform`.
    #[arg(long, default_value = "total")]
    pub weights: String,
    /// A second measurement with the same columns (or a second FRF file, with --frf): the
    /// chosen model's errors on its lines.
    #[arg(long, value_name = "FILE")]
    pub validate: Option<PathBuf>,
    /// Sampling period \[s\] at which the report shows the discrete zeros (and of `--delay
    /// samples`).
    #[arg(long, default_value_t = 400e-6, allow_hyphen_values = true)]
    pub ts: f64,
    /// Write the model as a plant file (TOML).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a Bode plot of the measurement and the model (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write a report page of the fit into this directory.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

impl FitArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> FitRequest {
        FitRequest {
            frf: self.frf.clone(),
            data: self.data.request(),
            integrators: self.integrators.clone(),
            order: self.order.clone(),
            zeros: self.zeros,
            max_order: self.max_order,
            delay: self.delay.clone(),
            ts: self.ts,
            band: self.band,
            weights: self.weights.clone(),
            validate: self.validate.clone(),
        }
    }
}

/// `FROM_HZ:TO_HZ`.
fn parse_band(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("'{s}': expected FROM_HZ:TO_HZ, e.g. 0.5:1000"))?;
    let num = |v: &str| {
        v.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{s}': '{v}' is not a number of Hz"))
    };
    Ok([num(a)?, num(b)?])
}

/// The report page of a fit: the measured FRF with its noise band against the model, the
/// relative error per line, the pole-zero map and the discrete zeros at `ts`.
fn fit_page(
    f: &Fit,
    data: &FitData,
    validation: Option<&nmp::ident::FitErrors>,
    ts: f64,
    name: &str,
) -> CliResult<Chapter> {
    let mut sec = Chapter::new(
        "fit",
        "Fit of a measured frequency response",
        format!(
            "{name}: {} lines, {} poles ({} integrators) and {} zeros, delay {:.4e} s; {}.",
            data.hz.len(),
            f.model.poles.len(),
            f.integrators,
            f.model.zeros.len(),
            f.model.delay,
            f.criterion
        ),
    );
    let curves = measured_and_model(f, data);
    sec.figure(
        "fit_bode.svg",
        "The measured FRF with its band of one standard deviation of the mean, and the fitted model.",
        Plot::Bode {
            title: format!("{name}: measurement and model"),
            curves,
        },
    );
    sec.figure(
        "fit_error.svg",
        "Relative error |G_model/G - 1| per line.",
        Plot::lines(
            "Relative error per line",
            "frequency [Hz]",
            "|G_model/G - 1|",
            vec![Curve::new(
                "model",
                data.hz.clone(),
                f.relative_errors.clone(),
            )],
            (Scale::Log, Scale::Log),
        ),
    );
    sec.figure(
        "fit_uncertainty.svg",
        format!(
            "The model's uncertainty W(f): the {:.0}th percentile of |P/P_model - 1| over the lines near each point (each line's error plus its measurement noise), beside the error per line.",
            100.0 * nmp::ident::UNCERTAINTY_QUANTILE
        ),
        Plot::lines(
            "Uncertainty of the model",
            "frequency [Hz]",
            "relative",
            vec![
                Curve::new("|G_model/G - 1| per line", data.hz.clone(), f.relative_errors.clone()),
                Curve::new(
                    "W(f)",
                    f.uncertainty.iter().map(|p| p.hz).collect(),
                    f.uncertainty.iter().map(|p| p.relative).collect(),
                ),
            ],
            (Scale::Log, Scale::Log),
        ),
    );
    let zpk = f.zpk()?;
    let dz = nmp::lti::c2d_zoh_zpk(&zpk, ts)?;
    let pts = |v: &[Complex64]| v.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>();
    sec.figure(
        "fit_pole_zero.svg",
        format!("Poles and zeros of the model sampled with ZOH at {ts:e} s (without the delay)."),
        Plot::PoleZero {
            title: format!("{name}, ZOH at {ts:e} s"),
            poles: pts(dz.poles()),
            zeros: pts(dz.zeros()),
        },
    );
    let mut rows = vec![
        ReportRow::new(
            "fit",
            "median relative error",
            None,
            Some(f.fit.median_relative_error),
            "",
            "over every line",
        ),
        ReportRow::new(
            "fit",
            "90th percentile relative error",
            None,
            Some(f.fit.p90_relative_error),
            "",
            "",
        ),
        ReportRow::new(
            "fit",
            "largest relative error",
            None,
            Some(f.fit.max_relative_error),
            "",
            "",
        ),
        ReportRow::new(
            "fit",
            "median relative error, held out",
            None,
            f.holdout_median_relative_error,
            "",
            &format!(
                "{}-fold: every {}th line predicted by the model refitted on the others",
                nmp::ident::FOLDS,
                nmp::ident::FOLDS
            ),
        ),
        ReportRow::new(
            "fit",
            "relative degree",
            None,
            Some(f.relative_degree as f64),
            "",
            "poles less zeros",
        ),
        ReportRow::new(
            "band",
            "from [Hz]",
            None,
            Some(f.band.0),
            "",
            "every root but the integrators must lie in the band",
        ),
        ReportRow::new("band", "to [Hz]", None, Some(f.band.1), "", ""),
    ];
    if let Some(v) = validation {
        rows.push(ReportRow::new(
            "validation",
            "median relative error",
            None,
            Some(v.median_relative_error),
            "",
            "on the validation measurement's lines",
        ));
        rows.push(ReportRow::new(
            "validation",
            "90th percentile relative error",
            None,
            Some(v.p90_relative_error),
            "",
            "",
        ));
    }
    for r in f.model.roots.iter().filter(|r| r.kind != "integrator") {
        rows.push(ReportRow::new(
            "roots",
            &format!("{} at {:.3} Hz: damping", r.kind.replace('_', " "), r.hz),
            None,
            Some(r.zeta),
            "",
            match (r.in_band, r.measured) {
                (true, true) => "in band, within the measured lines",
                (true, false) => "in band, beyond the measured lines",
                (false, _) => "outside the band",
            },
        ));
    }
    for m in &f.resonances {
        rows.push(ReportRow::new(
            "fit",
            &format!("resonance at {:.3} Hz: damping", m.hz),
            None,
            Some(m.zeta),
            "",
            "",
        ));
    }
    for m in &f.antiresonances {
        rows.push(ReportRow::new(
            "fit",
            &format!("antiresonance at {:.3} Hz: damping", m.hz),
            None,
            Some(m.zeta),
            "",
            "",
        ));
    }
    for z in dz.zeros() {
        rows.push(ReportRow::new(
            "discrete",
            &format!("zero {:.6}{:+.6}j", z.re, z.im),
            None,
            Some(z.norm()),
            "",
            if z.norm() >= 1.0 {
                "outside the unit circle"
            } else {
                "inside the unit circle"
            },
        ));
    }
    sec.table("The model", rows);
    Ok(sec)
}

/// Runs `nmp fit`.
pub fn run_fit(a: &FitArgs) -> CliResult {
    check_outputs(&[
        (a.out.as_deref(), "--out", false),
        (a.plot.as_deref(), "--plot", false),
        (a.report.as_deref(), "--report", true),
    ])?;
    // the settings are refused before the data is read
    let study = a.request().run()?;
    let (f, data, name, input, output) = (
        &study.fit,
        &study.data,
        &study.name,
        &study.input,
        &study.output,
    );
    let toml = a.out.as_ref().map(|_| {
        f.plant_toml(
            name,
            &format!(
                "fitted to {} lines, median relative error {}",
                data.hz.len(),
                ratio(f.fit.median_relative_error)
            ),
            input,
            output,
        )
    });
    // everything is computed before anything is written
    let page = match &a.report {
        Some(_) => Some(fit_page(
            f,
            data,
            study.report.validation.as_ref(),
            a.ts,
            name,
        )?),
        None => None,
    };
    let svg = match &a.plot {
        Some(_) => {
            let curves = measured_and_model(f, data);
            Some(
                bode_svg(&format!("{name}: measurement and model"), &curves)
                    .map_err(CliError::Internal)?,
            )
        }
        None => None,
    };
    let mut outputs = Outputs::new();
    if let (Some(p), Some(t)) = (&a.out, &toml) {
        // the file must load as a plant
        nmp::plants::from_toml_str(t, &p.display().to_string())?;
        outputs.file(p, t.as_bytes());
    }
    if let (Some(p), Some(s)) = (&a.plot, svg) {
        outputs.file(p, s);
    }
    if let (Some(dir), Some(page)) = (&a.report, page) {
        add_report(&mut outputs, dir, &[page], "nmp fit")?;
    }
    outputs.commit()?;
    if a.json {
        return print_json(&to_json(&study.report)?);
    }
    println!(
        "{name}: {} poles ({} integrators), {} zeros, delay {:.4e} s, relative degree {}",
        f.model.poles.len(),
        f.integrators,
        f.model.zeros.len(),
        f.model.delay,
        f.relative_degree
    );
    println!(
        "relative error over {} lines: median {}, 90th percentile {}, largest {}",
        data.hz.len(),
        ratio(f.fit.median_relative_error),
        ratio(f.fit.p90_relative_error),
        ratio(f.fit.max_relative_error)
    );
    if let Some(h) = f.holdout_median_relative_error {
        println!(
            "held out ({}-fold, every {}th line): median {}",
            nmp::ident::FOLDS,
            nmp::ident::FOLDS,
            ratio(h)
        );
    }
    if let (Some(v), Some(lines)) = (&study.report.validation, &study.validation) {
        println!(
            "validation on {} lines: median {}, 90th percentile {}, largest {}",
            lines.hz.len(),
            ratio(v.median_relative_error),
            ratio(v.p90_relative_error),
            ratio(v.max_relative_error)
        );
    }
    for m in &f.resonances {
        println!("resonance      {:>10.3} Hz, damping {:.4}", m.hz, m.zeta);
    }
    for m in &f.antiresonances {
        println!("antiresonance  {:>10.3} Hz, damping {:.4}", m.hz, m.zeta);
    }
    for z in &f.unstable_zeros {
        println!("unstable zero  {:.4} {:+.4}j rad/s", z[0], z[1]);
    }
    println!(
        "roots (band {}-{} Hz, measured lines {}-{} Hz):",
        f.band.0,
        f.band.1,
        data.hz[0],
        data.hz[data.hz.len() - 1]
    );
    for r in &f.model.roots {
        if r.kind == "integrator" {
            println!("  integrator");
            continue;
        }
        println!(
            "  {:<13}{:>10.3} Hz  damping {:>7.4}  {}{}",
            r.kind.replace('_', " "),
            r.hz,
            r.zeta,
            if r.in_band {
                "in band"
            } else {
                "OUTSIDE the band"
            },
            if r.measured {
                ", measured"
            } else {
                ", beyond the measured lines"
            }
        );
    }
    if let (Some(lo), Some(hi)) = (
        f.uncertainty
            .iter()
            .min_by(|a, b| a.relative.total_cmp(&b.relative)),
        f.uncertainty
            .iter()
            .max_by(|a, b| a.relative.total_cmp(&b.relative)),
    ) {
        println!(
            "uncertainty W(f), the {:.0}th percentile of |P/P_model - 1|: from {:.3} at {:.1} Hz to {:.3} at {:.1} Hz ({} points)",
            100.0 * nmp::ident::UNCERTAINTY_QUANTILE,
            lo.relative,
            lo.hz,
            hi.relative,
            hi.hz,
            f.uncertainty.len()
        );
    }
    let e = &f.integrator_estimate;
    println!(
        "rigid body: {} integrator(s){}; the lowest {} lines show {} (slope {:.2}, phase {:.1}°); weights: {}",
        f.integrators,
        if f.integrators < e.integrators {
            " and a real pole (viscous)"
        } else {
            ""
        },
        e.lines,
        e.integrators,
        e.slope,
        e.phase_deg,
        study.report.weights
    );
    println!("order: {}", f.criterion);
    for n in &f.notes {
        println!("note: {n}");
    }
    if let Some(p) = &a.out {
        println!("model: {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `nmp frf`'s and `nmp fit`'s defaults are their requests'.
    #[test]
    fn the_defaults_are_the_requests() {
        let a: FrfArgs = super::super::parse_args(&["frf"]);
        assert_eq!(a.data.request(), FrfRequest::default());
        let a: FitArgs = super::super::parse_args(&["fit"]);
        super::super::assert_default_request(a.request(), FitRequest::default(), None);
    }
}
