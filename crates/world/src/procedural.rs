//! Procedural instances of the paper's five categories, with randomised but plausible
//! dimensions (ranges from common retail items): bottles with shoulder, neck and cap, their
//! bodies round, oval, rounded-square or flat-faced (square, hexagonal, octagonal); gable-top
//! milk cartons; bowls with wall thickness and a foot ring; mugs with a handle; juice boxes
//! with an optional straw, and the tall flat grocery boxes (cereal, crackers, sugar) the class
//! also holds.

use std::f32::consts::{PI, TAU};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::mesh::{Mesh, cuboid};
use crate::model::{Category, ModelError, ObjectModel, Origin, Surface};

/// Segments around a surface of revolution.
const SEGMENTS: usize = 48;
/// Segments around collision hulls (hulls need far fewer points than rendering).
const HULL_SEGMENTS: usize = 16;
/// Segments around a bottle's hull: a multiple of 4, 6 and 8, so that the corners of every
/// polygonal body are hull points.
const BOTTLE_HULL_SEGMENTS: usize = 24;

/// One instance of `category` from `seed` (same seed, same object). Its instance id is
/// `proc/<category>/<seed>`.
pub fn generate(category: Category, seed: u64) -> Result<ObjectModel, ModelError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (category as u64).wrapping_mul(0x9e37_79b9));
    let (mesh, surfaces, hulls) = match category {
        Category::Bottle => bottle(&mut rng),
        Category::MilkCarton => milk_carton(&mut rng),
        Category::Bowl => bowl(&mut rng),
        Category::Mug => mug(&mut rng),
        Category::JuiceBox => juice_box(&mut rng),
    };
    ObjectModel::new(
        category.name(),
        format!("proc/{}/{seed}", category.name()),
        mesh,
        surfaces,
        hulls,
        Origin::Procedural { seed },
    )
}

/// `per_category` instances of each of the five categories, seeds derived from `seed`.
pub fn library(per_category: usize, seed: u64) -> Result<Vec<ObjectModel>, ModelError> {
    let mut out = Vec::with_capacity(per_category * 5);
    for c in Category::ALL {
        for k in 0..per_category as u64 {
            out.push(generate(c, seed.wrapping_mul(1000).wrapping_add(k))?);
        }
    }
    Ok(out)
}

type Parts = (Mesh, Vec<Surface>, Vec<Vec<[f32; 3]>>);

/// A closed surface of revolution about z. `profile` is `(r, z, part)` from the axis at the
/// bottom to the axis at the top, counter-clockwise in the (r, z) half-plane, so triangles face
/// outward; points with r = 0 become poles. The part of a band is the part of its lower end.
pub fn revolve(profile: &[(f32, f32, u8)], segments: usize) -> Mesh {
    sweep_profile(profile, segments, |_, a| [a.cos(), a.sin()])
}

/// Like [`revolve`], but ring `i` at angle `a` is the profile's `r` times `section(i, a)`
/// instead of times `(cos a, sin a)`: a section that is star-shaped about the axis keeps the
/// mesh closed and outward, whatever its shape.
fn sweep_profile(
    profile: &[(f32, f32, u8)],
    segments: usize,
    section: impl Fn(usize, f32) -> [f32; 2],
) -> Mesh {
    let mut m = Mesh::new();
    let mut rings: Vec<Vec<u32>> = Vec::with_capacity(profile.len());
    for (i, &(r, z, _)) in profile.iter().enumerate() {
        if r <= 0.0 {
            m.vertices.push([0.0, 0.0, z]);
            rings.push(vec![(m.vertices.len() - 1) as u32; segments]);
        } else {
            let base = m.vertices.len() as u32;
            for j in 0..segments {
                let [sx, sy] = section(i, TAU * j as f32 / segments as f32);
                m.vertices.push([r * sx, r * sy, z]);
            }
            rings.push((0..segments as u32).map(|j| base + j).collect());
        }
    }
    for i in 0..profile.len() - 1 {
        let part = profile[i].2;
        let (lo, hi) = (&rings[i], &rings[i + 1]);
        for j in 0..segments {
            let k = (j + 1) % segments;
            let (a, b, c, d) = (lo[j], lo[k], hi[k], hi[j]);
            if a != b {
                m.triangles.push([a, b, c]);
                m.part.push(part);
            }
            if c != d {
                m.triangles.push([a, c, d]);
                m.part.push(part);
            }
        }
    }
    m
}

