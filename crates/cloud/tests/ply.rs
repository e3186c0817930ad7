//! PLY points: a real mesh, round trips through all three encodings, and bad input.

mod common;

use std::path::Path;

use common::assert_same;
use gpsort_cloud::io::{self, DataProblem, Error, HeaderProblem, PlyEncoding, ply};
use gpsort_cloud::{Cloud, ExtraField, Normals, RgbStorage, Rgba, ScalarType};

const ENCODINGS: [PlyEncoding; 3] = [
    PlyEncoding::Ascii,
    PlyEncoding::BinaryLittleEndian,
    PlyEncoding::BinaryBigEndian,
];

fn parse(bytes: &[u8]) -> Result<Cloud, Error> {
    ply::parse(bytes, Path::new("bad.ply")).map(|(c, _)| c)
}

#[test]
fn real_mesh_reads_as_its_vertices() {
    let (cloud, info) = io::read_with_info(&common::data("fuze_bottle_pr.ply")).unwrap();
    assert_eq!(info.format.to_string(), "PLY binary_little_endian");
    assert_eq!(cloud.len(), 502);
    assert_eq!(cloud.valid_count(), 502);
    // Extents from the mesh manifest: 0.0726 0.0735 0.2151.
    let (lo, hi) = cloud.bounds().unwrap();
    let ext: Vec<f32> = (0..3).map(|k| hi[k] - lo[k]).collect();
    for (e, want) in ext.iter().zip([0.0726, 0.0735, 0.2151]) {
        assert!((e - want).abs() < 6e-5, "{ext:?}");
    }
    // The same vertices through every encoding.
    for enc in ENCODINGS {
        let bytes = ply::to_bytes(&cloud, enc, Path::new("x.ply")).unwrap();
        assert_same(&cloud, &parse(&bytes).unwrap());
    }
}

fn every_channel_ply_cloud(storage: RgbStorage) -> Cloud {
    let (w, h) = (3, 2);
    let n = w * h;
    let pts = (0..n)
        .map(|i| {
            if i == 4 {
                [f32::NAN; 3]
            } else {
                [i as f32 * 0.1, -1e-40, 1.0 / 3.0]
            }
        })
        .collect();
    let mut c = Cloud::organized(w, h, pts);
    let alpha = if storage == RgbStorage::U32Rgba {
        17
    } else {
        255
    };
    c.set_rgba(
        (0..n)
            .map(|i| Rgba {
                r: i as u8,
                g: 200,
                b: 255 - i as u8,
                a: alpha,
            })
            .collect(),
        storage,
    );
    let valid: Vec<bool> = (0..n).map(|i| i != 2).collect();
    c.set_normals(Normals {
        normal: (0..n)
            .map(|i| if valid[i] { [0.6, 0.0, 0.8] } else { [0.0; 3] })
            .collect(),
        curvature: Some(
            (0..n)
                .map(|i| if valid[i] { 0.01 * i as f32 } else { 0.0 })
                .collect(),
        ),
        valid,
    });
    c.set_intensity((0..n).map(|i| i as f32 * 3.5).collect());
    c.set_labels((0..n as u32).map(|i| i * 70_000).collect());
    c.push_extra_field(ExtraField {
        name: "time".into(),
        scalar: ScalarType::F64,
        count: 1,
        data: (0..n)
            .flat_map(|i| (1e9 + i as f64 / 7.0).to_le_bytes())
            .collect(),
    });
    c.push_extra_field(ExtraField {
        name: "ring".into(),
        scalar: ScalarType::I16,
        count: 1,
        data: (0..n).flat_map(|i| (-(i as i16)).to_le_bytes()).collect(),
    });
    c
}

#[test]
fn every_channel_round_trips_through_every_encoding() {
    for storage in [RgbStorage::FloatRgb, RgbStorage::U32Rgba] {
        let c = every_channel_ply_cloud(storage);
        let mut encoded = Vec::new();
        for enc in ENCODINGS {
            let bytes = ply::to_bytes(&c, enc, Path::new("x.ply")).unwrap();
            let back = parse(&bytes).unwrap();
            assert!(back.is_organized());
            assert_same(&c, &back);
            encoded.push(bytes);
        }
        // Big-endian data is little-endian data with every value's bytes reversed.
        let body = |b: &[u8]| {
            let at = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
            b[at..].to_vec()
        };
        let (le, be) = (body(&encoded[1]), body(&encoded[2]));
        assert_eq!(le.len(), be.len());
        assert_eq!(
            le[..4].iter().rev().collect::<Vec<_>>(),
            be[..4].iter().collect::<Vec<_>>()
        );
        assert_ne!(le, be);
    }
}

