//! Charts for the report, drawn with plotters' bitmap backend and the embedded font:
//! confusion-matrix heat maps, reliability diagrams, per-category confidence strips (the
//! paper's Figure 5), grouped bars with confidence-interval whiskers (Table I), and line plots
//! with confidence bands (threshold sweeps, ablations).
//!
//! Every chart is returned as an [`Image`], so it can be written as PNG or
//! inlined into a [`Report`](crate::report::Report).

mod backend;
mod bars;
mod confusion;
mod lines;
mod reliability;
mod strip;

pub use bars::{BarSeries, GroupedBars, grouped_bars};
pub use confusion::{CellShading, ConfusionMatrix, HeatMap, confusion_matrix, heat_colour};
pub use lines::{LinePlot, LinePoint, LineSeries, XScale, line_plot};
pub use reliability::{ReliabilityBin, ReliabilitySeries, reliability_bins, reliability_diagram};
pub use strip::{StripPoint, confidence_strip};

use gpsort_cloud::Rgba;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{Error, Result};
use crate::font::{PLOT_FAMILY, register_with_plotters};
use crate::image::Image;

/// Smallest chart accepted: below this the axes and labels do not fit.
pub const MIN_SIZE: (u32, u32) = (240, 180);

pub(crate) type Area<'a> = DrawingArea<backend::Canvas<'a>, Shift>;
pub(crate) type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Run `draw` on a blank white `width × height` canvas and return the picture.
pub(crate) fn render_chart(
    plot: &'static str,
    (width, height): (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<Image> {
    if width < MIN_SIZE.0 || height < MIN_SIZE.1 || width > 8192 || height > 8192 {
        return Err(Error::Invalid(format!(
            "{plot}: chart size {width}x{height} must be between {}x{} and 8192x8192",
            MIN_SIZE.0, MIN_SIZE.1
        )));
    }
    register_with_plotters();
    let mut buf = vec![255u8; 3 * width as usize * height as usize];
    {
        let root = backend::Canvas::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let fail = |e: Box<dyn std::error::Error>| Error::Plot {
            plot,
            message: e.to_string(),
        };
        draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(Box::new(e)))?;
    }
    Image::from_raw(width, height, buf)
}

/// An error for inputs a chart cannot draw.
pub(crate) fn invalid(plot: &str, what: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("{plot}: {what}"))
}

/// plotters' colour for ours.
pub(crate) fn rgb(c: Rgba) -> RGBColor {
    RGBColor(c.r, c.g, c.b)
}

/// The colour of series `i` (the distinct instance palette).
pub(crate) fn series_colour(i: usize) -> RGBColor {
    rgb(crate::palette::instance_colour(i as u32))
}

/// The embedded font at `px` in `colour`.
pub(crate) fn font(px: u32, colour: RGBColor) -> TextStyle<'static> {
    (PLOT_FAMILY, px).into_font().color(&colour)
}

/// Text anchored at its centre (`v` = top/centre/bottom).
pub(crate) fn centred(px: u32, colour: RGBColor, v: VPos) -> TextStyle<'static> {
    font(px, colour).pos(Pos::new(HPos::Center, v))
}

/// "12.3%" from a fraction.
pub(crate) fn pct(fraction: f64) -> String {
    if fraction.is_finite() {
        format!("{:.1}%", 100.0 * fraction)
    } else {
        "–".into()
    }
}

/// Category names are stored as `milk_carton`; people read "milk carton".
pub(crate) fn readable(name: &str) -> String {
    name.replace('_', " ")
}

/// Finite min and max of some values, widened to include `include`; `None` if none is finite.
pub(crate) fn finite_range(
    values: impl IntoIterator<Item = f64>,
    include: &[f64],
) -> Option<(f64, f64)> {
    values
        .into_iter()
        .chain(include.iter().copied())
        .filter(|v| v.is_finite())
        .fold(None, |r, v| match r {
            None => Some((v, v)),
            Some((lo, hi)) => Some((f64::min(lo, v), f64::max(hi, v))),
        })
}

/// A range with some air around it, never empty.
pub(crate) fn padded((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 {
        let d = if lo.abs() > 1e-12 {
            lo.abs() * 0.1
        } else {
            1.0
        };
        (lo - d, hi + d)
    } else {
        (lo - span * frac, hi + span * frac)
    }
}

/// Draw category names under a chart whose x coordinate `i` is category `i`'s centre.
pub(crate) fn category_labels<X, Y>(
    root: &Area<'_>,
    chart: &ChartContext<'_, backend::Canvas<'_>, Cartesian2d<X, Y>>,
    names: &[String],
    y_value: Y::ValueType,
    px: u32,
) -> DrawResult
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged,
    Y::ValueType: Clone,
{
    for (i, name) in names.iter().enumerate() {
        let (x, y) = chart.backend_coord(&(i as f64, y_value.clone()));
        root.draw(&Text::new(
            readable(name),
            (x, y + 8),
            centred(px, BLACK, VPos::Top),
        ))?;
    }
    Ok(())
}

/// Small deterministic jitter in −0.5..0.5 from an index (SplitMix64), so strip plots look the
/// same on every run without a random generator.
pub(crate) fn jitter(i: usize) -> f64 {
    let mut z = (i as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// How a legend entry is drawn.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Mark {
    /// A filled square (bars).
    Swatch,
    /// A black diamond (the paper's value).
    Diamond,
}

/// A one-line legend centred at row `y` (kept out of the plot so it hides no data).
pub(crate) fn legend_row(
    root: &Area<'_>,
    y: i32,
    entries: &[(String, RGBColor, Mark)],
) -> DrawResult {
    let px = 13u32;
    let gap = 18;
    let widths: Vec<i32> = entries
        .iter()
        .map(|(name, _, _)| 18 + crate::text_size(name, px as f32).0 as i32)
        .collect();
    let total: i32 = widths.iter().sum::<i32>() + gap * (entries.len() as i32 - 1).max(0);
    let mut x = (root.dim_in_pixel().0 as i32 - total) / 2;
    for ((name, colour, mark), w) in entries.iter().zip(widths) {
        match mark {
            Mark::Swatch => {
                root.draw(&Rectangle::new(
                    [(x, y - 6), (x + 12, y + 6)],
                    colour.filled(),
                ))?;
            }
            Mark::Diamond => {
                root.draw(&Polygon::new(
                    vec![(x + 6, y - 7), (x + 12, y), (x + 6, y + 7), (x, y)],
                    BLACK.filled(),
                ))?;
            }
        }
        root.draw(&Text::new(
            name.clone(),
            (x + 18, y),
            font(px, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += w + gap;
    }
    Ok(())
}
