//! Euclidean clustering, as PCL's `EuclideanClusterExtraction`: points closer than a tolerance
//! are in the same cluster; clusters outside `[min_size, max_size]` are dropped. Two paths with
//! the same contract: a kd-tree for any cloud, and image-grid neighbours for organized clouds
//! (PCL's `OrganizedConnectedComponentSegmentation` with a Euclidean comparator), which needs
//! no tree and runs in one pass.

use gpsort_cloud::{Cloud, KdTree, Neighbour, Point};
use serde::Serialize;

use crate::geom::dist2;

/// Clustering limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClusterParams {
    /// Largest distance between neighbours of one cluster, metres.
    pub tolerance: f32,
    /// Smallest cluster kept, in points.
    pub min_size: usize,
    /// Largest cluster kept, in points.
    pub max_size: usize,
}

impl Default for ClusterParams {
    fn default() -> Self {
        ClusterParams {
            tolerance: 0.02,
            min_size: 100,
            max_size: 300_000,
        }
    }
}

/// Union–find with path halving and union by size; roots are deterministic for a given
/// sequence of unions.
#[derive(Clone, Debug)]
pub(crate) struct DisjointSets {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl DisjointSets {
    pub(crate) fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = self.parent[x as usize];
        }
        x
    }

    pub(crate) fn union(&mut self, a: u32, b: u32) -> u32 {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return a;
        }
        if self.size[a as usize] < self.size[b as usize]
            || (self.size[a as usize] == self.size[b as usize] && a > b)
        {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
        a
    }

    pub(crate) fn set_size(&mut self, x: u32) -> usize {
        let r = self.find(x);
        self.size[r as usize] as usize
    }
}

/// Each point's segment: its index in `clusters` (lists of point indices of a cloud of `len`
/// points), `u32::MAX` for points in none.
pub(crate) fn segment_of_point(len: usize, clusters: &[Vec<u32>]) -> Vec<u32> {
    let mut seg_of = vec![u32::MAX; len];
    for (s, c) in clusters.iter().enumerate() {
        for &i in c {
            seg_of[i as usize] = s as u32;
        }
    }
    seg_of
}

/// The clusters joined as `sets` (over their indices) says: each sorted, ordered by
/// decreasing size, ties by first point, as every stage hands clusters on.
pub(crate) fn join(clusters: Vec<Vec<u32>>, sets: &mut DisjointSets) -> Vec<Vec<u32>> {
    let mut merged: Vec<Vec<u32>> = vec![Vec::new(); clusters.len()];
    for (s, c) in clusters.into_iter().enumerate() {
        merged[sets.find(s as u32) as usize].extend(c);
    }
    merged.retain(|c| !c.is_empty());
    for c in &mut merged {
        c.sort_unstable();
    }
    merged.sort_by_key(|c| (std::cmp::Reverse(c.len()), c[0]));
    merged
}

/// Group the members of `sets` (only the elements where `member` is true) into clusters,
/// keep those with a size in `[min, max]`, and order them by decreasing size, ties by
/// smallest element. Each cluster lists its elements ascending.
pub(crate) fn collect_clusters(
    sets: &mut DisjointSets,
    member: impl Fn(usize) -> bool,
    n: usize,
    min: usize,
    max: usize,
) -> Vec<Vec<u32>> {
    let mut slot = vec![u32::MAX; n];
    let mut clusters: Vec<Vec<u32>> = Vec::new();
    for i in 0..n {
        if !member(i) {
            continue;
        }
        let r = sets.find(i as u32) as usize;
        if slot[r] == u32::MAX {
            slot[r] = clusters.len() as u32;
            clusters.push(Vec::new());
        }
        clusters[slot[r] as usize].push(i as u32);
    }
    clusters.retain(|c| c.len() >= min && c.len() <= max);
    // Stable: equal sizes keep first-element order.
    clusters.sort_by_key(|c| std::cmp::Reverse(c.len()));
    clusters
}

/// Euclidean clusters of `points` on a kd-tree. Returns indices into `points`, clusters by
/// decreasing size.
pub fn euclidean_clusters(points: &[Point], params: &ClusterParams) -> Vec<Vec<u32>> {
    let tree = KdTree::build(points);
    euclidean_clusters_with(points, &tree, params)
}

