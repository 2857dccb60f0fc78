//! glTF 2.0 surfaces, `.gltf` (JSON with external or `data:` buffers) and `.glb`
//! (binary). Every triangle primitive of every mesh reached from the scene graph is read,
//! placed by its node's world transform.

use std::borrow::Cow;
use std::path::Path;

use glam::{DMat4, DQuat, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use crate::error::{Error, Result};
use crate::geometry::surface::Surface;

/// Reads all triangle primitives (modes triangles, strip and fan; points and lines are
/// skipped) of the meshes of the default scene, or of every scene when there is no
/// default, or of every root node when there is no scene at all. Node transforms (TRS or
/// matrix) are composed down the hierarchy; a mirroring transform flips the triangles so
/// that their orientation is kept.
pub fn read(path: &Path) -> Result<Surface> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    read_bytes(path, &bytes).map_err(|message| Error::Parse {
        path: path.to_owned(),
        message,
    })
}

fn read_bytes(path: &Path, bytes: &[u8]) -> Result<Surface, String> {
    check_position_accessors(bytes)?;
    let gltf = match gltf::Gltf::from_slice(bytes) {
        Ok(gltf) => gltf,
        // Tolerate the one rule that exporters often break: POSITION accessors without
        // min and max, which this reader does not need.
        Err(gltf::Error::Validation(errors))
            if errors.iter().all(|(p, e)| {
                let p = p.as_str();
                matches!(e, gltf::json::validation::Error::Missing)
                    && (p.ends_with(".min") || p.ends_with(".max"))
            }) =>
        {
            gltf::Gltf::from_slice_without_validation(bytes)
                .map_err(|e| format!("not a valid glTF file: {e}"))?
        }
        Err(e) => return Err(format!("not a valid glTF file: {e}")),
    };
    let buffers = load_buffers(path, &gltf)?;
    let document = &gltf.document;

    // Root nodes, each once.
    let candidates: Vec<gltf::Node> = if let Some(scene) = document.default_scene() {
        scene.nodes().collect()
    } else if document.scenes().len() > 0 {
        document.scenes().flat_map(|scene| scene.nodes()).collect()
    } else {
        let mut is_child = vec![false; document.nodes().len()];
        for node in document.nodes() {
            for child in node.children() {
                is_child[child.index()] = true;
            }
        }
        document.nodes().filter(|n| !is_child[n.index()]).collect()
    };
    let mut is_root = vec![false; document.nodes().len()];
    let roots: Vec<gltf::Node> = candidates
        .into_iter()
        .filter(|n| !std::mem::replace(&mut is_root[n.index()], true))
        .collect();

    let mut surface = Surface::default();
    let limit = document.nodes().len();
    let mut stack: Vec<(gltf::Node, DMat4, usize)> =
        roots.into_iter().map(|n| (n, DMat4::IDENTITY, 0)).collect();
    stack.reverse();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > limit {
            return Err(format!(
                "node {} is its own ancestor: the node hierarchy has a cycle",
                node.index()
            ));
        }
        let world = parent * local_matrix(&node);
        if let Some(mesh) = node.mesh() {
            add_mesh(&mut surface, &mesh, &world, &buffers)?;
        }
        let children: Vec<_> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world, depth + 1));
        }
    }
    if document.nodes().len() == 0 {
        // Meshes without any node: read them as they are.
        for mesh in document.meshes() {
            add_mesh(&mut surface, &mesh, &DMat4::IDENTITY, &buffers)?;
        }
    }
    Ok(surface)
}

