//! Helpers shared by the integration tests.

// Each test crate uses a part of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use vibrogrind::scene::{Mode, Scene};
use vibrogrind::sim::{self, Sample};

/// A path inside the repository.
pub fn root(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// A shipped scene, by file name.
pub fn scene(name: &str) -> Scene {
    Scene::load(&root("scenes").join(name)).expect("shipped scenes load")
}

/// Every sample of a run of `sc` in `mode`.
pub fn samples(sc: &Scene, mode: Mode) -> Vec<Sample> {
    let mut out = Vec::new();
    sim::run(sc, mode, 1, |s| out.push(*s)).expect("the run succeeds");
    out
}
