//! The smallest eigenpair of a symmetric 3×3 matrix, solved the way PCL 1.13's `pcl::eigen33`
//! solves it (closed-form cubic on the max-scaled matrix, `computeRoots`/`computeRoots2`, then
//! the largest cross product of two rows of `A − λ₀I`), in `f32` with PCL's operation order.
//!
//! This is not the most accurate 3×3 solver (two nearly equal small eigenvalues make the
//! eigenvector ill-conditioned), but matching it is what makes gpsort's normals agree with the
//! normals PCL users have. `docs/features.md` gives the measured agreement.

/// A symmetric 3×3 matrix, row-major.
pub(crate) type Mat3 = [[f32; 3]; 3];

fn cross(a: &[f32; 3], b: &[f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Roots of `x² − b·x + c` plus the root 0, ascending (PCL's `computeRoots2`).
fn roots2(b: f32, c: f32) -> [f32; 3] {
    // `b * b - 4.0 * c` promotes to double in the C++ because of the literal.
    let mut d = ((b * b) as f64 - 4.0 * c as f64) as f32;
    if d < 0.0 {
        d = 0.0;
    }
    let sd = d.sqrt();
    [0.0, 0.5 * (b - sd), 0.5 * (b + sd)]
}

/// Eigenvalues of a symmetric matrix, ascending (PCL's `computeRoots`).
fn roots(m: &Mat3) -> [f32; 3] {
    let c0 = m[0][0] * m[1][1] * m[2][2] + 2.0 * m[0][1] * m[0][2] * m[1][2]
        - m[0][0] * m[1][2] * m[1][2]
        - m[1][1] * m[0][2] * m[0][2]
        - m[2][2] * m[0][1] * m[0][1];
    let c1 = m[0][0] * m[1][1] - m[0][1] * m[0][1] + m[0][0] * m[2][2] - m[0][2] * m[0][2]
        + m[1][1] * m[2][2]
        - m[1][2] * m[1][2];
    let c2 = m[0][0] + m[1][1] + m[2][2];
    if c0.abs() < f32::EPSILON {
        return roots2(c2, c1);
    }
    let s_inv3 = (1.0f64 / 3.0) as f32;
    let s_sqrt3 = 3.0f32.sqrt();
    let c2_over_3 = c2 * s_inv3;
    let mut a_over_3 = (c1 - c2 * c2_over_3) * s_inv3;
    if a_over_3 > 0.0 {
        a_over_3 = 0.0;
    }
    let half_b = 0.5 * (c0 + c2_over_3 * (2.0 * c2_over_3 * c2_over_3 - c1));
    let mut q = half_b * half_b + a_over_3 * a_over_3 * a_over_3;
    if q > 0.0 {
        q = 0.0;
    }
    let rho = (-a_over_3).sqrt();
    let theta = (-q).sqrt().atan2(half_b) * s_inv3;
    let (cos_t, sin_t) = (theta.cos(), theta.sin());
    let mut r = [
        c2_over_3 + 2.0 * rho * cos_t,
        c2_over_3 - rho * (cos_t + s_sqrt3 * sin_t),
        c2_over_3 - rho * (cos_t - s_sqrt3 * sin_t),
    ];
    if r[0] >= r[1] {
        r.swap(0, 1);
    }
    if r[1] >= r[2] {
        r.swap(1, 2);
        if r[0] >= r[1] {
            r.swap(0, 1);
        }
    }
    if r[0] <= 0.0 {
        return roots2(c2, c1);
    }
    r
}

/// Smallest eigenvalue and a unit eigenvector of `m`. The vector has NaN components when the
/// null space is not one-dimensional (all points equal or on a line): callers treat that as
/// "no normal".
pub(crate) fn smallest_eigen(m: &Mat3) -> (f32, [f32; 3]) {
    let mut scale = m.iter().flatten().fold(0.0f32, |a, &v| a.max(v.abs()));
    if scale <= f32::MIN_POSITIVE {
        scale = 1.0;
    }
    let mut s = m.map(|row| row.map(|v| v / scale));
    let r = roots(&s);
    let value = r[0] * scale;
    for (k, row) in s.iter_mut().enumerate() {
        row[k] -= r[0];
    }
    let rows = [
        cross(&s[0], &s[1]),
        cross(&s[0], &s[2]),
        cross(&s[1], &s[2]),
    ];
    let len = rows.map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
    // Eigen's maxCoeff(&index) keeps the first maximum.
    let mut best = 0;
    for k in 1..3 {
        if len[k] > len[best] {
            best = k;
        }
    }
    let v = rows[best];
    (value, v.map(|c| c / len[best]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mul(m: &Mat3, v: &[f32; 3]) -> [f32; 3] {
        [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
    }

    #[test]
    fn diagonal_and_rotated_matrices() {
        let m = [[3.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 2.0]];
        let (l, v) = smallest_eigen(&m);
        assert!((l - 0.5).abs() < 1e-6);
        assert!((v[1].abs() - 1.0).abs() < 1e-6);
        // A covariance of a tilted, noisy plane: the eigen-equation must hold.
        let m = [
            [2.0e-4, 0.3e-4, 0.1e-4],
            [0.3e-4, 1.5e-4, 0.2e-4],
            [0.1e-4, 0.2e-4, 0.05e-4],
        ];
        let (l, v) = smallest_eigen(&m);
        let mv = mul(&m, &v);
        for k in 0..3 {
            assert!((mv[k] - l * v[k]).abs() < 1e-9, "{mv:?} vs {l} {v:?}");
        }
        assert!(((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn rank_one_has_no_defined_normal() {
        let m = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]];
        let (_, v) = smallest_eigen(&m);
        assert!(v.iter().any(|c| c.is_nan()));
        let (_, v) = smallest_eigen(&[[0.0; 3]; 3]);
        assert!(v.iter().any(|c| c.is_nan()));
    }
}
