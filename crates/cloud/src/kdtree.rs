//! Neighbour search over a fixed set of 3-D points, backed by kiddo's immutable kd-tree.
//!
//! Results carry the index into the slice the tree was built from and the *squared* Euclidean
//! distance, as PCL's `radiusSearch`/`nearestKSearch` report them.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::Point;

/// One neighbour: index into the build slice and squared distance to the query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// Index of the point in the slice given to [`KdTree::build`].
    pub index: u32,
    /// Squared Euclidean distance to the query.
    pub dist2: f32,
}

/// A kd-tree over a fixed set of points.
pub struct KdTree {
    tree: Option<ImmutableKdTree<f32, 3>>,
    len: usize,
}

impl std::fmt::Debug for KdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree").field("len", &self.len).finish()
    }
}

impl KdTree {
    /// Build a tree over `points`. Every point must be finite (take a cloud's
    /// [`valid_subset`](crate::Cloud::valid_subset) first); non-finite points are a programming
    /// error and panic.
    pub fn build(points: &[Point]) -> Self {
        assert!(
            points.iter().flatten().all(|v| v.is_finite()),
            "kd-tree points must be finite"
        );
        assert!(
            points.len() < u32::MAX as usize,
            "too many points for u32 indices"
        );
        let tree = if points.is_empty() {
            None
        } else {
            Some(ImmutableKdTree::new_from_slice(points).expect("finite points build a tree"))
        };
        KdTree {
            tree,
            len: points.len(),
        }
    }

    /// Number of points in the tree.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if the tree holds no points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// All points with squared distance `<= radius²` from `query`, the query point itself
    /// included when it is in the tree, sorted by distance. Appends to `out` after clearing it.
    pub fn radius(&self, query: &Point, radius: f32, out: &mut Vec<Neighbour>) {
        self.radius_unsorted(query, radius, out);
        out.sort_by(|a, b| a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index)));
    }

    /// As [`KdTree::radius`], in no particular order (faster when order does not matter).
    pub fn radius_unsorted(&self, query: &Point, radius: f32, out: &mut Vec<Neighbour>) {
        out.clear();
        let Some(tree) = &self.tree else { return };
        let found = tree
            .query(query)
            .within::<SquaredEuclidean<f32>>(radius * radius)
            .unsorted()
            .execute();
        out.extend(found.into_iter().map(|r| Neighbour {
            index: r.item,
            dist2: r.distance,
        }));
    }

    /// The `k` nearest points to `query`, nearest first (fewer if the tree is smaller).
    pub fn knn(&self, query: &Point, k: usize, out: &mut Vec<Neighbour>) {
        out.clear();
        let (Some(tree), Some(k)) = (&self.tree, NonZeroUsize::new(k.min(self.len))) else {
            return;
        };
        let found = tree
            .query(query)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute();
        out.extend(found.into_iter().map(|r| Neighbour {
            index: r.item,
            dist2: r.distance,
        }));
    }

    /// The nearest point to `query`, `None` for an empty tree.
    pub fn nearest(&self, query: &Point) -> Option<Neighbour> {
        let tree = self.tree.as_ref()?;
        let r = tree
            .query(query)
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        Some(Neighbour {
            index: r.item,
            dist2: r.distance,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(points: &[Point], q: &Point, r: f32) -> Vec<u32> {
        let mut v: Vec<u32> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>() <= r * r)
            .map(|(i, _)| i as u32)
            .collect();
        v.sort();
        v
    }

    #[test]
    fn radius_and_knn_agree_with_brute_force() {
        // A deterministic pseudo-random cloud with duplicates, as real scans have.
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        let mut pts: Vec<Point> = (0..2000).map(|_| [next(), next(), next()]).collect();
        pts.extend_from_within(0..50);
        let tree = KdTree::build(&pts);
        let mut out = Vec::new();
        for q in pts.iter().step_by(97) {
            tree.radius(q, 0.1, &mut out);
            let mut got: Vec<u32> = out.iter().map(|n| n.index).collect();
            got.sort();
            assert_eq!(got, brute(&pts, q, 0.1));
            assert!(out.windows(2).all(|w| w[0].dist2 <= w[1].dist2));
            tree.knn(q, 8, &mut out);
            assert_eq!(out.len(), 8);
            let mut d: Vec<f32> = pts
                .iter()
                .map(|p| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum())
                .collect();
            d.sort_by(f32::total_cmp);
            assert!((out[7].dist2 - d[7]).abs() < 1e-6);
        }
    }

    #[test]
    fn empty_tree_answers_nothing() {
        let tree = KdTree::build(&[]);
        let mut out = vec![Neighbour {
            index: 0,
            dist2: 0.0,
        }];
        tree.radius(&[0.0; 3], 1.0, &mut out);
        assert!(out.is_empty());
        assert!(tree.nearest(&[0.0; 3]).is_none());
    }
}
