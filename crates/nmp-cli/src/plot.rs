//! SVG plots with plotters (no system fonts needed: the SVG backend emits text elements).

use plotters::prelude::*;

/// One curve of a Bode plot.
pub struct BodeSeries {
    /// Legend label.
    pub label: String,
    /// Frequencies \[Hz\].
    pub freq_hz: Vec<f64>,
    /// Magnitude \[dB\].
    pub mag_db: Vec<f64>,
    /// Unwrapped phase \[deg\].
    pub phase_deg: Vec<f64>,
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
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
pub fn bode_svg(title: &str, series: &[BodeSeries]) -> Result<String, String> {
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
            .flat_map(|s| s.freq_hz.first().copied())
            .fold(f64::INFINITY, f64::min);
        let f_hi = series
            .iter()
            .flat_map(|s| s.freq_hz.last().copied())
            .fold(0.0, f64::max);
        let mag = range(series.iter().flat_map(|s| s.mag_db.iter().copied()));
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
                let color = COLORS[k % COLORS.len()];
                let ys = if pick == 0 { &s.mag_db } else { &s.phase_deg };
                chart
                    .draw_series(LineSeries::new(
                        s.freq_hz
                            .iter()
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
