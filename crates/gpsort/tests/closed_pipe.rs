//! A command whose reader has gone (`gpsort info F | head -1`) ends quietly: no panic, no
//! message, the way command-line tools end in a pipeline.

use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// SIGPIPE's number on Linux.
const SIGPIPE: i32 = 13;

#[test]
fn info_into_a_closed_pipe_ends_without_a_panic() {
    let scene = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/io/learn0.pcd");
    // The reading end is closed before the command starts, so its first write meets a closed
    // pipe whatever the timing.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_gpsort"))
        .arg("info")
        .arg(&scene)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
        "stderr: {stderr}"
    );
    // Ended by SIGPIPE, as `cat` is, or by a clean exit; never Rust's panic status 101.
    assert!(
        out.status.signal() == Some(SIGPIPE) || out.status.success(),
        "status {:?}, stderr: {stderr}",
        out.status
    );
}
