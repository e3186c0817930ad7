//! Procedural objects of none of the five classes, category [`OTHER`]: what a real table holds
//! besides them (tins and cans, tubes, fruit, tools, toys, balls). They train nothing; they are the
//! simulated out-of-class views on which the novelty threshold is chosen, so that "unknown"
//! is calibrated without looking at real frames.
//!
//! Each kind is a family with randomised dimensions; shapes that would be one of the classes
//! are avoided on purpose (no handle on a can, no neck on a tin, boxes only as parts of toys).

use std::f32::consts::{PI, TAU};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::mesh::{Mesh, cuboid};
use crate::model::{ModelError, ObjectModel, Origin, Surface};
use crate::procedural::revolve;

/// The category name of every distractor.
pub const OTHER: &str = "other";

/// The kinds of distractor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A tin or can: a short or squat cylinder with a rolled rim (soup, spice, cookie tin).
    Can,
    /// A fruit-like blob: a lumpy ellipsoid (apple, orange, lemon, potato).
    Fruit,
    /// A banana: a bent tapered tube lying on the table.
    Banana,
    /// A hand tool: a drill-like body on a grip, or a hammer lying down.
    Tool,
    /// A toy: a car (a box body on four wheels) or a stack of blocks.
    Toy,
    /// A ball.
    Ball,
    /// A tube or tall tin: a plain cylinder of a bottle's height without a neck (crisps
    /// tubes, tall tins, oat canisters), its lid flush or a little wider.
    Tube,
}

impl Kind {
    /// Every kind, in the order [`generate_all`] deals them.
    pub const ALL: [Kind; 7] = [
        Kind::Can,
        Kind::Fruit,
        Kind::Banana,
        Kind::Tool,
        Kind::Toy,
        Kind::Ball,
        Kind::Tube,
    ];

    /// Short name, used in instance ids.
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Can => "can",
            Kind::Fruit => "fruit",
            Kind::Banana => "banana",
            Kind::Tool => "tool",
            Kind::Toy => "toy",
            Kind::Ball => "ball",
            Kind::Tube => "tube",
        }
    }

    /// The kind of a distractor from its instance id (`other/<kind>/<seed>`, as [`generate`]
    /// names it); `None` for any other id.
    pub fn of_instance(instance: &str) -> Option<Kind> {
        let mut parts = instance.split('/');
        if parts.next() != Some(OTHER) {
            return None;
        }
        let name = parts.next()?;
        Kind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// One distractor of `kind` from `seed`; its instance id is `other/<kind>/<seed>`.
pub fn generate(kind: Kind, seed: u64) -> Result<ObjectModel, ModelError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (kind as u64 + 17).wrapping_mul(0x51_7cc1));
    let mut mesh = match kind {
        Kind::Can => can(&mut rng),
        Kind::Fruit => fruit(&mut rng),
        Kind::Banana => banana(&mut rng),
        Kind::Tool => tool(&mut rng),
        Kind::Toy => toy(&mut rng),
        Kind::Ball => ball(&mut rng),
        Kind::Tube => tube(&mut rng),
    };
    mesh.rest_on_origin();
    let palette = [
        [200, 40, 40],
        [240, 200, 40],
        [60, 160, 60],
        [40, 90, 200],
        [230, 230, 225],
        [60, 60, 60],
        [240, 130, 30],
    ];
    let rgb = palette[rng.random_range(0..palette.len())];
    let surfaces = vec![Surface {
        rgb,
        shiny: rng.random_bool(0.3),
    }];
    ObjectModel::new(
        OTHER,
        format!("{OTHER}/{}/{seed}", kind.name()),
        mesh,
        surfaces,
        Vec::new(),
        Origin::Procedural { seed },
    )
}

/// `n` distractors, the kinds dealt in turn, seeds derived from `seed`.
pub fn generate_all(n: usize, seed: u64) -> Result<Vec<ObjectModel>, ModelError> {
    (0..n)
        .map(|i| {
            generate(
                Kind::ALL[i % Kind::ALL.len()],
                seed.wrapping_mul(7_919).wrapping_add(i as u64),
            )
        })
        .collect()
}

/// Segments around surfaces of revolution.
const AROUND: usize = 32;

