//! What several CLI test files share: a small real model, trained the way `gpsort demo` trains
//! one (the same recipe as `ros_bags_cli.rs`); Debian's headless Chromium; a plain HTTP
//! exchange with gpsort's operator page; a child process that dies with the test; Debian's
//! ROS 1 master for the tests that talk to rospy.

// Each test file compiles this module on its own and uses only part of it.
#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use gpsort_classify::{ClassMap, GpOptions, SvmOptions};
use gpsort_compose::bundle::Bundle;
use gpsort_compose::novelty;
use gpsort_compose::training::{self, DescriptorSpec};
use gpsort_features::{Encoder, KMeansParams};
use gpsort_world::capture::CaptureSpec;
use gpsort_world::{Category, distractors, procedural};

/// A real model, trained here the way `gpsort demo` trains one but small: one procedural
/// instance per category, 8 turntable views each, a 32-word codebook (a few seconds); its
/// codes carry the view's shape above the table, as the demo's do, and "unknown" is
/// calibrated against four simulated distractors.
pub fn model() -> &'static Path {
    static MODEL: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &MODEL.get_or_init(train).1
}

fn train() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let seed = 7;
    let models: Vec<_> = Category::ALL
        .iter()
        .map(|&c| Arc::new(procedural::generate(c, seed).unwrap()))
        .collect();
    let capture = CaptureSpec {
        yaw_step_deg: 45.0,
        ..CaptureSpec::default()
    };
    let spec = DescriptorSpec {
        shape: true,
        ..DescriptorSpec::default()
    };
    let (views, _) = training::describe_views(&models, &capture, &spec, seed, || {}).unwrap();
    let names = ClassMap {
        names: Category::ALL.iter().map(|c| c.name().to_string()).collect(),
    };
    let kmeans = KMeansParams {
        k: 32,
        seed,
        ..KMeansParams::default()
    };
    let codebook = training::learn_codebook(&views, 60, &kmeans).unwrap();
    let bow = training::encode_views(&views, &codebook, Encoder::HardMax).unwrap();
    let x = training::with_shape(&bow, &views);
    let y = training::labels(&views, &names).unwrap();
    let gp = training::fit_gp(&x, &y, &names, &GpOptions::default()).unwrap();
    let svm_opts = SvmOptions {
        hyper: Some((10.0, 0.5)),
        ..SvmOptions::default()
    };
    let svm = training::fit_svm(&x, &y, &names, &svm_opts).unwrap();
    let novelty = Some({
        let others: Vec<_> = distractors::generate_all(4, seed)
            .unwrap()
            .into_iter()
            .map(Arc::new)
            .collect();
        let (dviews, _) = training::describe_views(&others, &capture, &spec, seed, || {}).unwrap();
        let dbow = training::encode_views(&dviews, &codebook, Encoder::HardMax).unwrap();
        let xd = training::with_shape(&dbow, &dviews);
        let rows = |x: &gpsort_classify::Mat<f64>| -> Vec<Vec<f32>> {
            (0..x.nrows())
                .map(|i| (0..x.ncols()).map(|j| x[(i, j)] as f32).collect())
                .collect()
        };
        // One fold per instance: every view is scored against the other instances.
        let fold: Vec<usize> = y.clone();
        let dfold: Vec<usize> = (0..dviews.len()).map(|i| i * 5 / dviews.len()).collect();
        Arc::new(
            novelty::calibrate(
                &rows(&x),
                &fold,
                &rows(&xd),
                &dfold,
                &novelty::Search {
                    ks: &[3],
                    shape: None,
                    max_false_unknown: 0.2,
                    queries: None,
                },
            )
            .unwrap(),
        )
    });
    let bundle = Bundle {
        descriptors: spec,
        codebook,
        encoder: Encoder::HardMax,
        gp,
        svm,
        seed,
        calibration: None,
        novelty,
        split: None,
    };
    let path = dir.path().join("model");
    bundle.save(&path).unwrap();
    (dir, path)
}

/// Debian's Chromium (or another Chromium) on PATH, if there is one.
pub fn chromium() -> Option<&'static str> {
    gpsort_peers::first_that_runs(
        &["chromium", "chromium-browser", "google-chrome"],
        &["--version"],
    )
}

/// The DOM of `url` after `budget_ms` of virtual time in headless `browser`, with a fresh
/// profile in `profile` and the flags a machine without network needs.
pub fn dump_dom(browser: &str, url: &str, profile: &Path, budget_ms: u32) -> String {
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--dump-dom",
        ])
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(url)
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// One HTTP exchange (`Connection: close`): the status code and the body's bytes.
pub fn http_bytes(addr: &str, method: &str, path: &str, body: &str) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).unwrap();
    let split = reply.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&reply[..split]);
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (code, reply[split + 4..].to_vec())
}

/// [`http_bytes`] with a text body.
pub fn http(addr: &str, method: &str, path: &str, body: &str) -> (u16, String) {
    let (code, bytes) = http_bytes(addr, method, path, body);
    (code, String::from_utf8(bytes).unwrap())
}

/// A child process killed and reaped when dropped, so that a failing test leaves nothing
/// running.
pub struct Killed(pub Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Whether Debian's ROS 1 (rosmaster, rospy and the message packages the peers import) is
/// installed. Under `CI` its absence is a failure, not a skip.
pub fn ros1() -> bool {
    let here = gpsort_peers::python_imports(
        "/usr/bin/python3",
        "rospy, sensor_msgs.msg, visualization_msgs.msg",
    ) && gpsort_peers::on_path("rosmaster").is_some();
    if !here {
        gpsort_peers::missing(
            "Debian's ROS 1 (rosmaster, rospy)",
            "apt-get install python3-rosmaster python3-rospy python3-sensor-msgs \
             python3-visualization-msgs",
        );
    }
    here
}

/// A TCP port nobody listens on right now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A ROS 1 master of this test alone, on a free port, stopped when dropped.
pub struct RosMaster {
    /// `ROS_MASTER_URI` for the nodes of the test.
    pub uri: String,
    _process: Killed,
}

/// Start `rosmaster --core` (logs under `home`) and wait until it accepts connections.
pub fn rosmaster(home: &Path) -> RosMaster {
    let port = free_port();
    let process = Killed(
        Command::new("rosmaster")
            .args(["--core", "-p", &port.to_string()])
            .env("ROS_HOME", home)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start rosmaster"),
    );
    let start = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "rosmaster did not come up"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    RosMaster {
        uri: format!("http://127.0.0.1:{port}/"),
        _process: process,
    }
}
