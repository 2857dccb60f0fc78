//! VTK XML UnstructuredGrid (`.vtu`): a writer (file version 1.0) and a reader.
//!
//! Data arrays are inline `format="binary"`: little-endian values prefixed by a UInt64 byte
//! count, base64-encoded together as one stream. Points are Float64 × 3, connectivity and
//! offsets Int64, cell types UInt8 (5 triangle, 10 tetrahedron). The boundary facets follow
//! the elements as a block of cells of their own type (3 line, 5 triangle). The cell array
//! `region` (Int32) holds the cell tag of every element (0 on facets), `boundary` the
//! boundary tag of every facet (0 on elements).
//!
//! The reader takes inline `ascii` or uncompressed `binary` arrays (UInt32 or UInt64
//! headers); compressed and appended data are refused with a message saying so.

use std::io::{self, Write};

use super::cells::{MeshData, finite_point_at, from_vtk_cells};
use super::medit::check_mesh;
use crate::mesh::Mesh;

/// VTK cell type of a 3-node triangle.
const VTK_TRIANGLE: u8 = 5;
/// VTK cell type of a 4-node tetrahedron.
const VTK_TETRA: u8 = 10;
/// VTK cell type of a 2-node line.
const VTK_LINE: u8 = 3;

/// Buffer size at which the output is handed to the writer.
const FLUSH_AT: usize = 1 << 16;

/// Writes `mesh` as a VTK XML UnstructuredGrid: triangles for N = 3, tetrahedra for N = 4.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> io::Result<()> {
    check_mesh(mesh)?;
    let (cell_type, facet_type) = if N == 3 {
        (VTK_TRIANGLE, VTK_LINE)
    } else {
        (VTK_TETRA, VTK_TRIANGLE)
    };
    let points = mesh.vertices.len();
    let elements = mesh.elements.len();
    let facets = mesh.facet_count();
    let cells = elements + facets;
    let mut out = Base64::new(w);

    out.text(&format!(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n\
         <UnstructuredGrid>\n\
         <Piece NumberOfPoints=\"{points}\" NumberOfCells=\"{cells}\">\n\
         <Points>\n"
    ));

    out.open_array("Float64", "Points", 3, points * 3 * 8)?;
    for v in &mesh.vertices {
        for c in [v.x, v.y, v.z] {
            out.bytes(&c.to_le_bytes())?;
        }
    }
    out.close_array()?;
    out.text("</Points>\n<Cells>\n");

    out.open_array(
        "Int64",
        "connectivity",
        1,
        (elements * N + facets * (N - 1)) * 8,
    )?;
    for element in &mesh.elements {
        for &v in element {
            out.bytes(&(v as i64).to_le_bytes())?;
        }
    }
    for (facet, _) in mesh.facets() {
        for &v in facet {
            out.bytes(&(v as i64).to_le_bytes())?;
        }
    }
    out.close_array()?;

    out.open_array("Int64", "offsets", 1, cells * 8)?;
    for i in 1..=elements {
        out.bytes(&((i * N) as i64).to_le_bytes())?;
    }
    for i in 1..=facets {
        out.bytes(&((elements * N + i * (N - 1)) as i64).to_le_bytes())?;
    }
    out.close_array()?;

    out.open_array("UInt8", "types", 1, cells)?;
    for i in 0..cells {
        out.bytes(&[if i < elements { cell_type } else { facet_type }])?;
    }
    out.close_array()?;
    out.text("</Cells>\n<CellData Scalars=\"region\">\n");

    out.open_array("Int32", "region", 1, cells * 4)?;
    for tag in mesh.cell_tags().chain(std::iter::repeat_n(0, facets)) {
        out.bytes(&(tag as i32).to_le_bytes())?;
    }
    out.close_array()?;
    out.open_array("Int32", "boundary", 1, cells * 4)?;
    let boundary = std::iter::repeat_n(0, elements).chain(mesh.facets().map(|(_, t)| t));
    for tag in boundary {
        out.bytes(&(tag as i32).to_le_bytes())?;
    }
    out.close_array()?;
    out.text("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    out.finish()
}

