//! Triangle meshes in the world's convention (metres, +z up, resting on z = 0, centred in x and
//! y) and the checks a mesh from a file must pass before it becomes an object.

use std::collections::HashMap;

/// A triangle mesh with one surface index per triangle (which [`crate::Surface`] colours it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Per-triangle surface index.
    pub part: Vec<u8>,
}

/// What [`Mesh::check`] found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshReport {
    /// Triangles with (near) zero area or repeated vertices.
    pub degenerate: usize,
    /// Edges used by one triangle only (holes).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
}

impl MeshReport {
    /// Closed two-manifold: every edge shared by exactly two triangles.
    pub fn watertight(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0
    }
}

impl Mesh {
    /// An empty mesh.
    pub fn new() -> Self {
        Mesh::default()
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True if the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Append `other`, its triangles keeping their surface indices.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
        self.part.extend_from_slice(&other.part);
    }

    /// Axis-aligned bounds `(min, max)`; `None` for a mesh without vertices.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(mut lo, mut hi), v| {
                    for k in 0..3 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                    (lo, hi)
                }),
        )
    }

    /// Size along each axis.
    pub fn extents(&self) -> [f32; 3] {
        self.bounds()
            .map(|(lo, hi)| [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]])
            .unwrap_or([0.0; 3])
    }

    /// Apply `f` to every vertex.
    pub fn map_vertices(&mut self, f: impl Fn([f32; 3]) -> [f32; 3]) {
        for v in &mut self.vertices {
            *v = f(*v);
        }
    }

    /// Move the mesh so that it rests on z = 0 with its bounding box centred on the z axis.
    pub fn rest_on_origin(&mut self) {
        if let Some((lo, hi)) = self.bounds() {
            let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]];
            self.map_vertices(|v| [v[0] - c[0], v[1] - c[1], v[2] - c[2]]);
        }
    }

    /// Merge vertices closer than `eps` (files such as STL repeat every vertex per triangle).
    pub fn weld(&mut self, eps: f32) {
        let inv = 1.0 / eps;
        let mut seen: HashMap<[i64; 3], u32> = HashMap::new();
        let mut remap = Vec::with_capacity(self.vertices.len());
        let mut kept = Vec::new();
        for v in &self.vertices {
            let key = v.map(|c| (c * inv).round() as i64);
            let id = *seen.entry(key).or_insert_with(|| {
                kept.push(*v);
                (kept.len() - 1) as u32
            });
            remap.push(id);
        }
        self.vertices = kept;
        for t in &mut self.triangles {
            *t = t.map(|i| remap[i as usize]);
        }
    }

    /// Remove degenerate triangles (repeated vertex or area below `min_area`); returns how many.
    pub fn drop_degenerate(&mut self, min_area: f32) -> usize {
        let before = self.triangles.len();
        let keep: Vec<bool> = self
            .triangles
            .iter()
            .map(|t| !is_degenerate(&self.vertices, t, min_area))
            .collect();
        let mut k = keep.iter();
        self.triangles.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.part.retain(|_| *k.next().unwrap_or(&true));
        before - self.triangles.len()
    }

    /// Count degenerate triangles and open or over-shared edges (on the mesh as it is; weld
    /// first for files that repeat vertices).
    pub fn check(&self, min_area: f32) -> MeshReport {
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        let mut degenerate = 0;
        for t in &self.triangles {
            if is_degenerate(&self.vertices, t, min_area) {
                degenerate += 1;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        MeshReport {
            degenerate,
            boundary_edges: edges.values().filter(|&&n| n == 1).count(),
            non_manifold_edges: edges.values().filter(|&&n| n > 2).count(),
        }
    }

    /// Signed volume (positive for a closed mesh with outward-facing triangles).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize].map(f64::from));
                let cross = [
                    b[1] * c[2] - b[2] * c[1],
                    b[2] * c[0] - b[0] * c[2],
                    b[0] * c[1] - b[1] * c[0],
                ];
                (a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]) / 6.0
            })
            .sum()
    }
}

