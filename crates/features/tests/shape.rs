//! The global shape descriptor: known answers on synthetic boxes and cylinders standing on a
//! tilted table (with noise and holes), and invariants on real object clusters.

mod common;

use gpsort_features::shape::{Plane, SHAPE_LEN, describe};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A table frame: origin on the plane, two in-plane axes and the upward normal.
struct Frame {
    o: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    n: [f64; 3],
}

fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / l)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A table tilted as a camera sees it: normal mostly along −y (optical frame), 0.8 m away.
fn camera_table() -> Frame {
    let n = normalize([0.1, -0.8, -0.55]);
    let e1 = normalize(cross(n, [0.0, 0.0, 1.0]));
    let e2 = cross(n, e1);
    Frame {
        o: [0.05, 0.2, 0.8],
        e1,
        e2,
        n,
    }
}

impl Frame {
    fn plane(&self) -> Plane {
        let d = -(self.n[0] * self.o[0] + self.n[1] * self.o[1] + self.n[2] * self.o[2]);
        Plane::new(self.n.map(|v| v as f32), d as f32)
    }

    /// Table coordinates (x, y in the plane, z height) to camera coordinates.
    fn point(&self, x: f64, y: f64, z: f64) -> [f32; 3] {
        [0, 1, 2].map(|i| (self.o[i] + x * self.e1[i] + y * self.e2[i] + z * self.n[i]) as f32)
    }
}

/// Gaussian noise (Box–Muller) of σ `sigma` on every coordinate, and a fraction `holes` of the
/// points removed, both seeded.
fn degrade(points: Vec<[f32; 3]>, sigma: f64, holes: f64, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gauss = || {
        let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random::<f64>());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let mut out = Vec::new();
    for p in points {
        let q = p.map(|c| c + (sigma * gauss()) as f32);
        if gauss().abs() > holes * 2.0 {
            out.push(q);
        }
    }
    out
}

/// Points every `step` metres on the top and the four sides of a `w × l × h` box turned by
/// `yaw` about the table normal (its visible and hidden sides alike: the descriptor must not
/// care which part of the surface it gets).
fn box_points(f: &Frame, w: f64, l: f64, h: f64, yaw: f64, step: f64) -> Vec<[f32; 3]> {
    let (c, s) = (yaw.cos(), yaw.sin());
    let mut local = Vec::new();
    let grid = |a: f64, b: f64| {
        let (na, nb) = ((a / step).round() as usize, (b / step).round() as usize);
        (0..=na).flat_map(move |i| {
            (0..=nb).map(move |j| (i as f64 * a / na as f64, j as f64 * b / nb as f64))
        })
    };
    for (x, y) in grid(w, l) {
        local.push([x - w / 2.0, y - l / 2.0, h]);
    }
    for (x, z) in grid(w, h) {
        local.push([x - w / 2.0, -l / 2.0, z]);
        local.push([x - w / 2.0, l / 2.0, z]);
    }
    for (y, z) in grid(l, h) {
        local.push([-w / 2.0, y - l / 2.0, z]);
        local.push([w / 2.0, y - l / 2.0, z]);
    }
    local
        .into_iter()
        .map(|[x, y, z]| f.point(c * x - s * y + 0.1, s * x + c * y - 0.05, z))
        .collect()
}

/// Points on the side and the top of a cylinder of radius `r` and height `h`.
fn cylinder_points(f: &Frame, r: f64, h: f64, step: f64) -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    let na = (std::f64::consts::TAU * r / step).round() as usize;
    let nz = (h / step).round() as usize;
    for i in 0..na {
        let a = i as f64 * std::f64::consts::TAU / na as f64;
        for j in 0..=nz {
            out.push(f.point(r * a.cos(), r * a.sin(), j as f64 * h / nz as f64));
        }
    }
    let nr = (r / step).round() as usize;
    for i in 0..=nr {
        let rr = i as f64 * r / nr as f64;
        let na = ((std::f64::consts::TAU * rr / step).round() as usize).max(1);
        for k in 0..na {
            let a = k as f64 * std::f64::consts::TAU / na as f64;
            out.push(f.point(rr * a.cos(), rr * a.sin(), h));
        }
    }
    out
}

