//! SVG plots with plotters (no system fonts needed: the SVG backend emits text elements). The
//! figure data ([`Curve`], [`BodeCurve`], [`Plot`]) comes from the library
//! ([`nmp::study::report`]); this module only draws it.

use nmp::study::report::Plot;
pub use nmp::study::report::{BodeCurve, Curve, Scale};
use plotters::prelude::*;

/// Draws a figure of the report as an SVG string.
pub fn render(plot: &Plot) -> Result<String, String> {
    match plot {
        Plot::Lines {
            title,
            x_label,
            y_label,
            curves,
            scales,
        } => lines_svg(title, x_label, y_label, curves, *scales),
        Plot::Bode { title, curves } => bode_svg(title, curves),
        Plot::PoleZero {
            title,
            poles,
            zeros,
        } => pole_zero_svg(title, poles, zeros),
        Plot::Boxes {
            title,
            y_label,
            boxes,
            scale,
        } => boxes_svg(title, y_label, boxes, *scale),
    }
}

/// Box plots side by side as an SVG string: per entry a box from the first to the third
/// quartile with the median, whiskers to the minimum and maximum, a dot at the 90th and a
/// cross at the 99th percentile; an entry without finite values is left empty.
pub fn boxes_svg(
    title: &str,
    y_label: &str,
    boxes: &[nmp::study::report::BoxStats],
    scale: Scale,
) -> Result<String, String> {
    let yr = finite_range(boxes.iter().flat_map(|b| [b.min, b.max]), scale);
    let n = boxes.len().max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let label_of = |v: &f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 {
                boxes
                    .get(i as usize)
                    .map(|b| b.label.clone())
                    .unwrap_or_default()
            } else {
                String::new()
            }
        };
        let fmt_y = |v: &f64| tick(*v, scale, yr.1 - yr.0);
        macro_rules! draw {
            ($ys:expr) => {{
                let mut chart = ChartBuilder::on(&root)
                    .caption(title, ("sans-serif", 20))
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(80)
                    .build_cartesian_2d(-0.5..(n as f64 - 0.5), $ys)
                    .map_err(|e| e.to_string())?;
                chart
                    .configure_mesh()
                    .x_labels(n)
                    .disable_x_mesh()
                    .x_label_formatter(&label_of)
                    .y_desc(y_label)
                    .y_label_formatter(&fmt_y)
                    .draw()
                    .map_err(|e| e.to_string())?;
                for (k, b) in boxes.iter().enumerate() {
                    if !(b.min.is_finite() && b.max.is_finite()) {
                        continue;
                    }
                    let color = series_color(&b.label, k);
                    let x = k as f64;
                    let w = 0.3;
                    chart
                        .draw_series([
                            Rectangle::new([(x - w, b.q1), (x + w, b.q3)], color.mix(0.3).filled()),
                            Rectangle::new([(x - w, b.q1), (x + w, b.q3)], color.stroke_width(2)),
                        ])
                        .map_err(|e| e.to_string())?;
                    chart
                        .draw_series([
                            PathElement::new(
                                vec![(x - w, b.median), (x + w, b.median)],
                                BLACK.stroke_width(2),
                            ),
                            PathElement::new(vec![(x, b.q3), (x, b.max)], color.stroke_width(1)),
                            PathElement::new(vec![(x, b.min), (x, b.q1)], color.stroke_width(1)),
                            PathElement::new(
                                vec![(x - w / 2.0, b.max), (x + w / 2.0, b.max)],
                                color.stroke_width(1),
                            ),
                            PathElement::new(
                                vec![(x - w / 2.0, b.min), (x + w / 2.0, b.min)],
                                color.stroke_width(1),
                            ),
                        ])
                        .map_err(|e| e.to_string())?;
                    chart
                        .draw_series([Circle::new((x, b.p90), 3, BLACK.filled())])
                        .map_err(|e| e.to_string())?;
                    chart
                        .draw_series([Cross::new((x, b.p99), 4, BLACK.stroke_width(1))])
                        .map_err(|e| e.to_string())?;
                }
            }};
        }
        match scale {
            Scale::Linear => draw!(yr.0..yr.1),
            Scale::Log => draw!((yr.0..yr.1).log_scale()),
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// One colour per method of the registry ([`nmp::ff::METHODS`], in its order), the same in
/// every plot of the report.
const METHOD_COLORS: [RGBColor; 18] = [
    RGBColor(127, 127, 127), // fb-only
    RGBColor(140, 86, 75),   // npzi
    RGBColor(188, 189, 34),  // zmetc
    RGBColor(255, 127, 14),  // zpetc
    RGBColor(44, 160, 44),   // cpmi
    RGBColor(152, 223, 138), // cpmi-shifted
    RGBColor(174, 199, 232), // ptc
    RGBColor(31, 119, 180),  // pptc
    RGBColor(255, 187, 120), // cpmi-truncated
    RGBColor(23, 190, 207),  // pptc-truncated
    RGBColor(227, 119, 194), // tsa
    RGBColor(214, 39, 40),   // fpptc
    RGBColor(148, 103, 189), // mintime
    RGBColor(0, 0, 0),       // optmrff
    RGBColor(197, 176, 213), // mrff-ccf
    RGBColor(255, 152, 150), // mrff-modal
    RGBColor(196, 156, 148), // mrff-2nd-approx
    RGBColor(158, 218, 229), // pptc-modal
];

/// The colour of a curve: its method's where the label starts with a method's name, else the
/// `k`-th of the general palette.
fn series_color(label: &str, k: usize) -> RGBColor {
    let first = label
        .split(|c: char| c.is_whitespace() || c == '(' || c == ',')
        .next()
        .unwrap_or("");
    nmp::ff::METHODS
        .iter()
        .position(|i| i.name == first)
        .and_then(|i| METHOD_COLORS.get(i).copied())
        .unwrap_or(COLORS[k % COLORS.len()])
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1.0);
    (lo - pad, hi + pad)
}

