//! A glTF 2.0 binary (`.glb`) of named parts, each one node with one mesh and one
//! base-colour material: what rerun 0.36.3's loader reads (no textures, no Draco, no
//! meshopt). Positions and normals are written in glTF's frame (y up): machine
//! `(x, y, z)` becomes `(x, z, −y)`; the viewer turns it back.

use std::borrow::Cow;
use std::collections::BTreeMap;

use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::mesh::Mesh;

/// One named node of a part: its mesh and its colour (sRGB, 0–255, as paint is
/// named; glTF's base colour is linear, so the writer converts it).
#[derive(Debug, Clone)]
pub struct Node {
    pub name: &'static str,
    pub mesh: Mesh,
    pub color: [u8; 3],
}

/// An sRGB channel as glTF's linear base colour wants it (IEC 61966-2-1).
fn linear(c: u8) -> f32 {
    let c = f64::from(c) / 255.0;
    let l = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    l as f32
}

#[derive(Debug, thiserror::Error)]
pub enum GlbError {
    #[error("cannot serialise the glTF JSON: {0}")]
    Json(#[from] json::Error),
    #[error("cannot write the glTF binary: {0}")]
    Binary(#[from] gltf::Error),
    #[error("part `{0}` is too large for a glTF binary")]
    TooLarge(&'static str),
}

fn y_up(p: [f32; 3]) -> [f32; 3] {
    [p[0], p[2], -p[1]]
}

fn accessor(
    root: &mut json::Root,
    view: json::Index<json::buffer::View>,
    count: usize,
    component: json::accessor::ComponentType,
    kind: json::accessor::Type,
    bounds: Option<([f32; 3], [f32; 3])>,
) -> json::Index<json::Accessor> {
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64(0)),
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(kind),
        min: bounds.map(|(lo, _)| json::Value::from(Vec::from(lo))),
        max: bounds.map(|(_, hi)| json::Value::from(Vec::from(hi))),
        name: None,
        normalized: false,
        sparse: None,
    })
}

/// The `.glb` bytes of a part made of `nodes`, under one root node named `part`.
pub fn write(part: &'static str, nodes: &[Node]) -> Result<Vec<u8>, GlbError> {
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some("vibrogrind parts (examples/machine_parts.rs)".into()),
            version: "2.0".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    let (bin, views, children) = buffers(nodes);
    let byte_length = bin.len();
    let buffer = root.push(json::Buffer {
        byte_length: USize64::from(byte_length),
        extensions: None,
        extras: Default::default(),
        name: None,
        uri: None,
    });
    let view_indices: Vec<_> = views
        .iter()
        .map(|&(offset, length, target)| {
            root.push(json::buffer::View {
                buffer,
                byte_length: USize64::from(length),
                byte_offset: Some(USize64::from(offset)),
                byte_stride: None,
                extensions: None,
                extras: Default::default(),
                name: None,
                target: Some(Valid(target)),
            })
        })
        .collect();
    let node_indices: Vec<_> = children
        .into_iter()
        .map(|(node, [p, n, i], vertices, indices, bounds)| {
            let mesh = push_mesh(
                &mut root,
                node,
                [view_indices[p], view_indices[n], view_indices[i]],
                (vertices, indices),
                bounds,
            );
            root.push(json::Node {
                mesh: Some(mesh),
                name: Some(node.name.to_string()),
                ..Default::default()
            })
        })
        .collect();
    let top = root.push(json::Node {
        children: Some(node_indices),
        name: Some(part.to_string()),
        ..Default::default()
    });
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some(part.to_string()),
        nodes: vec![top],
    });
    root.scene = Some(scene);
    let text = json::serialize::to_string(&root)?;
    let length = u32::try_from(12 + 8 + text.len() + 8 + byte_length + 8)
        .map_err(|_| GlbError::TooLarge(part))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length,
        },
        json: Cow::Owned(text.into_bytes()),
        bin: Some(Cow::Owned(bin)),
    };
    Ok(glb.to_vec()?)
}

/// A node's mesh with its accessors (over the buffer views `views`: positions,
/// normals, indices) and its material, pushed into `root`.
fn push_mesh(
    root: &mut json::Root,
    node: &Node,
    views: [json::Index<json::buffer::View>; 3],
    (vertices, indices): (usize, usize),
    bounds: ([f32; 3], [f32; 3]),
) -> json::Index<json::Mesh> {
    use json::accessor::{ComponentType, Type};
    let positions = accessor(
        root,
        views[0],
        vertices,
        ComponentType::F32,
        Type::Vec3,
        Some(bounds),
    );
    let normals = accessor(
        root,
        views[1],
        vertices,
        ComponentType::F32,
        Type::Vec3,
        None,
    );
    let index = accessor(
        root,
        views[2],
        indices,
        ComponentType::U32,
        Type::Scalar,
        None,
    );
    let [r, g, b] = node.color.map(linear);
    let material = root.push(json::Material {
        name: Some(node.name.to_string()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor([r, g, b, 1.0]),
            metallic_factor: json::material::StrengthFactor(0.0),
            roughness_factor: json::material::StrengthFactor(0.6),
            ..Default::default()
        },
        ..Default::default()
    });
    let attributes = BTreeMap::from([
        (Valid(json::mesh::Semantic::Positions), positions),
        (Valid(json::mesh::Semantic::Normals), normals),
    ]);
    root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(node.name.to_string()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(index),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    })
}

/// A buffer view: offset, length and target.
type View = (usize, usize, json::buffer::Target);

/// A node with its views (positions, normals, indices), its vertex and index counts,
/// and its bounds.
type NodeViews<'a> = (&'a Node, [usize; 3], usize, usize, ([f32; 3], [f32; 3]));

/// What a part's nodes put in the binary buffer: the bytes, the buffer views laid out
/// one after another, and each node's views.
fn buffers(nodes: &[Node]) -> (Vec<u8>, Vec<View>, Vec<NodeViews<'_>>) {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    // Buffer views are laid out one after another, each aligned to 4 bytes.
    let mut view = |bin: &mut Vec<u8>, bytes: Vec<u8>, target: json::buffer::Target| {
        let offset = bin.len();
        bin.extend_from_slice(&bytes);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push((offset, bytes.len(), target));
        views.len() - 1
    };
    let mut children = Vec::new();
    for node in nodes {
        let positions: Vec<[f32; 3]> = node.mesh.positions.iter().copied().map(y_up).collect();
        let normals: Vec<[f32; 3]> = node.mesh.normals.iter().copied().map(y_up).collect();
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let floats = |v: &[[f32; 3]]| v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let p = view(
            &mut bin,
            floats(&positions),
            json::buffer::Target::ArrayBuffer,
        );
        let n = view(
            &mut bin,
            floats(&normals),
            json::buffer::Target::ArrayBuffer,
        );
        let i = view(
            &mut bin,
            node.mesh
                .indices
                .iter()
                .flat_map(|i| i.to_le_bytes())
                .collect(),
            json::buffer::Target::ElementArrayBuffer,
        );
        children.push((
            node,
            [p, n, i],
            positions.len(),
            node.mesh.indices.len(),
            (lo, hi),
        ));
    }
    (bin, views, children)
}
