//! Reading object meshes from OBJ, STL and PLY files, bringing them to the world's convention
//! (metres, +z up) and refusing or flagging the ones that would make bad objects.

use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};

use crate::mesh::{Mesh, UpAxis};

/// Files larger than this are refused rather than parsed (a table-top object needs far less).
pub const MAX_FILE_BYTES: u64 = 256 << 20;
/// Meshes with more triangles than this are refused.
pub const MAX_TRIANGLES: usize = 2_000_000;
/// Largest plausible extent of a household object after scaling, metres.
pub const MAX_EXTENT_M: f32 = 1.0;
/// Smallest plausible extent of a household object after scaling, metres.
pub const MIN_EXTENT_M: f32 = 0.01;

/// Why a mesh file cannot become an object.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The extension is not one of obj, stl, ply.
    #[error("{path}: not a mesh format gpsort reads (obj, stl, ply)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The parser rejected the file.
    #[error("{path}: cannot parse: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's complaint.
        message: String,
    },
    /// Too big to be a table-top object.
    #[error("{path}: too large ({what})")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Size that was too large.
        what: String,
    },
    /// No triangles left (none in the file, or all degenerate).
    #[error("{path}: mesh has no usable triangles")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A coordinate is NaN or infinite, or an index points past the vertices.
    #[error("{path}: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// After scaling the object is larger than any household object: the file is most likely
    /// in centimetres or millimetres.
    #[error(
        "{path}: mesh is {extent:.3} m across after scale {scale:?}; it looks like centimetres \
         or millimetres — give a scale (e.g. 0.01) for it in the manifest"
    )]
    WrongUnits {
        /// The file.
        path: PathBuf,
        /// Largest extent after scaling, metres.
        extent: f32,
        /// Scale that was applied.
        scale: [f32; 3],
    },
    /// After scaling the object is smaller than a centimetre.
    #[error("{path}: mesh is only {extent:.4} m across after scale {scale:?}; check its units")]
    TooSmall {
        /// The file.
        path: PathBuf,
        /// Largest extent after scaling, metres.
        extent: f32,
        /// Scale that was applied.
        scale: [f32; 3],
    },
}

/// A problem that does not stop a mesh from being used.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshWarning {
    /// Holes or over-shared edges: fine for ray casting, but the object is not a closed solid.
    NotWatertight {
        /// Edges used by one triangle.
        boundary_edges: usize,
        /// Edges used by three or more.
        non_manifold_edges: usize,
    },
    /// Zero-area triangles were removed.
    DegenerateFaces {
        /// How many.
        removed: usize,
    },
}

impl std::fmt::Display for MeshWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshWarning::NotWatertight {
                boundary_edges,
                non_manifold_edges,
            } => write!(
                f,
                "not watertight ({boundary_edges} open edges, {non_manifold_edges} over-shared)"
            ),
            MeshWarning::DegenerateFaces { removed } => {
                write!(f, "{removed} degenerate triangles removed")
            }
        }
    }
}

/// How to bring a file's mesh to the world's convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Scale per axis, applied after the up-axis rotation (world x, y, z).
    pub scale: [f32; 3],
    /// Which file axis is up.
    pub up: UpAxis,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            scale: [1.0; 3],
            up: UpAxis::Z,
        }
    }
}

/// A mesh read from a file, in metres and +z up, resting on z = 0, with what was wrong with it.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    /// The mesh.
    pub mesh: Mesh,
    /// Problems found that did not stop it.
    pub warnings: Vec<MeshWarning>,
}