/// Points of the outer silhouette of a revolved profile, for a convex hull.
fn hull_of_profile(profile: &[(f32, f32, u8)]) -> Vec<[f32; 3]> {
    hull_of_section(profile, HULL_SEGMENTS, |_, a| [a.cos(), a.sin()])
}

/// Hull points of a profile swept around `section` (as in [`sweep_profile`]).
fn hull_of_section(
    profile: &[(f32, f32, u8)],
    segments: usize,
    section: impl Fn(usize, f32) -> [f32; 2],
) -> Vec<[f32; 3]> {
    let mut pts = Vec::new();
    for (i, &(r, z, _)) in profile.iter().enumerate() {
        for j in 0..segments {
            let [sx, sy] = section(i, TAU * j as f32 / segments as f32);
            pts.push([r * sx, r * sy, z]);
        }
    }
    pts
}

/// The cross-section of a bottle's body, as a multiple of its radius at angle `a`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Section {
    /// A circle.
    Round,
    /// A superellipse `|x|^p + |y|^p = 1`: a square with rounded corners.
    RoundedSquare {
        /// Exponent; 2 is a circle, larger is squarer.
        p: f32,
    },
    /// A regular polygon with its corners on the circle: flat faces, as on many juice and
    /// sauce bottles.
    Polygon {
        /// Number of faces (4, 6 or 8: divisors of the mesh's segments, so corners are
        /// vertices and the faces are exactly flat).
        sides: u32,
    },
}

impl Section {
    /// The distance from the axis to the section's boundary at angle `a`, for a unit circle
    /// (1 at the polygon's corners).
    fn radius(self, a: f32) -> f32 {
        match self {
            Section::Round => 1.0,
            Section::RoundedSquare { p } => {
                (a.cos().abs().powf(p) + a.sin().abs().powf(p)).powf(-1.0 / p)
            }
            Section::Polygon { sides } => {
                let wedge = TAU / sides as f32;
                let off = a.rem_euclid(wedge) - wedge / 2.0;
                (PI / sides as f32).cos() / off.cos()
            }
        }
    }
}

/// A bottle body's shape across the axis: its section and how flat it is (y over x).
#[derive(Clone, Copy, Debug, PartialEq)]
struct BodyShape {
    section: Section,
    aspect: f32,
}

impl BodyShape {
    /// Mostly round bottles, as before; the rest oval, rounded-square or flat-faced.
    fn draw<R: RngExt>(rng: &mut R) -> BodyShape {
        let section = match rng.random_range(0..20u32) {
            0..8 => Section::Round,
            8..11 => Section::RoundedSquare {
                p: rng.random_range(3.0..6.0f32),
            },
            11..15 => Section::Polygon { sides: 6 },
            15..18 => Section::Polygon { sides: 4 },
            _ => Section::Polygon { sides: 8 },
        };
        let aspect = if rng.random_bool(0.3) {
            rng.random_range(0.55..0.85f32)
        } else {
            1.0
        };
        BodyShape { section, aspect }
    }

    /// The section's point at angle `a`, blended towards the round neck by `w` (1 on the
    /// body, 0 from the neck up).
    fn at(self, w: f32, a: f32) -> [f32; 2] {
        let m = 1.0 + w * (self.section.radius(a) - 1.0);
        let ay = 1.0 + w * (self.aspect - 1.0);
        [m * a.cos(), m * ay * a.sin()]
    }
}

