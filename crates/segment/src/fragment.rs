//! Pieces too small or too thin to describe: a strip of a mug's handle, a rim, a sliver of an
//! object mostly hidden behind another, debris. A descriptor computed on them says nothing
//! about what they belong to, yet a classifier gives them a class as confidently as a whole
//! object. They are merged into the segment they touch where there is one (`interior.rs`);
//! what is left is marked [`Object::fragment`](crate::Object::fragment) for the caller to
//! treat as no evidence.
//!
//! The test is on physical size, not point count, so that it means the same on a sensor with
//! a finer or coarser grid and at any range: the spread of the piece's points along its
//! principal directions.

use crate::geom::{Moments, eigenvalues};

/// A piece narrower than this (metres) is a strip: 2.5 cm, the paper's FPFH radius (the demo's
/// model describes with 3.5 cm) — a strip fits in one neighbourhood across, so every
/// descriptor on it is one of an edge.
pub const FRAGMENT_WIDTH: f32 = 0.025;
/// A piece shorter than this (metres) is a speck: one neighbourhood's diameter.
pub const FRAGMENT_LENGTH: f32 = 0.05;

/// Whether the points with these moments form a fragment. Width and length are √12 times the
/// standard deviations along the second and the first principal direction (exact for a
/// uniformly sampled strip; a disc or a cylinder wall comes out a little shorter).
pub(crate) fn is_fragment(m: &Moments) -> bool {
    let [_, width, length] = eigenvalues(m.covariance()).map(|l| (12.0 * l.max(0.0)).sqrt() as f32);
    width < FRAGMENT_WIDTH || length < FRAGMENT_LENGTH
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moments(points: impl Iterator<Item = [f32; 3]>) -> Moments {
        let mut m = Moments::new([0.5, 0.2, 1.0]);
        for p in points {
            m.add(p);
        }
        m
    }

    #[test]
    fn strips_and_specks_are_fragments_a_box_face_is_not() {
        let grid = |w: f32, h: f32| {
            (0..40).flat_map(move |i| {
                (0..40).map(move |j| [0.5 + w * i as f32 / 39.0, 0.2 + h * j as f32 / 39.0, 1.0])
            })
        };
        // A 2 cm × 8 cm strip (a handle piece), a 4.5 cm square (a speck).
        assert!(is_fragment(&moments(grid(0.02, 0.08))));
        assert!(is_fragment(&moments(grid(0.045, 0.045))));
        // A 6 cm × 10 cm face, a 3 cm × 6 cm face.
        assert!(!is_fragment(&moments(grid(0.06, 0.10))));
        assert!(!is_fragment(&moments(grid(0.03, 0.06))));
    }
}
