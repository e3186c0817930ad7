//! Where the project's own data is: the meshes the study builds objects from and the real
//! captures of the demo's "Real data" section.
//!
//! Commands look in `./data/<what>` first (a checkout, or a user's copy beside their work), then
//! in the `data/` of the source tree the binary was built from. The second is why the demo
//! gives the same report whatever directory it is started in: before it, `gpsort demo` run
//! outside the repository's root silently trained on procedural objects only and left the real
//! data out. When neither is there, the caller says so and what to pass.

use std::path::{Path, PathBuf};

/// The data directory of the source tree this binary was built from.
fn source_tree() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// `./data/<what>` when it is a directory, else the source tree's `data/<what>` when that is,
/// else `None`.
pub fn find(what: &str) -> Option<PathBuf> {
    let here = Path::new("data").join(what);
    if here.is_dir() {
        return Some(here);
    }
    let built = source_tree().join(what);
    // Canonical, so that what is printed and recorded in a model is a plain absolute path.
    built
        .is_dir()
        .then(|| built.canonicalize().unwrap_or(built))
}

/// The mesh directory a study uses: the one given, else [`find`]`("meshes")`.
pub fn meshes(given: Option<&Path>) -> Option<PathBuf> {
    given.map(Path::to_path_buf).or_else(|| find("meshes"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_source_trees_data_is_found_from_any_directory() {
        // Tests run with the crate's directory as the working directory, where `./data` is
        // not: the lookup must fall through to the source tree and find the real meshes and
        // captures the repository holds.
        assert!(!Path::new("data").join("meshes").is_dir());
        let found = find("meshes").expect("the source tree's meshes");
        assert!(found.is_absolute(), "{}", found.display());
        assert!(found.join("mug").is_dir(), "{}", found.display());
        assert_eq!(meshes(None), Some(found));
        let real = find("real").expect("the source tree's real data");
        assert!(real.join("objects").is_dir(), "{}", real.display());
        assert_eq!(find("no such directory"), None);
        let given = Path::new("/somewhere/else");
        assert_eq!(meshes(Some(given)), Some(given.to_path_buf()));
    }
}