#[test]
fn multi_element_fields_split_and_64_bit_integers_are_refused() {
    let mut c = Cloud::from_points(vec![[1.0, 2.0, 3.0]; 2]);
    c.push_extra_field(ExtraField {
        name: "h".into(),
        scalar: ScalarType::U8,
        count: 3,
        data: vec![1, 2, 3, 4, 5, 6],
    });
    let back = parse(&ply::to_bytes(&c, PlyEncoding::Ascii, Path::new("x.ply")).unwrap()).unwrap();
    let names: Vec<_> = back.extra_fields().iter().map(|e| e.name.clone()).collect();
    assert_eq!(names, ["h_0", "h_1", "h_2"]);
    assert_eq!(back.extra_fields()[2].data, vec![3, 6]);
    c.push_extra_field(ExtraField {
        name: "id".into(),
        scalar: ScalarType::U64,
        count: 1,
        data: vec![0; 16],
    });
    assert!(matches!(
        ply::to_bytes(&c, PlyEncoding::BinaryLittleEndian, Path::new("x.ply")),
        Err(Error::Unwritable { .. })
    ));
}

#[test]
fn common_vertex_property_spellings_are_understood() {
    let text = b"ply\nformat ascii 1.0\ncomment from some scanner\nelement vertex 2\n\
property double x\nproperty double y\nproperty double z\nproperty float r\nproperty float g\n\
property float b\nproperty float scalar_intensity\nproperty list uchar int idx\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n\
0 0 1 1 0.5 0 0.25 2 7 8\n1 1 1 0 0 1 0.75 0\n3 0 1 1\n";
    let c = parse(text).unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c.rgba().unwrap()[0], Rgba::rgb(255, 128, 0));
    assert_eq!(c.intensity(), Some(&[0.25f32, 0.75][..]));
    assert_eq!(c.point(1), Some([1.0, 1.0, 1.0]));
}

#[test]
fn bad_ply_input_gets_typed_errors() {
    let header = |body: &str| format!("ply\nformat binary_little_endian 1.0\n{body}end_header\n");
    let head_err = |b: &[u8]| match parse(b) {
        Err(Error::Header { line, problem, .. }) => (line, problem),
        other => panic!("expected a header error, got {other:?}"),
    };
    let data_err = |b: &[u8]| match parse(b) {
        Err(Error::Data { problem, .. }) => problem,
        other => panic!("expected a data error, got {other:?}"),
    };
    assert!(matches!(parse(b""), Err(Error::Empty { .. })));
    assert!(matches!(
        head_err(b"plx\nformat ascii 1.0\nend_header\n"),
        (1, HeaderProblem::BadValue { .. })
    ));
    assert!(matches!(
        head_err(b"ply\nformat ascii 2.0\nend_header\n"),
        (2, HeaderProblem::BadValue { .. })
    ));
    assert_eq!(
        head_err(b"ply\nformat ascii 1.0\nelement vertex 1\n"),
        (3, HeaderProblem::Missing("end_header"))
    );
    assert_eq!(
        head_err(b"ply\nelement vertex 0\nend_header\n").1,
        HeaderProblem::Missing("format")
    );
    let h = header("element vertex 1\nproperty quad x\n");
    assert!(matches!(
        head_err(h.as_bytes()),
        (4, HeaderProblem::UnknownType { .. })
    ));
    let h = header("property float x\n");
    assert!(matches!(
        head_err(h.as_bytes()),
        (3, HeaderProblem::Other(_))
    ));
    // Four billion vertices in a few bytes: refused at the element line, nothing allocated.
    let h = header("element vertex 4000000000\nproperty float x\n") + "abcd";
    assert!(matches!(
        head_err(h.as_bytes()),
        (3, HeaderProblem::TooLarge { .. })
    ));
    let h = header("element vertex 1000000000000\n");
    assert!(matches!(
        head_err(h.as_bytes()),
        (3, HeaderProblem::Zero(_))
    ));
    let h = header("element vertex 18446744073709551615\nproperty float x\n");
    assert!(matches!(
        head_err(h.as_bytes()),
        (3, HeaderProblem::TooLarge { .. })
    ));

    let h = header("element vertex 2\nproperty float x\nproperty float y\nproperty float z\n");
    let mut b = h.into_bytes();
    b.extend((0..6).flat_map(|i| (i as f32).to_le_bytes()));
    assert_eq!(parse(&b).unwrap().len(), 2);
    assert!(matches!(
        data_err(&b[..b.len() - 1]),
        DataProblem::Truncated { .. }
    ));
    let mut long = b.clone();
    long.push(0);
    assert!(matches!(
        data_err(&long),
        DataProblem::Trailing { extra: 1, .. }
    ));

    // A face list longer than the file.
    let mut b =
        header("element vertex 0\nproperty float x\nelement face 1\nproperty list uchar int v\n")
            .into_bytes();
    b.extend_from_slice(&[200, 1, 0, 0, 0]);
    assert!(matches!(data_err(&b), DataProblem::Truncated { .. }));
    // A negative list length.
    let mut b = header("element face 1\nproperty list char int v\n").into_bytes();
    b.push(0xff);
    assert!(matches!(
        data_err(&b),
        DataProblem::Truncated { .. } | DataProblem::Line { .. }
    ));

    let text = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar y\nend_header\n1 2\n3 300\n";
    assert!(matches!(data_err(text), DataProblem::Line { line: 8, .. }));
    let text = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n2\n3\n";
    assert!(matches!(data_err(text), DataProblem::Trailing { .. }));
}
