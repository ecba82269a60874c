//! A run as a glTF 2.0 binary (`knuckle replay --format glb`), for Blender and other
//! tools: a node per spec frame in its hierarchy (translation: the frame's offset;
//! rotation: about its axis by its coordinate), a node per named point, a box per member
//! (frame to child frame, and to the tip), and one animation with one rotation channel
//! per joint over the replay's rows (linear). The world is the CSV's, z up, under a root
//! node that turns it to glTF's y up. Written here (the JSON with serde_json, the binary
//! chunk by hand) rather than through `gltf-json`, whose structs take every field
//! spelt out; the tests read it back with the `gltf` crate.

use serde_json::{json, Value};

use super::ReplayData;

/// The quaternion (x, y, z, w) of the rotation by `angle` about axis `x`, `y` or `z`.
fn quaternion(axis: &str, angle: f64) -> [f32; 4] {
    let (s, c) = (angle / 2.0).sin_cos();
    let (s, c) = (s as f32, c as f32);
    match axis {
        "x" => [s, 0.0, 0.0, c],
        "y" => [0.0, s, 0.0, c],
        _ => [0.0, 0.0, s, c],
    }
}

/// The quaternion turning the unit y axis onto the unit vector `d`.
fn y_onto(d: [f64; 3]) -> [f32; 4] {
    // q = (y × d, 1 + y·d), normalised; opposite vectors turn about x.
    let (x, y, z, w) = (d[2], 0.0, -d[0], 1.0 + d[1]);
    let n = (x * x + y * y + z * z + w * w).sqrt();
    if n < 1e-12 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    [(x / n) as f32, (y / n) as f32, (z / n) as f32, (w / n) as f32]
}

/// Appends `node` to `nodes` as a child of node `parent`.
fn child(nodes: &mut Vec<Value>, parent: usize, node: Value) {
    nodes.push(node);
    let index = nodes.len() - 1;
    nodes[parent]["children"].as_array_mut().expect("children").push(index.into());
}

/// The binary chunk being filled and its views.
#[derive(Default)]
struct Buffer {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffer {
    /// Appends `data` as a view (4-byte aligned) and an accessor of `count` elements of
    /// `kind` (`SCALAR`, `VEC3`, `VEC4`) and component type `component`; returns the
    /// accessor's index.
    fn add(&mut self, data: &[u8], count: usize, kind: &str, component: u32, extra: Value) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        self.views.push(json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()}));
        self.bytes.extend_from_slice(data);
        let mut accessor =
            json!({"bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": kind});
        if let (Value::Object(a), Value::Object(e)) = (&mut accessor, extra) {
            a.extend(e);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn floats(&mut self, values: &[f32], kind: &str, width: usize, extra: Value) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.add(&bytes, values.len() / width, kind, 5126, extra)
    }
}

