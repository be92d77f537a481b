//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};

use vibrogrind::scene::Scene;

/// A path inside the repository.
pub fn root(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// A shipped scene, by file name.
pub fn scene(name: &str) -> Scene {
    Scene::load(&root("scenes").join(name)).expect("shipped scenes load")
}