/// As [`euclidean_clusters`], with a tree already built on `points`.
pub fn euclidean_clusters_with(
    points: &[Point],
    tree: &KdTree,
    params: &ClusterParams,
) -> Vec<Vec<u32>> {
    let n = points.len();
    let mut sets = DisjointSets::new(n);
    let mut seen = vec![false; n];
    let mut queue: Vec<u32> = Vec::new();
    let mut nb: Vec<Neighbour> = Vec::new();
    for start in 0..n {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        queue.clear();
        queue.push(start as u32);
        while let Some(q) = queue.pop() {
            tree.radius_unsorted(&points[q as usize], params.tolerance, &mut nb);
            for r in &nb {
                if !seen[r.index as usize] {
                    seen[r.index as usize] = true;
                    sets.union(start as u32, r.index);
                    queue.push(r.index);
                }
            }
        }
    }
    collect_clusters(&mut sets, |_| true, n, params.min_size, params.max_size)
}

/// Euclidean clusters of the points of an organized `cloud` where `mask` is set, joining
/// 8-connected grid neighbours closer than the tolerance. Indices are into the cloud.
pub fn organized_euclidean_clusters(
    cloud: &Cloud,
    mask: &[bool],
    params: &ClusterParams,
) -> Vec<Vec<u32>> {
    let (w, h) = (cloud.width(), cloud.height());
    let xyz = cloud.xyz_raw();
    let on = |i: usize| mask[i] && cloud.is_valid(i);
    let t2 = params.tolerance * params.tolerance;
    let mut sets = DisjointSets::new(cloud.len());
    for row in 0..h {
        for col in 0..w {
            let i = row * w + col;
            if !on(i) {
                continue;
            }
            for j in forward_neighbours(w, h, row, col) {
                if on(j) && dist2(xyz[i], xyz[j]) <= t2 {
                    sets.union(i as u32, j as u32);
                }
            }
        }
    }
    collect_clusters(&mut sets, on, cloud.len(), params.min_size, params.max_size)
}

/// The image rows holding at least one set entry of `mask` (row-major, `w` wide), as a range:
/// the per-pixel passes of the later stages skip the sky and the floor.
pub(crate) fn masked_rows(mask: &[bool], w: usize) -> std::ops::Range<usize> {
    let first = mask.iter().position(|&m| m);
    let last = mask.iter().rposition(|&m| m);
    match (first, last) {
        (Some(a), Some(b)) => a / w..b / w + 1,
        _ => 0..0,
    }
}

/// The 8-neighbours of (`row`, `col`) that come later in row-major order (right, and the three
/// below), so that visiting every pixel visits every neighbour pair once.
pub(crate) fn forward_neighbours(
    w: usize,
    h: usize,
    row: usize,
    col: usize,
) -> impl Iterator<Item = usize> {
    let i = row * w + col;
    let right = (col + 1 < w).then_some(i + 1);
    let below = row + 1 < h;
    let down_left = (below && col > 0).then(|| i + w - 1);
    let down = below.then_some(i + w);
    let down_right = (below && col + 1 < w).then(|| i + w + 1);
    [right, down_left, down, down_right].into_iter().flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two 10×10 patches of points 5 mm apart, 5 cm between them, on a 30×10 grid.
    fn two_patches() -> Cloud {
        let (w, h) = (30, 10);
        let mut pts = vec![[f32::NAN; 3]; w * h];
        for r in 0..h {
            for c in 0..w {
                let x = c as f32 * 0.005 + if c >= 15 { 0.05 } else { 0.0 };
                if !(10..15).contains(&c) {
                    pts[r * w + c] = [x, r as f32 * 0.005, 1.0];
                }
            }
        }
        Cloud::organized(w, h, pts)
    }

    #[test]
    fn grid_and_tree_clusters_agree() {
        let c = two_patches();
        let p = ClusterParams {
            tolerance: 0.02,
            min_size: 10,
            max_size: 1000,
        };
        let grid = organized_euclidean_clusters(&c, &vec![true; c.len()], &p);
        assert_eq!(grid.len(), 2);
        assert_eq!(grid[0].len(), 150, "the right patch is bigger");
        let s = c.valid_subset();
        let pts: Vec<Point> = s.cloud.valid_points().map(|(_, p)| p).collect();
        let tree: Vec<Vec<u32>> = euclidean_clusters(&pts, &p)
            .into_iter()
            .map(|cl| cl.into_iter().map(|j| s.index[j as usize]).collect())
            .collect();
        assert_eq!(grid, tree);
    }

    #[test]
    fn size_limits_drop_clusters() {
        let c = two_patches();
        let mask = vec![true; c.len()];
        let p = ClusterParams {
            tolerance: 0.02,
            min_size: 101,
            max_size: 149,
        };
        assert!(organized_euclidean_clusters(&c, &mask, &p).is_empty());
        let merged = ClusterParams {
            tolerance: 0.09,
            min_size: 1,
            max_size: 1000,
        };
        let pts: Vec<Point> = c.valid_points().map(|(_, p)| p).collect();
        assert_eq!(euclidean_clusters(&pts, &merged).len(), 1);
    }
}
