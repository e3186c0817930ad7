//! Confusion-matrix heat map (the paper's Figures 3 and 4): rows are the true class, columns
//! the predicted one; each cell shows its count and its share of the row; a last column gives
//! each class's recall, a last row each prediction's precision, the corner the overall rate.

use gpsort_cloud::Rgba;
use plotters::prelude::*;
use plotters::style::text_anchor::VPos;

use super::{DrawResult, centred, invalid, pct, readable, render_chart, rgb};
use crate::error::Result;
use crate::image::{Image, Rect, contrasting_text};

/// What the cell shading follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CellShading {
    /// The cell's share of its row (recall-normalised; readable when classes differ in size).
    #[default]
    RowFraction,
    /// The raw count relative to the largest cell.
    Count,
}

/// The input: square counts, `counts[true][predicted]`, with class names.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfusionMatrix {
    /// Chart title, e.g. "GP, unseen instances".
    pub title: String,
    /// Class names, in row/column order.
    pub classes: Vec<String>,
    /// `counts[i][j]`: samples of true class `i` predicted as `j`.
    pub counts: Vec<Vec<u64>>,
    /// What the colour follows.
    pub shading: CellShading,
}

/// The picture and where each cell of the matrix is in it (`cells[i][j]`, without margins).
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// The chart.
    pub image: Image,
    /// Pixel rectangle of each matrix cell.
    pub cells: Vec<Vec<Rect>>,
}