fn assert_near(got: f32, want: f64, tol: f64, what: &str) {
    assert!(
        (got as f64 - want).abs() <= tol,
        "{what}: got {got:.4}, want {want:.4} ± {tol}"
    );
}

#[test]
fn boxes_give_their_dimensions() {
    let f = camera_table();
    for (w, l, h, yaw) in [
        (0.06, 0.12, 0.20, 0.5),
        (0.10, 0.10, 0.05, 1.2),
        (0.04, 0.25, 0.08, -0.3),
    ] {
        let pts = box_points(&f, w, l, h, yaw, 0.002);
        let d = describe(&pts, &f.plane()).unwrap();
        assert_near(d[0], h, 0.002, "height");
        // A square footprint has no major axis: both extents lie between the side and the
        // diagonal.
        let square = (l - w).abs() < 1e-9;
        if !square {
            assert_near(d[1], l.max(w), 0.003, "length");
            assert_near(d[2], l.min(w), 0.003, "width");
        } else {
            assert!(d[1] >= d[2] && d[2] as f64 >= w - 0.003 && (d[1] as f64) <= w * 1.42);
        }
        assert!((0.0..=1.0).contains(&d[3]) && (0.0..=1.0).contains(&d[4]));
        // Sensor-like noise (σ 1.5 mm) and 30 % of the points missing move it by millimetres.
        let noisy = describe(&degrade(pts, 0.0015, 0.3, 7), &f.plane()).unwrap();
        assert_near(noisy[0], h, 0.005, "noisy height");
        if !square {
            // (A square's axes are arbitrary, so its extents are not compared.)
            assert_near(noisy[1], l.max(w), 0.006, "noisy length");
            assert_near(noisy[2], l.min(w), 0.006, "noisy width");
        }
    }
}

#[test]
fn cylinders_give_their_dimensions() {
    let f = camera_table();
    for (r, h) in [(0.035, 0.15), (0.06, 0.09)] {
        let pts = cylinder_points(&f, r, h, 0.002);
        let d = describe(&pts, &f.plane()).unwrap();
        assert_near(d[0], h, 0.002, "height");
        assert_near(d[1], 2.0 * r, 0.003, "length");
        assert_near(d[2], 2.0 * r, 0.003, "width");
        let noisy = describe(&degrade(pts, 0.0015, 0.3, 3), &f.plane()).unwrap();
        assert_near(noisy[0], h, 0.005, "noisy height");
        assert_near(noisy[1], 2.0 * r, 0.006, "noisy length");
    }
    // A flat top seen from above is mostly "near the top"; a tall side is not.
    let flat = describe(&cylinder_points(&f, 0.06, 0.01, 0.002), &f.plane()).unwrap();
    let tall = describe(&cylinder_points(&f, 0.03, 0.2, 0.002), &f.plane()).unwrap();
    assert!(flat[4] > 0.9 && tall[4] < 0.3, "{flat:?} {tall:?}");
    assert!((tall[3] - 0.5).abs() < 0.1, "{tall:?}");
}

