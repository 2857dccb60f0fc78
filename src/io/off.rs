//! OFF surfaces (Object File Format): a header `OFF` (or `COFF`, `NOFF`, `CNOFF`, `STOFF`…,
//! whose extra per-vertex values are ignored), the counts of vertices, faces and edges
//! (on the header line or the next one), the vertices, then the faces as
//! `n i1 … in [colour]`. Polygons are fan-triangulated; `#` starts a comment.

use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::geometry::surface::Surface;

/// Reads an OFF file.
pub fn read(path: &Path, text: &str) -> Result<Surface> {
    parse(text).map_err(|message| Error::Parse {
        path: path.to_owned(),
        message,
    })
}

fn parse(text: &str) -> Result<Surface, String> {
    // Non-empty lines without comments, with 1-based line numbers.
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());

    let (header_line, header) = lines.next().ok_or("the file is empty")?;
    let mut tokens: Vec<&str> = header.split_ascii_whitespace().collect();
    let mut counts_line = header_line;
    let first = tokens[0];
    if first.parse::<u64>().is_err() {
        let prefix = first
            .len()
            .checked_sub(3)
            .filter(|&n| first.is_char_boundary(n) && first[n..].eq_ignore_ascii_case("OFF"))
            .map(|n| &first[..n]);
        let Some(prefix) = prefix.filter(|p| {
            p.chars()
                .all(|c| matches!(c, 'S' | 'T' | 'C' | 'N' | 'n' | '4'))
        }) else {
            return Err(format!(
                "line {header_line}: expected the 'OFF' header, found '{first}'"
            ));
        };
        if prefix.contains(['4', 'n']) {
            return Err(format!(
                "line {header_line}: '{first}' files (not 3D) are not supported"
            ));
        }
        if tokens
            .get(1)
            .is_some_and(|t| t.eq_ignore_ascii_case("BINARY"))
        {
            return Err(format!(
                "line {header_line}: binary OFF files are not supported"
            ));
        }
        tokens.remove(0);
        if tokens.is_empty() {
            let (line, next) = lines.next().ok_or(
                "unexpected end of file, expected the counts of vertices, faces and edges",
            )?;
            counts_line = line;
            tokens = next.split_ascii_whitespace().collect();
        }
    }
    if tokens.len() < 2 {
        return Err(format!(
            "line {counts_line}: expected the counts of vertices, faces and edges"
        ));
    }
    let count = |t: &str, what: &str| {
        t.parse::<usize>()
            .map_err(|_| format!("line {counts_line}: expected the number of {what}, found '{t}'"))
    };
    let n_vertices = count(tokens[0], "vertices")?;
    let n_faces = count(tokens[1], "faces")?;

    let mut surface = Surface::default();
    surface.vertices.reserve(n_vertices.min(1 << 24));
    for i in 0..n_vertices {
        let (line, text) = lines
            .next()
            .ok_or_else(|| format!("unexpected end of file: {i} of {n_vertices} vertices read"))?;
        let mut words = text.split_ascii_whitespace();
        let mut c = [0.0; 3];
        for (k, slot) in c.iter_mut().enumerate() {
            let w = words.next().ok_or_else(|| {
                format!("line {line}: vertex {i} has {k} coordinates, expected 3")
            })?;
            *slot = w
                .parse::<f64>()
                .map_err(|_| format!("line {line}: expected a coordinate, found '{w}'"))?;
        }
        surface.vertices.push(DVec3::from_array(c));
    }
    surface.triangles.reserve(n_faces.min(1 << 24));
    let mut polygon = Vec::new();
    for f in 0..n_faces {
        let (line, text) = lines
            .next()
            .ok_or_else(|| format!("unexpected end of file: {f} of {n_faces} faces read"))?;
        let mut words = text.split_ascii_whitespace();
        let first = words.next().unwrap_or("");
        let n: usize = first.parse().map_err(|_| {
            format!("line {line}: expected the vertex count of face {f}, found '{first}'")
        })?;
        if n < 3 {
            return Err(format!(
                "line {line}: face {f} has {n} vertices, a face needs at least 3"
            ));
        }
        polygon.clear();
        for k in 0..n {
            let w = words.next().ok_or_else(|| {
                format!("line {line}: face {f} announces {n} vertices but lists {k}")
            })?;
            let v: u32 = w
                .parse()
                .map_err(|_| format!("line {line}: expected a vertex index, found '{w}'"))?;
            if v as usize >= n_vertices {
                return Err(format!(
                    "line {line}: face {f} refers to vertex {v}, but there are only \
                     {n_vertices} vertices"
                ));
            }
            polygon.push(v);
        }
        for k in 1..n - 1 {
            surface
                .triangles
                .push([polygon[0], polygon[k], polygon[k + 1]]);
        }
    }
    Ok(surface)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_str(text: &str) -> Result<Surface> {
        read(Path::new("test.off"), text)
    }

    const CUBE: &str = "OFF
# a unit cube
8 6 12
0 0 0
1 0 0
0 1 0
1 1 0
0 0 1
1 0 1
0 1 1
1 1 1
4 0 2 3 1
4 4 5 7 6
4 0 1 5 4
4 2 6 7 3
4 0 4 6 2  # with a comment
4 1 3 7 5 255 0 0
";

    #[test]
    fn cube_with_quads() {
        let s = read_str(CUBE).unwrap();
        assert_eq!(s.vertices.len(), 8);
        assert_eq!(s.triangles.len(), 12);
        s.validate().unwrap();
        assert!((s.signed_volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn counts_on_the_header_line_and_variants() {
        let text = "OFF 4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 1 2 3\n3 0 3 2\n3 0 1 3\n3 0 2 1\n";
        let s = read_str(text).unwrap();
        assert_eq!(s.triangles.len(), 4);
        s.validate().unwrap();
        let colored = "COFF\n4 4 6\n0 0 0 1 0 0 1\n1 0 0 1 0 0 1\n0 1 0 1 0 0 1\n0 0 1 1 0 0 1\n3 1 2 3\n3 0 3 2\n3 0 1 3\n3 0 2 1\n";
        assert_eq!(read_str(colored).unwrap().vertices[1], DVec3::X);
        // No keyword at all.
        assert_eq!(read_str(&text[4..]).unwrap().triangles.len(), 4);
    }

    #[test]
    fn malformed() {
        let e = |t: &str| read_str(t).unwrap_err().to_string();
        assert!(e("").contains("empty"));
        assert!(e("PLY\n").contains("line 1: expected the 'OFF' header, found 'PLY'"));
        assert!(e("OFF\n2\n").contains("line 2: expected the counts"));
        assert!(e("OFF\n1 0 0\n0 0\n").contains("line 3: vertex 0 has 2 coordinates"));
        assert!(e("OFF\n1 0 0\n0 x 0\n").contains("line 3: expected a coordinate, found 'x'"));
        assert!(
            e("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")
                .contains("line 6: face 0 refers to vertex 3")
        );
        assert!(
            e("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n")
                .contains("announces 4 vertices but lists 3")
        );
        assert!(e("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n").contains("at least 3"));
        assert!(e("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").contains("1 of 2 faces read"));
        assert!(e("OFF BINARY\n").contains("binary"));
        assert!(e("4OFF\n").contains("not supported"));
    }
}
