//! Bad PCD input gets a typed error naming the file (and the header line), never a panic, a
//! hang or an allocation sized from an unchecked header.

mod common;

use std::path::Path;

use gpsort_cloud::io::{self, DataProblem, Error, HeaderProblem, PcdEncoding, pcd};
use proptest::prelude::*;

const NAME: &str = "bad.pcd";

fn parse(bytes: &[u8]) -> Result<gpsort_cloud::Cloud, Error> {
    pcd::parse(bytes, Path::new(NAME)).map(|(c, _)| c)
}

/// The header problem and its line, after checking the message names the file and the line.
fn header_error(bytes: &[u8]) -> (usize, HeaderProblem) {
    match parse(bytes) {
        Err(e @ Error::Header { .. }) => {
            let text = e.to_string();
            let Error::Header { line, problem, .. } = e else {
                unreachable!()
            };
            assert!(text.starts_with(&format!("{NAME}:{line}: ")), "{text}");
            (line, problem)
        }
        other => panic!("expected a header error, got {other:?}"),
    }
}

fn data_error(bytes: &[u8]) -> DataProblem {
    match parse(bytes) {
        Err(e @ Error::Data { .. }) => {
            assert!(e.to_string().starts_with(NAME), "{e}");
            let Error::Data { problem, .. } = e else {
                unreachable!()
            };
            problem
        }
        other => panic!("expected a data error, got {other:?}"),
    }
}

fn header(fields: &str, types: &str, points: &str, data: &str) -> String {
    let n = fields.split(' ').count();
    let sizes = vec!["4"; n].join(" ");
    let counts = vec!["1"; n].join(" ");
    format!(
        "# test\nVERSION 0.7\nFIELDS {fields}\nSIZE {sizes}\nTYPE {types}\nCOUNT {counts}\n\
WIDTH {points}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {points}\nDATA {data}\n"
    )
}

fn binary_xyz(points: usize) -> Vec<u8> {
    let mut b = header("x y z", "F F F", &points.to_string(), "binary").into_bytes();
    for i in 0..points * 3 {
        b.extend_from_slice(&(i as f32).to_le_bytes());
    }
    b
}

#[test]
fn empty_and_missing_files() {
    assert!(matches!(parse(b""), Err(Error::Empty { .. })));
    let missing = Path::new("/nonexistent/dir/cloud.pcd");
    let e = io::read(missing).unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/dir/cloud.pcd"));
}

#[test]
fn binary_header_is_not_text() {
    let mut b = b"VERSION 0.7\n".to_vec();
    b.extend_from_slice(&[0x00, 0xff, 0x13, 0x37, b'\n']);
    assert_eq!(header_error(&b), (2, HeaderProblem::NotText));
    // A PNG handed to the PCD reader.
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR";
    assert_eq!(header_error(png).1, HeaderProblem::NotText);
}

#[test]
fn points_must_be_width_times_height() {
    let text = header("x y z", "F F F", "10", "ascii").replace("POINTS 10", "POINTS 11");
    let (line, problem) = header_error(text.as_bytes());
    assert_eq!(line, 10);
    assert_eq!(
        problem,
        HeaderProblem::PointsMismatch {
            points: 11,
            width: 10,
            height: 1
        }
    );
}