/// Decodes standard base64, ignoring whitespace; `None` on any other character.
fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let mut value = [255u8; 256];
    for (i, &c) in ALPHABET.iter().enumerate() {
        value[c as usize] = i as u8;
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for &c in text.as_bytes() {
        if c.is_ascii_whitespace() || c == b'=' {
            continue;
        }
        let v = value[c as usize];
        if v == 255 {
            return None;
        }
        acc = acc << 6 | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Some(out)
}

/// Size of a VTK XML data type, whether it is a float, and whether it is signed.
fn xml_type(name: &str) -> Option<(usize, bool, bool)> {
    Some(match name {
        "Int8" => (1, false, true),
        "UInt8" => (1, false, false),
        "Int16" => (2, false, true),
        "UInt16" => (2, false, false),
        "Int32" => (4, false, true),
        "UInt32" => (4, false, false),
        "Int64" => (8, false, true),
        "UInt64" => (8, false, false),
        "Float32" => (4, true, true),
        "Float64" => (8, true, true),
        _ => return None,
    })
}

/// The values of one inline DataArray as f64.
fn array_values(node: roxmltree::Node, header64: bool) -> Result<Vec<f64>, String> {
    let name = node.attribute("Name").unwrap_or("?");
    let kind = node.attribute("type").unwrap_or("");
    let (size, float, signed) =
        xml_type(kind).ok_or_else(|| format!("array '{name}' has unknown type '{kind}'"))?;
    let text = node.text().unwrap_or("");
    match node.attribute("format").unwrap_or("ascii") {
        "ascii" => text
            .split_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| format!("array '{name}': '{t}' is not a number"))
            })
            .collect(),
        "binary" => {
            let bytes =
                decode_base64(text).ok_or_else(|| format!("array '{name}' is not base64"))?;
            let header = if header64 { 8 } else { 4 };
            if bytes.len() < header {
                return Err(format!("array '{name}' has no size header"));
            }
            let mut n = [0u8; 8];
            n[..header].copy_from_slice(&bytes[..header]);
            let length = u64::from_le_bytes(n) as usize;
            let data = &bytes[header..];
            if length > data.len() || !length.is_multiple_of(size) {
                return Err(format!(
                    "array '{name}' says {length} bytes but holds {}",
                    data.len()
                ));
            }
            Ok(data[..length]
                .chunks_exact(size)
                .map(|b| {
                    let mut v = [0u8; 8];
                    v[..size].copy_from_slice(b);
                    match (size, float, signed) {
                        (4, true, _) => f32::from_le_bytes(b.try_into().unwrap()) as f64,
                        (8, true, _) => f64::from_le_bytes(v),
                        (_, _, true) => {
                            // Sign-extend from `size` bytes.
                            let shift = 64 - 8 * size as u32;
                            ((i64::from_le_bytes(v) << shift) >> shift) as f64
                        }
                        _ => u64::from_le_bytes(v) as f64,
                    }
                })
                .collect())
        }
        "appended" => Err(format!(
            "array '{name}' is in an appended block, which is not supported (write inline \
             ascii or binary data)"
        )),
        other => Err(format!("array '{name}' has unknown format '{other}'")),
    }
}

/// Whole non-negative numbers from an array.
fn whole(values: Vec<f64>, what: &str) -> Result<Vec<u64>, String> {
    values
        .into_iter()
        .map(|v| {
            if v >= 0.0 && v.fract() == 0.0 {
                Ok(v as u64)
            } else {
                Err(format!("{what} has the value {v}, not an index"))
            }
        })
        .collect()
}

/// The DataArray children of `node`.
fn data_arrays<'a, 'i>(node: Option<roxmltree::Node<'a, 'i>>) -> Vec<roxmltree::Node<'a, 'i>> {
    node.map(|n| {
        n.children()
            .filter(|c| c.has_tag_name("DataArray"))
            .collect()
    })
    .unwrap_or_default()
}

