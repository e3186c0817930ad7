//! The Darboux-frame pair features of PFH/FPFH, computed in `f32` in exactly the order PCL 1.13
//! computes them (`pcl::computePairFeatures` in `pfh.cpp`, built with Eigen 3.4 on SSE), and
//! their 11-bin quantisation as `FPFHEstimation::computePointSPFHSignature` does it.
//!
//! Why the care: FPFH bins are floors of these numbers, so a one-ulp difference at a bin edge
//! moves a whole `100/(k−1)` of mass to the next bin. Eigen evaluates a 4-float dot product
//! (`w` lanes are zero here) as `(x·x' + z·z') + (y·y' + 0)`, and the sign of a zero result
//! matters: `atan2(±0, negative)` is `±π`, bins 0 and 10.

use gpsort_cloud::Point;

/// Bins per angular feature, as PCL's FPFH.
pub const BINS: usize = 11;

/// PCL's `d_pi_ = 1.0f / (2.0f * float(M_PI))`.
const D_PI: f32 = 1.0f32 / (2.0f32 * std::f32::consts::PI);

/// Eigen's `Vector4f::dot` with both `w` lanes zero.
#[inline(always)]
fn dot4(a: &Point, b: &Point) -> f32 {
    (a[0] * b[0] + a[2] * b[2]) + (a[1] * b[1] + 0.0)
}

/// Eigen's `cross3` (two packet products, then a subtraction).
#[inline(always)]
fn cross(a: &Point, b: &Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Whether PCL swaps source and target: `acos|a1| > acos|a2|`. `acos` is decreasing, so away
/// from near-ties this is `|a1| < |a2|`; close to a tie the real `acosf` decides, because two
/// different inputs can round to the same `acosf` value (then PCL does not swap).
#[inline(always)]
fn swaps(a1: f32, a2: f32) -> bool {
    let (f1, f2) = (a1.abs(), a2.abs());
    if f2 - f1 > 1e-6 {
        true
    } else if f1 >= f2 {
        false
    } else {
        f1.acos() > f2.acos()
    }
}

/// `(f1, f2, f3)` of the pair (p1 with normal n1, p2 with normal n2), or `None` where PCL's
/// `computePairFeatures` returns false (coincident points, or `d × u = 0`).
#[inline(always)]
pub fn pair_features(p1: &Point, n1: &Point, p2: &Point, n2: &Point) -> Option<[f32; 3]> {
    pair_features_raw(p1, n1, p2, n2).map(|r| r.features())
}

/// [`pair_features`] before the final `atan2`.
#[inline(always)]
pub fn pair_features_raw(p1: &Point, n1: &Point, p2: &Point, n2: &Point) -> Option<RawFeatures> {
    let mut d = [p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]];
    let f4 = dot4(&d, &d).sqrt();
    if f4 == 0.0 {
        return None;
    }
    let angle1 = dot4(n1, &d) / f4;
    let angle2 = dot4(n2, &d) / f4;
    let (u, n2c, f3) = if swaps(angle1, angle2) {
        d = [-d[0], -d[1], -d[2]];
        (n2, n1, -angle2)
    } else {
        (n1, n2, angle1)
    };
    frame_features(&d, u, n2c, f3)
}

/// Pair features before the `atan2`: `f1 = atan2(y, x)` is kept as its two arguments so the
/// hot path can bin it without calling `atan2f` (see [`bins_raw`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawFeatures {
    /// `w · n2`, the first argument of f1's `atan2`.
    pub y: f32,
    /// `u · n2`, the second argument of f1's `atan2`.
    pub x: f32,
    /// `v · n2`.
    pub f2: f32,
    /// `u · d / |d|` (after the swap).
    pub f3: f32,
}

impl RawFeatures {
    /// `(f1, f2, f3)` with `f1 = atan2f(y, x)`, as PCL.
    pub fn features(&self) -> [f32; 3] {
        [self.y.atan2(self.x), self.f2, self.f3]
    }
}

/// The part after the swap: Darboux frame `u = n1`, `v = d × u / |d × u|`, `w = u × v`.
#[inline(always)]
fn frame_features(d: &Point, u: &Point, n2: &Point, f3: f32) -> Option<RawFeatures> {
    let v = cross(d, u);
    let v_norm = dot4(&v, &v).sqrt();
    if v_norm == 0.0 {
        return None;
    }
    let v = [v[0] / v_norm, v[1] / v_norm, v[2] / v_norm];
    let w = cross(u, &v);
    Some(RawFeatures {
        y: dot4(&w, n2),
        x: dot4(u, n2),
        f2: dot4(&v, n2),
        f3,
    })
}