#[test]
fn unknown_type_zero_count_and_list_lengths_name_their_line() {
    let text = header("x y z", "F F Q", "1", "ascii");
    let (line, problem) = header_error(text.as_bytes());
    assert_eq!(line, 5);
    assert!(matches!(problem, HeaderProblem::UnknownType { ref kind, .. } if kind == "Q"));
    // F of size 2 does not exist in PCD either.
    let text = header("x y z", "F F F", "1", "ascii").replace("SIZE 4 4 4", "SIZE 4 4 2");
    assert!(matches!(
        header_error(text.as_bytes()),
        (5, HeaderProblem::UnknownType { .. })
    ));
    let text = header("x y z", "F F F", "1", "ascii").replace("COUNT 1 1 1", "COUNT 1 0 1");
    assert!(matches!(
        header_error(text.as_bytes()),
        (6, HeaderProblem::Zero(_))
    ));
    let text = header("x y z", "F F F", "1", "ascii").replace("SIZE 4 4 4", "SIZE 4 4");
    assert_eq!(
        header_error(text.as_bytes()),
        (
            4,
            HeaderProblem::Length {
                keyword: "SIZE",
                found: 2,
                expected: 3
            }
        )
    );
    let text = header("x y z", "F F F", "1", "ascii").replace("WIDTH 1", "WIDTH -1");
    assert!(matches!(
        header_error(text.as_bytes()),
        (7, HeaderProblem::BadValue { .. })
    ));
    let text = header("x y z", "F F F", "1", "ascii").replace("VERSION 0.7", "VERSION 0.7\nFOO 3");
    assert_eq!(
        header_error(text.as_bytes()),
        (3, HeaderProblem::UnknownKeyword("FOO".into()))
    );
    let text = header("x y z", "F F F", "1", "ascii").replace("DATA ascii", "DATA zip");
    assert_eq!(
        header_error(text.as_bytes()),
        (11, HeaderProblem::UnknownEncoding("zip".into()))
    );
    let text = header("x y z", "F F F", "1", "ascii").replace("DATA ascii\n", "");
    assert_eq!(
        header_error(text.as_bytes()).1,
        HeaderProblem::Missing("DATA")
    );
    let text = header("x y z", "F F F", "1", "ascii").replace("FIELDS x y z\n", "");
    assert_eq!(
        header_error(text.as_bytes()).1,
        HeaderProblem::Missing("FIELDS")
    );
}

#[test]
fn enormous_counts_are_refused_before_allocating() {
    // 10^18 points, 4 × 10^9 elements per point, and the largest u64: each returns at once
    // instead of allocating.
    for enc in ["ascii", "binary", "binary_compressed"] {
        let text = header("x y z", "F F F", "1000000000000000000", enc);
        let (line, problem) = header_error(text.as_bytes());
        assert_eq!(line, 10, "{enc}");
        let too_large = matches!(problem, HeaderProblem::TooLarge { .. });
        // binary_compressed also says its 32-bit size fields cannot hold it.
        let over_limit = enc == "binary_compressed" && matches!(problem, HeaderProblem::Other(_));
        assert!(too_large || over_limit, "{enc}: {problem:?}");
    }
    // A million points claimed by a few bytes: binary is refused by exact size, compressed by
    // LZF's largest expansion, text by running out of lines.
    let text = header("x y z", "F F F", "1000000", "binary") + "0123456789";
    assert!(matches!(
        data_error(text.as_bytes()),
        DataProblem::Truncated {
            expected: 12_000_000,
            ..
        }
    ));
    let text = header("x y z", "F F F", "1000000", "binary_compressed") + "0123456789";
    assert!(matches!(
        header_error(text.as_bytes()),
        (10, HeaderProblem::TooLarge { .. })
    ));
    let text = header("x y z", "F F F", "1000000", "ascii") + "1 2 3\n";
    assert!(matches!(
        data_error(text.as_bytes()),
        DataProblem::PointCount { found: 1, .. }
    ));
    let text = header("x y z", "F F F", "18446744073709551615", "binary")
        .replace("HEIGHT 1", "HEIGHT 18446744073709551615");
    assert!(matches!(
        header_error(text.as_bytes()).1,
        HeaderProblem::PointsMismatch { .. }
    ));
    let text =
        header("x y z", "F F F", "1", "binary").replace("COUNT 1 1 1", "COUNT 1 1 4000000000");
    assert!(matches!(
        header_error(text.as_bytes()),
        (6, HeaderProblem::Other(_))
    ));
    let text = header("x y z", "F F F", "0", "binary")
        .replace("COUNT 1 1 1", "COUNT 1 1 18446744073709551615");
    assert!(matches!(
        header_error(text.as_bytes()).1,
        HeaderProblem::Other(_)
    ));
}