/// Reads an UnstructuredGrid with one piece.
pub fn read(bytes: &[u8]) -> Result<MeshData, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "the file is not UTF-8 XML".to_string())?;
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("not valid XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "VTKFile" || root.attribute("type") != Some("UnstructuredGrid") {
        return Err("not a VTK UnstructuredGrid file".into());
    }
    if let Some(compressor) = root.attribute("compressor") {
        return Err(format!(
            "compressed data ({compressor}) is not supported (write it without compression)"
        ));
    }
    if root.attribute("byte_order") == Some("BigEndian") {
        return Err("big-endian data is not supported".into());
    }
    let header64 = root.attribute("header_type") == Some("UInt64");
    let piece = root
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .ok_or("the file has no Piece")?;
    let child = |name: &str| piece.children().find(|n| n.has_tag_name(name));
    let points = data_arrays(child("Points"));
    let points = points.first().ok_or("the piece has no Points array")?;
    let coordinates = array_values(*points, header64)?;
    let components: usize = points
        .attribute("NumberOfComponents")
        .and_then(|c| c.parse().ok())
        .unwrap_or(1);
    if components != 3 || coordinates.len() % 3 != 0 {
        return Err("the Points array does not have 3 components".into());
    }
    let points = coordinates
        .chunks_exact(3)
        .enumerate()
        .map(|(i, p)| finite_point_at(glam::DVec3::new(p[0], p[1], p[2]), i))
        .collect::<Result<Vec<_>, _>>()?;
    let cells = data_arrays(child("Cells"));
    let cell_array = |name: &str| -> Result<Vec<u64>, String> {
        let node = cells
            .iter()
            .find(|n| n.attribute("Name") == Some(name))
            .ok_or_else(|| format!("the Cells have no '{name}' array"))?;
        whole(array_values(*node, header64)?, name)
    };
    let connectivity = cell_array("connectivity")?;
    let offsets = cell_array("offsets")?;
    let types: Vec<u8> = cell_array("types")?
        .into_iter()
        .map(|t| t.min(255) as u8)
        .collect();
    let mut arrays = Vec::new();
    for node in data_arrays(child("CellData")) {
        let components = node.attribute("NumberOfComponents").unwrap_or("1");
        if components == "1" {
            let name = node.attribute("Name").unwrap_or("").to_owned();
            arrays.push((name, array_values(node, header64)?));
        }
    }
    from_vtk_cells(points, &offsets, &connectivity, &types, &arrays)
}

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Raw bytes gathered before they are encoded in bulk (a multiple of 3).
const STAGE: usize = 3 << 14;

/// Output buffer with a streaming base64 encoder: text goes through as is, binary data is
/// gathered and encoded in large runs of whole 3-byte groups.
struct Base64<'w> {
    out: &'w mut dyn Write,
    buf: Vec<u8>,
    raw: Vec<u8>,
}

impl<'w> Base64<'w> {
    fn new(out: &'w mut dyn Write) -> Self {
        Base64 {
            out,
            buf: Vec::with_capacity(FLUSH_AT + STAGE * 2),
            raw: Vec::with_capacity(STAGE + 64),
        }
    }

    fn text(&mut self, s: &str) {
        self.buf.extend_from_slice(s.as_bytes());
    }

    /// Starts an inline binary DataArray whose data is `byte_count` bytes long.
    fn open_array(
        &mut self,
        kind: &str,
        name: &str,
        components: usize,
        byte_count: usize,
    ) -> io::Result<()> {
        // One component is the default; leaving it out keeps meshio's arrays flat.
        let components = if components == 1 {
            String::new()
        } else {
            format!(" NumberOfComponents=\"{components}\"")
        };
        self.text(&format!(
            "<DataArray type=\"{kind}\" Name=\"{name}\"{components} format=\"binary\">\n"
        ));
        self.bytes(&(byte_count as u64).to_le_bytes())
    }

    fn close_array(&mut self) -> io::Result<()> {
        self.end_stream();
        self.text("\n</DataArray>\n");
        self.maybe_flush()
    }

    fn bytes(&mut self, data: &[u8]) -> io::Result<()> {
        self.raw.extend_from_slice(data);
        if self.raw.len() >= STAGE {
            self.encode_groups();
            self.maybe_flush()?;
        }
        Ok(())
    }