/// The features of both orderings of an unordered pair: `(p→q, q→p)`. PCL's swap makes the
/// frame independent of the order, and every operation on a negated difference is exactly
/// negated, so the two are bit-identical, with two exceptions handled here: a swap tie (both
/// orders keep their own source), and a zero component of `q − p` (PCL's `-(p − q)` is `-0`
/// where `q − p` is `+0`) when `w · n2` is exactly zero, the one place a signed zero can
/// change a bin (`atan2(±0, x < 0) = ±π`).
#[inline(always)]
pub fn pair_features_both(
    p: &Point,
    np: &Point,
    q: &Point,
    nq: &Point,
) -> (Option<RawFeatures>, Option<RawFeatures>) {
    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let f4 = dot4(&d, &d).sqrt();
    if f4 == 0.0 {
        return (None, None);
    }
    let a1 = dot4(np, &d) / f4;
    let a2 = dot4(nq, &d) / f4;
    let swap_pq = swaps(a1, a2);
    // Seen from q the angles are -a2 and -a1 (up to the sign of zero, which abs removes).
    let swap_qp = swaps(-a2, -a1);
    let neg = |v: &Point| [-v[0], -v[1], -v[2]];
    let pq = if swap_pq {
        frame_features(&neg(&d), nq, np, -a2)
    } else {
        frame_features(&d, np, nq, a1)
    };
    if swap_pq != swap_qp {
        match pq {
            // |d × u| does not depend on signs: both orders are degenerate.
            None => return (None, None),
            Some(r) if r.y != 0.0 || d.iter().all(|&c| c != 0.0) => return (pq, pq),
            _ => {}
        }
    }
    (pq, pair_features_raw(q, nq, p, np))
}

/// `floor` for the small finite values binned here, without a libm call (x86-64 without
/// SSE4.1 has no rounding instruction). NaN gives 0, as the clamped C++ cast does.
#[inline(always)]
fn floor_i32(x: f64) -> i32 {
    let t = x as i32;
    if (t as f64) > x { t - 1 } else { t }
}

/// `atan(z)` for `0 ≤ z ≤ 1`, Abramowitz & Stegun 4.4.49 (|error| ≤ 2·10⁻⁸).
#[inline(always)]
fn atan01(z: f64) -> f64 {
    let z2 = z * z;
    let p = 0.0028662257;
    let p = p * z2 - 0.0161657367;
    let p = p * z2 + 0.0429096138;
    let p = p * z2 - 0.0752896400;
    let p = p * z2 + 0.1065626393;
    let p = p * z2 - 0.1420889944;
    let p = p * z2 + 0.1999355085;
    let p = p * z2 - 0.3333314528;
    z * (p * z2 + 1.0)
}

/// PCL's bin of `f1 = atan2f(y, x)`. A polynomial `atan2` good to 2·10⁻⁸ decides the bin
/// unless the angle is within 10⁻⁵ of a bin edge (or an argument is zero, infinite or NaN);
/// then the real `atan2f` does, so the result is always PCL's.
#[inline(always)]
fn f1_bin(y: f32, x: f32) -> u8 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let scale = BINS as f64 * D_PI as f64;
    if y != 0.0 && x != 0.0 && y.is_finite() && x.is_finite() {
        let (ay, ax) = ((y as f64).abs(), (x as f64).abs());
        let mut a = if ay <= ax {
            atan01(ay / ax)
        } else {
            FRAC_PI_2 - atan01(ax / ay)
        };
        if x < 0.0 {
            a = PI - a;
        }
        if y < 0.0 {
            a = -a;
        }
        let t = (a + PI) * scale;
        let f = floor_i32(t);
        let frac = t - f as f64;
        if frac > 1e-5 && frac < 1.0 - 1e-5 {
            return f.clamp(0, BINS as i32 - 1) as u8;
        }
    }
    clamp_bin(BINS as f64 * ((y.atan2(x) as f64 + PI) * D_PI as f64))
}

/// [`bins`] of raw features, without `atan2f` in the common case.
#[inline(always)]
pub fn bins_raw(f: Option<RawFeatures>) -> [u8; 3] {
    match f {
        None => bins(None),
        Some(r) => {
            let n = BINS as f64;
            [
                f1_bin(r.y, r.x),
                clamp_bin(n * ((r.f2 as f64 + 1.0) * 0.5)),
                clamp_bin(n * ((r.f3 as f64 + 1.0) * 0.5)),
            ]
        }
    }
}