#[test]
fn binary_data_shorter_or_longer_than_the_header_says() {
    let good = binary_xyz(5);
    assert_eq!(parse(&good).unwrap().len(), 5);
    assert_eq!(
        data_error(&good[..good.len() - 3]),
        DataProblem::Truncated {
            expected: 60,
            available: 57
        }
    );
    let mut long = good.clone();
    long.extend_from_slice(b"garbage");
    assert_eq!(
        data_error(&long),
        DataProblem::Trailing {
            expected: 60,
            extra: 7
        }
    );
}

#[test]
fn text_data_shorter_longer_or_wrong() {
    let h = header("x y z", "F F F", "2", "ascii");
    let ok = format!("{h}1 2 3\n4 5 6\n\n");
    assert_eq!(parse(ok.as_bytes()).unwrap().len(), 2);
    assert_eq!(
        data_error(format!("{h}1 2 3\n").as_bytes()),
        DataProblem::PointCount {
            found: 1,
            expected: 2
        }
    );
    let problem = data_error(format!("{h}1 2 3\n4 5 6\n7 8 9\n").as_bytes());
    assert!(
        matches!(problem, DataProblem::Line { line: 14, .. }),
        "{problem:?}"
    );
    let problem = data_error(format!("{h}1 2 3\n4 five 6\n").as_bytes());
    assert!(
        matches!(problem, DataProblem::Line { line: 13, .. }),
        "{problem:?}"
    );
    let problem = data_error(format!("{h}1 2 3\n4 5\n").as_bytes());
    assert!(
        matches!(problem, DataProblem::Line { line: 13, .. }),
        "{problem:?}"
    );
    let problem = data_error(format!("{h}1 2 3\n4 5 6 7\n").as_bytes());
    assert!(
        matches!(problem, DataProblem::Line { line: 13, .. }),
        "{problem:?}"
    );
    // An integer field refuses a value out of its range.
    let h = header("x y z label", "F F F U", "1", "ascii").replace("SIZE 4 4 4 4", "SIZE 4 4 4 1");
    let problem = data_error(format!("{h}1 2 3 256\n").as_bytes());
    assert!(
        matches!(problem, DataProblem::Line { line: 12, .. }),
        "{problem:?}"
    );
}

fn compressed_milk() -> Vec<u8> {
    std::fs::read(common::data("milk.pcd")).unwrap()
}

fn data_start(bytes: &[u8]) -> usize {
    pcd::parse(bytes, Path::new(NAME)).unwrap().1.data_offset
}

#[test]
fn compressed_data_that_lies_about_its_sizes() {
    let good = compressed_milk();
    let at = data_start(&good);
    let claimed = u32::from_le_bytes(good[at..at + 4].try_into().unwrap());

    // Compressed size larger than the file.
    let mut b = good.clone();
    b[at..at + 4].copy_from_slice(&(claimed + 100_000).to_le_bytes());
    assert!(matches!(
        data_error(&b),
        DataProblem::CompressedTooLarge { .. }
    ));
    // The file cut inside the compressed bytes.
    assert!(matches!(
        data_error(&good[..at + 8 + claimed as usize / 2]),
        DataProblem::CompressedTooLarge { .. }
    ));
    // Cut inside the 8-byte size prefix.
    assert!(matches!(
        data_error(&good[..at + 5]),
        DataProblem::Truncated { .. }
    ));
    // Uncompressed size not what POINTS × point size gives.
    let mut b = good.clone();
    b[at + 4..at + 8].copy_from_slice(&7u32.to_le_bytes());
    assert!(matches!(
        data_error(&b),
        DataProblem::UncompressedSize { found: 7, .. }
    ));
    // Non-zero bytes after the data are not PCL's page padding.
    let mut b = good.clone();
    b.extend_from_slice(b"tail");
    assert!(matches!(data_error(&b), DataProblem::Trailing { .. }));
    // A back reference before the start of the output is corrupt LZF.
    let mut b = header("x y z", "F F F", "1", "binary_compressed").into_bytes();
    // One literal byte, then a copy from 6 bytes back.
    let lzf = [0x00, 0x41, 0x20, 0x05];
    b.extend_from_slice(&(lzf.len() as u32).to_le_bytes());
    b.extend_from_slice(&12u32.to_le_bytes());
    b.extend_from_slice(&lzf);
    assert!(matches!(data_error(&b), DataProblem::Lzf(_)));
    // A valid stream that decodes to fewer bytes than it claims.
    let mut b = header("x y z", "F F F", "1", "binary_compressed").into_bytes();
    let lzf = [0x02, 1, 2, 3];
    b.extend_from_slice(&(lzf.len() as u32).to_le_bytes());
    b.extend_from_slice(&12u32.to_le_bytes());
    b.extend_from_slice(&lzf);
    assert!(matches!(data_error(&b), DataProblem::Lzf(_)));
}