fn pick<R: RngExt>(rng: &mut R, palette: &[[u8; 3]]) -> [u8; 3] {
    let base = palette[rng.random_range(0..palette.len())];
    // A little variation so that two instances of one palette entry differ.
    base.map(|c| (c as i32 + rng.random_range(-12..=12)).clamp(0, 255) as u8)
}

fn bottle<R: RngExt>(rng: &mut R) -> Parts {
    let radius = rng.random_range(0.024..0.048f32);
    let body = rng.random_range(0.09..0.21f32);
    let shoulder = rng.random_range(0.025..0.05f32);
    let neck_r = rng.random_range(0.011..0.016f32);
    let neck = rng.random_range(0.015..0.035f32);
    let cap_r = neck_r + rng.random_range(0.001..0.004f32);
    let cap = rng.random_range(0.012..0.022f32);
    // Each profile point with how much of the body's section it takes (1 on the body, easing
    // to 0 — round — at the neck).
    let mut p = vec![(0.0, 0.0, 0), (radius * 0.92, 0.0, 0), (radius, 0.006, 0)];
    let mut body_weight = vec![1.0f32; 3];
    p.push((radius, body, 0));
    body_weight.push(1.0);
    // Shoulder: a quarter cosine from the body to the neck.
    for k in 1..=8 {
        let s = k as f32 / 8.0;
        let ease = 0.5 + 0.5 * (PI * s).cos();
        let r = neck_r + (radius - neck_r) * ease;
        p.push((r, body + shoulder * s, 0));
        body_weight.push(ease);
    }
    let neck_top = body + shoulder + neck;
    p.push((neck_r, neck_top, 0));
    p.push((cap_r, neck_top, 1));
    p.push((cap_r, neck_top + cap, 1));
    p.push((0.0, neck_top + cap, 1));
    body_weight.resize(p.len(), 0.0);
    let body_colour = pick(
        rng,
        &[
            [235, 140, 20],
            [240, 200, 40],
            [120, 180, 60],
            [200, 40, 50],
        ],
    );
    let cap_colour = pick(
        rng,
        &[[240, 240, 240], [30, 80, 180], [200, 30, 30], [40, 140, 40]],
    );
    let surfaces = vec![
        Surface {
            rgb: body_colour,
            shiny: rng.random_bool(0.3),
        },
        Surface {
            rgb: cap_colour,
            shiny: false,
        },
    ];
    // Drawn last, so that a bottle's dimensions and colours do not depend on its shape.
    let shape = BodyShape::draw(rng);
    let section = |i: usize, a: f32| shape.at(body_weight[i], a);
    let hull = hull_of_section(&p, BOTTLE_HULL_SEGMENTS, section);
    (sweep_profile(&p, SEGMENTS, section), surfaces, vec![hull])
}

fn milk_carton<R: RngExt>(rng: &mut R) -> Parts {
    let w = rng.random_range(0.065..0.095f32);
    let d = w * rng.random_range(0.95..1.05f32);
    let h = rng.random_range(0.15..0.24f32);
    let g = w * rng.random_range(0.25..0.45f32);
    let (a, b) = (w / 2.0, d / 2.0);
    let v = vec![
        [-a, -b, 0.0],
        [a, -b, 0.0],
        [a, b, 0.0],
        [-a, b, 0.0],
        [-a, -b, h],
        [a, -b, h],
        [a, b, h],
        [-a, b, h],
        [-a, 0.0, h + g],
        [a, 0.0, h + g],
    ];
    // Walls are wound outward (checked by the closed-and-positive-volume test).
    let t: Vec<[u32; 3]> = vec![
        [0, 2, 1],
        [0, 3, 2],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
        [4, 5, 9],
        [4, 9, 8],
        [6, 7, 8],
        [6, 8, 9],
        [5, 6, 9],
        [7, 4, 8],
    ];
    // The roof slopes (triangles 10..14) take the second surface (printed top).
    let part = (0..t.len())
        .map(|i| u8::from((10..14).contains(&i)))
        .collect();
    let mut mesh = Mesh {
        vertices: v.clone(),
        triangles: t,
        part,
    };
    let fin = rng.random_range(0.008..0.016f32);
    let fin_t = 0.002;
    mesh.append(&cuboid(
        [-a, -fin_t, h + g - 0.002],
        [a, fin_t, h + g + fin],
        1,
    ));
    let surfaces = vec![
        Surface {
            rgb: pick(rng, &[[245, 245, 240], [235, 235, 225]]),
            shiny: false,
        },
        Surface {
            rgb: pick(
                rng,
                &[[40, 90, 200], [210, 40, 40], [40, 160, 70], [240, 180, 30]],
            ),
            shiny: false,
        },
    ];
    let mut hull = v;
    hull.extend([[-a, 0.0, h + g + fin], [a, 0.0, h + g + fin]]);
    (mesh, surfaces, vec![hull])
}

