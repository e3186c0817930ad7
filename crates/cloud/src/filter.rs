//! Point filters: pass-through (keep points inside limits along an axis) and voxel grid
//! (one centroid per occupied voxel, as PCL's `VoxelGrid`).
//!
//! Both see only valid points: an invalid point never passes a filter and never contributes to
//! a centroid.

use crate::{Cloud, Point, Rgba};

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis (depth, for a camera-frame cloud).
    Z,
}

impl Axis {
    /// Index of the axis in a [`Point`].
    pub const fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// PCL's `PassThrough`: keep the points whose coordinate along `axis` lies in `[min, max]`
/// (or outside it, when `negative`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PassThrough {
    /// The axis tested.
    pub axis: Axis,
    /// Lower limit, inclusive.
    pub min: f32,
    /// Upper limit, inclusive.
    pub max: f32,
    /// Keep the points outside the limits instead.
    pub negative: bool,
}

impl PassThrough {
    /// Keep points with `min <= p[axis] <= max`.
    pub const fn new(axis: Axis, min: f32, max: f32) -> Self {
        PassThrough {
            axis,
            min,
            max,
            negative: false,
        }
    }

    /// Whether a (valid) point passes.
    pub fn passes(&self, p: &Point) -> bool {
        let v = p[self.axis.index()];
        let inside = v >= self.min && v <= self.max;
        inside != self.negative
    }

    /// One flag per point of `cloud`: valid and passing.
    pub fn mask(&self, cloud: &Cloud) -> Vec<bool> {
        cloud
            .xyz_raw()
            .iter()
            .zip(cloud.validity())
            .map(|(p, &v)| v && self.passes(p))
            .collect()
    }

    /// Indices of the valid points that pass, ascending (PCL's `filter(Indices&)`).
    pub fn indices(&self, cloud: &Cloud) -> Vec<u32> {
        cloud
            .valid_points()
            .filter(|(_, p)| self.passes(p))
            .map(|(i, _)| i as u32)
            .collect()
    }

    /// The cloud with every point that does not pass made invalid; layout and channels kept
    /// (PCL's `setKeepOrganized(true)`).
    pub fn apply_organized(&self, cloud: &Cloud) -> Cloud {
        let mut out = cloud.clone();
        for (i, keep) in self.mask(cloud).into_iter().enumerate() {
            if !keep && out.is_valid(i) {
                out.invalidate(i);
            }
        }
        out
    }

    /// The passing points as a dense unorganized cloud with the map back (PCL's default).
    pub fn apply(&self, cloud: &Cloud) -> crate::Subset {
        cloud.select(self.indices(cloud))
    }
}

/// The result of [`voxel_grid`]: one centroid per occupied voxel, and which voxel every input
/// point fell into, so results on the centroids can be spread back onto the input.
#[derive(Clone, Debug, PartialEq)]
pub struct Voxelized {
    /// One point per occupied voxel (with at least `min_points` points), dense and unorganized,
    /// ordered as PCL orders them (by voxel index, x fastest). Colours are averaged when the
    /// input has them; other channels are dropped.
    pub cloud: Cloud,
    /// For each input point, the index of its centroid in `cloud`; `None` for invalid points
    /// and for points of voxels with fewer than `min_points` points.
    pub voxel_of: Vec<Option<u32>>,
}

/// Why a voxel grid cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VoxelError {
    /// A leaf size is not a positive finite number.
    #[error("voxel leaf size must be positive and finite, got {0:?}")]
    BadLeaf([f32; 3]),
}