#[test]
fn unknown_extension_and_content_are_refused_by_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("notes.txt");
    std::fs::write(&p, "hello\n").unwrap();
    assert!(matches!(io::read(&p), Err(Error::UnknownFormat { .. })));
    let p = dir.path().join("cloud.xyz");
    assert!(matches!(
        io::write(&p, &gpsort_cloud::Cloud::from_points(vec![])),
        Err(Error::Unwritable { .. })
    ));
}

/// Parse must return, whatever the bytes: the property checked below.
fn survives(bytes: &[u8]) {
    let _ = parse(bytes);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn mutated_real_compressed_files_never_panic(
        flips in prop::collection::vec((0usize..400, any::<u8>()), 1..6),
        cut in 0usize..200_000,
    ) {
        let mut b = compressed_milk();
        // Flip bytes in the header and the size prefix, where the checks are.
        for (at, v) in flips {
            let at = at.min(b.len() - 1);
            b[at] = v;
        }
        survives(&b);
        b.truncate(cut.min(b.len()));
        survives(&b);
    }

    #[test]
    fn mutated_lzf_streams_never_panic(flips in prop::collection::vec((0usize..150_000, any::<u8>()), 1..20)) {
        let mut b = compressed_milk();
        let start = data_start(&b) + 8;
        for (at, v) in flips {
            let at = (start + at).min(b.len() - 1);
            b[at] = v;
        }
        survives(&b);
    }

    #[test]
    fn header_numbers_replaced_at_random_never_panic(
        which in 0usize..20,
        value in prop_oneof![any::<u64>().prop_map(|v| v.to_string()), "-?[0-9]{0,25}", "[a-z.]{0,4}"],
        enc in prop::sample::select(vec![PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed]),
    ) {
        let cloud = io::read(&common::data("min_cut_segmentation_tutorial.pcd")).unwrap();
        let sub = cloud.select((0..50).collect()).cloud;
        let bytes = pcd::to_bytes(&sub, enc);
        let at = data_start(&bytes);
        let head = String::from_utf8(bytes[..at].to_vec()).unwrap();
        // Replace the `which`-th number of the header with `value`.
        let mut k = 0;
        let new_head: Vec<String> = head
            .split(' ')
            .map(|t| {
                let numeric = t.trim_end().parse::<f64>().is_ok();
                let out = if numeric && k == which { format!("{value}{}", &t[t.trim_end().len()..]) } else { t.to_owned() };
                k += usize::from(numeric);
                out
            })
            .collect();
        let mut b = new_head.join(" ").into_bytes();
        b.extend_from_slice(&bytes[at..]);
        survives(&b);
    }
}

#[test]
fn a_header_with_very_many_fields_is_handled_in_linear_time() {
    // 200,000 fields named `x`: one becomes the coordinate, the rest extras, without a
    // quadratic pass over the list (which would take minutes).
    let n = 200_000;
    let names = vec!["x"; n].join(" ");
    let text = format!("FIELDS {names}\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA binary\n");
    let t = std::time::Instant::now();
    let c = parse(text.as_bytes()).unwrap();
    assert!(c.is_empty());
    assert_eq!(c.extra_fields().len(), n - 1);
    assert!(t.elapsed().as_secs() < 10);
}
