//! VTK XML UnstructuredGrid (`.vtu`) writer, file version 1.0.
//!
//! Data arrays are inline `format="binary"`: little-endian values prefixed by a UInt64 byte
//! count, base64-encoded together as one stream. Points are Float64 × 3, connectivity and
//! offsets Int64, cell types UInt8 (5 triangle, 10 tetrahedron); the cell data array
//! `region` (Int32) holds the region tag of every cell (1 interior, 2 exterior).

use std::io::{self, Write};

use super::medit::check_mesh;
use crate::mesh::Mesh;

/// VTK cell type of a 3-node triangle.
const VTK_TRIANGLE: u8 = 5;
/// VTK cell type of a 4-node tetrahedron.
const VTK_TETRA: u8 = 10;

/// Buffer size at which the output is handed to the writer.
const FLUSH_AT: usize = 1 << 16;

/// Writes `mesh` as a VTK XML UnstructuredGrid: triangles for N = 3, tetrahedra for N = 4.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> io::Result<()> {
    check_mesh(mesh)?;
    let cell_type = if N == 3 { VTK_TRIANGLE } else { VTK_TETRA };
    let points = mesh.vertices.len();
    let cells = mesh.elements.len();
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

    out.open_array("Int64", "connectivity", 1, cells * N * 8)?;
    for element in &mesh.elements {
        for &v in element {
            out.bytes(&(v as i64).to_le_bytes())?;
        }
    }
    out.close_array()?;

    out.open_array("Int64", "offsets", 1, cells * 8)?;
    for i in 1..=cells {
        out.bytes(&((i * N) as i64).to_le_bytes())?;
    }
    out.close_array()?;

    out.open_array("UInt8", "types", 1, cells)?;
    for _ in 0..cells {
        out.bytes(&[cell_type])?;
    }
    out.close_array()?;
    out.text("</Cells>\n<CellData Scalars=\"region\">\n");

    out.open_array("Int32", "region", 1, cells * 4)?;
    for region in &mesh.regions {
        out.bytes(&(region.tag() as i32).to_le_bytes())?;
    }
    out.close_array()?;
    out.text("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    out.finish()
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
        let value = |c: u8| ALPHABET.iter().position(|&a| a == c).unwrap() as u32;
        let bytes = text.trim().as_bytes();
        assert_eq!(bytes.len() % 4, 0);
        let mut out = Vec::new();
        for quad in bytes.chunks(4) {
            let pad = quad.iter().filter(|&&c| c == b'=').count();
            let n = quad
                .iter()
                .map(|&c| if c == b'=' { 0 } else { value(c) })
                .fold(0, |acc, v| acc << 6 | v);
            out.extend_from_slice(&n.to_be_bytes()[1..4 - pad]);
        }
        out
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
}