/// Clamp a floored bin into `0..BINS`, as PCL does (`NaN` casts to `i32::MIN` in C++ on x86
/// and so lands in bin 0; Rust's cast gives 0 too).
#[inline(always)]
fn clamp_bin(x: f64) -> u8 {
    floor_i32(x).clamp(0, BINS as i32 - 1) as u8
}

/// PCL's binning, in `f64` as the C++ promotes it: `floor(11·((f1 + π)·d_pi))`,
/// `floor(11·((f2 + 1)·0.5))`, `floor(11·((f3 + 1)·0.5))`. A pair PCL's FPFHEstimation could not
/// compute still counts (its wrapper ignores the failure and bins the zeroed features): that is
/// bin 5 of each feature.
#[inline(always)]
pub fn bins(f: Option<[f32; 3]>) -> [u8; 3] {
    let [f1, f2, f3] = f.unwrap_or([0.0; 3]);
    let n = BINS as f64;
    [
        clamp_bin(n * ((f1 as f64 + std::f64::consts::PI) * D_PI as f64)),
        clamp_bin(n * ((f2 as f64 + 1.0) * 0.5)),
        clamp_bin(n * ((f3 as f64 + 1.0) * 0.5)),
    ]
}

/// Pairs evaluated together by [`bins_lanes`].
pub const LANES: usize = 8;

/// A batch of pairs sharing the source point, structure-of-arrays so the arithmetic
/// vectorises (the operations are the scalar ones, lane by lane: IEEE results are identical).
#[derive(Clone, Copy, Debug, Default)]
pub struct Lanes {
    /// Target x, y, z.
    pub q: [[f32; LANES]; 3],
    /// Target normal x, y, z.
    pub nq: [[f32; LANES]; 3],
}

/// `atan(z)` for `0 ≤ z ≤ 1`, Abramowitz & Stegun 4.4.47 (|error| ≤ 10⁻⁵), Estrin's scheme.
#[inline(always)]
fn atan01_coarse(z: f32) -> f32 {
    let z2 = z * z;
    let z4 = z2 * z2;
    let lo = 0.999_866 - 0.330_299_5 * z2;
    let mid = 0.180_141 - 0.085_133 * z2;
    z * (lo + z4 * (mid + z4 * 0.020_835_1))
}

