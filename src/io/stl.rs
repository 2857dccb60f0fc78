//! STL surfaces, ASCII or binary. STL repeats every vertex in every facet: identical
//! vertices are welded here (by bit pattern) so that the surface has shared vertices.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::geometry::surface::Surface;

/// Reads an ASCII or binary STL file. A file starting with `solid` is read as ASCII when
/// it parses as such; otherwise (binary headers may start with `solid` too) as binary.
pub fn read(path: &Path, bytes: &[u8]) -> Result<Surface> {
    let parse_error = |message: String| Error::Parse {
        path: path.to_owned(),
        message,
    };
    let looks_ascii = bytes.trim_ascii_start().starts_with(b"solid");
    if looks_ascii {
        let ascii = std::str::from_utf8(bytes)
            .map_err(|_| "the file starts with 'solid' but is not text".to_string())
            .and_then(read_ascii);
        match ascii {
            Ok(surface) => return Ok(surface),
            Err(message) => {
                // A binary file whose header happens to start with "solid".
                if binary_size_matches(bytes) {
                    return read_binary(bytes).map_err(parse_error);
                }
                return Err(parse_error(format!("ASCII STL: {message}")));
            }
        }
    }
    read_binary(bytes).map_err(parse_error)
}

fn binary_size_matches(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        bytes.len() as u64 == 84 + 50 * count
    }
}

/// Welds vertices with identical coordinates (-0 and +0 are the same).
#[derive(Default)]
struct Welder {
    surface: Surface,
    seen: HashMap<[u64; 3], u32>,
}

impl Welder {
    fn vertex(&mut self, p: DVec3) -> u32 {
        let key = [p.x, p.y, p.z].map(|c| if c == 0.0 { 0 } else { c.to_bits() });
        let vertices = &mut self.surface.vertices;
        *self.seen.entry(key).or_insert_with(|| {
            vertices.push(p);
            (vertices.len() - 1) as u32
        })
    }

    fn triangle(&mut self, corners: [DVec3; 3]) {
        let t = corners.map(|p| self.vertex(p));
        self.surface.triangles.push(t);
    }
}

fn read_binary(bytes: &[u8]) -> Result<Surface, String> {
    if bytes.len() < 84 {
        return Err(format!(
            "binary STL: the file has {} bytes, but a binary STL has at least 84 (80-byte \
             header and triangle count)",
            bytes.len()
        ));
    }
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let expected = 84 + 50 * count;
    if bytes.len() as u64 != expected {
        return Err(format!(
            "binary STL: the header announces {count} triangles, which take {expected} bytes, \
             but the file has {} bytes",
            bytes.len()
        ));
    }
    let mut welder = Welder::default();
    welder.surface.triangles.reserve(count as usize);
    for record in bytes[84..].chunks_exact(50) {
        let f = |i: usize| {
            let o = 12 + 4 * i;
            f32::from_le_bytes([record[o], record[o + 1], record[o + 2], record[o + 3]]) as f64
        };
        let p = |k: usize| DVec3::new(f(3 * k), f(3 * k + 1), f(3 * k + 2));
        welder.triangle([p(0), p(1), p(2)]);
    }
    Ok(welder.surface)
}

/// Whitespace-separated words with their 1-based line numbers.
struct Words<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: std::str::SplitAsciiWhitespace<'a>,
    line: usize,
}

impl<'a> Words<'a> {
    fn new(text: &'a str) -> Self {
        Words {
            lines: text.lines().enumerate(),
            current: "".split_ascii_whitespace(),
            line: 0,
        }
    }

    fn next(&mut self) -> Option<(&'a str, usize)> {
        loop {
            if let Some(w) = self.current.next() {
                return Some((w, self.line));
            }
            let (i, line) = self.lines.next()?;
            self.line = i + 1;
            self.current = line.split_ascii_whitespace();
        }
    }

    fn expect(&mut self, keyword: &str) -> Result<usize, String> {
        match self.next() {
            Some((w, line)) if w.eq_ignore_ascii_case(keyword) => Ok(line),
            Some((w, line)) => Err(format!("line {line}: expected '{keyword}', found '{w}'")),
            None => Err(format!("unexpected end of file, expected '{keyword}'")),
        }
    }

    fn number(&mut self) -> Result<f64, String> {
        match self.next() {
            Some((w, line)) => w
                .parse::<f64>()
                .map_err(|_| format!("line {line}: expected a number, found '{w}'")),
            None => Err("unexpected end of file, expected a number".into()),
        }
    }

    /// Skips the rest of the current line (solid names may contain spaces).
    fn skip_line(&mut self) {
        self.current = "".split_ascii_whitespace();
    }
}

