//! The one typeface every picture and plot uses, compiled into the crate so that drawing text
//! works on a machine with no fonts installed.
//!
//! DejaVu Sans (Bitstream Vera licence; DejaVu changes public domain), copied from Debian's
//! `fonts-dejavu-core` 2.37; the licence text is in `assets/DejaVuSans-LICENSE.txt` and
//! `docs/show.md`.

use std::sync::{Once, OnceLock};

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};

/// The TrueType file.
pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name plotters is told to use; plotters' ab_glyph backend never looks at the system.
pub(crate) const PLOT_FAMILY: &str = "sans-serif";

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    // The bytes are compiled in and tested, so a parse failure is a build defect, not bad input.
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("embedded font parses"))
}

/// Make the embedded font plotters' `sans-serif`; idempotent and cheap after the first call.
pub(crate) fn register_with_plotters() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(
            PLOT_FAMILY,
            plotters::style::FontStyle::Normal,
            FONT_BYTES,
        )
        .is_err()
        {
            tracing::error!("plotters rejected the embedded font; plot text will be missing");
        }
    });
}

/// Width and height in pixels of `text` set at `px` pixels (the line height: ascent + descent).
pub fn text_size(text: &str, px: f32) -> (u32, u32) {
    let f = font().as_scaled(PxScale::from(px));
    let mut width = 0.0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            width += f.kern(p, id);
        }
        width += f.h_advance(id);
        prev = Some(id);
    }
    let height = f.ascent() - f.descent();
    (width.ceil().max(0.0) as u32, height.ceil().max(0.0) as u32)
}

/// Rasterise `text` with its top-left corner at (`x`, `y`), calling `plot(x, y, coverage)` for
/// every covered pixel (coverage in 0..=1). Pixels may fall outside any image; the caller clips.
pub(crate) fn rasterise(text: &str, x: f32, y: f32, px: f32, mut plot: impl FnMut(i64, i64, f32)) {
    let f = font().as_scaled(PxScale::from(px));
    let baseline = y + f.ascent();
    let mut caret = x;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            caret += f.kern(p, id);
        }
        let glyph = id.with_scale_and_position(PxScale::from(px), point(caret, baseline));
        if let Some(outline) = font().outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|gx, gy, cov| {
                plot(b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64, cov);
            });
        }
        caret += f.h_advance(id);
        prev = Some(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longer_text_is_wider_and_bigger_text_is_taller() {
        let (w1, h1) = text_size("mug", 14.0);
        let (w2, _) = text_size("mug 0.93", 14.0);
        let (_, h3) = text_size("mug", 28.0);
        assert!(w2 > w1 && w1 > 0);
        assert!(h3 > h1 && h1 >= 14);
    }

    #[test]
    fn glyphs_cover_pixels_and_spaces_do_not() {
        let mut n = 0;
        rasterise("A", 0.0, 0.0, 20.0, |_, _, c| n += (c > 0.5) as usize);
        assert!(n > 20, "an A at 20 px covers pixels, got {n}");
        let mut m = 0;
        rasterise("   ", 0.0, 0.0, 20.0, |_, _, c| m += (c > 0.0) as usize);
        assert_eq!(m, 0);
    }
}
