//! Per-category confidence strip plot (the paper's Figure 5): one column of points per true
//! category, each prediction at its confidence, correct ones as green dots and wrong ones as
//! red crosses, with the decision threshold as a dashed line if given.

use plotters::prelude::*;

use super::{DrawResult, category_labels, font, invalid, jitter, render_chart};
use crate::error::Result;
use crate::image::Image;
use crate::palette;

/// One prediction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StripPoint {
    /// True category (index into the names).
    pub category: usize,
    /// Confidence of the predicted class.
    pub confidence: f64,
    /// Whether the prediction was right.
    pub correct: bool,
}

/// Colour of correct predictions.
pub const CORRECT: RGBColor = RGBColor(30, 150, 60);
/// Colour of wrong predictions.
pub const WRONG: RGBColor = RGBColor(215, 30, 30);

/// Draw the strip plot; `threshold` (e.g. τ) is drawn as a horizontal line.
pub fn confidence_strip(
    title: &str,
    categories: &[String],
    points: &[StripPoint],
    threshold: Option<f64>,
    size: (u32, u32),
) -> Result<Image> {
    const PLOT: &str = "confidence strip plot";
    let k = categories.len();
    if k == 0 {
        return Err(invalid(PLOT, "no categories"));
    }
    if let Some(p) = points.iter().find(|p| p.category >= k) {
        return Err(invalid(
            PLOT,
            format!("category {} but only {k} names", p.category),
        ));
    }
    render_chart(PLOT, size, |root| -> DrawResult {
        let mut chart = ChartBuilder::on(root)
            .caption(title, font(20, BLACK))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5f64..(k as f64 - 0.5), 0.0f64..1.02)?;
        // Faint category bands help the eye keep columns apart.
        for c in (0..k).step_by(2) {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(c as f64 - 0.5, 0.0), (c as f64 + 0.5, 1.02)],
                RGBColor(246, 246, 246).filled(),
            )))?;
        }
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc("confidence of the predicted class")
            .label_style(font(13, BLACK))
            .axis_desc_style(font(14, BLACK))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        category_labels(root, &chart, categories, 0.0, 14)?;
        if let Some(t) = threshold.filter(|t| t.is_finite()) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(-0.5, t), (k as f64 - 0.5, t)],
                    6,
                    4,
                    super::rgb(palette::UNKNOWN).stroke_width(2),
                ))?
                .label(format!("threshold {t:.2}"))
                .legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], super::rgb(palette::UNKNOWN))
                });
        }
        let place = |i: usize, p: &StripPoint| {
            (
                p.category as f64 + 0.6 * jitter(i),
                p.confidence.clamp(0.0, 1.0),
            )
        };
        let finite = || {
            points
                .iter()
                .enumerate()
                .filter(|(_, p)| p.confidence.is_finite())
        };
        chart
            .draw_series(
                finite()
                    .filter(|(_, p)| p.correct)
                    .map(|(i, p)| Circle::new(place(i, p), 4, CORRECT.mix(0.8).filled())),
            )?
            .label("correct")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, CORRECT.filled()));
        chart
            .draw_series(
                finite()
                    .filter(|(_, p)| !p.correct)
                    .map(|(i, p)| Cross::new(place(i, p), 5, WRONG.stroke_width(2))),
            )?
            .label("wrong")
            .legend(|(x, y)| Cross::new((x + 10, y), 5, WRONG.stroke_width(2)));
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