    /// Encodes the whole 3-byte groups gathered so far, keeping the 0 to 2 bytes left.
    fn encode_groups(&mut self) {
        let whole = self.raw.len() / 3 * 3;
        let at = self.buf.len();
        self.buf.resize(at + whole / 3 * 4, 0);
        let groups = self.raw[..whole].chunks_exact(3);
        for (group, out) in groups.zip(self.buf[at..].chunks_exact_mut(4)) {
            let n = (group[0] as u32) << 16 | (group[1] as u32) << 8 | group[2] as u32;
            out[0] = ALPHABET[(n >> 18) as usize & 63];
            out[1] = ALPHABET[(n >> 12) as usize & 63];
            out[2] = ALPHABET[(n >> 6) as usize & 63];
            out[3] = ALPHABET[n as usize & 63];
        }
        self.raw.drain(..whole);
    }

    /// Encodes everything gathered, the last 1 or 2 bytes with padding: the end of a
    /// base64 stream.
    fn end_stream(&mut self) {
        self.encode_groups();
        let (a, b) = match *self.raw.as_slice() {
            [a] => (a, None),
            [a, b] => (a, Some(b)),
            _ => return,
        };
        let n = (a as u32) << 16 | (b.unwrap_or(0) as u32) << 8;
        self.buf.extend_from_slice(&[
            ALPHABET[(n >> 18) as usize & 63],
            ALPHABET[(n >> 12) as usize & 63],
            if b.is_some() {
                ALPHABET[(n >> 6) as usize & 63]
            } else {
                b'='
            },
            b'=',
        ]);
        self.raw.clear();
    }

