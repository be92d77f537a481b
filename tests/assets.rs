//! The machine's parts in `assets/`: they are what the generator writes (so that the
//! committed files and the code that draws them cannot drift apart), each parses as
//! glTF 2.0 with named nodes and materials, and the parts the model has dimensions
//! for are drawn at the paper's (Table 1).
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::root;

use vibrogrind::parts;

#[test]
fn the_committed_parts_are_what_the_generator_writes() {
    let generated = parts::generate().unwrap();
    assert_eq!(generated.len(), 16);
    for (name, bytes) in &generated {
        let committed = std::fs::read(root().join("assets").join(name)).unwrap();
        assert!(
            committed == *bytes,
            "assets/{name} differs from the generator's: run \
             `cargo run --release --example machine_parts`"
        );
    }
    // No part is left in assets/ that the generator no longer writes.
    for entry in std::fs::read_dir(root().join("assets")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".glb") {
            assert!(generated.iter().any(|(n, _)| *n == name), "stale {name}");
        }
    }
    // The generator is deterministic.
    assert_eq!(parts::generate().unwrap(), generated);
}

/// The bounds (glTF frame: y up, z = −y of the machine) of the node named `node`.
fn bounds(doc: &gltf::Gltf, node: &str) -> ([f64; 3], [f64; 3]) {
    let n = doc
        .nodes()
        .find(|n| n.name() == Some(node))
        .unwrap_or_else(|| panic!("no node {node}"));
    let primitive = n.mesh().unwrap().primitives().next().unwrap();
    let b = primitive.bounding_box();
    (b.min.map(f64::from), b.max.map(f64::from))
}

#[test]
fn every_part_is_gltf_with_named_nodes_and_coloured_materials() {
    for part in parts::parts() {
        let bytes = part.glb().unwrap();
        let doc = gltf::Gltf::from_slice(&bytes).unwrap();
        let scene = doc.default_scene().unwrap();
        let roots: Vec<_> = scene.nodes().collect();
        assert_eq!(roots.len(), 1, "{}: one root node", part.name);
        assert_eq!(roots[0].name(), Some(part.name));
        let children: Vec<_> = roots[0].children().collect();
        assert_eq!(children.len(), part.nodes.len(), "{}", part.name);
        for (child, node) in children.iter().zip(&part.nodes) {
            assert_eq!(child.name(), Some(node.name), "{}", part.name);
            let mesh = child.mesh().unwrap();
            for p in mesh.primitives() {
                assert!(p.get(&gltf::Semantic::Positions).is_some());
                assert!(p.get(&gltf::Semantic::Normals).is_some());
                assert!(p.indices().is_some());
                let material = p.material();
                assert_eq!(material.name(), Some(node.name), "{}", part.name);
                let [r, g, b, a] = material.pbr_metallic_roughness().base_color_factor();
                assert!(a == 1.0 && [r, g, b].iter().all(|c| (0.0..=1.0).contains(c)));
            }
        }
    }
}

#[test]
fn the_wheel_and_the_workpiece_are_drawn_at_the_papers_dimensions() {
    let part = |name: &str| {
        let p = parts::parts().into_iter().find(|p| p.name == name).unwrap();
        gltf::Gltf::from_slice(&p.glb().unwrap()).unwrap()
    };
    // The abrasive ring: the paper's d_s across and b_D wide along the spindle
    // (glTF's z), as the paper's scene gives them (200 mm and 20 mm), not as the
    // generator's own constants say.
    let paper = common::scene("paper-conventional.toml");
    let (d_s, b_d) = (paper.wheel.diameter_mm * 1e-3, paper.wheel.width_mm * 1e-3);
    assert_eq!((d_s, b_d), (0.2, 0.02), "the paper's wheel is 200 × 20 mm");
    let wheel = part("wheel");
    let (lo, hi) = bounds(&wheel, "abrasive");
    let tol = 1e-6;
    assert!((hi[0] - lo[0] - d_s).abs() < tol, "{lo:?} {hi:?}");
    assert!((hi[1] - lo[1] - d_s).abs() < tol, "{lo:?} {hi:?}");
    assert!((hi[2] - lo[2] - b_d).abs() < tol, "{lo:?} {hi:?}");
    // The workpiece is a unit block the viewer scales to the scene's L × b × h, its
    // origin on its top face (where the relief lies).
    let work = part("workpiece");
    let (lo, hi) = bounds(&work, "workpiece");
    for axis in [0, 2] {
        assert!((hi[axis] - lo[axis] - 1.0).abs() < tol, "axis {axis}");
    }
    assert!(hi[1].abs() < tol && (lo[1] + 1.0).abs() < tol);
}