/// Refuses a POSITION attribute naming an accessor that does not exist: the validation of
/// gltf-json 1.4 indexes it unchecked and panics (found by the `gltf` fuzz target,
/// `tests/data/fuzz/gltf/`). Input that does not parse is left to the reader's own message.
fn check_position_accessors(bytes: &[u8]) -> Result<(), String> {
    use gltf::json::mesh::Semantic;
    use gltf::json::validation::Checked;
    let glb;
    let json: &[u8] = if bytes.starts_with(b"glTF") {
        match gltf::Glb::from_slice(bytes) {
            Ok(parsed) => {
                glb = parsed;
                &glb.json
            }
            Err(_) => return Ok(()),
        }
    } else {
        bytes
    };
    let Ok(root) = gltf::json::Root::from_slice(json) else {
        return Ok(());
    };
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive
                .attributes
                .get(&Checked::Valid(Semantic::Positions));
            if let Some(index) = position.filter(|i| i.value() >= root.accessors.len()) {
                return Err(format!(
                    "not a valid glTF file: mesh {m} primitive {p}: POSITION names accessor {}, \
                     but there are {} accessors",
                    index.value(),
                    root.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

fn local_matrix(node: &gltf::Node) -> DMat4 {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let [x, y, z, w] = rotation.map(f64::from);
            let q = DQuat::from_xyzw(x, y, z, w);
            let q = if q.length_squared() > 0.0 {
                q.normalize()
            } else {
                DQuat::IDENTITY
            };
            DMat4::from_scale_rotation_translation(
                DVec3::from_array(scale.map(f64::from)),
                q,
                DVec3::from_array(translation.map(f64::from)),
            )
        }
    }
}

/// The bytes of every buffer: the GLB binary chunk, a `data:` URI, or a file beside
/// `path`.
fn load_buffers<'a>(path: &Path, gltf: &'a gltf::Gltf) -> Result<Vec<Cow<'a, [u8]>>, String> {
    let mut buffers = Vec::new();
    for buffer in gltf.document.buffers() {
        let i = buffer.index();
        let data: Cow<[u8]> = match buffer.source() {
            gltf::buffer::Source::Bin => Cow::Borrowed(gltf.blob.as_deref().ok_or_else(|| {
                format!("buffer {i} refers to the binary chunk of a GLB file, but there is none")
            })?),
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let (header, payload) = rest
                        .split_once(',')
                        .ok_or_else(|| format!("buffer {i}: malformed data URI (no comma)"))?;
                    let data = if header.ends_with(";base64") {
                        decode_base64(payload)
                            .map_err(|e| format!("buffer {i}: bad base64 data URI: {e}"))?
                    } else {
                        percent_decode(payload)
                    };
                    Cow::Owned(data)
                } else {
                    let relative = String::from_utf8_lossy(&percent_decode(uri)).into_owned();
                    let file = path.parent().unwrap_or(Path::new("")).join(&relative);
                    Cow::Owned(std::fs::read(&file).map_err(|e| {
                        format!(
                            "buffer {i}: cannot read '{relative}' ({}): {e}",
                            file.display()
                        )
                    })?)
                }
            }
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "buffer {i} declares {} bytes but has {}",
                buffer.length(),
                data.len()
            ));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// Decodes base64 (standard or URL-safe alphabet, padding optional, whitespace ignored).
fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 3);
    let mut acc: u32 = 0;
    let mut bits = 0;
    let mut padding = false;
    for (i, c) in text.bytes().enumerate() {
        let value = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding = true;
                continue;
            }
            b' ' | b'\t' | b'\r' | b'\n' => continue,
            _ => return Err(format!("invalid character '{}' at {i}", c.escape_ascii())),
        };
        if padding {
            return Err(format!("data after the '=' padding at {i}"));
        }
        acc = (acc << 6) | value as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// Decodes `%XX` escapes of a URI.
fn percent_decode(text: &str) -> Vec<u8> {
    let bytes = text.as_bytes();
    let hex = |b: u8| (b as char).to_digit(16);
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    out
}