/// PCL's `VoxelGrid`: bucket the valid points into axis-aligned boxes of size `leaf`
/// (anchored at `floor(min / leaf)`, as PCL does) and replace each occupied box by the centroid
/// of its points. Voxels with fewer than `min_points` points are dropped (PCL's
/// `setMinimumPointsNumberPerVoxel`; 0 or 1 keeps all).
pub fn voxel_grid(
    cloud: &Cloud,
    leaf: [f32; 3],
    min_points: usize,
) -> Result<Voxelized, VoxelError> {
    if leaf.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
        return Err(VoxelError::BadLeaf(leaf));
    }
    let inv = leaf.map(|l| 1.0 / l);
    // Integer voxel coordinates, as PCL: floor(p * (1 / leaf)).
    let cell = |p: &Point| -> [i64; 3] {
        [
            (p[0] * inv[0]).floor() as i64,
            (p[1] * inv[1]).floor() as i64,
            (p[2] * inv[2]).floor() as i64,
        ]
    };
    let mut keyed: Vec<([i64; 3], u32)> = cloud
        .valid_points()
        .map(|(i, p)| (cell(&p), i as u32))
        .collect();
    let mut voxel_of = vec![None; cloud.len()];
    if keyed.is_empty() {
        return Ok(Voxelized {
            cloud: Cloud::from_points(Vec::new()),
            voxel_of,
        });
    }
    // PCL's linear index is x + y * dx + z * dx * dy over the bounding box: sorting by
    // (z, y, x) gives the same order without forming the product, which cannot overflow here.
    keyed.sort_unstable_by_key(|(c, i)| (c[2], c[1], c[0], *i));
    let xyz = cloud.xyz_raw();
    let colours = cloud.rgba();
    let mut points = Vec::new();
    let mut rgba = Vec::new();
    let mut start = 0;
    while start < keyed.len() {
        let key = keyed[start].0;
        let end = start + keyed[start..].iter().take_while(|(c, _)| *c == key).count();
        let members = &keyed[start..end];
        start = end;
        if members.len() < min_points {
            continue;
        }
        let mut sum = [0f64; 3];
        let mut csum = [0u64; 4];
        for &(_, i) in members {
            let p = xyz[i as usize];
            for k in 0..3 {
                sum[k] += p[k] as f64;
            }
            if let Some(c) = colours {
                let c = c[i as usize];
                csum[0] += c.r as u64;
                csum[1] += c.g as u64;
                csum[2] += c.b as u64;
                csum[3] += c.a as u64;
            }
        }
        let n = members.len() as f64;
        let id = points.len() as u32;
        points.push(sum.map(|s| (s / n) as f32));
        if colours.is_some() {
            let m = members.len() as u64;
            // Rounded mean of each channel.
            let avg = |s: u64| ((s + m / 2) / m) as u8;
            rgba.push(Rgba {
                r: avg(csum[0]),
                g: avg(csum[1]),
                b: avg(csum[2]),
                a: avg(csum[3]),
            });
        }
        for &(_, i) in members {
            voxel_of[i as usize] = Some(id);
        }
    }
    let mut out = Cloud::from_points(points);
    out.set_viewpoint(cloud.viewpoint());
    if colours.is_some() {
        out.set_rgba(rgba, cloud.rgb_storage());
    }
    Ok(Voxelized {
        cloud: out,
        voxel_of,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pass_through_keeps_inclusive_limits_and_drops_invalid() {
        let c = Cloud::organized(
            2,
            2,
            vec![
                [0.0, 0.0, 0.5],
                [0.0, 0.0, 1.0],
                [f32::NAN, 0.0, 0.7],
                [0.0, 0.0, 1.01],
            ],
        );
        let f = PassThrough::new(Axis::Z, 0.5, 1.0);
        assert_eq!(f.mask(&c), vec![true, true, false, false]);
        assert_eq!(f.indices(&c), vec![0, 1]);
        let neg = PassThrough {
            negative: true,
            ..f
        };
        assert_eq!(neg.indices(&c), vec![3]);
        let org = f.apply_organized(&c);
        assert_eq!((org.width(), org.height()), (2, 2));
        assert_eq!(org.validity(), &[true, true, false, false]);
        let sub = f.apply(&c);
        assert_eq!(sub.cloud.len(), 2);
        assert_eq!(sub.index, vec![0, 1]);
    }

    #[test]
    fn voxel_centroids_match_hand_computed_answers() {
        // Leaf 0.1: cells are anchored at multiples of 0.1, negative coordinates floor down.
        let pts = vec![
            [0.01, 0.01, 0.01],
            [0.03, 0.05, 0.09],
            [0.15, 0.01, 0.01],
            [-0.01, 0.01, 0.01],
            [f32::NAN, 0.0, 0.0],
            [0.02, 0.03, 0.05],
        ];
        let mut c = Cloud::from_points(pts);
        c.set_rgba(
            vec![
                Rgba::rgb(10, 0, 0),
                Rgba::rgb(20, 0, 0),
                Rgba::rgb(30, 0, 0),
                Rgba::rgb(40, 0, 0),
                Rgba::rgb(0, 0, 0),
                Rgba::rgb(31, 0, 0),
            ],
            crate::RgbStorage::FloatRgb,
        );
        let v = voxel_grid(&c, [0.1; 3], 0).unwrap();
        assert_eq!(v.cloud.len(), 3);
        // Order: x fastest, so the cell at x = -1 comes first.
        let got: Vec<Point> = v.cloud.valid_points().map(|(_, p)| p).collect();
        let close = |a: Point, b: Point| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-6);
        assert!(close(got[0], [-0.01, 0.01, 0.01]));
        assert!(close(got[1], [0.02, 0.03, 0.05]));
        assert!(close(got[2], [0.15, 0.01, 0.01]));
        assert_eq!(
            v.voxel_of,
            vec![Some(1), Some(1), Some(2), Some(0), None, Some(1)]
        );
        // (10 + 20 + 31) / 3 = 20.33 rounds to 20.
        assert_eq!(v.cloud.rgba().unwrap()[1].r, 20);

        let sparse = voxel_grid(&c, [0.1; 3], 2).unwrap();
        assert_eq!(sparse.cloud.len(), 1);
        assert_eq!(sparse.voxel_of[2], None);
    }

    #[test]
    fn voxel_rejects_bad_leaves_and_handles_empty_clouds() {
        let c = Cloud::from_points(vec![[f32::NAN; 3]]);
        assert!(voxel_grid(&c, [0.0, 0.1, 0.1], 0).is_err());
        assert!(voxel_grid(&c, [f32::NAN, 0.1, 0.1], 0).is_err());
        let v = voxel_grid(&c, [0.1; 3], 0).unwrap();
        assert!(v.cloud.is_empty());
        assert_eq!(v.voxel_of, vec![None]);
    }
}