/// A two-panel Bode plot (magnitude over phase) as an SVG string.
pub fn bode_svg(title: &str, series: &[BodeCurve]) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| e.to_string())?;
        let (top, bottom) = root.split_vertically(330);
        let f_lo = series
            .iter()
            .flat_map(|s| s.hz.first().copied())
            .fold(f64::INFINITY, f64::min);
        let f_hi = series
            .iter()
            .flat_map(|s| s.hz.last().copied())
            .fold(0.0, f64::max);
        let mag = range(series.iter().flat_map(|s| s.magnitude_db.iter().copied()));
        let ph = range(series.iter().flat_map(|s| s.phase_deg.iter().copied()));
        for (area, (lo, hi), ylabel, pick) in [
            (&top, mag, "magnitude [dB]", 0usize),
            (&bottom, ph, "phase [deg]", 1usize),
        ] {
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d((f_lo..f_hi).log_scale(), lo..hi)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("frequency [Hz]")
                .y_desc(ylabel)
                .draw()
                .map_err(|e| e.to_string())?;
            for (k, s) in series.iter().enumerate() {
                let color = series_color(&s.label, k);
                let ys = if pick == 0 {
                    &s.magnitude_db
                } else {
                    &s.phase_deg
                };
                chart
                    .draw_series(LineSeries::new(
                        s.hz.iter()
                            .copied()
                            .zip(ys.iter().copied())
                            .filter(|(_, y)| y.is_finite()),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
            if pick == 0 {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn finite_range(vals: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (scale == Scale::Linear || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if scale == Scale::Log {
            (1e-3, 1.0)
        } else {
            (-1.0, 1.0)
        };
    }
    match scale {
        Scale::Log => {
            if hi <= lo {
                (lo / 2.0, hi * 2.0)
            } else {
                (lo / 1.5, hi * 1.5)
            }
        }
        Scale::Linear => {
            let pad = if hi > lo {
                (hi - lo) * 0.05
            } else {
                lo.abs().max(1e-300) * 0.1
            };
            (lo - pad, hi + pad)
        }
    }
}

/// A tick label: short decimals on linear axes, powers of ten on log axes.
fn tick(v: f64, scale: Scale, span: f64) -> String {
    if scale == Scale::Linear && v.abs() <= 1e-9 * span {
        return "0".into();
    }
    if scale == Scale::Log || (v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5)) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" { "0".into() } else { s.to_string() }
    }
}

/// A line plot as an SVG string: `series` on axes of the given scales.
pub fn lines_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Curve],
    scales: (Scale, Scale),
) -> Result<String, String> {
    let keep = |v: f64, s: Scale| v.is_finite() && (s == Scale::Linear || v > 0.0);
    let xr = finite_range(series.iter().flat_map(|s| s.x.iter().copied()), scales.0);
    let yr = finite_range(series.iter().flat_map(|s| s.y.iter().copied()), scales.1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        macro_rules! draw {
            ($xs:expr, $ys:expr) => {{
                let mut chart = ChartBuilder::on(&root)
                    .caption(title, ("sans-serif", 20))
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(80)
                    .build_cartesian_2d($xs, $ys)
                    .map_err(|e| e.to_string())?;
                let fmt_x = |v: &f64| tick(*v, scales.0, xr.1 - xr.0);
                let fmt_y = |v: &f64| tick(*v, scales.1, yr.1 - yr.0);
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .x_label_formatter(&fmt_x)
                    .y_label_formatter(&fmt_y)
                    .draw()
                    .map_err(|e| e.to_string())?;
                for (k, s) in series.iter().enumerate() {
                    let color = series_color(&s.label, k);
                    chart
                        .draw_series(LineSeries::new(
                            s.x.iter()
                                .copied()
                                .zip(s.y.iter().copied())
                                .filter(|(x, y)| keep(*x, scales.0) && keep(*y, scales.1)),
                            color.stroke_width(2),
                        ))
                        .map_err(|e| e.to_string())?
                        .label(s.label.clone())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                }
                if series.len() > 1 || !series.first().is_none_or(|s| s.label.is_empty()) {
                    chart
                        .configure_series_labels()
                        .background_style(WHITE.mix(0.8))
                        .border_style(BLACK)
                        .draw()
                        .map_err(|e| e.to_string())?;
                }
            }};
        }
        match scales {
            (Scale::Linear, Scale::Linear) => draw!(xr.0..xr.1, yr.0..yr.1),
            (Scale::Log, Scale::Linear) => draw!((xr.0..xr.1).log_scale(), yr.0..yr.1),
            (Scale::Linear, Scale::Log) => draw!(xr.0..xr.1, (yr.0..yr.1).log_scale()),
            (Scale::Log, Scale::Log) => draw!((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale()),
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// A pole-zero map in the z-plane (Fig. 2.18 style): the unit circle, poles as crosses, zeros
/// as circles, as an SVG string.
pub fn pole_zero_svg(
    title: &str,
    poles: &[(f64, f64)],
    zeros: &[(f64, f64)],
) -> Result<String, String> {
    let reach = poles
        .iter()
        .chain(zeros)
        .map(|(re, im)| re.abs().max(im.abs()))
        .fold(1.2f64, f64::max)
        * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (560, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-reach..reach, -reach..reach)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("Re z")
            .y_desc("Im z")
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(
                (0..=200).map(|k| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / 200.0;
                    (a.cos(), a.sin())
                }),
                BLACK.mix(0.5),
            ))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                poles
                    .iter()
                    .map(|&(x, y)| Cross::new((x, y), 6, COLORS[1].stroke_width(2))),
            )
            .map_err(|e| e.to_string())?
            .label("poles")
            .legend(|(x, y)| Cross::new((x, y), 5, COLORS[1].stroke_width(2)));
        chart
            .draw_series(
                zeros
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 6, COLORS[0].stroke_width(2))),
            )
            .map_err(|e| e.to_string())?
            .label("zeros")
            .legend(|(x, y)| Circle::new((x, y), 5, COLORS[0].stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_method_keeps_its_colour_from_plot_to_plot() {
        assert_eq!(series_color("pptc", 0), series_color("pptc", 5));
        assert_eq!(series_color("pptc (frames)", 3), series_color("pptc", 1));
        assert_ne!(series_color("pptc", 0), series_color("zpetc", 0));
        assert_eq!(series_color("case 1", 2), COLORS[2]);
        // every method of the registry has its own colour
        for (i, a) in nmp::ff::METHODS.iter().enumerate() {
            for b in &nmp::ff::METHODS[i + 1..] {
                assert_ne!(
                    series_color(a.name, 0),
                    series_color(b.name, 0),
                    "{} {}",
                    a.name,
                    b.name
                );
            }
        }
    }
}