fn bowl<R: RngExt>(rng: &mut R) -> Parts {
    let rim = rng.random_range(0.055..0.1f32);
    let height = rng.random_range(0.04..0.085f32);
    let wall = rng.random_range(0.003..0.006f32);
    let foot_r = rim * rng.random_range(0.35..0.5f32);
    let foot_h = rng.random_range(0.005..0.01f32);
    let foot_w = rng.random_range(0.003..0.006f32);
    let flare = rng.random_range(0.6..1.0f32);
    // Outer wall: from the foot ring up to the rim, a curve bulging outward.
    let outer = |s: f32| {
        let r = foot_r + (rim - foot_r) * (1.0 - (1.0 - s).powf(1.0 + flare));
        (r, foot_h + (height - foot_h) * s)
    };
    let mut p = vec![
        (0.0, foot_h, 0),
        (foot_r - foot_w, foot_h, 0),
        (foot_r - foot_w, 0.0, 0),
        (foot_r, 0.0, 0),
        (foot_r, foot_h, 0),
    ];
    const N: usize = 14;
    for k in 1..=N {
        let (r, z) = outer(k as f32 / N as f32);
        p.push((r, z, 0));
    }
    // Rim, then the inner wall back down at (about) `wall` from the outer one.
    for k in (0..=N).rev() {
        let (r, z) = outer(k as f32 / N as f32);
        let z_in = (z).max(foot_h + wall);
        p.push(((r - wall).max(0.0), z_in, 0));
    }
    p.push((0.0, foot_h + wall, 0));
    // Drop consecutive duplicates (the last inner points can coincide at the bottom).
    p.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6);
    let surfaces = vec![Surface {
        rgb: pick(
            rng,
            &[
                [245, 245, 240],
                [230, 220, 190],
                [60, 110, 190],
                [90, 160, 90],
                [200, 70, 60],
            ],
        ),
        shiny: rng.random_bool(0.6),
    }];
    let outer_profile: Vec<(f32, f32, u8)> = p.iter().take(5 + N).copied().collect();
    let hull = hull_of_profile(&outer_profile);
    (revolve(&p, SEGMENTS), surfaces, vec![hull])
}