fn is_degenerate(v: &[[f32; 3]], t: &[u32; 3], min_area: f32) -> bool {
    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
        return true;
    }
    let [a, b, c] = t.map(|i| v[i as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let cr = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt() <= min_area
}

/// Which file axis points up. Meshes are rotated so that this axis becomes +z.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum UpAxis {
    /// +x is up.
    X,
    /// +y is up (common for OBJ exports).
    Y,
    /// +z is up (the world's convention).
    #[default]
    Z,
    /// −x is up.
    NegX,
    /// −y is up.
    NegY,
    /// −z is up.
    NegZ,
}

impl UpAxis {
    /// The proper rotation taking this axis to +z.
    pub fn to_z_up(self, v: [f32; 3]) -> [f32; 3] {
        let [x, y, z] = v;
        match self {
            UpAxis::Z => [x, y, z],
            UpAxis::Y => [x, -z, y],
            UpAxis::X => [-z, y, x],
            UpAxis::NegZ => [x, -y, -z],
            UpAxis::NegY => [x, z, -y],
            UpAxis::NegX => [z, y, -x],
        }
    }
}

impl std::str::FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "x" | "+x" => UpAxis::X,
            "y" | "+y" => UpAxis::Y,
            "z" | "+z" | "" => UpAxis::Z,
            "-x" => UpAxis::NegX,
            "-y" => UpAxis::NegY,
            "-z" => UpAxis::NegZ,
            other => {
                return Err(format!(
                    "up axis must be one of x y z -x -y -z, got {other:?}"
                ));
            }
        })
    }
}

/// A closed box with corners `lo` and `hi`, every triangle on surface `part`.
pub fn cuboid(lo: [f32; 3], hi: [f32; 3], part: u8) -> Mesh {
    let v = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    let vertices = (0..8).map(v).collect();
    // Corner i has bit 0 = x, bit 1 = y, bit 2 = z; faces wound outward.
    let quads: [[u32; 4]; 6] = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let mut triangles = Vec::with_capacity(12);
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    Mesh {
        vertices,
        part: vec![part; triangles.len()],
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_is_closed_outward_and_has_its_volume() {
        let m = cuboid([0.0; 3], [0.1, 0.2, 0.3], 0);
        let r = m.check(0.0);
        assert!(r.watertight(), "{r:?}");
        assert_eq!(r.degenerate, 0);
        assert!((m.signed_volume() - 0.006).abs() < 1e-9);
    }

    #[test]
    fn up_axes_are_rotations_taking_the_axis_to_z() {
        let cases = [
            (UpAxis::X, [1.0, 0.0, 0.0]),
            (UpAxis::Y, [0.0, 1.0, 0.0]),
            (UpAxis::Z, [0.0, 0.0, 1.0]),
            (UpAxis::NegX, [-1.0, 0.0, 0.0]),
            (UpAxis::NegY, [0.0, -1.0, 0.0]),
            (UpAxis::NegZ, [0.0, 0.0, -1.0]),
        ];
        for (axis, up) in cases {
            assert_eq!(axis.to_z_up(up), [0.0, 0.0, 1.0], "{axis:?}");
            // A rotation keeps a box's volume sign: the mesh stays outward-facing.
            let mut m = cuboid([0.0; 3], [0.1, 0.2, 0.3], 0);
            m.map_vertices(|v| axis.to_z_up(v));
            assert!(m.signed_volume() > 0.0, "{axis:?} mirrors");
        }
        assert_eq!("-Y".parse::<UpAxis>(), Ok(UpAxis::NegY));
        assert!("w".parse::<UpAxis>().is_err());
    }

    #[test]
    fn weld_closes_a_triangle_soup_and_degenerates_are_found() {
        let c = cuboid([0.0; 3], [1.0; 3], 0);
        // Soup: every triangle with its own vertices, as STL stores them.
        let mut soup = Mesh::new();
        for t in &c.triangles {
            let base = soup.vertices.len() as u32;
            soup.vertices
                .extend(t.iter().map(|&i| c.vertices[i as usize]));
            soup.triangles.push([base, base + 1, base + 2]);
            soup.part.push(0);
        }
        assert!(!soup.check(0.0).watertight());
        soup.weld(1e-6);
        assert_eq!(soup.vertices.len(), 8);
        assert!(soup.check(0.0).watertight());
        soup.triangles.push([0, 0, 1]);
        soup.part.push(0);
        assert_eq!(soup.check(0.0).degenerate, 1);
        assert_eq!(soup.drop_degenerate(1e-12), 1);
        assert_eq!(soup.triangles.len(), soup.part.len());
    }
}
