//! Polygonal-prism extraction, as PCL's `ExtractPolygonalPrismData`: the points between two
//! heights above a plane whose projection onto it falls inside a convex polygon.

use gpsort_cloud::Cloud;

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
    let mut mask = vec![false; cloud.len()];
    for (i, p) in cloud.valid_points() {
        let l = frame.to_local(p);
        mask[i] =
            l[2] > min_height && l[2] <= max_height && hull.contains_inset([l[0], l[1]], margin);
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