/// White → blue, by a value in 0..=1 (three-stop ramp like matplotlib's "Blues").
pub fn heat_colour(t: f64) -> Rgba {
    let stops = [
        (247.0, 251.0, 255.0),
        (107.0, 174.0, 214.0),
        (8.0, 48.0, 107.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (a, b, f) = if t < 0.5 {
        (stops[0], stops[1], t / 0.5)
    } else {
        (stops[1], stops[2], (t - 0.5) / 0.5)
    };
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    Rgba::rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draw the heat map at `size` pixels.
pub fn confusion_matrix(m: &ConfusionMatrix, size: (u32, u32)) -> Result<HeatMap> {
    const PLOT: &str = "confusion matrix";
    let k = m.classes.len();
    if k == 0 || k > 40 {
        return Err(invalid(PLOT, format!("{k} classes (need 1..=40)")));
    }
    if m.counts.len() != k || m.counts.iter().any(|r| r.len() != k) {
        return Err(invalid(
            PLOT,
            format!("counts must be {k}x{k}, one row per class"),
        ));
    }
    let (w, h) = (size.0 as i64, size.1 as i64);
    let label_px = 14u32;
    let widest = m
        .classes
        .iter()
        .map(|c| crate::text_size(&readable(c), label_px as f32).0 as i64)
        .max()
        .unwrap_or(0);
    let (title_h, header_h, footer_h) = (40i64, 44i64, 26i64);
    let left = (widest + 24).max(90);
    let cell_w = (w - left - 10) / (k as i64 + 1);
    let cell_h = (h - title_h - header_h - footer_h) / (k as i64 + 1);
    if cell_w < 24 || cell_h < 20 {
        return Err(invalid(PLOT, format!("{k} classes do not fit in {w}x{h}")));
    }
    let cell = |i: usize, j: usize| {
        Rect::new(
            left + j as i64 * cell_w,
            title_h + header_h + i as i64 * cell_h,
            cell_w,
            cell_h,
        )
    };
    let cells: Vec<Vec<Rect>> = (0..k)
        .map(|i| (0..k).map(|j| cell(i, j)).collect())
        .collect();

    let row_sum: Vec<u64> = m.counts.iter().map(|r| r.iter().sum()).collect();
    let col_sum: Vec<u64> = (0..k)
        .map(|j| m.counts.iter().map(|r| r[j]).sum())
        .collect();
    let total: u64 = row_sum.iter().sum();
    let correct: u64 = (0..k).map(|i| m.counts[i][i]).sum();
    let max_count = m.counts.iter().flatten().copied().max().unwrap_or(0);
    let frac = |a: u64, b: u64| {
        if b == 0 {
            f64::NAN
        } else {
            a as f64 / b as f64
        }
    };

    let image = render_chart(PLOT, size, |root| -> DrawResult {
        let title = format!(
            "{} — overall {} ({correct}/{total})",
            m.title,
            pct(frac(correct, total))
        );
        root.draw(&Text::new(
            title,
            ((w / 2) as i32, 10),
            centred(20, BLACK, VPos::Top),
        ))?;
        let big = ((cell_h / 3) as u32).clamp(10, 20);
        let small = (big * 3 / 4).max(9);
        let fill = |r: Rect, c: Rgba| {
            root.draw(&Rectangle::new(
                [(r.x0 as i32, r.y0 as i32), (r.x1 as i32, r.y1 as i32)],
                rgb(c).filled(),
            ))
        };
        let outline = |r: Rect| {
            root.draw(&Rectangle::new(
                [(r.x0 as i32, r.y0 as i32), (r.x1 as i32, r.y1 as i32)],
                RGBColor(160, 160, 160),
            ))
        };
        let two_lines = |r: Rect, top: &str, bottom: &str, bg: Rgba| -> DrawResult {
            let c = rgb(contrasting_text(bg));
            let cx = ((r.x0 + r.x1) / 2) as i32;
            let cy = ((r.y0 + r.y1) / 2) as i32;
            root.draw(&Text::new(
                top.to_owned(),
                (cx, cy - 1),
                centred(big, c, VPos::Bottom),
            ))?;
            root.draw(&Text::new(
                bottom.to_owned(),
                (cx, cy + 2),
                centred(small, c, VPos::Top),
            ))?;
            Ok(())
        };
        for i in 0..k {
            for j in 0..k {
                let n = m.counts[i][j];
                let t = match m.shading {
                    CellShading::RowFraction => frac(n, row_sum[i]),
                    CellShading::Count => frac(n, max_count),
                };
                let bg = heat_colour(t);
                fill(cells[i][j], bg)?;
                outline(cells[i][j])?;
                two_lines(cells[i][j], &n.to_string(), &pct(frac(n, row_sum[i])), bg)?;
            }
        }
        // Margins: recall per true class, precision per predicted class, overall rate.
        let margin_bg = Rgba::rgb(236, 236, 236);
        for i in 0..k {
            let r = cell(i, k);
            fill(r, margin_bg)?;
            outline(r)?;
            two_lines(
                r,
                &pct(frac(m.counts[i][i], row_sum[i])),
                &format!("of {}", row_sum[i]),
                margin_bg,
            )?;
            let r = cell(k, i);
            fill(r, margin_bg)?;
            outline(r)?;
            two_lines(
                r,
                &pct(frac(m.counts[i][i], col_sum[i])),
                &format!("of {}", col_sum[i]),
                margin_bg,
            )?;
        }
        let corner = cell(k, k);
        let corner_bg = Rgba::rgb(210, 210, 210);
        fill(corner, corner_bg)?;
        outline(corner)?;
        two_lines(corner, &pct(frac(correct, total)), "overall", corner_bg)?;

        // Axis names: true classes on the left, predicted ones on top.
        let label = font_left(label_px);
        for (i, name) in m
            .classes
            .iter()
            .chain(std::iter::once(&"precision".to_owned()))
            .enumerate()
        {
            let r = cell(i, 0);
            root.draw(&Text::new(
                readable(name),
                (12, ((r.y0 + r.y1) / 2) as i32),
                label.clone(),
            ))?;
        }
        for (j, name) in m
            .classes
            .iter()
            .chain(std::iter::once(&"recall".to_owned()))
            .enumerate()
        {
            let r = cell(0, j);
            root.draw(&Text::new(
                readable(name),
                (((r.x0 + r.x1) / 2) as i32, (r.y0 - 6) as i32),
                centred(label_px, BLACK, VPos::Bottom),
            ))?;
        }
        root.draw(&Text::new(
            "true ↓  predicted →".to_owned(),
            (12, (title_h + 4) as i32),
            super::font(12, RGBColor(90, 90, 90)),
        ))?;
        root.draw(&Text::new(
            "cell: count and % of its true class".to_owned(),
            ((w / 2) as i32, (h - 6) as i32),
            centred(12, RGBColor(90, 90, 90), VPos::Bottom),
        ))?;
        Ok(())
    })?;
    Ok(HeatMap { image, cells })
}

fn font_left(px: u32) -> TextStyle<'static> {
    use plotters::style::text_anchor::{HPos, Pos};
    super::font(px, BLACK).pos(Pos::new(HPos::Left, VPos::Center))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_darkens_monotonically() {
        let mut last = f32::INFINITY;
        for k in 0..=20 {
            let l = crate::image::luma(heat_colour(k as f64 / 20.0));
            assert!(l < last);
            last = l;
        }
    }

    #[test]
    fn non_square_counts_are_rejected() {
        let m = ConfusionMatrix {
            title: "x".into(),
            classes: vec!["a".into(), "b".into()],
            counts: vec![vec![1, 2], vec![3]],
            shading: CellShading::Count,
        };
        assert!(confusion_matrix(&m, (600, 500)).is_err());
    }
}