fn mug<R: RngExt>(rng: &mut R) -> Parts {
    let top_r = rng.random_range(0.033..0.05f32);
    let bottom_r = top_r * rng.random_range(0.8..1.0f32);
    let height = rng.random_range(0.075..0.12f32);
    let wall = rng.random_range(0.003..0.005f32);
    let floor = rng.random_range(0.006..0.01f32);
    let p = vec![
        (0.0, 0.0, 0),
        (bottom_r, 0.0, 0),
        (top_r, height, 0),
        (top_r - wall, height, 0),
        (bottom_r - wall, floor, 0),
        (0.0, floor, 0),
    ];
    let mut mesh = revolve(&p, SEGMENTS);
    // Handle: a tube swept along a half ellipse on the +x side.
    let tube = rng.random_range(0.004..0.007f32);
    let reach = rng.random_range(0.022..0.032f32);
    let z0 = height * rng.random_range(0.15..0.25f32);
    let z1 = height * rng.random_range(0.75..0.88f32);
    let wall_r = |z: f32| bottom_r + (top_r - bottom_r) * z / height;
    let path: Vec<[f32; 3]> = (0..=16)
        .map(|k| {
            let s = PI * k as f32 / 16.0;
            let z = 0.5 * (z0 + z1) - 0.5 * (z1 - z0) * s.cos();
            [wall_r(z) - 0.5 * wall + reach * s.sin(), 0.0, z]
        })
        .collect();
    let handle = sweep_tube(&path, tube, 10, 1);
    let handle_hull = handle.vertices.clone();
    mesh.append(&handle);
    let colour = pick(
        rng,
        &[
            [245, 245, 240],
            [30, 60, 140],
            [180, 30, 40],
            [40, 40, 40],
            [230, 190, 60],
        ],
    );
    let shiny = rng.random_bool(0.5);
    let surfaces = vec![
        Surface { rgb: colour, shiny },
        Surface { rgb: colour, shiny },
    ];
    let body_hull = hull_of_profile(&p[..3]);
    (mesh, surfaces, vec![body_hull, handle_hull])
}

fn juice_box<R: RngExt>(rng: &mut R) -> Parts {
    // Drink cartons, and (half of the boxes) the flat boxes groceries come in, drawn with
    // their proportions: sugar and crackers (9 × 17, 16 × 21 cm) through cereal and muesli up
    // to family size (23 × 33 cm), as wide as 0.5–0.85 of their height and as deep as
    // 0.25–0.5 of their width, 3.5–9 cm. Real tables hold many of the large ones (the mOSD
    // scenes' cereal boxes are 23–31 cm long; docs/classify.md).
    let package = rng.random_bool(0.5);
    let (w, d, h) = if package {
        let h = rng.random_range(0.15..0.33f32);
        let w = h * rng.random_range(0.5..0.85f32);
        let d = (w * rng.random_range(0.25..0.5f32)).clamp(0.035, 0.09);
        (w, d, h)
    } else {
        (
            rng.random_range(0.04..0.065f32),
            rng.random_range(0.028..0.045f32),
            rng.random_range(0.08..0.13f32),
        )
    };
    let mut mesh = cuboid([-w / 2.0, -d / 2.0, 0.0], [w / 2.0, d / 2.0, h], 0);
    let mut hulls = vec![mesh.vertices.clone()];
    if !package && rng.random_bool(0.6) {
        let r = 0.0025;
        let len = rng.random_range(0.05..0.08f32);
        let stick_out = len * rng.random_range(0.4..0.6f32);
        let x = w * rng.random_range(-0.3..0.3f32);
        let lean = rng.random_range(0.0..0.35f32);
        let start = [x, 0.0, h - (len - stick_out)];
        let end = [x + len * lean.sin(), 0.0, start[2] + len * lean.cos()];
        let straw = sweep_tube(&[start, end], r, 8, 1);
        hulls.push(straw.vertices.clone());
        mesh.append(&straw);
    }
    let surfaces = vec![
        Surface {
            rgb: pick(
                rng,
                &[
                    [250, 150, 30],
                    [230, 50, 60],
                    [60, 170, 70],
                    [250, 220, 60],
                    [120, 60, 160],
                ],
            ),
            shiny: false,
        },
        Surface {
            rgb: pick(rng, &[[240, 240, 240], [250, 90, 150], [60, 160, 220]]),
            shiny: false,
        },
    ];
    (mesh, surfaces, hulls)
}

