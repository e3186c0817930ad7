//! Reliability diagram: accuracy against confidence per confidence bin, the diagonal of perfect
//! calibration, and below it how many predictions fell in each bin.

use plotters::prelude::*;
use plotters::style::text_anchor::VPos;

use super::{DrawResult, centred, font, invalid, render_chart, series_colour};
use crate::error::{Result, check_len};
use crate::image::Image;

/// One confidence bin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReliabilityBin {
    /// Lower edge of the bin.
    pub lower: f64,
    /// Upper edge of the bin.
    pub upper: f64,
    /// Predictions in the bin.
    pub count: u64,
    /// Mean confidence of those predictions (NaN when empty).
    pub mean_confidence: f64,
    /// Fraction of them that were right (NaN when empty).
    pub accuracy: f64,
}

/// One classifier's bins, with its expected calibration error if the caller computed it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReliabilitySeries {
    /// Legend name, e.g. "GP".
    pub name: String,
    /// The bins, in increasing confidence.
    pub bins: Vec<ReliabilityBin>,
    /// Expected calibration error, shown in the legend.
    pub ece: Option<f64>,
}

/// Bin predictions into `n_bins` equal-width confidence bins on 0..=1 (a confidence of exactly
/// 1 goes in the last bin). This is only grouping for the picture: the calibration metrics
/// themselves belong to the classifier's metrics.
pub fn reliability_bins(
    confidence: &[f64],
    correct: &[bool],
    n_bins: usize,
) -> Result<Vec<ReliabilityBin>> {
    check_len(
        "correct flags (one per confidence)",
        confidence.len(),
        correct.len(),
    )?;
    if n_bins == 0 || n_bins > 1000 {
        return Err(invalid(
            "reliability bins",
            format!("{n_bins} bins (need 1..=1000)"),
        ));
    }
    let mut sum_conf = vec![0.0; n_bins];
    let mut hits = vec![0u64; n_bins];
    let mut count = vec![0u64; n_bins];
    for (&c, &ok) in confidence.iter().zip(correct) {
        if !c.is_finite() {
            continue;
        }
        let b = ((c.clamp(0.0, 1.0) * n_bins as f64) as usize).min(n_bins - 1);
        sum_conf[b] += c;
        hits[b] += ok as u64;
        count[b] += 1;
    }
    Ok((0..n_bins)
        .map(|b| {
            let n = count[b] as f64;
            ReliabilityBin {
                lower: b as f64 / n_bins as f64,
                upper: (b + 1) as f64 / n_bins as f64,
                count: count[b],
                mean_confidence: if n > 0.0 { sum_conf[b] / n } else { f64::NAN },
                accuracy: if n > 0.0 {
                    hits[b] as f64 / n
                } else {
                    f64::NAN
                },
            }
        })
        .collect())
}

/// Draw the diagram: top, accuracy vs mean confidence per non-empty bin for each series with
/// the diagonal; bottom, bin counts as grouped bars labelled with the count.
pub fn reliability_diagram(
    title: &str,
    series: &[ReliabilitySeries],
    size: (u32, u32),
) -> Result<Image> {
    const PLOT: &str = "reliability diagram";
    if series.is_empty() {
        return Err(invalid(PLOT, "no series"));
    }
    render_chart(PLOT, size, |root| -> DrawResult {
        let (top, bottom) = root.split_vertically((size.1 as f64 * 0.70) as u32);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, font(20, BLACK))
            .margin(12)
            .margin_right(24)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0f64..1.0, 0.0f64..1.0)?;
        chart
            .configure_mesh()
            .x_desc("confidence (mean per bin)")
            .y_desc("accuracy")
            .label_style(font(13, BLACK))
            .axis_desc_style(font(14, BLACK))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                [(0.0, 0.0), (1.0, 1.0)],
                RGBColor(120, 120, 120).stroke_width(1),
            ))?
            .label("perfect calibration")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(120, 120, 120)));
        for (s_i, s) in series.iter().enumerate() {
            let colour = series_colour(s_i);
            let pts: Vec<(f64, f64)> = s
                .bins
                .iter()
                .filter(|b| b.count > 0 && b.mean_confidence.is_finite() && b.accuracy.is_finite())
                .map(|b| (b.mean_confidence, b.accuracy))
                .collect();
            let name = match s.ece {
                Some(e) if e.is_finite() => format!("{} (ECE {:.3})", s.name, e),
                _ => s.name.clone(),
            };
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(font(13, BLACK))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;

        // Bin counts.
        let max_count = series
            .iter()
            .flat_map(|s| s.bins.iter().map(|b| b.count))
            .max()
            .unwrap_or(0)
            .max(1);
        let mut counts = ChartBuilder::on(&bottom)
            .margin(12)
            .margin_top(4)
            .margin_right(24)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0f64..1.0, 0.0f64..(max_count as f64 * 1.25))?;
        counts
            .configure_mesh()
            .disable_x_mesh()
            .y_desc("predictions")
            .x_desc("confidence bin")
            .y_labels(4)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(font(12, BLACK))
            .axis_desc_style(font(13, BLACK))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let n_series = series.len() as f64;
        for (s_i, s) in series.iter().enumerate() {
            let colour = series_colour(s_i);
            for b in &s.bins {
                let width = (b.upper - b.lower) / n_series;
                let x0 = b.lower + width * s_i as f64 + width * 0.1;
                let x1 = x0 + width * 0.8;
                counts.draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x1, b.count as f64)],
                    colour.mix(0.75).filled(),
                )))?;
                if b.count > 0 {
                    let (px, py) = counts.backend_coord(&(0.5 * (x0 + x1), b.count as f64));
                    root.draw(&Text::new(
                        b.count.to_string(),
                        (px, py - 2),
                        centred(10, BLACK, VPos::Bottom),
                    ))?;
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_count_and_average_what_falls_in_them() {
        let conf = [0.05, 0.15, 0.95, 1.0, 0.91, f64::NAN];
        let ok = [false, true, true, true, false, true];
        let b = reliability_bins(&conf, &ok, 10).unwrap();
        assert_eq!(b.len(), 10);
        assert_eq!(b[0].count, 1);
        assert_eq!(b[0].accuracy, 0.0);
        assert_eq!(
            b[9].count, 3,
            "0.91, 0.95 and exactly 1.0 share the last bin"
        );
        assert!((b[9].accuracy - 2.0 / 3.0).abs() < 1e-12);
        assert!((b[9].mean_confidence - (0.95 + 1.0 + 0.91) / 3.0).abs() < 1e-12);
        assert!(b[5].accuracy.is_nan());
        assert_eq!(b.iter().map(|x| x.count).sum::<u64>(), 5, "NaN is skipped");
        assert!(reliability_bins(&conf, &ok[..2], 10).is_err());
        assert!(reliability_bins(&conf, &ok, 0).is_err());
    }
}
