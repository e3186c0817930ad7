//! Paths shared by the I/O integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use gpsort_cloud::{Cloud, ExtraField, Normals, RgbStorage, Rgba, ScalarType, Viewpoint};

/// `data/io` of the workspace: small real files that ship with the project.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/io")
        .join(name)
}

/// `data/<dir>` of the workspace.
pub fn repo_data(dir: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(dir)
}

/// `../shared/data/scenes` beside the workspace, if it is there (it is optional).
pub fn shared_scenes() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/scenes");
    p.is_dir().then_some(p)
}

/// Bit-level equality of float slices (NaN equals NaN of the same bits).
pub fn same_bits(a: &[[f32; 3]], b: &[[f32; 3]]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| (0..3).all(|k| p[k].to_bits() == q[k].to_bits()))
}

/// Every channel of two clouds equal, floats compared by bits, and colour stored alike.
pub fn assert_same(a: &Cloud, b: &Cloud) {
    assert_same_data(a, b);
    assert_eq!(a.rgb_storage(), b.rgb_storage());
}

/// Every channel of two clouds equal, floats compared by bits; packed colour may be stored as
/// float in one and as uint32 in the other (text PCD always uses uint32).
pub fn assert_same_data(a: &Cloud, b: &Cloud) {
    assert_eq!((a.width(), a.height()), (b.width(), b.height()));
    assert!(same_bits(a.xyz_raw(), b.xyz_raw()), "xyz differ");
    assert_eq!(a.validity(), b.validity());
    assert_eq!(a.rgba(), b.rgba());
    assert_eq!(a.labels(), b.labels());
    let bits = |v: Option<&[f32]>| v.map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert_eq!(bits(a.intensity()), bits(b.intensity()));
    match (a.normals(), b.normals()) {
        (Some(n), Some(m)) => {
            assert!(same_bits(&n.normal, &m.normal));
            assert_eq!(n.valid, m.valid);
            assert_eq!(bits(n.curvature.as_deref()), bits(m.curvature.as_deref()));
        }
        (n, m) => assert_eq!(n.is_some(), m.is_some()),
    }
    assert_eq!(a.extra_fields(), b.extra_fields());
    assert_eq!(a.viewpoint(), b.viewpoint());
}

/// A small organized cloud using every channel, with awkward values in each.
pub fn every_channel_cloud() -> Cloud {
    let (w, h) = (4, 3);
    let n = w * h;
    let awkward = [0.1f32, -0.0, 1e-40, f32::MAX, 1.0 / 3.0, -7.25e-5];
    let pts = (0..n)
        .map(|i| {
            if i % 5 == 3 {
                [f32::NAN, 0.0, 1.0]
            } else {
                let a = awkward[i % awkward.len()];
                [a, i as f32 * 0.001, 1.0 + a.abs().min(1.0)]
            }
        })
        .collect();
    let mut c = Cloud::organized(w, h, pts);
    // Colours whose packed bits are NaN as floats: the reason PCL writes rgb as an integer.
    let rgba = (0..n)
        .map(|i| Rgba::rgb(0xff, (i * 20) as u8, (255 - i) as u8))
        .collect();
    c.set_rgba(rgba, RgbStorage::FloatRgb);
    let valid: Vec<bool> = (0..n).map(|i| i % 4 != 1).collect();
    let normal = (0..n)
        .map(|i| if valid[i] { [0.0, 0.6, -0.8] } else { [0.0; 3] })
        .collect();
    let curvature = Some(
        (0..n)
            .map(|i| if valid[i] { i as f32 / 97.0 } else { 0.0 })
            .collect(),
    );
    c.set_normals(Normals {
        normal,
        curvature,
        valid,
    });
    c.set_intensity((0..n).map(|i| i as f32 * 1.5e7).collect());
    c.set_labels((0..n as u32).map(|i| i * 1_000_003).collect());
    c.push_extra_field(ExtraField {
        name: "fpfh".into(),
        scalar: ScalarType::F32,
        count: 3,
        data: (0..n * 3)
            .flat_map(|i| (i as f32 / 7.0).to_le_bytes())
            .collect(),
    });
    c.push_extra_field(ExtraField {
        name: "timestamp".into(),
        scalar: ScalarType::F64,
        count: 1,
        data: (0..n)
            .flat_map(|i| (1.7e9 + i as f64 / 3.0).to_le_bytes())
            .collect(),
    });
    c.push_extra_field(ExtraField {
        name: "ring".into(),
        scalar: ScalarType::I16,
        count: 1,
        data: (0..n).flat_map(|i| (i as i16 - 6).to_le_bytes()).collect(),
    });
    c.push_extra_field(ExtraField {
        name: "flags".into(),
        scalar: ScalarType::U8,
        count: 2,
        data: (0..n * 2).map(|i| (i * 37) as u8).collect(),
    });
    c.push_extra_field(ExtraField {
        name: "id".into(),
        scalar: ScalarType::U64,
        count: 1,
        data: (0..n as u64)
            .flat_map(|i| (u64::MAX - i).to_le_bytes())
            .collect(),
    });
    c.set_viewpoint(Viewpoint {
        origin: [0.1, -2.0, 3.5],
        orientation: [0.0, 1.0, 0.0, 0.0],
    });
    c
}
