//! TetGen / Triangle `.node` + `.ele` reader: the points, then the triangles or tetrahedra
//! with their first regional attribute as tag. Also reads the point list that Triangle's
//! `.poly` starts with.

use glam::DVec3;

use super::cells::{Cursor, MeshData, finite_point};

/// The points of a `.node` file and the number its first point has (0 or 1), which the
/// `.ele` and `.poly` files use too.
pub struct Nodes {
    pub points: Vec<DVec3>,
    pub first: u64,
}

/// The bytes with `#` comments blanked out, as both formats allow them anywhere.
pub fn without_comments(bytes: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    let mut comment = false;
    for b in &mut out {
        if *b == b'\n' {
            comment = false;
        } else if *b == b'#' {
            comment = true;
        }
        if comment {
            *b = b' ';
        }
    }
    out
}

/// Reads the point block: `count dimension attributes markers`, then one line per point.
pub fn read_points(c: &mut Cursor, limit: usize) -> Result<Nodes, String> {
    let n = c.count("the number of points", limit)?;
    let dim: usize = c.parse("the dimension")?;
    if dim != 2 && dim != 3 {
        return Err(c.error(format!("dimension {dim} (expected 2 or 3)")));
    }
    let attributes = c.count("the number of attributes", limit)?;
    let markers = c.count("the number of boundary markers", 1)?;
    let mut points = Vec::with_capacity(n);
    let mut first = 0;
    for i in 0..n {
        let number: u64 = c.parse("a point number")?;
        if i == 0 {
            if number > 1 {
                return Err(c.error(format!("the first point is number {number} (0 or 1)")));
            }
            first = number;
        } else if number != first + i as u64 {
            return Err(c.error(format!(
                "point number {number} where {} was expected",
                first + i as u64
            )));
        }
        let mut p = DVec3::ZERO;
        for k in 0..dim {
            p[k] = c.parse("a coordinate")?;
        }
        for _ in 0..attributes + markers {
            c.parse::<f64>("a point attribute or marker")?;
        }
        points.push(finite_point(p, c)?);
    }
    Ok(Nodes { points, first })
}

/// Reads a `.node` file.
pub fn read_nodes(bytes: &[u8]) -> Result<Nodes, String> {
    let bytes = without_comments(bytes);
    let mut c = Cursor::new(&bytes);
    let nodes = read_points(&mut c, bytes.len())?;
    if nodes.points.is_empty() {
        return Err("the file has no points".into());
    }
    Ok(nodes)
}

/// The 0-based index of point `number`, checked against the point count.
pub fn point_index(number: u64, nodes: &Nodes, c: &Cursor) -> Result<u32, String> {
    match number.checked_sub(nodes.first) {
        Some(i) if (i as usize) < nodes.points.len() => Ok(i as u32),
        _ => Err(c.error(format!(
            "point {number} does not exist (points are numbered {} to {})",
            nodes.first,
            nodes.first + nodes.points.len() as u64 - 1
        ))),
    }
}

/// Reads a `.ele` file: `count nodes_per_element attributes`, then one element per line
/// (second-order elements keep their corners). The first attribute, if any, is the tag.
pub fn read_elements(bytes: &[u8], nodes: Nodes) -> Result<MeshData, String> {
    let bytes = without_comments(bytes);
    let mut c = Cursor::new(&bytes);
    let n = c.count("the number of elements", bytes.len())?;
    let per = c.count("the nodes per element", 10)?;
    let corners = match per {
        3 | 6 => 3,
        4 | 10 => 4,
        _ => return Err(c.error(format!("{per} nodes per element (expected 3, 4, 6 or 10)"))),
    };
    let attributes = c.count("the number of attributes", bytes.len())?;
    let mut cells = Vec::with_capacity(n * corners);
    let mut tags = Vec::with_capacity(n);
    for _ in 0..n {
        c.parse::<u64>("an element number")?;
        for k in 0..per {
            let v = point_index(c.parse("a point number")?, &nodes, &c)?;
            if k < corners {
                cells.push(v);
            }
        }
        let mut tag = 0;
        for k in 0..attributes {
            let a: f64 = c.parse("an element attribute")?;
            if k == 0 {
                tag = a.abs() as u32;
            }
        }
        tags.push(tag);
    }
    let mut data = MeshData {
        points: nodes.points,
        ..MeshData::default()
    };
    data.push(corners, &cells, &tags);
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::cells::AnyMesh;

    #[test]
    fn reads_tetgen_files() {
        let node = b"# a tetrahedron\n4 3 0 1\n1 0 0 0 1\n2 1 0 0 1\n3 0 1 0 1 # c\n4 0 0 1 0\n";
        let ele = b"1 4 1\n1 1 2 3 4 2\n";
        let AnyMesh::Tet(mesh) = read_elements(ele, read_nodes(node).unwrap())
            .unwrap()
            .into_mesh()
            .unwrap()
        else {
            panic!("expected tetrahedra")
        };
        assert_eq!(mesh.elements, [[0, 1, 2, 3]]);
        assert_eq!(mesh.vertices[3], DVec3::Z);
        assert_eq!(mesh.regions, [crate::mesh::Region::Exterior]);
        // Triangle: 2D, numbered from 0.
        let node = b"3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n";
        let ele = b"1 3 0\n0 0 1 2\n";
        let data = read_elements(ele, read_nodes(node).unwrap()).unwrap();
        assert!(matches!(data.into_mesh().unwrap(), AnyMesh::Tri(_)));
        for (node, ele, expected) in [
            (&b"2 4 0 0\n"[..], &b""[..], "dimension 4"),
            (b"2 2 0 0\n1 0 0\n3 1 1\n", b"", "point number 3 where 2"),
            (
                b"1 2 0 0\n1 0 0\n",
                b"1 3 0\n1 1 2 3\n",
                "point 2 does not exist",
            ),
            (b"1 2 0 0\n1 0 0\n", b"1 5 0\n", "5 nodes per element"),
            (b"1 2 0 0\n1 0\n", b"", "ends where a coordinate"),
        ] {
            let error = read_nodes(node)
                .and_then(|n| read_elements(ele, n))
                .unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
    }
}