fn can<R: RngExt>(rng: &mut R) -> Mesh {
    // From spice cans (r 2.5 cm, h 10 cm) through soup cans to squat cookie tins (r 10 cm,
    // h 6 cm).
    let r = rng.random_range(0.025..0.1f32);
    let h = if r > 0.06 {
        rng.random_range(0.04..0.1f32)
    } else {
        rng.random_range(0.05..0.16f32)
    };
    let lip = 0.003;
    let profile = [
        (0.0, 0.0, 0),
        (r - lip, 0.0, 0),
        (r, lip, 0),
        (r, h - lip, 0),
        (r - lip, h, 0),
        (0.0, h, 0),
    ];
    revolve(&profile, AROUND)
}

fn tube<R: RngExt>(rng: &mut R) -> Mesh {
    // Crisps tubes (r 3.7 cm, h 23–25 cm) to oat canisters (r 6 cm, h 18 cm): taller than
    // any can above, as tall as the bottles, with no shoulder or neck.
    let r = rng.random_range(0.032..0.06f32);
    let h = rng.random_range(0.17..0.3f32);
    // Half of them have a lid a little wider than the tube, 1–2 cm tall.
    let (lid_r, lid_h) = if rng.random_bool(0.5) {
        (
            r + rng.random_range(0.001..0.004f32),
            rng.random_range(0.01..0.02f32),
        )
    } else {
        (r, 0.0)
    };
    let lip = 0.002;
    let mut profile = vec![(0.0, 0.0, 0), (r - lip, 0.0, 0), (r, lip, 0)];
    if lid_h > 0.0 {
        profile.extend([(r, h - lid_h, 0), (lid_r, h - lid_h, 0)]);
    }
    profile.extend([(lid_r, h - lip, 0), (lid_r - lip, h, 0), (0.0, h, 0)]);
    revolve(&profile, AROUND)
}

/// A closed surface of revolution about z through `rings` (r, z), poles at both ends.
fn revolved(points: impl Iterator<Item = (f32, f32)>) -> Mesh {
    let profile: Vec<(f32, f32, u8)> = points.map(|(r, z)| (r, z, 0)).collect();
    revolve(&profile, AROUND)
}

fn fruit<R: RngExt>(rng: &mut R) -> Mesh {
    let a = rng.random_range(0.03..0.05f32);
    let c = a * rng.random_range(0.75..1.3f32);
    let lobes = rng.random_range(2..6) as f32;
    let bump = rng.random_range(0.0..0.08f32);
    let phase = rng.random_range(0.0..TAU);
    let stretch = rng.random_range(0.75..1.0f32);
    let mut m = revolved((0..=16).map(|k| {
        let t = PI * k as f32 / 16.0;
        (a * t.sin(), c * (1.0 - t.cos()))
    }));
    // Lumps around the axis and an elliptic section: no surface of revolution is exactly a
    // fruit, and a perfect sphere is another distractor kind.
    m.map_vertices(|[x, y, z]| {
        let ang = y.atan2(x);
        let s = 1.0 + bump * (lobes * ang + phase).sin();
        [x * s, y * s * stretch, z]
    });
    m
}

fn ball<R: RngExt>(rng: &mut R) -> Mesh {
    let r = rng.random_range(0.03..0.11f32);
    revolved((0..=16).map(|k| {
        let t = PI * k as f32 / 16.0;
        (r * t.sin(), r * (1.0 - t.cos()))
    }))
}

fn banana<R: RngExt>(rng: &mut R) -> Mesh {
    let len = rng.random_range(0.15..0.22f32);
    let bend = rng.random_range(0.025..0.05f32);
    let r = rng.random_range(0.015..0.02f32);
    let n = 10;
    let path: Vec<[f32; 3]> = (0..=n)
        .map(|i| {
            let s = i as f32 / n as f32 * 2.0 - 1.0;
            [s * len / 2.0, 0.0, bend * (1.0 - s * s)]
        })
        .collect();
    crate::procedural::sweep_tube(&path, r, 12, 0)
}

