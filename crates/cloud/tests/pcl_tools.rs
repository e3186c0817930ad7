//! Files gpsort writes are read by PCL's own tools: `pcl_convert_pcd_ascii_binary` (Debian's
//! pcl-tools) converts each of them to each encoding, and gpsort reads PCL's output back to the
//! same cloud, bit for bit.
//!
//! Runs when the tool is on PATH. Under CI (the `CI` variable set) a missing tool is a failure,
//! not a skip, so the check cannot silently stop running.

mod common;

use std::path::Path;
use std::process::Command;

use common::{assert_same, assert_same_data, every_channel_cloud};
use gpsort_cloud::ScalarType;
use gpsort_cloud::io::{self, PcdEncoding};

const TOOL: &str = "pcl_convert_pcd_ascii_binary";

fn tool_available() -> bool {
    let found = gpsort_peers::on_path(TOOL).is_some();
    if !found {
        gpsort_peers::missing(&format!("{TOOL} on PATH"), "apt-get install pcl-tools");
    }
    found
}

fn pcl_convert(input: &Path, output: &Path, encoding: PcdEncoding) {
    let code = match encoding {
        PcdEncoding::Ascii => "0",
        PcdEncoding::Binary => "1",
        PcdEncoding::BinaryCompressed => "2",
    };
    // Precision 17 so PCL's text keeps every bit of floats and doubles.
    let out = Command::new(TOOL)
        .arg(input)
        .arg(output)
        .arg(code)
        .arg("17")
        .output()
        .expect("run pcl_convert_pcd_ascii_binary");
    let log =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && output.is_file(),
        "{TOOL} failed: {log}"
    );
    assert!(
        !log.contains("ERROR") && !log.contains("Error"),
        "{TOOL} complained: {log}"
    );
}

const ENCODINGS: [PcdEncoding; 3] = [
    PcdEncoding::Ascii,
    PcdEncoding::Binary,
    PcdEncoding::BinaryCompressed,
];

#[test]
fn pcl_reads_what_gpsort_writes() {
    if !tool_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // PCL 1.13 reads 8-byte integer fields as zeros (a PCL limitation), so leave them out.
    let mut every = every_channel_cloud();
    let extras: Vec<_> = every.extra_fields().to_vec();
    every.clear_extra_fields();
    for e in extras.into_iter().filter(|e| e.scalar != ScalarType::U64) {
        every.push_extra_field(e);
    }
    let clouds = [
        ("every_channel", every),
        ("learn0", io::read(&common::data("learn0.pcd")).unwrap()),
    ];
    for (name, cloud) in &clouds {
        for ours in ENCODINGS {
            let src = dir.path().join(format!("{name}_{ours:?}.pcd"));
            io::write_pcd(&src, cloud, ours).unwrap();
            for theirs in ENCODINGS {
                let dst = dir
                    .path()
                    .join(format!("{name}_{ours:?}_pcl_{theirs:?}.pcd"));
                pcl_convert(&src, &dst, theirs);
                let back = io::read(&dst).unwrap_or_else(|e| panic!("{e}"));
                if theirs == PcdEncoding::Ascii || ours == PcdEncoding::Ascii {
                    // Text turns float-packed colour into TYPE U, in PCL as in gpsort.
                    assert_same_data(cloud, &back);
                } else {
                    assert_same(cloud, &back);
                }
            }
        }
    }
}
