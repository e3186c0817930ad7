//! Fixed-radius neighbour search on a uniform grid of cells at least one radius wide.
//!
//! Points are stored sorted by cell (structure of arrays), so a query reads nine contiguous
//! runs of memory, and a range of sorted positions is a spatial slab: what the multi-threaded
//! SPFH pass needs to give each worker a small private accumulator.
//!
//! Distances are computed as PCL's FLANN kd-tree does, `((dx² + dy²) + dz²)` in `f32`, and a
//! neighbour is a point with squared distance strictly below `(f32)(r·r)` with `r·r` in `f64`
//! (FLANN's radius result set uses `<`; PCL squares the radius in double, then casts).

use gpsort_cloud::Point;

/// The squared radius exactly as PCL hands it to FLANN.
pub(crate) fn pcl_radius2(radius: f64) -> f32 {
    (radius * radius) as f32
}

#[cfg(test)]
/// Squared distance in FLANN's `L2_Simple` order.
#[inline(always)]
pub(crate) fn dist2(a: &Point, b: &Point) -> f32 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// Points bucketed into cells, sorted by cell key (major axis = the longest one).
pub(crate) struct Grid {
    /// `order[s]` is the input index of the point at sorted position `s`.
    pub order: Vec<u32>,
    /// Coordinates in sorted order.
    pub pts: Vec<Point>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted positions in cell `c`.
    cell_start: Vec<u32>,
    /// Cells along (minor, middle, major) axis.
    dims: [usize; 3],
    /// Which coordinate each of (minor, middle, major) is.
    axes: [usize; 3],
    origin: Point,
    inv_cell: f32,
    r2: f32,
}

