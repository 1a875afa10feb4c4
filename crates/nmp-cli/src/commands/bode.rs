//! `nmp bode`: frequency response as CSV or an SVG Bode plot.

use super::{check_ts, load_plant};
use crate::error::{CliError, CliResult};
use crate::output::write_atomic;
use crate::plot::bode_svg;
use clap::Args;
use nmp::lti::{FrequencyResponse, c2d_zoh_zpk, logspace};
use nmp::study::report::BodeCurve;
use std::f64::consts::PI;
use std::path::PathBuf;

/// Arguments of `nmp bode`.
#[derive(Args, Debug)]
pub struct BodeArgs {
    /// Plant spec (name[:key=value,…] or a .toml file).
    #[arg(long)]
    pub plant: String,
    /// Also show the ZOH-discretized plant at this sampling period \[s\].
    #[arg(long, allow_hyphen_values = true)]
    pub ts: Option<f64>,
    /// A pure input delay \[s\], applied exactly as e^{-jωτ}.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub delay: f64,
    /// Lowest frequency \[Hz\] (default: a decade below the slowest nonzero pole or zero).
    #[arg(long, allow_hyphen_values = true)]
    pub fmin: Option<f64>,
    /// Highest frequency \[Hz\] (default: the Nyquist frequency with --ts, else a decade above the
    /// fastest pole or zero).
    #[arg(long, allow_hyphen_values = true)]
    pub fmax: Option<f64>,
    /// Number of log-spaced frequencies.
    #[arg(long, default_value_t = 600, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub points: usize,
    /// Output file: .csv for a table, .svg for a plot.
    #[arg(long)]
    pub out: PathBuf,
}

enum Format {
    Csv,
    Svg,
}

/// Runs `nmp bode`.
pub fn run(a: &BodeArgs) -> CliResult {
    crate::output::check_outputs(&[(Some(a.out.as_path()), "--out", false)])?;
    let format = match a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
    {
        Some(e) if e == "csv" => Format::Csv,
        Some(e) if e == "svg" => Format::Svg,
        _ => {
            return Err(CliError::input(format!(
                "--out '{}': the file must end in .csv or .svg",
                a.out.display()
            )));
        }
    };
    let ts = check_ts(a.ts)?;
    if !(a.delay.is_finite() && a.delay >= 0.0) {
        return Err(CliError::input(format!(
            "--delay must be a non-negative number of seconds, got {}",
            a.delay
        )));
    }
    if a.points < 2 {
        return Err(CliError::input("--points must be at least 2"));
    }
    let plant = load_plant(&a.plant)?;
    let zpk = plant.zpk();
    let mags: Vec<f64> = zpk
        .zeros()
        .iter()
        .chain(zpk.poles())
        .map(|r| r.norm())
        .filter(|m| *m > 0.0)
        .collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = if mags.is_empty() {
        (1.0, 1000.0)
    } else {
        (lo, hi)
    };
    let nyquist = ts.map(|t| 0.5 / t);
    let fmin = a.fmin.unwrap_or(lo / (2.0 * PI) / 10.0);
    let fmax = a.fmax.or(nyquist).unwrap_or(hi / (2.0 * PI) * 10.0);
    for (name, v) in [("--fmin", fmin), ("--fmax", fmax)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(CliError::input(format!(
                "{name} must be a positive frequency in Hz, got {v}"
            )));
        }
    }
    if fmax <= fmin {
        return Err(CliError::input(format!(
            "--fmax ({fmax} Hz) must be above --fmin ({fmin} Hz)"
        )));
    }
    let freqs = logspace(fmin, fmax, a.points);
    let cont = zpk.clone().with_delay(a.delay);
    let cvals: Vec<_> = freqs.iter().map(|f| cont.response(2.0 * PI * f)).collect();
    let mut series = vec![BodeCurve::of_response("continuous", freqs.clone(), &cvals)];
    if let Some(t) = ts {
        let d = c2d_zoh_zpk(zpk, t)?.with_delay(a.delay);
        let nyq = nyquist.unwrap_or(f64::INFINITY);
        let df: Vec<f64> = freqs
            .iter()
            .copied()
            .filter(|f| *f <= nyq * (1.0 + 1e-12))
            .collect();
        let dvals: Vec<_> = df.iter().map(|f| d.response(2.0 * PI * f)).collect();
        series.push(BodeCurve::of_response(
            format!("ZOH, Ts = {t:e} s"),
            df,
            &dvals,
        ));
    }
    let bytes = match format {
        Format::Csv => csv_bytes(&series)?,
        Format::Svg => {
            let mut title = format!("Bode: {}", plant.name());
            if a.delay > 0.0 {
                title.push_str(&format!(", delay {:e} s", a.delay));
            }
            bode_svg(&title, &series)
                .map_err(CliError::Internal)?
                .into_bytes()
        }
    };
    write_atomic(&a.out, &bytes)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

fn csv_bytes(series: &[BodeCurve]) -> CliResult<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec![
        "freq_hz".to_string(),
        "magnitude_db".into(),
        "phase_deg".into(),
    ];
    if series.len() > 1 {
        header.push("magnitude_db_discrete".into());
        header.push("phase_deg_discrete".into());
    }
    let enc = |e: csv::Error| CliError::Internal(format!("CSV encoding failed: {e}"));
    w.write_record(&header).map_err(enc)?;
    let c = &series[0];
    for i in 0..c.hz.len() {
        let mut row = vec![
            format!("{:.9e}", c.hz[i]),
            format!("{:.9e}", c.magnitude_db[i]),
            format!("{:.9e}", c.phase_deg[i]),
        ];
        if let Some(d) = series.get(1) {
            if i < d.hz.len() {
                row.push(format!("{:.9e}", d.magnitude_db[i]));
                row.push(format!("{:.9e}", d.phase_deg[i]));
            } else {
                row.push(String::new());
                row.push(String::new());
            }
        }
        w.write_record(&row).map_err(enc)?;
    }
    w.into_inner()
        .map_err(|e| CliError::Internal(format!("CSV encoding failed: {e}")))
}
