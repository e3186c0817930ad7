//! A global shape descriptor of one object view standing on a table: how tall it is, how long
//! and wide its footprint is, and how its points are spread in height, in metres and ratios.
//!
//! FPFH histograms are scale-free; these numbers are not, which is what separates a juice box
//! from a milk carton of the same shape. They are robust statistics (percentiles, not extremes)
//! so that sensor noise, flying pixels and holes move them by millimetres, not centimetres.
//!
//! The table is given as plain numbers ([`Plane`]); this module knows nothing of how it was
//! found. Values, in order ([`SHAPE_LEN`] of them):
//!
//! | index | name | meaning |
//! |---|---|---|
//! | 0 | `height` | 98th percentile of the points' heights above the table, m |
//! | 1 | `length` | footprint extent along its major axis, m |
//! | 2 | `width` | footprint extent along its minor axis, m |
//! | 3 | `median_height` | median height / `height` (0.5 for a box seen from the side; 1 near the top for a box seen from above) |
//! | 4 | `top_fraction` | fraction of points within 1 cm of `height` (a flat top seen from above is near 1) |
//!
//! The footprint is the points projected onto the table plane; its axes are the principal axes
//! of that 2-D point set (PCA), and an extent is the distance between the 1st and 99th
//! percentiles of the points' coordinates along an axis. Percentiles interpolate linearly
//! between order statistics. `height` and the extents are measured from the points the camera
//! saw: a view shows part of the object, so a width seen edge-on is a lower bound.

use gpsort_cloud::Cloud;

use crate::error::{Error, Result};

/// Number of values of a shape descriptor.
pub const SHAPE_LEN: usize = 5;

/// Names of the values, in order (for CSV headers and reports).
pub const SHAPE_NAMES: [&str; SHAPE_LEN] =
    ["height", "length", "width", "median_height", "top_fraction"];

/// Percentile of the heights taken as the object's top.
const TOP_PERCENTILE: f64 = 0.98;
/// Percentiles bounding a footprint extent.
const EXTENT_PERCENTILES: [f64; 2] = [0.01, 0.99];
/// Band below the top counted by `top_fraction`, m.
const TOP_BAND_M: f64 = 0.01;

/// The supporting plane: `normal · p + d` is a point's height above it (metres). The normal
/// points up, out of the table. A normal that is not of unit length is normalised (with `d`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Upward normal.
    pub normal: [f32; 3],
    /// Offset.
    pub d: f32,
}

impl Plane {
    /// A plane from its coefficients `a x + b y + c z + d = 0`, `(a, b, c)` pointing up.
    pub fn new(normal: [f32; 3], d: f32) -> Plane {
        Plane { normal, d }
    }

    /// The unit normal and offset in `f64`, or an error for a plane that is not one.
    fn unit(&self) -> Result<([f64; 3], f64)> {
        let bad = || Error::BadPlane {
            normal: self.normal,
            d: self.d,
        };
        let n = self.normal.map(f64::from);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if !(len.is_finite() && len > 1e-12 && self.d.is_finite()) {
            return Err(bad());
        }
        Ok((n.map(|v| v / len), self.d as f64 / len))
    }
}

/// Linearly interpolated percentile `p` (0..1) of sorted values.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let pos = p * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    match sorted.get(i + 1) {
        Some(&next) => sorted[i] + f * (next - sorted[i]),
        None => sorted[i],
    }
}