impl Grid {
    /// Bucket `points` (all finite) for searches of the given radius (> 0).
    pub fn build(points: &[Point], radius: f64) -> Grid {
        let r2 = pcl_radius2(radius);
        let n = points.len();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if n == 0 {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        // A little wider than the radius so that rounding in the cell computation can never
        // put a true neighbour two cells away.
        let mut cell = (radius * (1.0 + 1e-5)) as f32;
        let limit = 4 * n + 4096;
        let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let dims_for = |cell: f32| -> [usize; 3] {
            let d = |e: f32| ((e / cell) as usize).saturating_add(1).min(1 << 20);
            [d(extent[0]), d(extent[1]), d(extent[2])]
        };
        let mut d = dims_for(cell);
        while d[0].saturating_mul(d[1]).saturating_mul(d[2]) > limit {
            cell *= 1.5;
            d = dims_for(cell);
        }
        let mut axes = [0usize, 1, 2];
        axes.sort_by_key(|&a| d[a]);
        let dims = [d[axes[0]], d[axes[1]], d[axes[2]]];
        let mut grid = Grid {
            order: Vec::new(),
            pts: Vec::new(),
            xs: Vec::new(),
            ys: Vec::new(),
            zs: Vec::new(),
            cell_start: Vec::new(),
            dims,
            axes,
            origin: lo,
            inv_cell: 1.0 / cell,
            r2,
        };
        let ncells = dims[0] * dims[1] * dims[2];
        let keys: Vec<u32> = points.iter().map(|p| grid.key_of(p) as u32).collect();
        let mut start = vec![0u32; ncells + 1];
        for &k in &keys {
            start[k as usize + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for (i, &k) in keys.iter().enumerate() {
            let slot = &mut fill[k as usize];
            order[*slot as usize] = i as u32;
            *slot += 1;
        }
        grid.pts = order.iter().map(|&i| points[i as usize]).collect();
        grid.xs = grid.pts.iter().map(|p| p[0]).collect();
        grid.ys = grid.pts.iter().map(|p| p[1]).collect();
        grid.zs = grid.pts.iter().map(|p| p[2]).collect();
        grid.order = order;
        grid.cell_start = start;
        grid
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    fn cell_coords(&self, p: &Point) -> [usize; 3] {
        let mut c = [0usize; 3];
        for s in 0..3 {
            let a = self.axes[s];
            let f = (p[a] - self.origin[a]) * self.inv_cell;
            // Clamp: queries may lie outside the bounding box; NaN maps to 0.
            let i = if f > 0.0 { f as usize } else { 0 };
            c[s] = i.min(self.dims[s] - 1);
        }
        c
    }

    fn key_of(&self, p: &Point) -> usize {
        let c = self.cell_coords(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// The runs of sorted positions in the 3×3×3 cells around `q`.
    fn runs(&self, q: &Point, mut f: impl FnMut(usize, usize)) {
        let c = self.cell_coords(q);
        let x0 = c[0].saturating_sub(1);
        let x1 = (c[0] + 1).min(self.dims[0] - 1);
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(self.dims[2] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(self.dims[1] - 1) {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let a = self.cell_start[row + x0] as usize;
                let b = self.cell_start[row + x1 + 1] as usize;
                if a < b {
                    f(a, b);
                }
            }
        }
    }

    /// Every sorted position `j` within the radius of `q` (the point itself included when it is
    /// in the grid), with its squared distance, in sorted order. Clears the buffers first.
    pub fn search(&self, q: &Point, idx: &mut Vec<u32>, d2: &mut Vec<f32>) {
        self.search_after(q, 0, idx, d2);
    }

    /// As [`Grid::search`], keeping only sorted positions `>= first` (the SPFH pass visits
    /// each unordered pair from its lower end).
    pub fn search_after(&self, q: &Point, first: usize, idx: &mut Vec<u32>, d2: &mut Vec<f32>) {
        idx.clear();
        d2.clear();
        let (qx, qy, qz) = (q[0], q[1], q[2]);
        let r2 = self.r2;
        self.runs(q, |a, b| {
            let a = a.max(first);
            if a >= b {
                return;
            }
            // Branch-free compaction: write every candidate, advance only on a hit.
            let base = idx.len();
            idx.resize(base + (b - a), 0);
            d2.resize(base + (b - a), 0.0);
            let mut n = base;
            let (xs, ys, zs) = (&self.xs[a..b], &self.ys[a..b], &self.zs[a..b]);
            for t in 0..(b - a) {
                let dx = qx - xs[t];
                let dy = qy - ys[t];
                let dz = qz - zs[t];
                let d = dx * dx + dy * dy + dz * dz;
                idx[n] = (a + t) as u32;
                d2[n] = d;
                n += (d < r2) as usize;
            }
            idx.truncate(n);
            d2.truncate(n);
        });
    }

    /// The range of sorted positions that neighbours of the points at sorted positions
    /// `lo..hi` can occupy (one cell layer either side along the major axis).
    pub fn reach(&self, lo: usize, hi: usize) -> (usize, usize) {
        if lo >= hi {
            return (lo, lo);
        }
        let layer = self.dims[0] * self.dims[1];
        let z_lo = self.cell_coords(&self.pts[lo])[2].saturating_sub(1);
        let z_hi = (self.cell_coords(&self.pts[hi - 1])[2] + 1).min(self.dims[2] - 1);
        (
            self.cell_start[z_lo * layer] as usize,
            self.cell_start[(z_hi + 1) * layer] as usize,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32) / (1u64 << 24) as f32
    }

    #[test]
    fn finds_exactly_the_brute_force_neighbours() {
        let mut s = 7u64;
        // A flat, elongated cloud with duplicates: the shapes real clusters have.
        let mut pts: Vec<Point> = (0..3000)
            .map(|_| {
                [
                    lcg(&mut s) * 0.4,
                    lcg(&mut s) * 0.1,
                    0.8 + lcg(&mut s) * 0.02,
                ]
            })
            .collect();
        pts.extend_from_within(0..40);
        let r = 0.013;
        let grid = Grid::build(&pts, r);
        let r2 = pcl_radius2(r);
        let (mut idx, mut d2) = (Vec::new(), Vec::new());
        for (i, q) in pts.iter().enumerate().step_by(13) {
            grid.search(q, &mut idx, &mut d2);
            let mut got: Vec<u32> = idx.iter().map(|&j| grid.order[j as usize]).collect();
            got.sort();
            let want: Vec<u32> = (0..pts.len() as u32)
                .filter(|&j| dist2(q, &pts[j as usize]) < r2)
                .collect();
            assert_eq!(got, want, "query {i}");
            for (&j, &d) in idx.iter().zip(&d2) {
                assert_eq!(d, dist2(q, &grid.pts[j as usize]));
            }
        }
    }

    #[test]
    fn reach_covers_every_neighbour_of_a_slab() {
        let mut s = 99u64;
        let pts: Vec<Point> = (0..2000)
            .map(|_| [lcg(&mut s), lcg(&mut s) * 0.5, lcg(&mut s) * 0.2])
            .collect();
        let grid = Grid::build(&pts, 0.05);
        let (mut idx, mut d2) = (Vec::new(), Vec::new());
        let (lo, hi) = (500, 900);
        let (a, b) = grid.reach(lo, hi);
        for s in lo..hi {
            grid.search(&grid.pts[s], &mut idx, &mut d2);
            assert!(idx.iter().all(|&j| (a..b).contains(&(j as usize))));
        }
    }

    #[test]
    fn huge_extent_does_not_allocate_huge_grids() {
        let pts = vec![[0.0, 0.0, 0.0], [1000.0, 1000.0, 1000.0], [0.001, 0.0, 0.0]];
        let grid = Grid::build(&pts, 0.01);
        let (mut idx, mut d2) = (Vec::new(), Vec::new());
        grid.search(&pts[0], &mut idx, &mut d2);
        assert_eq!(idx.len(), 2);
    }
}
