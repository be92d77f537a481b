//! Helpers shared by the integration tests.

// Each test crate uses a part of them.
#![allow(dead_code)]

use std::path::Path;

use vibrogrind::scene::{Mode, Scene};
use vibrogrind::sim::{self, Sample};

/// The repository's root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped scene, by file name.
pub fn scene(name: &str) -> Scene {
    Scene::load(&root().join("scenes").join(name)).expect("shipped scenes load")
}

/// Every sample of a run of `sc` in `mode`.
pub fn samples(sc: &Scene, mode: Mode) -> Vec<Sample> {
    let mut out = Vec::new();
    sim::run(sc, mode, 1, |s| out.push(*s)).expect("the run succeeds");
    out
}