/// Two unit vectors spanning the plane with normal `n`.
fn plane_basis(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    // Start from the world axis least aligned with n.
    let a = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() <= n[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let cross = |u: [f64; 3], v: [f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let e1 = cross(n, a);
    let l = (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt();
    let e1 = e1.map(|v| v / l);
    (e1, cross(n, e1))
}

/// The shape descriptor of an object view (see the module documentation for the values).
///
/// Non-finite points are ignored. Fewer than 3 finite points is [`Error::TooFewPoints`]; a
/// plane with a zero or non-finite normal or a non-finite offset is [`Error::BadPlane`].
/// Degenerate but finite input has a defined result: coincident points give zero extents, and
/// a view whose top is at or below the table gives `height ≤ 0` with `median_height` 0.
pub fn describe(points: &[[f32; 3]], plane: &Plane) -> Result<[f32; SHAPE_LEN]> {
    let (n, d) = plane.unit()?;
    let (e1, e2) = plane_basis(n);
    let dot =
        |a: [f64; 3], p: &[f32; 3]| a[0] * p[0] as f64 + a[1] * p[1] as f64 + a[2] * p[2] as f64;
    let finite: Vec<&[f32; 3]> = points
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    if finite.len() < 3 {
        return Err(Error::TooFewPoints {
            need: 3,
            got: finite.len(),
        });
    }
    let mut heights: Vec<f64> = finite.iter().map(|p| dot(n, p) + d).collect();
    // Footprint in plane coordinates, centred (for a well-conditioned covariance).
    let uv: Vec<[f64; 2]> = finite.iter().map(|p| [dot(e1, p), dot(e2, p)]).collect();
    let m = uv.len() as f64;
    let mean = uv
        .iter()
        .fold([0.0, 0.0], |a, q| [a[0] + q[0] / m, a[1] + q[1] / m]);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in &uv {
        let (x, y) = (q[0] - mean[0], q[1] - mean[1]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    // Major axis of the 2-D covariance (any axis when it is isotropic).
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (c, s) = (theta.cos(), theta.sin());
    let extent = |axis: [f64; 2]| {
        let mut t: Vec<f64> = uv
            .iter()
            .map(|q| (q[0] - mean[0]) * axis[0] + (q[1] - mean[1]) * axis[1])
            .collect();
        t.sort_by(f64::total_cmp);
        percentile(&t, EXTENT_PERCENTILES[1]) - percentile(&t, EXTENT_PERCENTILES[0])
    };
    let (major, minor) = (extent([c, s]), extent([-s, c]));
    let (length, width) = if major >= minor {
        (major, minor)
    } else {
        (minor, major)
    };
    heights.sort_by(f64::total_cmp);
    let height = percentile(&heights, TOP_PERCENTILE);
    let median = percentile(&heights, 0.5);
    let median_height = if height > 0.0 {
        (median / height).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let near_top = heights.len() - heights.partition_point(|&h| h < height - TOP_BAND_M);
    Ok([
        height as f32,
        length as f32,
        width as f32,
        median_height as f32,
        (near_top as f64 / m) as f32,
    ])
}

/// [`describe`] on the valid points of a cloud.
pub fn describe_cloud(cloud: &Cloud, plane: &Plane) -> Result<[f32; SHAPE_LEN]> {
    let pts: Vec<[f32; 3]> = cloud.valid_points().map(|(_, p)| p).collect();
    describe(&pts, plane)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_interpolates() {
        let v = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 0.5), 2.0);
        assert!((percentile(&v, 0.1) - 0.4).abs() < 1e-12);
        assert_eq!(percentile(&v, 1.0), 4.0);
        assert_eq!(percentile(&[7.0], 0.3), 7.0);
    }

    #[test]
    fn bad_input_is_refused_or_defined() {
        let up = Plane::new([0.0, 0.0, 1.0], 0.0);
        assert!(matches!(
            describe(&[[0.0; 3], [1.0, 0.0, 0.0]], &up),
            Err(Error::TooFewPoints { need: 3, got: 2 })
        ));
        let nan = [f32::NAN, 0.0, 0.0];
        assert!(matches!(
            describe(&[[0.0; 3], nan, [1.0, 0.0, 0.0], nan], &up),
            Err(Error::TooFewPoints { got: 2, .. })
        ));
        for bad in [
            Plane::new([0.0; 3], 0.0),
            Plane::new([f32::NAN, 0.0, 1.0], 0.0),
            Plane::new([0.0, 0.0, 1.0], f32::INFINITY),
        ] {
            assert!(matches!(
                describe(&[[0.0; 3]; 3], &bad),
                Err(Error::BadPlane { .. })
            ));
        }
        // Coincident points: zero extents, defined ratios.
        let d = describe(&[[0.1, 0.2, 0.05]; 4], &up).unwrap();
        assert_eq!(d, [0.05, 0.0, 0.0, 1.0, 1.0]);
        // Below the table.
        let d = describe(&[[0.0, 0.0, -0.1], [0.1, 0.0, -0.1], [0.0, 0.1, -0.1]], &up).unwrap();
        assert!(d[0] < 0.0 && d[3] == 0.0);
        // A non-unit normal is normalised with its offset.
        let a = describe(&[[0.0, 0.0, 0.3], [0.1, 0.0, 0.3], [0.0, 0.1, 0.3]], &up).unwrap();
        let b = describe(
            &[[0.0, 0.0, 0.3], [0.1, 0.0, 0.3], [0.0, 0.1, 0.3]],
            &Plane::new([0.0, 0.0, 4.0], 0.0),
        )
        .unwrap();
        assert_eq!(a, b);
    }
}