fn tool<R: RngExt>(rng: &mut R) -> Mesh {
    if rng.random_bool(0.5) {
        // A drill standing on its battery: a battery block, a grip and a barrel across the top.
        let bw = rng.random_range(0.06..0.08f32);
        let bh = rng.random_range(0.03..0.05f32);
        let grip_h = rng.random_range(0.09..0.13f32);
        let barrel = rng.random_range(0.14..0.2f32);
        let mut m = cuboid([-bw / 2.0, -0.05, 0.0], [bw / 2.0, 0.05, bh], 0);
        m.append(&cuboid(
            [-0.018, -0.025, bh - 0.005],
            [0.018, 0.025, bh + grip_h],
            0,
        ));
        m.append(&cuboid(
            [-0.03, -0.03 - barrel * 0.2, bh + grip_h - 0.01],
            [0.03, barrel * 0.8, bh + grip_h + 0.05],
            0,
        ));
        m
    } else {
        // A hammer lying down: a long handle and a head across one end.
        let len = rng.random_range(0.25..0.33f32);
        let hr = rng.random_range(0.012..0.016f32);
        let mut m = cuboid([-len / 2.0, -hr, 0.0], [len / 2.0, hr, 2.0 * hr], 0);
        let head = rng.random_range(0.09..0.13f32);
        m.append(&cuboid(
            [len / 2.0 - 0.03, -head / 2.0, 0.0],
            [len / 2.0, head / 2.0, 0.03],
            0,
        ));
        m
    }
}

fn toy<R: RngExt>(rng: &mut R) -> Mesh {
    if rng.random_bool(0.5) {
        // A car: a body, a cabin and four wheels.
        let l = rng.random_range(0.08..0.16f32);
        let w = l * rng.random_range(0.4..0.55f32);
        let wheel = l * rng.random_range(0.12..0.18f32);
        let h = wheel * 1.6;
        let mut m = cuboid([-l / 2.0, -w / 2.0, wheel * 0.6], [l / 2.0, w / 2.0, h], 0);
        m.append(&cuboid(
            [-l / 4.0, -w / 2.0 + 0.004, h - 0.002],
            [l / 6.0, w / 2.0 - 0.004, h + wheel * 1.2],
            0,
        ));
        for (sx, sy) in [(-1.0f32, -1.0f32), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let cx = sx * l * 0.32;
            let cy = sy * (w / 2.0 + 0.004);
            // A short cylinder about z, turned a right angle about x (a proper rotation, so
            // it stays outward) to roll along x.
            let mut t = revolve(
                &[
                    (0.0, 0.0, 0),
                    (wheel, 0.0, 0),
                    (wheel, 0.012, 0),
                    (0.0, 0.012, 0),
                ],
                16,
            );
            t.map_vertices(|[x, y, z]| [cx + x, cy + 0.006 - z, wheel + y]);
            m.append(&t);
        }
        m
    } else {
        // Stacked blocks, each turned a little on the one below.
        let mut m = Mesh::new();
        let mut z = 0.0;
        for k in 0..rng.random_range(2..5) {
            let s = rng.random_range(0.025..0.05f32);
            let turn = rng.random_range(0.0..0.8f32) * k as f32;
            let mut b = cuboid([-s / 2.0, -s / 2.0, z], [s / 2.0, s / 2.0, z + s], 0);
            let (c, sn) = (turn.cos(), turn.sin());
            b.map_vertices(|[x, y, zz]| [c * x - sn * y, sn * x + c * y, zz]);
            m.append(&b);
            z += s;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_deterministic_sized_like_a_table_object_and_not_a_class() {
        for kind in Kind::ALL {
            for seed in 0..5 {
                let m = generate(kind, seed).unwrap();
                assert_eq!(m.category, OTHER);
                assert!(crate::model::Category::from_name(&m.category).is_none());
                let e = m.mesh.extents();
                let big = e.iter().copied().fold(0.0f32, f32::max);
                assert!((0.04..0.4).contains(&big), "{kind:?} {seed}: {e:?}");
                assert!(m.height() > 0.01, "{kind:?} {seed}: flat");
                let (lo, _) = m.mesh.bounds().unwrap();
                assert!(lo[2].abs() < 1e-5, "{kind:?} {seed}: rests on z = 0");
                let again = generate(kind, seed).unwrap();
                assert_eq!(m.mesh.vertices, again.mesh.vertices);
            }
        }
        let all = generate_all(12, 3).unwrap();
        let ids: std::collections::BTreeSet<_> = all.iter().map(|m| m.instance.clone()).collect();
        assert_eq!(ids.len(), 12, "distinct instance ids");
        // Each instance names its kind, in the order the kinds are dealt.
        for (i, m) in all.iter().enumerate() {
            assert_eq!(
                Kind::of_instance(&m.instance),
                Some(Kind::ALL[i % Kind::ALL.len()])
            );
        }
        assert_eq!(Kind::of_instance("mug/ikea_mug"), None);
        assert_eq!(Kind::of_instance("other/spaceship/3"), None);
    }
}