/// The bytes of a buffer view.
fn view_bytes<'b>(view: &gltf::buffer::View, buffers: &'b [Cow<[u8]>]) -> Result<&'b [u8], String> {
    let buffer = &buffers[view.buffer().index()];
    let (offset, length) = (view.offset(), view.length());
    buffer
        .get(offset..offset.saturating_add(length))
        .ok_or_else(|| {
            format!(
                "buffer view {} (bytes {offset}..{}) lies outside buffer {} ({} bytes)",
                view.index(),
                offset.saturating_add(length),
                view.buffer().index(),
                buffer.len()
            )
        })
}

/// Reads `count` elements of `size` bytes each from `data` at `offset`, `stride` apart.
fn strided<'b>(
    data: &'b [u8],
    offset: usize,
    stride: usize,
    size: usize,
    count: usize,
    what: &str,
) -> Result<impl Iterator<Item = &'b [u8]>, String> {
    if count > 0 {
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(size));
        if end.is_none_or(|end| end > data.len()) {
            return Err(format!(
                "{what}: {count} elements of {size} bytes, {stride} bytes apart from byte \
                 {offset}, do not fit in the {} bytes of their buffer view",
                data.len()
            ));
        }
    }
    Ok((0..count).map(move |k| &data[offset + k * stride..offset + k * stride + size]))
}

/// Reads an accessor whose elements are `size` bytes, decoding each with `decode`;
/// handles byte strides, accessors without a view (zeros) and sparse substitution.
fn read_accessor<T: Copy + Default>(
    accessor: &gltf::Accessor,
    buffers: &[Cow<[u8]>],
    size: usize,
    what: &str,
    decode: impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    let count = accessor.count();
    let mut out = match accessor.view() {
        Some(view) => {
            let data = view_bytes(&view, buffers)?;
            let stride = view.stride().unwrap_or(size);
            if stride < size {
                return Err(format!(
                    "{what}: buffer view {} has a byte stride of {stride}, smaller than the \
                     {size}-byte elements",
                    view.index()
                ));
            }
            strided(data, accessor.offset(), stride, size, count, what)?
                .map(&decode)
                .collect()
        }
        None => vec![T::default(); count],
    };
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        let indices = sparse.indices();
        let index_size = match indices.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let index_data = view_bytes(&indices.view(), buffers)?;
        let values = sparse.values();
        let value_data = view_bytes(&values.view(), buffers)?;
        let targets = strided(
            index_data,
            indices.offset(),
            index_size,
            index_size,
            n,
            what,
        )?;
        let replacements = strided(value_data, values.offset(), size, size, n, what)?;
        for (target, value) in targets.zip(replacements) {
            let i = match index_size {
                1 => target[0] as usize,
                2 => u16::from_le_bytes([target[0], target[1]]) as usize,
                _ => u32::from_le_bytes([target[0], target[1], target[2], target[3]]) as usize,
            };
            let slot = out.get_mut(i).ok_or_else(|| {
                format!("{what}: sparse index {i} is beyond the {count} elements")
            })?;
            *slot = decode(value);
        }
    }
    Ok(out)
}

