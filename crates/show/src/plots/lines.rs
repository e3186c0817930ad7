//! Line plot with a shaded confidence band per series (threshold sweeps, codebook size and
//! other ablations).

use plotters::prelude::*;

use super::{DrawResult, finite_range, font, invalid, padded, render_chart, series_colour};
use crate::error::Result;
use crate::image::Image;

/// One point of a series, with an optional interval `(low, high)` around `y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinePoint {
    /// Abscissa.
    pub x: f64,
    /// Value.
    pub y: f64,
    /// Confidence interval of the value.
    pub band: Option<(f64, f64)>,
}

/// One line.
#[derive(Clone, Debug, PartialEq)]
pub struct LineSeries {
    /// Legend name.
    pub name: String,
    /// Points in increasing x.
    pub points: Vec<LinePoint>,
}

/// How x is spaced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum XScale {
    /// Evenly.
    #[default]
    Linear,
    /// By powers of two (codebook sizes 32, 64, … 1024); x must be positive.
    Log2,
}

/// The chart's input.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// What x measures.
    pub x_label: String,
    /// What y measures.
    pub y_label: String,
    /// The lines.
    pub series: Vec<LineSeries>,
    /// x spacing.
    pub x_scale: XScale,
    /// Fixed y range; by default the data's, padded.
    pub y_range: Option<(f64, f64)>,
    /// A vertical marker, e.g. the chosen threshold: `(x, label)`.
    pub marker: Option<(f64, String)>,
}

/// Draw the chart.
pub fn line_plot(p: &LinePlot, size: (u32, u32)) -> Result<Image> {
    const PLOT: &str = "line plot";
    if p.series.is_empty() {
        return Err(invalid(PLOT, "no series"));
    }
    let tx = |x: f64| match p.x_scale {
        XScale::Linear => x,
        XScale::Log2 => x.log2(),
    };
    if p.x_scale == XScale::Log2
        && p.series
            .iter()
            .flat_map(|s| &s.points)
            .any(|q| q.x.is_nan() || q.x <= 0.0)
    {
        return Err(invalid(PLOT, "a log-scale x must be positive"));
    }
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| tx(q.x)));
    let (x0, x1) = padded(finite_range(xs, &[]).unwrap_or((0.0, 1.0)), 0.03);
    let ys = p.series.iter().flat_map(|s| {
        s.points.iter().flat_map(|q| {
            [
                q.y,
                q.band.map_or(q.y, |b| b.0),
                q.band.map_or(q.y, |b| b.1),
            ]
        })
    });
    let (y0, y1) = match p.y_range {
        Some(r) if r.0.is_finite() && r.1.is_finite() && r.1 > r.0 => r,
        Some(r) => {
            return Err(invalid(
                PLOT,
                format!("y range {r:?} is empty or not finite"),
            ));
        }
        None => padded(finite_range(ys, &[]).unwrap_or((0.0, 1.0)), 0.08),
    };
    let log = p.x_scale == XScale::Log2;
    let x_fmt = move |v: &f64| {
        if log {
            let e = v.round();
            if (v - e).abs() < 1e-6 {
                format!("{}", 2f64.powf(e))
            } else {
                String::new()
            }
        } else {
            format!("{v:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_owned()
        }
    };
    render_chart(PLOT, size, |root| -> DrawResult {
        let mut chart = ChartBuilder::on(root)
            .caption(&p.title, font(20, BLACK))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(p.x_label.as_str())
            .y_desc(p.y_label.as_str())
            .x_label_formatter(&x_fmt)
            .x_labels(if log {
                ((x1 - x0).ceil() as usize + 1).clamp(2, 24)
            } else {
                10
            })
            .label_style(font(13, BLACK))
            .axis_desc_style(font(14, BLACK))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (s_i, s) in p.series.iter().enumerate() {
            let colour = series_colour(s_i);
            let pts: Vec<&LinePoint> = s
                .points
                .iter()
                .filter(|q| q.x.is_finite() && q.y.is_finite())
                .collect();
            let banded: Vec<(f64, (f64, f64))> = pts
                .iter()
                .filter_map(|q| {
                    q.band
                        .filter(|b| b.0.is_finite() && b.1.is_finite())
                        .map(|b| (tx(q.x), b))
                })
                .collect();
            if banded.len() >= 2 {
                let mut poly: Vec<(f64, f64)> = banded.iter().map(|&(x, b)| (x, b.1)).collect();
                poly.extend(banded.iter().rev().map(|&(x, b)| (x, b.0)));
                chart.draw_series(std::iter::once(Polygon::new(
                    poly,
                    colour.mix(0.2).filled(),
                )))?;
            }
            let line: Vec<(f64, f64)> = pts.iter().map(|q| (tx(q.x), q.y)).collect();
            chart
                .draw_series(plotters::series::LineSeries::new(
                    line.clone(),
                    colour.stroke_width(2),
                ))?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(line.iter().map(|&q| Circle::new(q, 3, colour.filled())))?;
        }
        if let Some((mx, label)) = &p.marker
            && mx.is_finite()
        {
            let x = tx(*mx);
            chart
                .draw_series(DashedLineSeries::new(
                    [(x, y0), (x, y1)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))?
                .label(label.as_str())
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(font(13, BLACK))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;
        Ok(())
    })
}