/// Read an OBJ, STL or PLY file, scale and rotate it, weld duplicated vertices, drop degenerate
/// triangles and check it. Every failure names the file; warnings are returned (and logged at debug).
pub fn load_mesh(path: &Path, options: &MeshOptions) -> Result<LoadedMesh, MeshError> {
    let io = |source| MeshError::Io {
        path: path.to_owned(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_FILE_BYTES {
        return Err(MeshError::TooLarge {
            path: path.to_owned(),
            what: format!("{size} bytes"),
        });
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let file = File::open(path).map_err(io)?;
    let mut reader = BufReader::new(file);
    let parse = |message: String| MeshError::Parse {
        path: path.to_owned(),
        message,
    };
    let (vertices, triangles) = match ext.as_deref() {
        Some("obj") => read_obj(&mut reader).map_err(parse)?,
        Some("stl") => read_stl(&mut reader).map_err(parse)?,
        Some("ply") => read_ply(&mut reader).map_err(parse)?,
        _ => {
            return Err(MeshError::UnknownFormat {
                path: path.to_owned(),
            });
        }
    };
    build(path, vertices, triangles, options)
}

/// Validate and normalise raw vertices and triangles (the part of [`load_mesh`] after parsing).
pub fn build(
    path: &Path,
    vertices: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    options: &MeshOptions,
) -> Result<LoadedMesh, MeshError> {
    let malformed = |message: String| MeshError::Malformed {
        path: path.to_owned(),
        message,
    };
    if triangles.len() > MAX_TRIANGLES {
        return Err(MeshError::TooLarge {
            path: path.to_owned(),
            what: format!("{} triangles", triangles.len()),
        });
    }
    if triangles.is_empty() || vertices.is_empty() {
        return Err(MeshError::Empty {
            path: path.to_owned(),
        });
    }
    if let Some(i) = vertices
        .iter()
        .position(|v| v.iter().any(|c| !c.is_finite()))
    {
        return Err(malformed(format!("vertex {i} is not finite")));
    }
    let n = vertices.len() as u32;
    if let Some(t) = triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
        return Err(malformed(format!(
            "triangle {t:?} refers past the {n} vertices"
        )));
    }
    let mut mesh = Mesh {
        part: vec![0; triangles.len()],
        vertices,
        triangles,
    };
    let s = options.scale;
    mesh.map_vertices(|v| {
        let r = options.up.to_z_up(v);
        [r[0] * s[0], r[1] * s[1], r[2] * s[2]]
    });
    let extent = mesh.extents().into_iter().fold(0.0f32, f32::max);
    if extent > MAX_EXTENT_M {
        return Err(MeshError::WrongUnits {
            path: path.to_owned(),
            extent,
            scale: s,
        });
    }
    if extent < MIN_EXTENT_M {
        return Err(MeshError::TooSmall {
            path: path.to_owned(),
            extent,
            scale: s,
        });
    }
    // A negative scale mirrors the mesh: flip the winding so triangles still face outward.
    if s[0] * s[1] * s[2] < 0.0 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
    }
    mesh.weld(extent * 1e-6);
    let mut warnings = Vec::new();
    let removed = mesh.drop_degenerate(extent * extent * 1e-12);
    if removed > 0 {
        warnings.push(MeshWarning::DegenerateFaces { removed });
    }
    if mesh.is_empty() {
        return Err(MeshError::Empty {
            path: path.to_owned(),
        });
    }
    let report = mesh.check(0.0);
    if !report.watertight() {
        warnings.push(MeshWarning::NotWatertight {
            boundary_edges: report.boundary_edges,
            non_manifold_edges: report.non_manifold_edges,
        });
    }
    mesh.rest_on_origin();
    // The caller decides whether a warning is worth the user's attention (a mesh of their own)
    // or not (the project's bundled meshes): here it is only a detail for `-v`.
    for w in &warnings {
        tracing::debug!("{}: {w}", path.display());
    }
    Ok(LoadedMesh { mesh, warnings })
}

type Raw = (Vec<[f32; 3]>, Vec<[u32; 3]>);

fn read_obj(reader: &mut impl std::io::BufRead) -> Result<Raw, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are not needed (geometry only) and their files are usually absent.
    let (models, _materials) =
        tobj::load_obj_buf(reader, &options, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| e.to_string())?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for m in models {
        let base = vertices.len() as u32;
        let p = &m.mesh.positions;
        vertices.extend(p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
        let idx = &m.mesh.indices;
        if idx.len() % 3 != 0 {
            return Err("face indices are not a multiple of three".into());
        }
        triangles.extend(
            idx.chunks_exact(3)
                .map(|c| [c[0] + base, c[1] + base, c[2] + base]),
        );
    }
    Ok((vertices, triangles))
}

fn read_stl<R: Read + Seek>(reader: &mut R) -> Result<Raw, String> {
    let mesh = stl_io::read_stl(reader).map_err(|e| e.to_string())?;
    let vertices = mesh.vertices.iter().map(|v| v.0).collect();
    let triangles = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    Ok((vertices, triangles))
}

fn read_ply(reader: &mut impl Read) -> Result<Raw, String> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::DefaultElement;
    let parser = Parser::<DefaultElement>::new();
    let ply = parser.read_ply(reader).map_err(|e| e.to_string())?;
    let vertex = ply
        .payload
        .get("vertex")
        .ok_or("no vertex element".to_string())?;
    let coord = |e: &DefaultElement, k: &str| -> Result<f32, String> {
        e.get(k)
            .and_then(|p| p.to_f32_lossy())
            .ok_or_else(|| format!("vertex without a numeric {k}"))
    };
    let vertices = vertex
        .iter()
        .map(|e| Ok([coord(e, "x")?, coord(e, "y")?, coord(e, "z")?]))
        .collect::<Result<Vec<_>, String>>()?;
    let mut triangles = Vec::new();
    if let Some(faces) = ply.payload.get("face") {
        for f in faces {
            let list = f
                .get("vertex_indices")
                .or_else(|| f.get("vertex_index"))
                .and_then(|p| p.to_u32_list())
                .ok_or("face without a vertex_indices list")?;
            // Fan-triangulate polygons.
            for k in 1..list.len().saturating_sub(1) {
                triangles.push([list[0], list[k], list[k + 1]]);
            }
        }
    }
    Ok((vertices, triangles))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn write(dir: &Path, name: &str, body: &[u8]) -> PathBuf {
        let p = dir.join(name);
        File::create(&p).unwrap().write_all(body).unwrap();
        p
    }

    const TETRA_OBJ: &str =
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

    #[test]
    fn obj_ply_and_stl_of_one_tetrahedron_agree() {
        let dir = tempfile::tempdir().unwrap();
        let obj = load_mesh(
            &write(dir.path(), "t.obj", TETRA_OBJ.as_bytes()),
            &MeshOptions::default(),
        )
        .unwrap();
        assert!(obj.warnings.is_empty(), "{:?}", obj.warnings);
        let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                   property float z\nelement face 4\nproperty list uchar int vertex_indices\n\
                   end_header\n0 0 0\n0.1 0 0\n0 0.1 0\n0 0 0.1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
        let ply = load_mesh(
            &write(dir.path(), "t.ply", ply.as_bytes()),
            &MeshOptions::default(),
        )
        .unwrap();
        let mut stl = String::from("solid t\n");
        for t in &obj.mesh.triangles {
            stl.push_str("facet normal 0 0 0\nouter loop\n");
            for &i in t {
                let v = obj.mesh.vertices[i as usize];
                stl.push_str(&format!("vertex {} {} {}\n", v[0], v[1], v[2]));
            }
            stl.push_str("endloop\nendfacet\n");
        }
        stl.push_str("endsolid t\n");
        let stl = load_mesh(
            &write(dir.path(), "t.stl", stl.as_bytes()),
            &MeshOptions::default(),
        )
        .unwrap();
        for m in [&obj.mesh, &ply.mesh, &stl.mesh] {
            assert_eq!(m.triangles.len(), 4);
            assert_eq!(m.vertices.len(), 4);
            let vol = m.signed_volume();
            assert!((vol - 0.001 / 6.0).abs() < 1e-8, "volume {vol}");
            assert!(m.check(0.0).watertight());
        }
    }

    #[test]
    fn centimetres_empty_garbage_and_holes_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        let cm = TETRA_OBJ.replace("0.1", "12");
        let p = write(dir.path(), "cm.obj", cm.as_bytes());
        let e = load_mesh(&p, &MeshOptions::default()).unwrap_err();
        assert!(matches!(e, MeshError::WrongUnits { .. }), "{e}");
        assert!(e.to_string().contains("cm.obj"));
        let ok = load_mesh(
            &p,
            &MeshOptions {
                scale: [0.01; 3],
                ..Default::default()
            },
        )
        .unwrap();
        assert!((ok.mesh.extents()[0] - 0.12).abs() < 1e-6);

        let e = load_mesh(
            &write(dir.path(), "e.obj", b"# nothing\n"),
            &MeshOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, MeshError::Empty { .. }), "{e}");
        let e = load_mesh(
            &write(dir.path(), "g.ply", b"ply\nformat nonsense\n"),
            &MeshOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, MeshError::Parse { .. }), "{e}");
        let e = load_mesh(
            &write(dir.path(), "g.stl", b"\x00\x01"),
            &MeshOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, MeshError::Parse { .. }), "{e}");
        let e = load_mesh(
            &write(dir.path(), "x.dae", b"<x/>"),
            &MeshOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, MeshError::UnknownFormat { .. }), "{e}");
        let bad_index = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 9\n";
        let e = load_mesh(
            &write(dir.path(), "i.obj", bad_index.as_bytes()),
            &MeshOptions::default(),
        );
        assert!(e.is_err());

        // An open tetrahedron (one face missing) plus a zero-area face: usable, with warnings.
        let open = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 2 2\n";
        let m = load_mesh(
            &write(dir.path(), "o.obj", open.as_bytes()),
            &MeshOptions::default(),
        )
        .unwrap();
        assert!(
            m.warnings
                .contains(&MeshWarning::DegenerateFaces { removed: 1 })
        );
        assert!(m.warnings.iter().any(|w| matches!(
            w,
            MeshWarning::NotWatertight {
                boundary_edges: 3,
                ..
            }
        )));
    }

    #[test]
    fn y_up_files_stand_up_and_rest_on_the_table() {
        let dir = tempfile::tempdir().unwrap();
        // A tall thin box along y.
        let c = crate::mesh::cuboid([0.0, 0.0, 0.0], [0.02, 0.2, 0.03], 0);
        let mut obj = String::new();
        for v in &c.vertices {
            obj.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
        }
        for t in &c.triangles {
            obj.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        let p = write(dir.path(), "y.obj", obj.as_bytes());
        let m = load_mesh(
            &p,
            &MeshOptions {
                up: UpAxis::Y,
                ..Default::default()
            },
        )
        .unwrap();
        let (lo, hi) = m.mesh.bounds().unwrap();
        assert!((hi[2] - 0.2).abs() < 1e-6 && lo[2].abs() < 1e-7);
        assert!((lo[0] + hi[0]).abs() < 1e-6 && (lo[1] + hi[1]).abs() < 1e-6);
        assert!(m.mesh.signed_volume() > 0.0);
    }
}