    fn maybe_flush(&mut self) -> io::Result<()> {
        if self.buf.len() >= FLUSH_AT {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    fn finish(mut self) -> io::Result<()> {
        debug_assert!(self.raw.is_empty(), "base64 stream not ended");
        self.out.write_all(&self.buf)?;
        self.buf.clear();
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::medit::tests::{grid_tets, two_tets, two_triangles};

    /// Standard base64 (RFC 4648, with `=` padding) of `data`.
    fn base64_encode(data: &[u8]) -> String {
        let mut bytes = Vec::new();
        let mut encoder = Base64::new(&mut bytes);
        encoder.bytes(data).unwrap();
        encoder.end_stream();
        encoder.finish().unwrap();
        String::from_utf8(bytes).expect("base64 is ASCII")
    }

    fn decode(text: &str) -> Vec<u8> {
        decode_base64(text).unwrap()
    }

    /// The decoded data of the DataArray `name`, after checking its UInt64 size header.
    fn array(text: &str, name: &str) -> Vec<u8> {
        let start = text.find(&format!("Name=\"{name}\"")).unwrap();
        let body_start = start + text[start..].find(">\n").unwrap() + 2;
        let body_end = body_start + text[body_start..].find("\n</DataArray>").unwrap();
        let bytes = decode(&text[body_start..body_end]);
        let size = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!(size, bytes.len() - 8, "{name}");
        bytes[8..].to_vec()
    }

    fn i64s(bytes: &[u8]) -> Vec<i64> {
        bytes
            .chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn to_string<const N: usize>(mesh: &Mesh<N>) -> String {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh).unwrap();
        String::from_utf8(bytes).unwrap()
    }

    #[test]
    fn base64_known_vectors() {
        // RFC 4648, section 10.
        for (plain, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64_encode(plain.as_bytes()), encoded);
        }
        let all: Vec<u8> = (0..=255).collect();
        assert_eq!(decode(&base64_encode(&all)), all);
        assert!(base64_encode(&[0xfb, 0xff]).starts_with("+/"));
        // Longer than the staging buffer, fed in uneven pieces.
        let data: Vec<u8> = (0..200_000u32).map(|i| (i * 7919 % 251) as u8).collect();
        let mut bytes = Vec::new();
        let mut encoder = Base64::new(&mut bytes);
        for piece in data.chunks(7) {
            encoder.bytes(piece).unwrap();
        }
        encoder.end_stream();
        encoder.finish().unwrap();
        let text = String::from_utf8(bytes).unwrap();
        assert_eq!(text, base64_encode(&data));
        assert_eq!(decode(&text), data);
    }

    #[test]
    fn triangles_round_trip() {
        let mesh = two_triangles();
        let text = to_string(&mesh);
        assert!(text.contains(
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        ));
        assert!(text.contains("<Piece NumberOfPoints=\"4\" NumberOfCells=\"2\">"));
        let points: Vec<f64> = array(&text, "Points")
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let expected: Vec<f64> = mesh.vertices.iter().flat_map(|v| v.to_array()).collect();
        assert_eq!(points, expected);
        assert_eq!(i64s(&array(&text, "connectivity")), [0, 1, 2, 0, 2, 3]);
        assert_eq!(i64s(&array(&text, "offsets")), [3, 6]);
        assert_eq!(array(&text, "types"), [5, 5]);
        let regions: Vec<i32> = array(&text, "region")
            .chunks(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(regions, [1, 2]);
        assert!(text.ends_with("</VTKFile>\n"));
    }

    #[test]
    fn tetrahedra_round_trip() {
        let text = to_string(&two_tets());
        assert!(text.contains("<Piece NumberOfPoints=\"5\" NumberOfCells=\"2\">"));
        assert_eq!(
            i64s(&array(&text, "connectivity")),
            [0, 1, 2, 3, 0, 2, 1, 4]
        );
        assert_eq!(i64s(&array(&text, "offsets")), [4, 8]);
        assert_eq!(array(&text, "types"), [10, 10]);
        assert_eq!(array(&text, "region"), [1, 0, 0, 0, 2, 0, 0, 0]);
    }

    #[test]
    fn large_and_empty_meshes() {
        let mesh = grid_tets(8);
        let text = to_string(&mesh);
        let connectivity = i64s(&array(&text, "connectivity"));
        assert_eq!(connectivity.len(), mesh.elements.len() * 4);
        assert_eq!(
            connectivity[connectivity.len() - 1],
            *mesh.elements.last().unwrap().last().unwrap() as i64
        );
        let empty = to_string(&Mesh::<3>::default());
        assert!(array(&empty, "Points").is_empty());
        assert!(array(&empty, "types").is_empty());
    }

    #[test]
    fn facets_follow_the_elements_and_read_back() {
        use crate::io::medit::tests::{assert_same_cells, tagged_tets, tets_of, tris_of};
        let mesh = tagged_tets();
        let text = to_string(&mesh);
        assert!(text.contains("NumberOfCells=\"4\""));
        assert_eq!(array(&text, "types"), [10, 10, 5, 5]);
        assert_eq!(i64s(&array(&text, "offsets")), [4, 8, 11, 14]);
        let boundary: Vec<i32> = array(&text, "boundary")
            .chunks(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(boundary, [0, 0, 1, 2]);
        assert_same_cells(&tets_of(read(text.as_bytes()).unwrap()), &mesh);

        let ascii = "<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece>\
            <Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">\
            0 0 0 1 0 0 0 1 0</DataArray></Points><Cells>\
            <DataArray type=\"Int32\" Name=\"connectivity\">0 1 2</DataArray>\
            <DataArray type=\"Int32\" Name=\"offsets\">3</DataArray>\
            <DataArray type=\"UInt8\" Name=\"types\">5</DataArray></Cells>\
            </Piece></UnstructuredGrid></VTKFile>";
        assert_eq!(
            tris_of(read(ascii.as_bytes()).unwrap()).elements,
            [[0, 1, 2]]
        );
        for (text, expected) in [
            ("<a", "not valid XML"),
            ("<VTKFile type=\"PolyData\"/>", "not a VTK UnstructuredGrid"),
            (
                &ascii.replace(
                    "<VTKFile ",
                    "<VTKFile compressor=\"vtkZLibDataCompressor\" ",
                ),
                "compressed",
            ),
            (&ascii.replace(">0 1 2<", ">0 1 7<"), "refers to vertex 7"),
            (&ascii.replace(">3<", ">x<"), "'x' is not a number"),
            (
                &ascii.replace("Name=\"types\"", "Name=\"kinds\""),
                "no 'types'",
            ),
            (
                &ascii.replace("format=\"ascii\"", "format=\"appended\""),
                "appended",
            ),
        ] {
            let error = read(text.as_bytes()).unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
    }
}
