//! How far each segmented object stands from every other one: the context a view was taken in.
//!
//! A classifier trained on objects seen alone is right about an object standing clear of the
//! others and often confidently wrong about one in a heap (a partial view, a fragment, two
//! objects in one segment). The loop cannot tell from the probabilities which case it is in;
//! it can from the geometry, so each detection carries its clearance.

use std::collections::{HashMap, HashSet};

use gpsort_cloud::{Cloud, Point};

/// Clearances are measured up to this (metres); an object farther than this from everything
/// else gets exactly this value.
pub const CLEARANCE_CAP: f32 = 0.05;

/// Points are thinned to one per voxel of this size before distances are taken, which bounds
/// the cost on full-resolution clouds; the clearance is then exact to about this much.
const REPRESENTATIVE_VOXEL: f32 = 0.005;

type Cell = (i32, i32, i32);

/// Squared distance between two points.
pub(crate) fn dist2(a: &Point, b: &Point) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

fn cell(p: &Point, size: f32) -> Cell {
    (
        (p[0] / size).floor() as i32,
        (p[1] / size).floor() as i32,
        (p[2] / size).floor() as i32,
    )
}

/// One point per occupied voxel of one object's valid points.
fn representatives(cloud: &Cloud, indices: &[u32]) -> Vec<Point> {
    let mut seen: HashSet<Cell> = HashSet::new();
    indices
        .iter()
        .filter_map(|&i| cloud.point(i as usize))
        .filter(|p| seen.insert(cell(p, REPRESENTATIVE_VOXEL)))
        .collect()
}

/// For each object (given by the indices of its points in `cloud`), the smallest distance from
/// its points to a point of any other object, capped at [`CLEARANCE_CAP`]. Invalid points are
/// ignored; an object with no valid point, or alone, gets the cap.
pub fn clearances(cloud: &Cloud, objects: &[&[u32]]) -> Vec<f32> {
    let reps: Vec<Vec<Point>> = objects
        .iter()
        .map(|idx| representatives(cloud, idx))
        .collect();
    // Grid cells as large as the cap: every point within the cap of a point lies in one of
    // the 27 cells around it.
    let mut grid: HashMap<Cell, Vec<(usize, Point)>> = HashMap::new();
    for (k, pts) in reps.iter().enumerate() {
        for p in pts {
            grid.entry(cell(p, CLEARANCE_CAP))
                .or_default()
                .push((k, *p));
        }
    }
    reps.iter()
        .enumerate()
        .map(|(k, pts)| {
            let mut best2 = CLEARANCE_CAP * CLEARANCE_CAP;
            for p in pts {
                let (cx, cy, cz) = cell(p, CLEARANCE_CAP);
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let Some(others) = grid.get(&(cx + dx, cy + dy, cz + dz)) else {
                                continue;
                            };
                            for (j, q) in others {
                                if *j != k {
                                    best2 = best2.min(dist2(p, q));
                                }
                            }
                        }
                    }
                }
            }
            best2.sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cloud of little cubes of points (1 cm on a side, 2 mm spacing) at the given corners.
    fn cubes(corners: &[Point]) -> (Cloud, Vec<Vec<u32>>) {
        let mut pts = Vec::new();
        let mut objects = Vec::new();
        for c in corners {
            let mut idx = Vec::new();
            for a in 0..6 {
                for b in 0..6 {
                    for e in 0..6 {
                        idx.push(pts.len() as u32);
                        pts.push([
                            c[0] + a as f32 * 0.002,
                            c[1] + b as f32 * 0.002,
                            c[2] + e as f32 * 0.002,
                        ]);
                    }
                }
            }
            objects.push(idx);
        }
        (Cloud::from_points(pts), objects)
    }

    #[test]
    fn clearance_is_the_gap_between_point_sets_up_to_the_cap() {
        // Cubes 1 cm wide: a and b 2 cm apart (gap 1 cm), c far from both.
        let (cloud, objects) = cubes(&[[0.0, 0.0, 1.0], [0.02, 0.0, 1.0], [0.5, 0.0, 1.0]]);
        let refs: Vec<&[u32]> = objects.iter().map(Vec::as_slice).collect();
        let c = clearances(&cloud, &refs);
        // Voxel thinning can only widen the gap, by less than a voxel diagonal.
        let slack = REPRESENTATIVE_VOXEL * 3f32.sqrt();
        for k in 0..2 {
            assert!(c[k] >= 0.01 - 1e-6 && c[k] <= 0.01 + slack, "{c:?}");
        }
        assert_eq!(c[2], CLEARANCE_CAP);
        // Alone on the table, or with no valid point: the cap.
        assert_eq!(clearances(&cloud, &refs[..1]), vec![CLEARANCE_CAP]);
        assert_eq!(clearances(&cloud, &[&[], refs[0]]), vec![CLEARANCE_CAP; 2]);
    }

    #[test]
    fn touching_objects_have_no_clearance() {
        let (cloud, objects) = cubes(&[[0.0, 0.0, 1.0], [0.012, 0.0, 1.0]]);
        let refs: Vec<&[u32]> = objects.iter().map(Vec::as_slice).collect();
        let c = clearances(&cloud, &refs);
        assert!(c.iter().all(|&d| d < 0.01), "{c:?}");
    }
}
