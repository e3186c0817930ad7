//! The map is checked: ARCHITECTURE.md's table says, for each crate, which gpsort crates it must
//! not know about, and the crates are listed top to bottom in the order data flows. `cargo
//! metadata` says what each crate really depends on; a dependency the map forbids, or one on a
//! crate further down the list, fails here.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

/// One row of the architecture table: the crate's package name and the gpsort crates named in
/// its "must not know about" column, in the table's order.
struct Row {
    package: String,
    forbidden: Vec<String>,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Rows of the table whose first cell is `` `crates/x` (package) ``.
fn rows(map: &str) -> Vec<Row> {
    map.lines()
        .filter(|l| l.starts_with("| `crates/"))
        .map(|line| {
            let cells: Vec<&str> = line.split(" | ").collect();
            let first = cells[0];
            let package = match (first.find('('), first.find(')')) {
                (Some(a), Some(b)) => first[a + 1..b].to_string(),
                // The binary's row names its folder only.
                _ => first
                    .trim_start_matches("| `crates/")
                    .trim_end_matches('`')
                    .to_string(),
            };
            let last = cells.last().copied().unwrap_or_default();
            let forbidden = last
                .split('`')
                .skip(1)
                .step_by(2)
                .filter(|name| name.starts_with("gpsort-"))
                .map(str::to_string)
                .collect();
            Row { package, forbidden }
        })
        .collect()
}

/// Every workspace package's normal (not dev, not build) gpsort dependencies.
fn dependencies() -> BTreeMap<String, Vec<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root())
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata is JSON");
    meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .filter(|d| d["kind"].is_null())
                .filter_map(|d| d["name"].as_str())
                .filter(|n| n.starts_with("gpsort"))
                .map(str::to_string)
                .collect();
            (p["name"].as_str().expect("name").to_string(), deps)
        })
        .collect()
}

#[test]
fn every_crate_depends_only_on_what_its_row_allows() {
    let map = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let rows = rows(&map);
    let deps = dependencies();
    // Every workspace crate has a row, and every row a crate.
    let listed: Vec<&str> = rows.iter().map(|r| r.package.as_str()).collect();
    for name in deps.keys() {
        assert!(
            listed.contains(&name.as_str()),
            "{name} has no row in ARCHITECTURE.md"
        );
    }
    for r in &rows {
        assert!(
            deps.contains_key(&r.package),
            "ARCHITECTURE.md lists {}, which is not a workspace crate",
            r.package
        );
    }
    let mut broken = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        for dep in &deps[&row.package] {
            if row.forbidden.contains(dep) {
                broken.push(format!(
                    "{} depends on {dep}, which its row forbids",
                    row.package
                ));
            }
            match listed.iter().position(|l| l == dep) {
                Some(j) if j >= i => broken.push(format!(
                    "{} depends on {dep}, which stands below it in the map",
                    row.package
                )),
                _ => {}
            }
        }
    }
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

#[test]
fn the_checker_reads_the_forbidden_column() {
    // A row of the table's shape, to show the parser finds what the check relies on.
    let row = "| `crates/segment` (gpsort-segment) | RANSAC, `plane` | descriptors (`gpsort-features`, `gpsort-sort`) |";
    let parsed = rows(row);
    assert_eq!(parsed.len(), 1);
    assert_eq!(parsed[0].package, "gpsort-segment");
    assert_eq!(parsed[0].forbidden, ["gpsort-features", "gpsort-sort"]);
}