/// A closed tube of radius `r` along a polyline in the xz plane (end caps included), on
/// surface `part`.
pub fn sweep_tube(path: &[[f32; 3]], r: f32, around: usize, part: u8) -> Mesh {
    let sub = |a: [f32; 3], b: [f32; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let norm = |v: [f32; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
        v.map(|c| c / l)
    };
    let cross = |a: [f32; 3], b: [f32; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let mut m = Mesh::new();
    let n = path.len();
    for i in 0..n {
        let t = norm(if i == 0 {
            sub(path[1], path[0])
        } else if i == n - 1 {
            sub(path[n - 1], path[n - 2])
        } else {
            sub(path[i + 1], path[i - 1])
        });
        // The paths here lie in the xz plane, so y is a stable normal direction.
        let u = norm(cross(t, [0.0, 1.0, 0.0]));
        let w = cross(t, u);
        for j in 0..around {
            let a = TAU * j as f32 / around as f32;
            let (c, s) = (a.cos() * r, a.sin() * r);
            m.vertices.push([
                path[i][0] + u[0] * c + w[0] * s,
                path[i][1] + u[1] * c + w[1] * s,
                path[i][2] + u[2] * c + w[2] * s,
            ]);
        }
    }
    let ring = |i: usize, j: usize| (i * around + j % around) as u32;
    for i in 0..n - 1 {
        for j in 0..around {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j + 1),
                ring(i + 1, j),
            );
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
    }
    let first = m.vertices.len() as u32;
    m.vertices.push(path[0]);
    let last = first + 1;
    m.vertices.push(path[n - 1]);
    for j in 0..around {
        m.triangles.push([first, ring(0, j + 1), ring(0, j)]);
        m.triangles.push([last, ring(n - 1, j), ring(n - 1, j + 1)]);
    }
    // Wind outward: the loops above follow (u, w, t); flip everything if that is inward.
    m.part = vec![part; m.triangles.len()];
    if m.signed_volume() < 0.0 {
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_category_is_closed_outward_plausible_and_deterministic() {
        for c in Category::ALL {
            for seed in 0..6 {
                let m = generate(c, seed).unwrap();
                assert_eq!(m.category, c.name());
                let r = m.mesh.check(1e-12);
                // The mug handle and the straw are separate closed pieces pushed into the
                // wall, so every component is closed even though they intersect.
                assert!(r.watertight(), "{c:?} {seed}: {r:?}");
                assert_eq!(r.degenerate, 0, "{c:?} {seed}");
                assert!(m.mesh.signed_volume() > 0.0, "{c:?} {seed} faces inward");
                let [x, y, z] = m.mesh.extents();
                let (lo, hi) = match c {
                    // Flat bottles are down to 0.55 × 0.87 (hexagon apothem) as deep.
                    Category::Bottle => ([0.045, 0.02, 0.14], [0.1, 0.1, 0.34]),
                    Category::MilkCarton => ([0.06, 0.06, 0.17], [0.1, 0.1, 0.30]),
                    Category::Bowl => ([0.1, 0.1, 0.04], [0.21, 0.21, 0.09]),
                    Category::Mug => ([0.08, 0.06, 0.075], [0.15, 0.105, 0.12]),
                    Category::JuiceBox => ([0.035, 0.025, 0.08], [0.281, 0.09, 0.33]),
                };
                for (k, v) in [x, y, z].into_iter().enumerate() {
                    assert!(
                        v >= lo[k] && v <= hi[k],
                        "{c:?} {seed}: extent {k} = {v} outside [{}, {}]",
                        lo[k],
                        hi[k]
                    );
                }
                assert_eq!(m.mesh.vertices, generate(c, seed).unwrap().mesh.vertices);
            }
            assert_ne!(
                generate(c, 1).unwrap().mesh.vertices,
                generate(c, 2).unwrap().mesh.vertices
            );
        }
    }

    #[test]
    fn revolved_cylinder_has_the_analytic_volume() {
        let (r, h) = (0.05f32, 0.1f32);
        let m = revolve(&[(0.0, 0.0, 0), (r, 0.0, 0), (r, h, 0), (0.0, h, 0)], 256);
        let exact = std::f64::consts::PI * (r as f64).powi(2) * h as f64;
        // A 256-gon inscribed in the circle loses (1 - sin(2π/n)·n/2π) of the area.
        assert!((m.signed_volume() - exact).abs() / exact < 1e-3);
    }

    #[test]
    fn polygonal_bodies_have_flat_faces_and_the_prism_volume() {
        let (r, h) = (0.04f32, 0.1f32);
        let profile = [(0.0, 0.0, 0), (r, 0.0, 0), (r, h, 0), (0.0, h, 0)];
        for sides in [4u32, 6, 8] {
            let shape = BodyShape {
                section: Section::Polygon { sides },
                aspect: 1.0,
            };
            let m = sweep_profile(&profile, SEGMENTS, |_, a| shape.at(1.0, a));
            assert!(m.check(1e-12).watertight(), "{sides} sides");
            let apothem = r * (PI / sides as f32).cos();
            for v in m.vertices.iter().filter(|v| v[0] != 0.0 || v[1] != 0.0) {
                // On the boundary of the polygon: the farthest face plane through it.
                let reach = (0..sides)
                    .map(|k| {
                        let a = TAU * (k as f32 + 0.5) / sides as f32;
                        v[0] * a.cos() + v[1] * a.sin()
                    })
                    .fold(f32::MIN, f32::max);
                assert!((reach - apothem).abs() < 1e-6, "{sides} sides: {v:?}");
            }
            // A regular n-gon of circumradius r has area n r² sin(2π/n) / 2.
            let n = sides as f64;
            let exact = n * (r as f64).powi(2) * (TAU as f64 / n).sin() / 2.0 * h as f64;
            let vol = m.signed_volume();
            assert!(
                (vol - exact).abs() / exact < 1e-5,
                "{sides}: {vol} vs {exact}"
            );
        }
        // A flattened body keeps its width and loses depth in proportion.
        let oval = BodyShape {
            section: Section::Round,
            aspect: 0.6,
        };
        let m = sweep_profile(&profile, SEGMENTS, |_, a| oval.at(1.0, a));
        let [x, y, _] = m.extents();
        assert!((x - 2.0 * r).abs() < 1e-6 && (y / x - 0.6).abs() < 1e-3);
        // And the neck (weight 0) stays round whatever the body.
        assert_eq!(oval.at(0.0, 1.0), [1.0f32.cos(), 1.0f32.sin()]);
    }

    #[test]
    fn bottle_bodies_come_in_every_shape() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let shapes: Vec<BodyShape> = (0..2000).map(|_| BodyShape::draw(&mut rng)).collect();
        let share = |f: &dyn Fn(&BodyShape) -> bool| {
            shapes.iter().filter(|s| f(s)).count() as f64 / shapes.len() as f64
        };
        assert!((share(&|s| s.section == Section::Round) - 0.4).abs() < 0.05);
        for sides in [4, 6, 8] {
            assert!(share(&|s| s.section == Section::Polygon { sides }) > 0.05);
        }
        assert!(share(&|s| matches!(s.section, Section::RoundedSquare { .. })) > 0.1);
        assert!((share(&|s| s.aspect < 1.0) - 0.3).abs() < 0.05);
        // A superellipse lies between the circle and its circumscribed square.
        let sq = Section::RoundedSquare { p: 4.0 };
        for k in 0..64 {
            let a = TAU * k as f32 / 64.0;
            let rad = sq.radius(a);
            let square = 1.0 / a.cos().abs().max(a.sin().abs());
            assert!((1.0 - 1e-6..=square + 1e-6).contains(&rad), "{a}: {rad}");
        }
    }

    #[test]
    fn bowls_are_hollow_and_mugs_have_handles() {
        let b = generate(Category::Bowl, 3).unwrap();
        let hull_volume = {
            let r = b.footprint_radius() as f64;
            std::f64::consts::PI * r * r * b.height() as f64
        };
        // A hollow bowl holds far less material than its bounding cylinder.
        assert!(b.mesh.signed_volume() < 0.3 * hull_volume);
        let m = generate(Category::Mug, 3).unwrap();
        assert_eq!(m.hulls.len(), 2);
        let (lo, hi) = m.mesh.bounds().unwrap();
        // The handle sticks out on +x only.
        assert!(hi[0] > -lo[0] + 0.015);
    }
}
