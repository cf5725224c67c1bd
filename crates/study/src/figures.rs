//! Figures as SVG (plotters' SVG backend: text stays text, no system libraries), drawn in
//! memory and written atomically (an error names the file).

use std::ops::Range;
use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// One line of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend.
    pub label: String,
    /// (x, y) points in x order.
    pub points: Vec<(f64, f64)>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Dashed horizontal reference lines (label, y) across `x`, coloured after `first_color` series.
fn draw_references(
    chart: &mut Chart,
    references: &[(String, f64)],
    x: (f64, f64),
    first_color: usize,
    width: u32,
) -> Result<()> {
    for (i, (label, y)) in references.iter().enumerate() {
        let color = COLORS[(first_color + i) % COLORS.len()];
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: width,
        };
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x.0, *y), (x.1, *y)],
                8,
                6,
                style,
            ))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    Ok(())
}

/// The legend box, at `position` (plotters' default when `None`).
fn draw_legend<'a>(chart: &mut Chart<'a, 'a>, position: Option<SeriesLabelPosition>) -> Result<()> {
    let mut labels = chart.configure_series_labels();
    if let Some(p) = position {
        labels.position(p);
    }
    labels
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// Draws a `size` px SVG titled `title` over `x` × `y` (`draw` adds the mesh, the series and
/// the legend) and writes it to `path`.
fn svg_chart(
    path: &Path,
    size: (u32, u32),
    title: &str,
    x: Range<f64>,
    y: Range<f64>,
    draw: impl for<'a> FnOnce(&mut Chart<'a, 'a>) -> Result<()>,
) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(x, y)?;
        draw(&mut chart)?;
        root.present()?;
    }
    crate::output::write_atomic(path, svg.as_bytes())
}

/// A line chart with axis labels (units included by the caller), a legend, and optional
/// horizontal reference lines (label, y).
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    references: &[(String, f64)],
) -> Result<()> {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(references.iter().map(|r| r.1));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (y0, y1) = ys
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(anyhow!("{}: nothing to plot", path.display()));
    }
    let pad = ((y1 - y0) * 0.08).max(1e-6);
    let (x, y) = (x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad));
    svg_chart(path, (900, 520), title, x, y, |chart| {
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()?;
        for (i, s) in series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied().filter(|p| p.1.is_finite()),
                    color.stroke_width(2),
                ))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        draw_references(chart, references, (x0, x1), series.len(), 1)?;
        draw_legend(chart, None)
    })
}

/// A series over the hours of the day: (hour, mean, std) per point.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Its legend.
    pub label: String,
    /// (hour, mean, std) points in hour order.
    pub points: Vec<(f64, f64, f64)>,
}

/// Lines with ±1 std bands over hours 0–24.
pub fn band_chart(path: &Path, title: &str, y_label: &str, bands: &[Band]) -> Result<()> {
    let y1 = bands
        .iter()
        .flat_map(|b| b.points.iter().map(|p| p.1 + p.2))
        .filter(|y| y.is_finite())
        .fold(0.0, f64::max);
    let y = 0.0..(y1 * 1.08).max(1e-6);
    svg_chart(path, (900, 480), title, 0.0..24.0, y, |chart| {
        chart
            .configure_mesh()
            .x_desc("hour of day")
            .y_desc(y_label)
            .x_labels(13)
            .label_style(("sans-serif", 14))
            .draw()?;
        for (i, b) in bands.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            // hourly values are drawn at the middle of their hour
            let pts: Vec<(f64, f64, f64)> =
                b.points.iter().map(|&(h, m, s)| (h + 0.5, m, s)).collect();
            let mut poly: Vec<(f64, f64)> = pts.iter().map(|&(h, m, s)| (h, m + s)).collect();
            poly.extend(pts.iter().rev().map(|&(h, m, s)| (h, (m - s).max(0.0))));
            chart.draw_series(std::iter::once(Polygon::new(
                poly,
                color.mix(0.18).filled(),
            )))?;
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|&(h, m, _)| (h, m)),
                    color.stroke_width(2),
                ))?
                .label(b.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        draw_legend(chart, Some(SeriesLabelPosition::UpperLeft))
    })
}

/// Vertical bars with value labels and horizontal reference lines (label, y).
pub fn bar_chart(
    path: &Path,
    title: &str,
    y_label: &str,
    bars: &[(String, f64)],
    references: &[(String, f64)],
) -> Result<()> {
    let y1 = bars
        .iter()
        .map(|b| b.1)
        .chain(references.iter().map(|r| r.1))
        .filter(|y| y.is_finite())
        .fold(0.0, f64::max);
    let n = bars.len().max(1);
    let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
    let y = 0.0..(y1 * 1.15).max(1e-6);
    svg_chart(path, (900, 480), title, 0.0..n as f64, y, |chart| {
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| centred_label(&labels, *x))
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()?;
        for (i, (_, v)) in bars.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let x = i as f64;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x + 0.2, 0.0), (x + 0.8, *v)],
                color.filled(),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("{v:.1}"),
                (x + 0.38, *v + y1 * 0.03),
                ("sans-serif", 14),
            )))?;
        }
        draw_references(chart, references, (0.0, n as f64), bars.len(), 2)?;
        if !references.is_empty() {
            draw_legend(chart, None)?;
        }
        Ok(())
    })
}

/// The label of the bar (or group) `i` at the centre of its slot `i..i + 1`, and none elsewhere.
fn centred_label(labels: &[String], x: f64) -> String {
    let i = (x - 0.5).round();
    if (x - 0.5 - i).abs() < 1e-6 && i >= 0.0 {
        labels.get(i as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

/// Bars grouped by `groups` (x labels), one bar per series in each group, with a legend.
pub fn grouped_bar_chart(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[(String, Vec<f64>)],
) -> Result<()> {
    let y1 = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|y| y.is_finite())
        .fold(0.0, f64::max);
    let n = groups.len().max(1);
    let k = series.len().max(1);
    let y = 0.0..(y1 * 1.2).max(1e-6);
    svg_chart(path, (1100, 500), title, 0.0..n as f64, y, |chart| {
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| centred_label(groups, *x))
            .y_desc(y_label)
            .label_style(("sans-serif", 13))
            .draw()?;
        let width = 0.8 / k as f64;
        for (j, (label, values)) in series.iter().enumerate() {
            let color = COLORS[j % COLORS.len()];
            chart
                .draw_series(values.iter().enumerate().map(|(i, v)| {
                    let x = i as f64 + 0.1 + j as f64 * width;
                    Rectangle::new([(x, 0.0), (x + width * 0.9, *v)], color.filled())
                }))?
                .label(label.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled())
                });
        }
        draw_legend(chart, Some(SeriesLabelPosition::UpperLeft))
    })
}