/// PCL's three bins for the pairs (p, q_l) of a batch, shared by both orders of each pair,
/// for the lanes whose `exact[l]` is false. A lane is left to the exact scalar path
/// ([`pair_features_both`], [`bins_raw`]) when anything is delicate: coincident points, a
/// near-tie of the swap test, `d × u = 0`, a zero `atan2` argument, an angle within 5·10⁻⁵ of a
/// bin edge, or a non-finite value. Those are rare (well under 1% of pairs on real clusters).
#[inline(always)]
pub fn bins_lanes(p: &Point, np: &Point, l: &Lanes) -> ([[u8; LANES]; 3], [bool; LANES]) {
    use std::f32::consts::{FRAC_PI_2, PI};
    let mut out = [[0u8; LANES]; 3];
    let mut exact = [false; LANES];
    let scale = BINS as f32 * D_PI;
    for i in 0..LANES {
        let d = [l.q[0][i] - p[0], l.q[1][i] - p[1], l.q[2][i] - p[2]];
        let nq = [l.nq[0][i], l.nq[1][i], l.nq[2][i]];
        let f4 = dot4(&d, &d).sqrt();
        let a1 = dot4(np, &d) / f4;
        let a2 = dot4(&nq, &d) / f4;
        let (fa1, fa2) = (a1.abs(), a2.abs());
        let swap = fa2 - fa1 > 1e-6;
        // NaN counts as near: it must take the exact path.
        let near = (fa2 - fa1).abs().is_nan() || (fa2 - fa1).abs() <= 1e-6;
        let sel = |a: f32, b: f32| if swap { a } else { b };
        let u = [sel(nq[0], np[0]), sel(nq[1], np[1]), sel(nq[2], np[2])];
        let m = [sel(np[0], nq[0]), sel(np[1], nq[1]), sel(np[2], nq[2])];
        let dd = [sel(-d[0], d[0]), sel(-d[1], d[1]), sel(-d[2], d[2])];
        let f3 = sel(-a2, a1);
        let v = cross(&dd, &u);
        let vn = dot4(&v, &v).sqrt();
        let v = [v[0] / vn, v[1] / vn, v[2] / vn];
        let w = cross(&u, &v);
        let y = dot4(&w, &m);
        let x = dot4(&u, &m);
        let f2 = dot4(&v, &m);
        let (ay, ax) = (y.abs(), x.abs());
        let small = ay.min(ax) / ay.max(ax);
        let t0 = atan01_coarse(small);
        let a = if ay <= ax { t0 } else { FRAC_PI_2 - t0 };
        let a = if x < 0.0 { PI - a } else { a };
        let a = if y < 0.0 { -a } else { a };
        let t = (a + PI) * scale;
        let b1 = t as i32;
        let frac = t - b1 as f32;
        let b2 = floor_i32(BINS as f64 * ((f2 as f64 + 1.0) * 0.5));
        let b3 = floor_i32(BINS as f64 * ((f3 as f64 + 1.0) * 0.5));
        let clean = f4 > 0.0
            && !near
            && vn > 0.0
            && ay > 0.0
            && ax > 0.0
            && ay < f32::INFINITY
            && ax < f32::INFINITY
            && frac > 5e-5
            && frac < 1.0 - 5e-5
            && t > 0.0;
        exact[i] = !clean;
        out[0][i] = b1.clamp(0, BINS as i32 - 1) as u8;
        out[1][i] = b2.clamp(0, BINS as i32 - 1) as u8;
        out[2][i] = b3.clamp(0, BINS as i32 - 1) as u8;
    }
    (out, exact)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn norm(v: Point) -> Point {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    }

    /// The textbook definition in f64, for values away from ties.
    fn textbook(p1: Point, n1: Point, p2: Point, n2: Point) -> [f64; 3] {
        let c = |v: Point| [v[0] as f64, v[1] as f64, v[2] as f64];
        let (p1, n1, p2, n2) = (c(p1), c(n1), c(p2), c(n2));
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let cr = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let mut d = [p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]];
        let l = dot(d, d).sqrt();
        let (a1, a2) = (dot(n1, d) / l, dot(n2, d) / l);
        let (u, m, f3) = if a1.abs().acos() > a2.abs().acos() {
            d = [-d[0], -d[1], -d[2]];
            (n2, n1, -a2)
        } else {
            (n1, n2, a1)
        };
        let v = cr(d, u);
        let vl = dot(v, v).sqrt();
        let v = [v[0] / vl, v[1] / vl, v[2] / vl];
        let w = cr(u, v);
        [dot(w, m).atan2(dot(u, m)), dot(v, m), f3]
    }

    #[test]
    fn matches_the_textbook_definition() {
        let mut s = 1u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 40) as f32) / (1u64 << 24) as f32 - 0.5
        };
        for _ in 0..2000 {
            let p1 = [r(), r(), r()];
            let p2 = [r(), r(), r()];
            let n1 = norm([r(), r(), r()]);
            let n2 = norm([r(), r(), r()]);
            let got = pair_features(&p1, &n1, &p2, &n2).unwrap();
            let want = textbook(p1, n1, p2, n2);
            for k in 0..3 {
                assert!((got[k] as f64 - want[k]).abs() < 1e-4, "{got:?} {want:?}");
            }
            assert!(got[0].abs() <= std::f32::consts::PI && got[1].abs() <= 1.0);
        }
    }

    #[test]
    fn both_orders_agree_with_one_order_at_a_time() {
        let mut s = 5u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 40) as f32) / (1u64 << 24) as f32 - 0.5
        };
        // Random pairs, plus exact ties: coplanar points with equal normals.
        let mut cases = Vec::new();
        for _ in 0..1000 {
            cases.push((
                [r(), r(), r()],
                norm([r(), r(), r()]),
                [r(), r(), r()],
                norm([r(), r(), r()]),
            ));
        }
        cases.push((
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.01, 0.0, 1.0],
            [0.0, 0.0, 1.0],
        ));
        cases.push((
            [0.0, 0.0, 1.0],
            [0.0, 0.6, 0.8],
            [0.0, 0.01, 1.0],
            [0.0, -0.6, 0.8],
        ));
        for (p, np, q, nq) in cases {
            let (a, b) = pair_features_both(&p, &np, &q, &nq);
            let bits = |f: Option<[f32; 3]>| f.map(|v| v.map(f32::to_bits));
            let feat = |r: Option<RawFeatures>| r.map(|r| r.features());
            assert_eq!(bits(feat(a)), bits(pair_features(&p, &np, &q, &nq)));
            assert_eq!(bits(feat(b)), bits(pair_features(&q, &nq, &p, &np)));
            assert_eq!(bins_raw(a), bins(pair_features(&p, &np, &q, &nq)));
        }
    }

    #[test]
    fn lanes_agree_with_the_scalar_path() {
        let mut s = 11u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 40) as f32) / (1u64 << 24) as f32 - 0.5
        };
        let mut fast = 0;
        for _ in 0..3000 {
            let p = [r() * 0.05, r() * 0.05, 1.0 + r() * 0.05];
            let np = norm([r(), r(), -1.0]);
            let mut l = Lanes::default();
            for i in 0..LANES {
                let (q, nq) = if i == 3 {
                    (p, np) // coincident
                } else if i == 5 {
                    ([p[0] + 0.01, p[1], p[2]], np) // zero components, equal normals
                } else {
                    (
                        [r() * 0.05, r() * 0.05, 1.0 + r() * 0.05],
                        norm([r(), r(), -1.0]),
                    )
                };
                for k in 0..3 {
                    l.q[k][i] = q[k];
                    l.nq[k][i] = nq[k];
                }
            }
            let (b, exact) = bins_lanes(&p, &np, &l);
            assert!(exact[3]);
            for i in 0..LANES {
                if exact[i] {
                    continue;
                }
                fast += 1;
                let q = [l.q[0][i], l.q[1][i], l.q[2][i]];
                let nq = [l.nq[0][i], l.nq[1][i], l.nq[2][i]];
                let (pq, qp) = pair_features_both(&p, &np, &q, &nq);
                let want = bins_raw(pq);
                assert_eq!([b[0][i], b[1][i], b[2][i]], want);
                assert_eq!(bins_raw(qp), want);
            }
        }
        assert!(fast > 17_000, "{fast} of 18000 lanes took the fast path");
    }

    #[test]
    fn degenerate_pairs_are_none_and_bin_in_the_middle() {
        let n = [0.0, 0.0, 1.0];
        let p = [0.1, 0.2, 0.3];
        assert_eq!(pair_features(&p, &n, &p, &n), None);
        // d parallel to the source normal: d × u = 0.
        let q = [0.1, 0.2, 0.4];
        assert_eq!(pair_features(&p, &n, &q, &n), None);
        assert_eq!(bins(None), [5, 5, 5]);
    }

    #[test]
    fn fast_angle_bins_equal_atan2f_bins() {
        // Dense sweep of directions, including exact bin edges and the ±π cut.
        let mut checked = 0;
        for i in 0..200_000 {
            let t = -std::f64::consts::PI + i as f64 * (2.0 * std::f64::consts::PI / 200_000.0);
            for (y, x) in [
                (t.sin() as f32, t.cos() as f32),
                (t.sin() as f32 * 3e-3, t.cos() as f32 * 3e-3),
            ] {
                let want = bins(Some([y.atan2(x), 0.0, 0.0]))[0];
                assert_eq!(f1_bin(y, x), want, "y={y:e} x={x:e}");
                checked += 1;
            }
        }
        for (y, x) in [
            (0.0, -1.0),
            (-0.0, -1.0),
            (0.0, 1.0),
            (1.0, 0.0),
            (f32::NAN, 1.0),
        ] {
            assert_eq!(f1_bin(y, x), bins(Some([f32::atan2(y, x), 0.0, 0.0]))[0]);
        }
        assert!(checked > 0);
        for x in [-3.5f64, -1.0, -0.2, 0.0, 0.7, 10.0, 10.999] {
            assert_eq!(floor_i32(x), x.floor() as i32);
        }
    }

    #[test]
    fn bin_edges_follow_pcl() {
        // The extremes clamp into the end bins; -π lands in bin 0 and +π in bin 10.
        assert_eq!(bins(Some([-std::f32::consts::PI, -1.0, -1.0])), [0, 0, 0]);
        assert_eq!(bins(Some([std::f32::consts::PI, 1.0, 1.0])), [10, 10, 10]);
        assert_eq!(bins(Some([f32::NAN, f32::NAN, f32::NAN])), [0, 0, 0]);
        // f2 = 1/11 - 1 + tiny is just in bin 0 or 1 depending on the double rounding.
        let edge = (2.0f64 / 11.0 - 1.0) as f32;
        let b = bins(Some([0.0, edge, 0.0]))[1];
        let want = (11.0 * ((edge as f64 + 1.0) * 0.5)).floor() as u8;
        assert_eq!(b, want);
    }
}
