//! The tests' peers — the other implementations and tools gpsort is checked against (PCL's
//! command-line tools, scikit-learn, ROS 1, Cyclone DDS, rosbags, mcap, Chromium) — and the one
//! rule for a test whose peer is missing: on a developer's machine it says what to install and
//! does not run what needs the peer; under CI (the environment variable `CI` set, as `.ci/run`
//! sets it after installing every peer) it fails, so that no check passes by not running.
//!
//! A dev-dependency of the crates whose tests use a peer, never a normal dependency. It must
//! not know about gpsort: only processes, paths and the environment.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The interpreters tried, in order: the `python3` on `PATH` (where pip installs), then
/// Debian's, which alone has the apt-installed ROS 1 modules.
const PYTHONS: [&str; 2] = ["python3", "/usr/bin/python3"];

/// Whether the tests run under CI (`CI` is set, to anything).
pub fn under_ci() -> bool {
    std::env::var_os("CI").is_some()
}

/// The peer `what` is missing, `install` says how to get it. Under CI this panics (at the
/// caller); elsewhere it prints that the part of the test needing the peer does not run, and
/// the caller returns or carries on without it.
#[track_caller]
pub fn missing(what: &str, install: &str) {
    if under_ci() {
        panic!("CI is set but {what} is missing: {install}");
    }
    eprintln!("not run: {what} is missing ({install})");
}

/// The first interpreter of [`PYTHONS`] that imports `modules`, a Python import list such as
/// `"sklearn, numpy"`.
pub fn python_with(modules: &str) -> Option<&'static str> {
    PYTHONS.into_iter().find(|py| python_imports(py, modules))
}

/// Whether the interpreter `python` imports `modules` (for a peer only one interpreter has:
/// Debian's `/usr/bin/python3` with the apt-installed ROS 1 modules).
pub fn python_imports(python: &str, modules: &str) -> bool {
    succeeds(Command::new(python).args(["-c", &format!("import {modules}")]))
}

/// What the Python program `script` prints when `python` runs it on `file` (its one argument,
/// `sys.argv[1]`). A script that cannot start or exits with failure panics at the caller with
/// its standard error: a peer that is here but fails is a test failure, never a skip.
#[track_caller]
pub fn run_script(python: &str, script: &str, file: &Path) -> Vec<u8> {
    let out = Command::new(python)
        .arg("-c")
        .arg(script)
        .arg(file)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("{python} could not start: {e}"));
    assert!(
        out.status.success(),
        "{python} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// `tool` as found on `PATH` (a file of that name in one of its directories).
pub fn on_path(tool: &str) -> Option<PathBuf> {
    let paths = std::env::var_os("PATH")?;
    std::env::split_paths(&paths)
        .map(|d| d.join(tool))
        .find(|p| p.is_file())
}

/// The first of `names` that runs with `args` and exits with success (a browser that answers
/// `--version`, say).
pub fn first_that_runs(names: &[&'static str], args: &[&str]) -> Option<&'static str> {
    names
        .iter()
        .copied()
        .find(|n| succeeds(Command::new(n).args(args)))
}

/// Whether `cmd` starts and exits with success (its output discarded).
fn succeeds(cmd: &mut Command) -> bool {
    cmd.stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_that_fails_or_does_not_exist_is_not_found_and_sh_is() {
        assert_eq!(
            first_that_runs(&["gpsort-no-such-tool", "sh"], &["-c", "exit 0"]),
            Some("sh")
        );
        assert_eq!(first_that_runs(&["sh"], &["-c", "exit 3"]), None);
        assert!(on_path("sh").is_some_and(|p| p.is_file()));
        assert!(on_path("gpsort-no-such-tool").is_none());
    }

    #[test]
    fn python_finds_a_module_every_python_has_not_one_none_has_and_runs_a_script() {
        // Under CI python3 is a peer itself (.ci/run installs scikit-learn with it).
        let Some(py) = python_with("sys") else {
            missing("python3", "apt-get install python3");
            return;
        };
        assert!(python_with("sys, json").is_some());
        assert!(python_with("gpsort_no_such_module").is_none());
        assert!(!python_imports("gpsort-no-such-python", "sys"));
        let dir = std::env::temp_dir();
        assert_eq!(
            run_script(py, "import sys; print(sys.argv[1])", &dir),
            format!("{}\n", dir.display()).into_bytes()
        );
        // A script that fails is a failure, not an empty answer.
        let failed =
            std::panic::catch_unwind(|| run_script(py, "import sys; sys.exit(3)", Path::new(".")));
        assert!(failed.is_err());
    }
}