fn add_mesh(
    surface: &mut Surface,
    mesh: &gltf::Mesh,
    world: &DMat4,
    buffers: &[Cow<[u8]>],
) -> Result<(), String> {
    let flip = world.determinant() < 0.0;
    for primitive in mesh.primitives() {
        let mode = primitive.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            continue;
        }
        let what = format!("mesh {} primitive {}", mesh.index(), primitive.index());
        let accessor = primitive
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| format!("{what} has no POSITION attribute"))?;
        if accessor.data_type() != DataType::F32
            || accessor.dimensions() != Dimensions::Vec3
            || accessor.normalized()
        {
            return Err(format!(
                "{what}: positions must be float VEC3 (quantized positions are not supported), \
                 found {:?} {:?}",
                accessor.data_type(),
                accessor.dimensions()
            ));
        }
        let positions = read_accessor(&accessor, buffers, 12, &format!("{what} positions"), |b| {
            let f = |k: usize| f32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]) as f64;
            DVec3::new(f(0), f(4), f(8))
        })?;
        let n = positions.len();
        let indices: Vec<u32> =
            match primitive.indices() {
                Some(accessor) => {
                    let size = match accessor.data_type() {
                        DataType::U8 => 1,
                        DataType::U16 => 2,
                        DataType::U32 => 4,
                        other => {
                            return Err(format!(
                                "{what}: indices must be unsigned integers, found {other:?}"
                            ));
                        }
                    };
                    if accessor.dimensions() != Dimensions::Scalar {
                        return Err(format!(
                            "{what}: indices must be scalars, found {:?}",
                            accessor.dimensions()
                        ));
                    }
                    let indices =
                        read_accessor(&accessor, buffers, size, &format!("{what} indices"), |b| {
                            match b.len() {
                                1 => b[0] as u32,
                                2 => u16::from_le_bytes([b[0], b[1]]) as u32,
                                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                            }
                        })?;
                    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
                        return Err(format!(
                            "{what}: index {bad} is beyond the {n} vertices of the primitive"
                        ));
                    }
                    indices
                }
                None => (0..n as u32).collect(),
            };
        let base = surface.vertices.len() as u32;
        surface
            .vertices
            .extend(positions.iter().map(|&p| world.transform_point3(p)));
        let mut push = |t: [u32; 3]| {
            let [a, b, c] = t.map(|i| base + i);
            surface
                .triangles
                .push(if flip { [a, c, b] } else { [a, b, c] });
        };
        match mode {
            Mode::Triangles => {
                for t in indices.chunks_exact(3) {
                    push([t[0], t[1], t[2]]);
                }
            }
            Mode::TriangleStrip => {
                for k in 0..indices.len().saturating_sub(2) {
                    let (a, b, c) = (indices[k], indices[k + 1], indices[k + 2]);
                    push(if k % 2 == 0 { [a, b, c] } else { [b, a, c] });
                }
            }
            _ => {
                for k in 1..indices.len().saturating_sub(1) {
                    push([indices[0], indices[k], indices[k + 1]]);
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit tetrahedron: 4 positions, then 12 u16 indices.
    fn tet_bin() -> Vec<u8> {
        let mut bin = Vec::new();
        for p in [
            [0f32, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ] {
            for c in p {
                bin.extend(c.to_le_bytes());
            }
        }
        for i in [1u16, 2, 3, 0, 3, 2, 0, 1, 3, 0, 2, 1] {
            bin.extend(i.to_le_bytes());
        }
        bin
    }

    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut j = json.as_bytes().to_vec();
        while !j.len().is_multiple_of(4) {
            j.push(b' ');
        }
        let mut b = bin.to_vec();
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
        let total = 12 + 8 + j.len() + 8 + b.len();
        let mut out = Vec::new();
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((j.len() as u32).to_le_bytes());
        out.extend(0x4E4F_534Au32.to_le_bytes());
        out.extend(j);
        out.extend((b.len() as u32).to_le_bytes());
        out.extend(0x004E_4942u32.to_le_bytes());
        out.extend(b);
        out
    }

    fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    fn encode_base64(data: &[u8]) -> String {
        const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for chunk in data.chunks(3) {
            let b = [
                chunk[0],
                *chunk.get(1).unwrap_or(&0),
                *chunk.get(2).unwrap_or(&0),
            ];
            let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
            for k in 0..4 {
                if k <= chunk.len() {
                    s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    s.push('=');
                }
            }
        }
        s
    }

    /// Two nodes use the tetrahedron mesh: the first under a parent that scales by 2 and
    /// itself translated by (10, 0, 0); the second mirrored. A points primitive is skipped.
    fn scene_json(buffer: &str, length: usize) -> String {
        format!(
            r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 2]}}, {{"nodes": [3]}}],
  "nodes": [
    {{"scale": [2, 2, 2], "children": [1]}},
    {{"translation": [10, 0, 0], "mesh": 0}},
    {{"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "mesh": 0}},
    {{"mesh": 0}}
  ],
  "meshes": [{{"primitives": [
    {{"attributes": {{"POSITION": 0}}, "indices": 1}},
    {{"attributes": {{"POSITION": 0}}, "mode": 0}}
  ]}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
      "min": [0, 0, 0], "max": [1, 1, 1]}},
    {{"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 24}}
  ],
  "buffers": [{{"byteLength": {length}{buffer}}}]
}}"#
        )
    }

    fn check_scene(s: &Surface) {
        assert_eq!(s.vertices.len(), 8);
        assert_eq!(s.triangles.len(), 8);
        // First copy: scale 2 after translation 10: vertices at 20 + 2 * p.
        assert_eq!(s.vertices[0], DVec3::new(20.0, 0.0, 0.0));
        assert_eq!(s.vertices[1], DVec3::new(22.0, 0.0, 0.0));
        assert_eq!(s.vertices[3], DVec3::new(20.0, 0.0, 2.0));
        // Second copy mirrored in x, still outward.
        assert_eq!(s.vertices[5], DVec3::new(-1.0, 0.0, 0.0));
        let first = Surface::new(s.vertices.clone(), s.triangles[..4].to_vec()).cleaned();
        let second = Surface::new(s.vertices.clone(), s.triangles[4..].to_vec()).cleaned();
        for (part, volume) in [(first, 8.0 / 6.0), (second, 1.0 / 6.0)] {
            part.validate().unwrap();
            assert!((part.signed_volume() - volume).abs() < 1e-12);
        }
    }

    #[test]
    fn glb_with_node_transforms() {
        let dir = tempfile::tempdir().unwrap();
        let path = write(&dir, "tet.glb", &glb(&scene_json("", 72), &tet_bin()));
        check_scene(&read(&path).unwrap());
    }

    #[test]
    fn gltf_with_data_uri_and_external_file() {
        let dir = tempfile::tempdir().unwrap();
        let uri = format!(
            r#", "uri": "data:application/octet-stream;base64,{}""#,
            encode_base64(&tet_bin())
        );
        let path = write(&dir, "a.gltf", scene_json(&uri, 72).as_bytes());
        check_scene(&read(&path).unwrap());
        write(&dir, "tet data.bin", &tet_bin());
        let path = write(
            &dir,
            "b.gltf",
            scene_json(r#", "uri": "tet%20data.bin""#, 72).as_bytes(),
        );
        check_scene(&read(&path).unwrap());
        let path = write(
            &dir,
            "c.gltf",
            scene_json(r#", "uri": "missing.bin""#, 72).as_bytes(),
        );
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("buffer 0: cannot read 'missing.bin'"), "{e}");
    }

    #[test]
    fn strided_u8_unindexed_and_sparse() {
        // Positions interleaved with normals (stride 24), u8 indices, a second primitive
        // without indices, a triangle fan, and no scene at all.
        let mut bin = Vec::new();
        let p = [
            [0f32, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        for q in p {
            for c in q.iter().chain(&[9.0f32, 9.0, 9.0]) {
                bin.extend(c.to_le_bytes());
            }
        }
        bin.extend([1u8, 2, 3, 0, 3, 2, 0, 1, 3, 0, 2, 1]); // 96..108
        // Sparse: replace vertex 2 by (0, 0, 5): index u8 at 108, value at 112.
        bin.extend([2u8, 0, 0, 0]);
        for c in [0f32, 0.0, 5.0] {
            bin.extend(c.to_le_bytes());
        }
        let json = r#"{
  "asset": {"version": "2.0"},
  "nodes": [{"mesh": 0, "translation": [0, 0, 1]}],
  "meshes": [{"primitives": [
    {"attributes": {"POSITION": 0}, "indices": 1},
    {"attributes": {"POSITION": 2}},
    {"attributes": {"POSITION": 0}, "mode": 6}
  ]}],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
    {"bufferView": 1, "componentType": 5121, "count": 12, "type": "SCALAR"},
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
     "sparse": {"count": 1, "indices": {"bufferView": 2, "componentType": 5121},
                "values": {"bufferView": 3}}}
  ],
  "bufferViews": [
    {"buffer": 0, "byteOffset": 0, "byteLength": 96, "byteStride": 24},
    {"buffer": 0, "byteOffset": 96, "byteLength": 12},
    {"buffer": 0, "byteOffset": 108, "byteLength": 1},
    {"buffer": 0, "byteOffset": 112, "byteLength": 12}
  ],
  "buffers": [{"byteLength": 124}]
}"#;
        let dir = tempfile::tempdir().unwrap();
        let path = write(&dir, "t.glb", &glb(json, &bin));
        let s = read(&path).unwrap();
        // 4 triangles + 1 unindexed + 2 from the fan of 4 vertices.
        assert_eq!(s.triangles.len(), 7);
        assert_eq!(s.vertices.len(), 4 + 3 + 4);
        assert_eq!(s.vertices[3], DVec3::new(0.0, 0.0, 2.0));
        assert_eq!(s.vertices[5], DVec3::new(1.0, 0.0, 1.0));
        assert_eq!(
            s.vertices[6],
            DVec3::new(0.0, 0.0, 6.0),
            "sparse substitution"
        );
        assert_eq!(s.triangles[4], [4, 5, 6]);
        assert_eq!(s.triangles[5], [7, 8, 9]);
        assert_eq!(s.triangles[6], [7, 9, 10]);
        let tet = Surface::new(s.vertices.clone(), s.triangles[..4].to_vec());
        tet.validate().unwrap();
    }

    #[test]
    fn malformed_files() {
        let dir = tempfile::tempdir().unwrap();
        let e = |name: &str, bytes: &[u8]| read(&write(&dir, name, bytes)).unwrap_err().to_string();
        assert!(e("a.gltf", b"{ not json").contains("not a valid glTF file"));
        assert!(e("b.glb", b"glTF\x02\0\0\0\x10\0\0\0").contains("not a valid glTF file"));
        // The buffer is shorter than declared.
        let m = e("c.glb", &glb(&scene_json("", 80), &tet_bin()));
        assert!(m.contains("buffer 0 declares 80 bytes but has 72"), "{m}");
        // An index beyond the vertices.
        let mut bin = tet_bin();
        bin[48] = 7;
        let m = e("d.glb", &glb(&scene_json("", 72), &bin));
        assert!(
            m.contains("mesh 0 primitive 0: index 7 is beyond the 4 vertices"),
            "{m}"
        );
        // An accessor running past its view.
        let json = scene_json("", 72).replace(r#""count": 12"#, r#""count": 13"#);
        let m = e("e.glb", &glb(&json, &tet_bin()));
        assert!(m.contains("do not fit"), "{m}");
        // Bad base64.
        let json = scene_json(
            r#", "uri": "data:application/octet-stream;base64,AA*A""#,
            72,
        );
        let m = e("f.gltf", json.as_bytes());
        assert!(m.contains("bad base64"), "{m}");
        // A GLB without binary chunk.
        let m = e("g.gltf", scene_json("", 72).as_bytes());
        assert!(m.contains("binary chunk"), "{m}");
        // No file.
        assert!(matches!(
            read(Path::new("/nonexistent/x.glb")),
            Err(Error::Io { .. })
        ));
    }

    #[test]
    fn base64_round_trip() {
        for data in [&b""[..], b"a", b"ab", b"abc", b"abcd", &[0, 255, 128, 7, 9]] {
            assert_eq!(decode_base64(&encode_base64(data)).unwrap(), data);
        }
        assert_eq!(decode_base64("aGVs\nbG8").unwrap(), b"hello");
        assert!(decode_base64("aG=Vs").is_err());
        assert_eq!(percent_decode("a%20b%2"), b"a b%2");
    }
}