fn read_ascii(text: &str) -> Result<Surface, String> {
    let mut words = Words::new(text);
    let mut welder = Welder::default();
    let mut solids = 0;
    while let Some((word, line)) = words.next() {
        if !word.eq_ignore_ascii_case("solid") {
            return Err(format!("line {line}: expected 'solid', found '{word}'"));
        }
        solids += 1;
        words.skip_line();
        loop {
            let Some((word, line)) = words.next() else {
                return Err("unexpected end of file, expected 'endsolid'".into());
            };
            if word.eq_ignore_ascii_case("endsolid") {
                words.skip_line();
                break;
            }
            if !word.eq_ignore_ascii_case("facet") {
                return Err(format!(
                    "line {line}: expected 'facet' or 'endsolid', found '{word}'"
                ));
            }
            words.expect("normal")?;
            for _ in 0..3 {
                words.number()?;
            }
            words.expect("outer")?;
            words.expect("loop")?;
            let mut corners = Vec::with_capacity(3);
            let end_line = loop {
                match words.next() {
                    Some((w, _)) if w.eq_ignore_ascii_case("vertex") => {
                        let (x, y, z) = (words.number()?, words.number()?, words.number()?);
                        corners.push(DVec3::new(x, y, z));
                    }
                    Some((w, line)) if w.eq_ignore_ascii_case("endloop") => break line,
                    Some((w, line)) => {
                        return Err(format!(
                            "line {line}: expected 'vertex' or 'endloop', found '{w}'"
                        ));
                    }
                    None => return Err("unexpected end of file, expected 'endloop'".into()),
                }
            };
            if corners.len() < 3 {
                return Err(format!(
                    "line {end_line}: a facet has {} vertices, it needs 3",
                    corners.len()
                ));
            }
            // Facets are triangles; fan-triangulate the rare polygon.
            for k in 1..corners.len() - 1 {
                welder.triangle([corners[0], corners[k], corners[k + 1]]);
            }
            words.expect("endfacet")?;
        }
    }
    if solids == 0 {
        return Err("no 'solid' found".into());
    }
    Ok(welder.surface)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TET: &str = "solid tet with a long name
  facet normal 0 0 -1
    outer loop
      vertex 0 0 0
      vertex 0 1 0
      vertex 1 0 0
    endloop
  endfacet
  facet normal 0 -1 0
    outer loop
      vertex 0 0 0
      vertex 1 0 0
      vertex 0 0 1
    endloop
  endfacet
  facet normal -1 0 0
    outer loop
      vertex 0 0 0
      vertex 0 0 1
      vertex 0 1 0
    endloop
  endfacet
  facet normal 1 1 1
    outer loop
      vertex 1 0 0
      vertex 0 1 0
      vertex 0 0 1
    endloop
  endfacet
endsolid tet
";

    fn path() -> &'static Path {
        Path::new("test.stl")
    }

    fn binary(header: &[u8], triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut bytes = vec![0u8; 80];
        bytes[..header.len()].copy_from_slice(header);
        bytes.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            bytes.extend([0u8; 12]);
            for p in t {
                for c in p {
                    bytes.extend(c.to_le_bytes());
                }
            }
            bytes.extend([0u8; 2]);
        }
        bytes
    }

    const TET_F32: [[[f32; 3]; 3]; 4] = [
        [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    ];

    #[test]
    fn ascii_tetrahedron_is_welded_and_closed() {
        let s = read(path(), TET.as_bytes()).unwrap();
        assert_eq!(s.vertices.len(), 4);
        assert_eq!(s.triangles.len(), 4);
        s.validate().unwrap();
        assert!(s.signed_volume() > 0.0);
    }

    #[test]
    fn binary_tetrahedron() {
        let s = read(path(), &binary(b"binary tet", &TET_F32)).unwrap();
        assert_eq!((s.vertices.len(), s.triangles.len()), (4, 4));
        s.validate().unwrap();
        // A binary header starting with "solid" is still read as binary.
        let s = read(path(), &binary(b"solid but binary", &TET_F32)).unwrap();
        assert_eq!(s.triangles.len(), 4);
    }

    #[test]
    fn binary_size_mismatch() {
        let mut bytes = binary(b"x", &TET_F32);
        bytes.pop();
        let e = read(path(), &bytes).unwrap_err().to_string();
        assert!(
            e.contains("announces 4 triangles, which take 284 bytes, but the file has 283"),
            "{e}"
        );
        let e = read(path(), b"tiny").unwrap_err().to_string();
        assert!(e.contains("at least 84"), "{e}");
    }

    #[test]
    fn malformed_ascii() {
        let bad = TET.replace(
            "vertex 0 1 0\n      vertex 1 0 0",
            "vertex 0 1 zero\n vertex 1 0 0",
        );
        let e = read(path(), bad.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("line 5: expected a number, found 'zero'"), "{e}");
        let e = read(
            path(),
            b"solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("unexpected end of file"), "{e}");
        let e = read(path(), b"solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n endloop\n endfacet\nendsolid\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 5: a facet has 1 vertices"), "{e}");
        let e = read(path(), b"solid x\n facet normal 0 0 1\n inner loop\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3: expected 'outer', found 'inner'"), "{e}");
    }

    #[test]
    fn several_solids_and_signed_zero() {
        let text = format!("{TET}{}", TET.replace("vertex 0 0 0", "vertex -0 0 -0"));
        let s = read(path(), text.as_bytes()).unwrap();
        assert_eq!(s.vertices.len(), 4);
        assert_eq!(s.triangles.len(), 8);
    }
}
