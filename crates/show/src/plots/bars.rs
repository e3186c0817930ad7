//! Grouped bar chart with 95% confidence-interval whiskers (Table I: objects correctly binned
//! per category and policy), with the paper's value marked beside ours where it has one.

use plotters::prelude::*;
use plotters::style::text_anchor::VPos;

use super::{
    DrawResult, Mark, category_labels, finite_range, font, invalid, legend_row, padded,
    render_chart, series_colour,
};
use crate::error::Result;
use crate::image::Image;

/// One series of bars (e.g. one policy), one value per group.
#[derive(Clone, Debug, PartialEq)]
pub struct BarSeries {
    /// Legend name.
    pub name: String,
    /// Bar heights, one per group (NaN: no bar).
    pub values: Vec<f64>,
    /// Interval `(low, high)` per group, drawn as a whisker.
    pub ci: Option<Vec<(f64, f64)>>,
    /// The paper's value per group where it reports one, drawn as a black diamond.
    pub paper: Option<Vec<Option<f64>>>,
}

/// The chart's input.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupedBars {
    /// Title.
    pub title: String,
    /// Group names along x (e.g. categories, or "uncluttered" / "cluttered").
    pub groups: Vec<String>,
    /// The series, drawn side by side within each group.
    pub series: Vec<BarSeries>,
    /// What y measures.
    pub y_label: String,
    /// Fixed y range; by default from zero to just above the largest bar or whisker.
    pub y_range: Option<(f64, f64)>,
}

/// Draw the chart.
pub fn grouped_bars(b: &GroupedBars, size: (u32, u32)) -> Result<Image> {
    const PLOT: &str = "grouped bars";
    let g = b.groups.len();
    if g == 0 || b.series.is_empty() {
        return Err(invalid(PLOT, "needs at least one group and one series"));
    }
    for s in &b.series {
        let bad = s.values.len() != g
            || s.ci.as_ref().is_some_and(|c| c.len() != g)
            || s.paper.as_ref().is_some_and(|p| p.len() != g);
        if bad {
            return Err(invalid(
                PLOT,
                format!("series {:?} needs one value per group ({g})", s.name),
            ));
        }
    }
    let all = b.series.iter().flat_map(|s| {
        let ci = s.ci.iter().flatten().flat_map(|&(lo, hi)| [lo, hi]);
        let paper = s.paper.iter().flatten().flatten().copied();
        s.values.iter().copied().chain(ci).chain(paper)
    });
    let (y0, y1) = match b.y_range {
        Some(r) if r.0.is_finite() && r.1.is_finite() && r.1 > r.0 => r,
        Some(r) => {
            return Err(invalid(
                PLOT,
                format!("y range {r:?} is empty or not finite"),
            ));
        }
        None => {
            let (lo, hi) = padded(finite_range(all, &[0.0]).unwrap_or((0.0, 1.0)), 0.08);
            (lo.min(0.0), hi)
        }
    };
    render_chart(PLOT, size, |root| -> DrawResult {
        let mut chart = ChartBuilder::on(root)
            .margin(14)
            .margin_top(66)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(-0.5f64..(g as f64 - 0.5), y0..y1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc(b.y_label.as_str())
            .label_style(font(13, BLACK))
            .axis_desc_style(font(14, BLACK))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        category_labels(root, &chart, &b.groups, y0, 14)?;
        let n = b.series.len() as f64;
        let slot = 0.8 / n;
        let mut paper_shown = false;
        let mut legend = Vec::new();
        for (s_i, s) in b.series.iter().enumerate() {
            let colour = series_colour(s_i);
            let centre = |gi: usize| gi as f64 - 0.4 + slot * (s_i as f64 + 0.5);
            let bars = s
                .values
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(gi, &v)| {
                    let x = centre(gi);
                    Rectangle::new(
                        [
                            (x - 0.42 * slot, y0.max(0.0).min(v)),
                            (x + 0.42 * slot, v.max(y0.max(0.0))),
                        ],
                        colour.filled(),
                    )
                });
            chart.draw_series(bars)?;
            legend.push((s.name.clone(), colour, Mark::Swatch));
            if let Some(ci) = &s.ci {
                for (gi, &(lo, hi)) in ci.iter().enumerate() {
                    if !(lo.is_finite() && hi.is_finite()) {
                        continue;
                    }
                    let x = centre(gi);
                    let cap = 0.15 * slot;
                    let ink = BLACK.stroke_width(2);
                    chart.draw_series([
                        PathElement::new([(x, lo), (x, hi)], ink),
                        PathElement::new([(x - cap, lo), (x + cap, lo)], ink),
                        PathElement::new([(x - cap, hi), (x + cap, hi)], ink),
                    ])?;
                }
            }
            if let Some(paper) = &s.paper {
                let marks: Vec<_> = paper
                    .iter()
                    .enumerate()
                    .filter_map(|(gi, p)| p.filter(|v| v.is_finite()).map(|v| (centre(gi), v)))
                    .collect();
                chart.draw_series(marks.iter().map(|&p| {
                    EmptyElement::at(p)
                        + Polygon::new(vec![(0, -7), (6, 0), (0, 7), (-6, 0)], BLACK.filled())
                }))?;
                paper_shown |= !marks.is_empty();
            }
        }
        if paper_shown {
            legend.push(("paper".to_owned(), BLACK, Mark::Diamond));
        }
        let mid = (root.dim_in_pixel().0 / 2) as i32;
        root.draw(&Text::new(
            b.title.clone(),
            (mid, 12),
            super::centred(20, BLACK, VPos::Top),
        ))?;
        legend_row(root, 52, &legend)?;
        Ok(())
    })
}