/// The nodes of `data`'s crane: 0 the root (z up to y up), then a node per frame in the
/// spec's hierarchy, per named point, and per member (mesh 0, the unit box, scaled).
fn nodes(data: &ReplayData) -> Vec<Value> {
    let g = &data.geometry;
    let mut nodes: Vec<Value> = vec![
        json!({"name": "knuckle (z up)", "rotation": quaternion("x", -std::f64::consts::FRAC_PI_2), "children": []}),
    ];
    let frame_node = |name: &str| 1 + g.frames.iter().position(|f| f.name == name).expect("a frame of the spec");
    for f in &g.frames {
        let angle = f.coordinate.map_or(f.angle, |c| data.q[c].first().copied().unwrap_or(0.0));
        nodes.push(
            json!({"name": f.name, "translation": f.offset, "rotation": quaternion(&f.axis, angle), "children": []}),
        );
    }
    for (k, f) in g.frames.iter().enumerate() {
        let parent = if f.parent == "world" { 0 } else { frame_node(&f.parent) };
        nodes[parent]["children"].as_array_mut().expect("children").push((1 + k).into());
    }
    for p in &g.points {
        child(&mut nodes, frame_node(&p.frame), json!({"name": p.name, "translation": p.at}));
    }
    let width = (g.reach / 55.0) as f32;
    for f in &g.frames {
        let mut ends: Vec<(String, [f64; 3])> =
            g.frames.iter().filter(|c| c.parent == f.name).map(|c| (c.name.clone(), c.offset)).collect();
        ends.extend(g.points.iter().filter(|p| p.name == g.tip && p.frame == f.name).map(|p| (p.name.clone(), p.at)));
        for (to, end) in ends {
            let length = (end[0] * end[0] + end[1] * end[1] + end[2] * end[2]).sqrt();
            if length < 1e-9 {
                continue;
            }
            let beam = json!({
                "name": format!("{} to {to}", f.name),
                "mesh": 0,
                "translation": [end[0] / 2.0, end[1] / 2.0, end[2] / 2.0],
                "rotation": y_onto([end[0] / length, end[1] / length, end[2] / length]),
                "scale": [width, length as f32, width],
            });
            child(&mut nodes, frame_node(&f.name), beam);
        }
    }
    nodes
}

/// The GLB of `data`.
pub fn glb(data: &ReplayData) -> Vec<u8> {
    let g = &data.geometry;
    let mut buffer = Buffer::default();
    // A unit box about the origin (8 corners, 12 triangles), the members' one mesh.
    let corners: Vec<f32> = (0..8)
        .flat_map(|i| {
            [
                if i & 1 == 0 { -0.5 } else { 0.5 },
                if i & 2 == 0 { -0.5 } else { 0.5 },
                if i & 4 == 0 { -0.5 } else { 0.5 },
            ]
        })
        .collect();
    let position = buffer.floats(&corners, "VEC3", 3, json!({"min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]}));
    let faces: [u16; 36] =
        [0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5];
    let indices =
        buffer.add(&faces.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>(), 36, "SCALAR", 5123, json!({}));
    let times: Vec<f32> = data.t.iter().map(|&t| t as f32).collect();
    let (t0, t1) = (times.first().copied().unwrap_or(0.0), times.last().copied().unwrap_or(0.0));
    let input = buffer.floats(&times, "SCALAR", 1, json!({"min": [t0], "max": [t1]}));

    let nodes = nodes(data);
    // One rotation channel per joint.
    let (mut samplers, mut channels) = (Vec::new(), Vec::new());
    for (k, f) in g.frames.iter().enumerate() {
        let Some(c) = f.coordinate else { continue };
        let rotations: Vec<f32> = data.q[c].iter().flat_map(|&a| quaternion(&f.axis, a)).collect();
        let output = buffer.floats(&rotations, "VEC4", 4, json!({}));
        samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
        channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": 1 + k, "path": "rotation"}}));
    }
    while !buffer.bytes.len().is_multiple_of(4) {
        buffer.bytes.push(0);
    }
    let document = json!({
        "asset": {"version": "2.0", "generator": format!("knuckle {}", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": data.name, "nodes": [0]}],
        "nodes": nodes,
        "meshes": [{"name": "member", "primitives": [{"attributes": {"POSITION": position}, "indices": indices, "material": 0}]}],
        "materials": [{"name": "steel", "pbrMetallicRoughness": {"baseColorFactor": [0.85, 0.64, 0.0, 1.0], "metallicFactor": 0.2, "roughnessFactor": 0.55}}],
        "animations": [{"name": data.name, "samplers": samplers, "channels": channels}],
        "buffers": [{"byteLength": buffer.bytes.len()}],
        "bufferViews": buffer.views,
        "accessors": buffer.accessors,
    });
    let mut text = serde_json::to_vec(&document).expect("a glTF document is JSON");
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + buffer.bytes.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(buffer.bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&buffer.bytes);
    out
}
