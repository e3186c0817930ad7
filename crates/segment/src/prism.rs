//! Polygonal-prism extraction, as PCL's `ExtractPolygonalPrismData`: the points between two
//! heights above a plane whose projection onto it falls inside a convex polygon.

use gpsort_cloud::Cloud;
use rayon::prelude::*;

use crate::geom::{dot, sub};
use crate::hull::{Hull, TableFrame};

/// One flag per point of `cloud`: valid, `min_height < height <= max_height` above the
/// frame's plane (towards the sensor), and inside `hull` once projected, at least `margin`
/// from its edges (0 for PCL's behaviour).
pub fn prism_mask(
    cloud: &Cloud,
    frame: &TableFrame,
    hull: &Hull,
    min_height: f32,
    max_height: f32,
    margin: f32,
) -> Vec<bool> {
    let limits = Limits {
        min_height,
        max_height,
        margin,
    };
    prism_candidates(cloud, frame, hull, &limits, |_| true, false)
}

/// The prism's height band and hull margin.
pub(crate) struct Limits {
    pub(crate) min_height: f32,
    pub(crate) max_height: f32,
    pub(crate) margin: f32,
}

/// [`prism_mask`] restricted to the points where `keep` holds, optionally on the rayon pool
/// (blocks of rows; the answer does not depend on it). The height, a single dot product, is
/// tested first: most points of a frame are table or background and never reach the hull.
pub(crate) fn prism_candidates(
    cloud: &Cloud,
    frame: &TableFrame,
    hull: &Hull,
    limits: &Limits,
    keep: impl Fn(usize) -> bool + Sync,
    parallel: bool,
) -> Vec<bool> {
    const BLOCK: usize = 8192;
    let xyz = cloud.xyz_raw();
    let valid = cloud.validity();
    let inside = hull.inset(limits.margin);
    let block = |b: usize, out: &mut [bool]| {
        for (k, m) in out.iter_mut().enumerate() {
            let i = b * BLOCK + k;
            if !(valid[i] && keep(i)) {
                continue;
            }
            let q = sub(xyz[i], frame.origin);
            let h = dot(q, frame.n);
            *m = h > limits.min_height
                && h <= limits.max_height
                && inside.contains([dot(q, frame.u), dot(q, frame.v)]);
        }
    };
    let mut mask = vec![false; cloud.len()];
    if parallel {
        mask.par_chunks_mut(BLOCK)
            .enumerate()
            .for_each(|(b, out)| block(b, out));
    } else {
        for (b, out) in mask.chunks_mut(BLOCK).enumerate() {
            block(b, out);
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Plane;

    #[test]
    fn keeps_points_above_the_hull_between_the_heights() {
        // Table y = 0.5 (normal towards the sensor is -y), hull the square |u|, |v| <= 0.2
        // around (0, 0.5, 1).
        let plane = Plane {
            normal: [0.0, -1.0, 0.0],
            d: 0.5,
        };
        let frame = TableFrame::new(&plane, [0.0, 0.5, 1.0]);
        let sq = [[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]];
        let hull = Hull::of(&sq);
        let c = Cloud::from_points(vec![
            [0.0, 0.45, 1.0],  // 5 cm above, inside
            [0.0, 0.55, 1.0],  // below the table
            [0.3, 0.45, 1.0],  // outside the hull
            [0.0, -0.2, 1.0],  // 70 cm above
            [0.1, 0.499, 1.1], // inside the band
            [f32::NAN, 0.4, 1.0],
        ]);
        let m = prism_mask(&c, &frame, &hull, 0.01, 0.5, 0.0);
        assert_eq!(m, vec![true, false, false, false, false, false]);
    }
}
