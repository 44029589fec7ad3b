//! The repository's own copies of the survey files the tests read
//! (`testdata/` at the top of the workspace; `testdata/SOURCES.md` says
//! where each came from and under which licence). Shared by the app's
//! tests and, through `#[path]`, the simulator's.

use std::path::{Path, PathBuf};

/// `testdata/REL` at the top of the workspace. A file that is not there
/// fails the test, naming it: no test passes without the data it checks.
pub fn testdata(rel: &str) -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = here
        .ancestors()
        .find(|d| d.join("Cargo.lock").is_file())
        .unwrap_or(here);
    let p = root.join("testdata").join(rel);
    assert!(
        p.exists(),
        "{} is missing: it is part of the repository (testdata/SOURCES.md says what it \
         is and where it came from); restore it with `git checkout -- testdata/{rel}`",
        p.display()
    );
    p
}
