//! Where the test inputs are. Every input a test needs is in the repository:
//! `tests/data/` (real meshes with their licences, see its README), `data/`
//! (the shipped rigs and the demo's hand) and `fuzz/` (seeds and saved
//! inputs). The larger third-party set in `../shared/data/meshes/` (or
//! `$MORPHWATT_TEST_DATA`) is used as an extra when it is there, never needed.

use std::path::{Path, PathBuf};

/// The repository's root (the crate's manifest directory).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `rel`, a path relative to the repository's root.
pub fn repo(rel: &str) -> PathBuf {
    root().join(rel)
}

/// A shipped rig, `data/rigs/<name>`.
pub fn rig(name: &str) -> PathBuf {
    root().join("data/rigs").join(name)
}

/// The optional larger mesh set: `$MORPHWATT_TEST_DATA` if set, else
/// `../shared/data/meshes` beside the repository.
pub fn shared_dir() -> PathBuf {
    std::env::var_os("MORPHWATT_TEST_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../shared/data/meshes"))
}

/// The test mesh `name`: `tests/data/<name>`, else the same file in
/// [`shared_dir`]. Panics naming both places when it is in neither (every
/// mesh a test asks for this way is committed in `tests/data`).
#[track_caller]
pub fn mesh(name: &str) -> PathBuf {
    let local = root().join("tests/data").join(name);
    if local.is_file() {
        return local;
    }
    let shared = shared_dir().join(name);
    if shared.is_file() {
        return shared;
    }
    panic!(
        "missing test mesh {name}: neither {} nor {}",
        local.display(),
        shared.display()
    )
}

/// A mesh used only when it is present (in `tests/data` or in
/// [`shared_dir`]): `None`, with a note on stderr, when it is in neither.
pub fn extra(name: &str) -> Option<PathBuf> {
    let found = [root().join("tests/data"), shared_dir()]
        .into_iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file());
    if found.is_none() {
        eprintln!(
            "note: {name} is neither in tests/data nor in {}; skipped",
            shared_dir().display()
        );
    }
    found
}