/// A real cluster and a plane under it: the descriptor does not change when the camera moves
/// (the same rigid motion applied to points and plane), and subsampling by two (holes) moves
/// it by millimetres.
#[test]
fn real_clusters_are_invariant_to_camera_motion() {
    for name in ["full_learn33_obj5", "v5_learn39_obj5"] {
        let pts = common::reference(name).points;
        // The plane: normal towards the camera's −y (up in mOSD's tilted camera), through the
        // cluster's lowest point along it.
        let n = normalize([0.0, -0.87, -0.5]);
        let lowest = pts
            .iter()
            .map(|p| n[0] * p[0] as f64 + n[1] * p[1] as f64 + n[2] * p[2] as f64)
            .fold(f64::INFINITY, f64::min);
        let plane = Plane::new(n.map(|v| v as f32), -lowest as f32);
        let a = describe(&pts, &plane).unwrap();
        assert!(a[0] > 0.02 && a[1] >= a[2] && a[2] > 0.01, "{name}: {a:?}");
        // A rotation about an arbitrary axis by 0.7 rad, then a translation.
        let axis = normalize([0.3, 0.5, 0.8]);
        let (s, c) = 0.7f64.sin_cos();
        let rot = |v: [f64; 3]| {
            let k = axis;
            let kv = cross(k, v);
            let kd = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
            [0, 1, 2].map(|i| v[i] * c + kv[i] * s + k[i] * kd * (1.0 - c))
        };
        let t = [0.4, -0.2, 1.1];
        let moved: Vec<[f32; 3]> = pts
            .iter()
            .map(|p| {
                let q = rot(p.map(f64::from));
                [0, 1, 2].map(|i| (q[i] + t[i]) as f32)
            })
            .collect();
        let n2 = rot(n);
        let d2 = -lowest - (n2[0] * t[0] + n2[1] * t[1] + n2[2] * t[2]);
        let b = describe(&moved, &Plane::new(n2.map(|v| v as f32), d2 as f32)).unwrap();
        for i in 0..SHAPE_LEN {
            assert!(
                (a[i] - b[i]).abs() < 2e-4,
                "{name} value {i}: {} vs {}",
                a[i],
                b[i]
            );
        }
        let half: Vec<[f32; 3]> = pts.iter().step_by(2).copied().collect();
        let h = describe(&half, &plane).unwrap();
        for i in 0..3 {
            assert!(
                (a[i] - h[i]).abs() < 0.003,
                "{name} value {i}: {} vs {}",
                a[i],
                h[i]
            );
        }
    }
}

/// On real mOSD learn scenes (`data/io/learn0.pcd`, `data/mosd`): the table plane fitted to the table-labelled
/// points, every object described against it. Heights and extents must be those of household
/// objects, and almost no object point may lie under the table.
#[test]
fn real_scene_objects_have_plausible_shapes() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let dir = data.join("mosd");
    let mut scenes: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    scenes.push(data.join("io/learn0.pcd"));
    scenes.sort();
    let mut objects = 0;
    for path in scenes
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "pcd"))
    {
        let cloud = gpsort_cloud::io::read(path).unwrap();
        let labels = cloud.labels().unwrap().to_vec();
        // Least squares z = a x + b y + c over the table (labels 1..9).
        let (mut m, mut r) = ([[0.0f64; 3]; 3], [0.0f64; 3]);
        let mut by_object: std::collections::BTreeMap<u32, Vec<[f32; 3]>> = Default::default();
        for (i, p) in cloud.valid_points() {
            let q = [p[0] as f64, p[1] as f64, 1.0];
            if (1..10).contains(&labels[i]) {
                for a in 0..3 {
                    for b in 0..3 {
                        m[a][b] += q[a] * q[b];
                    }
                    r[a] += q[a] * p[2] as f64;
                }
            } else if labels[i] >= 20 {
                by_object.entry(labels[i] / 10).or_default().push(p);
            }
        }
        let det = |m: [[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d0 = det(m);
        let coef: Vec<f64> = (0..3)
            .map(|c| {
                let mut mc = m;
                for (row, rv) in mc.iter_mut().zip(r) {
                    row[c] = rv;
                }
                det(mc) / d0
            })
            .collect();
        // a x + b y − z + c = 0, oriented so that the camera (the origin) is above it.
        let s = if coef[2] > 0.0 { 1.0 } else { -1.0 };
        let plane = Plane::new(
            [coef[0] as f32 * s, coef[1] as f32 * s, -s],
            coef[2] as f32 * s,
        );
        for (id, pts) in by_object {
            if pts.len() < 200 {
                continue;
            }
            let d = describe(&pts, &plane).unwrap();
            let name = format!("{} object {id}", path.display());
            assert!((0.02..0.45).contains(&d[0]), "{name}: height {d:?}");
            assert!(
                d[1] >= d[2] && d[2] > 0.01 && d[1] < 0.5,
                "{name}: extents {d:?}"
            );
            assert!(
                (0.0..=1.0).contains(&d[3]) && (0.0..=1.0).contains(&d[4]),
                "{name}"
            );
            let n = plane.normal;
            let below = pts
                .iter()
                .filter(|p| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + plane.d < -0.01)
                .count();
            assert!(
                below * 50 < pts.len(),
                "{name}: {below} of {} points under the table",
                pts.len()
            );
            objects += 1;
        }
    }
    assert!(objects >= 10, "{objects} objects checked");
}
