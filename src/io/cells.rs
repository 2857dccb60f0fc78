//! What the mesh readers share: the cells of a file before they become a [`Mesh`], and a
//! cursor over the bytes that reads text tokens and little-endian binary values with errors
//! that say where the file went wrong.

use std::str::FromStr;

use glam::DVec3;

use crate::mesh::{BoundaryFacets, Mesh, Region, TetMesh, TriMesh};

/// A block of cells of one kind, as read from a file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CellBlock {
    /// Vertices per cell: 2 (line), 3 (triangle) or 4 (tetrahedron).
    pub nodes_per_cell: usize,
    /// 0-based vertex indices, `nodes_per_cell` per cell.
    pub nodes: Vec<u32>,
    /// One tag per cell (0 when the file has none).
    pub tags: Vec<u32>,
}

/// Points and cell blocks of a mesh file, with the names the file gives to tags.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    pub points: Vec<DVec3>,
    pub blocks: Vec<CellBlock>,
    /// `(dimension, tag, name)`, e.g. from Gmsh physical names.
    pub names: Vec<(usize, u32, String)>,
}

/// A mesh read from a file: triangles in the plane or tetrahedra.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyMesh {
    Tri(TriMesh),
    Tet(TetMesh),
}

impl MeshData {
    /// Adds `cells` of `nodes_per_cell` vertices with `tags`, merging with a block of the same
    /// kind.
    pub fn push(&mut self, nodes_per_cell: usize, nodes: &[u32], tags: &[u32]) {
        match self
            .blocks
            .iter_mut()
            .find(|b| b.nodes_per_cell == nodes_per_cell)
        {
            Some(block) => {
                block.nodes.extend_from_slice(nodes);
                block.tags.extend_from_slice(tags);
            }
            None => self.blocks.push(CellBlock {
                nodes_per_cell,
                nodes: nodes.to_vec(),
                tags: tags.to_vec(),
            }),
        }
    }

    /// The tetrahedra (or, without them, the triangles, which must lie in a plane z = const)
    /// as a mesh; the cells one dimension lower become its boundary facets. Cell tags 1 and 2
    /// are the interior and the exterior; with other tags every cell is interior.
    pub fn into_mesh(self) -> Result<AnyMesh, String> {
        let has = |n: usize| {
            self.blocks
                .iter()
                .any(|b| b.nodes_per_cell == n && !b.tags.is_empty())
        };
        if has(4) {
            Ok(AnyMesh::Tet(self.build::<4>()?))
        } else if has(3) {
            let (lo, hi) = self.bounds();
            let extent = (hi - lo).max_element().max(f64::MIN_POSITIVE);
            if (hi.z - lo.z) > 1e-12 * extent {
                return Err(format!(
                    "the triangles are not in a plane z = const (z spans [{}, {}]); only planar \
                     triangle meshes and tetrahedral meshes can be checked",
                    lo.z, hi.z
                ));
            }
            Ok(AnyMesh::Tri(self.build::<3>()?))
        } else {
            Err("the file has no triangles or tetrahedra".into())
        }
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        self.points
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    }

    fn build<const N: usize>(self) -> Result<Mesh<N>, String> {
        let n = self.points.len();
        let check = |nodes: &[u32], what: &str| match nodes.iter().find(|&&v| v as usize >= n) {
            Some(v) => Err(format!(
                "a {what} refers to vertex {} but there are {n} vertices",
                *v as u64 + 1
            )),
            None => Ok(()),
        };
        let mut mesh = Mesh::<N> {
            vertices: self.points,
            ..Mesh::default()
        };
        let mut cell_tags: Vec<u32> = Vec::new();
        for block in self.blocks {
            if block.nodes_per_cell == N {
                check(&block.nodes, "cell")?;
                mesh.elements.extend(
                    block
                        .nodes
                        .chunks_exact(N)
                        .map(|c| std::array::from_fn(|i| c[i])),
                );
                cell_tags.extend_from_slice(&block.tags);
            } else if block.nodes_per_cell == N - 1 {
                check(&block.nodes, "boundary facet")?;
                mesh.boundary.indices.extend_from_slice(&block.nodes);
                mesh.boundary.tags.extend_from_slice(&block.tags);
            }
        }
        let two_regions = cell_tags.iter().all(|&t| t == 1 || t == 2);
        mesh.regions = cell_tags
            .iter()
            .map(|&t| {
                if two_regions && t == 2 {
                    Region::Exterior
                } else {
                    Region::Interior
                }
            })
            .collect();
        let mut tags = mesh.boundary.tags.clone();
        tags.sort_unstable();
        tags.dedup();
        mesh.boundary.names = tags
            .into_iter()
            .map(|t| {
                let name = self
                    .names
                    .iter()
                    .find(|(d, tag, _)| *d == N - 2 && *tag == t)
                    .map_or_else(|| format!("boundary_{t}"), |(_, _, name)| name.clone());
                (t, name)
            })
            .collect();
        if mesh.boundary.names.is_empty() {
            mesh.boundary = BoundaryFacets::default();
        }
        Ok(mesh)
    }
}

/// VTK cell types the readers keep, with their corner count: line, triangle, tetrahedron and
/// their quadratic forms (corners first).
fn vtk_corners(cell_type: u8) -> Option<usize> {
    match cell_type {
        3 | 21 => Some(2),
        5 | 22 => Some(3),
        10 | 24 => Some(4),
        _ => None,
    }
}

/// Cells of a VTK file (`.vtk` or `.vtu`): `offsets[i]` is where cell i ends in
/// `connectivity`. The tag of a cell is its `region` value, else its `boundary` value, else
/// the first other integer cell array (`gmsh:physical`, `medit:ref`...), else 0.
pub fn from_vtk_cells(
    points: Vec<DVec3>,
    offsets: &[u64],
    connectivity: &[u64],
    types: &[u8],
    arrays: &[(String, Vec<f64>)],
) -> Result<MeshData, String> {
    if offsets.len() != types.len() {
        return Err(format!(
            "{} cell offsets but {} cell types",
            offsets.len(),
            types.len()
        ));
    }
    let cells = types.len();
    if let Some((name, _)) = arrays.iter().find(|(_, a)| a.len() != cells) {
        return Err(format!("cell array '{name}' does not have {cells} values"));
    }
    let array = |name: &str| arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a);
    let region = array("region");
    let boundary = array("boundary");
    let other = arrays
        .iter()
        .find(|(n, _)| n != "region" && n != "boundary")
        .map(|(_, a)| a);
    let n = points.len();
    let mut data = MeshData {
        points,
        ..MeshData::default()
    };
    let mut start = 0u64;
    let mut nodes = Vec::new();
    for (i, (&end, &cell_type)) in offsets.iter().zip(types).enumerate() {
        if end < start || end as usize > connectivity.len() {
            return Err(format!(
                "cell {i} has offset {end} outside the connectivity"
            ));
        }
        let cell = &connectivity[start as usize..end as usize];
        start = end;
        let Some(corners) = vtk_corners(cell_type) else {
            continue;
        };
        if cell.len() < corners {
            return Err(format!(
                "cell {i} of type {cell_type} has {} vertices",
                cell.len()
            ));
        }
        nodes.clear();
        for &v in &cell[..corners] {
            if v as usize >= n {
                return Err(format!(
                    "cell {i} refers to vertex {v} but there are {n} vertices"
                ));
            }
            nodes.push(v as u32);
        }
        let value = |a: Option<&Vec<f64>>| a.map_or(0.0, |a| a[i]);
        let tag = [value(region), value(boundary), value(other)]
            .into_iter()
            .find(|&t| t != 0.0)
            .unwrap_or(0.0);
        data.push(corners, &nodes, &[tag.abs() as u32]);
    }
    Ok(data)
}

/// A position in the bytes of a file.
pub struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Cursor { bytes, at: 0 }
    }

    /// The 1-based line of the current position, for error messages.
    pub fn line_number(&self) -> usize {
        1 + self.bytes[..self.at.min(self.bytes.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    }

    /// An error message at the current line.
    pub fn error(&self, message: impl std::fmt::Display) -> String {
        format!("line {}: {message}", self.line_number())
    }

    pub fn at_end(&self) -> bool {
        self.at >= self.bytes.len()
    }

    fn skip_space(&mut self) {
        while self.at < self.bytes.len() && self.bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
    }

    /// The next whitespace-separated token, if any.
    pub fn token(&mut self) -> Option<&'a str> {
        self.skip_space();
        let start = self.at;
        while self.at < self.bytes.len() && !self.bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        (self.at > start)
            .then(|| std::str::from_utf8(&self.bytes[start..self.at]).ok())
            .flatten()
    }

    /// The next token parsed as `T`, naming `what` when it is missing or malformed.
    pub fn parse<T: FromStr>(&mut self, what: &str) -> Result<T, String> {
        match self.token() {
            Some(t) => t
                .parse()
                .map_err(|_| self.error(format!("expected {what}, found '{t}'"))),
            None => Err(self.error(format!("the file ends where {what} was expected"))),
        }
    }

    /// A count that must not exceed what `limit` bytes could describe (guards allocations
    /// against corrupt headers).
    pub fn count(&mut self, what: &str, limit: usize) -> Result<usize, String> {
        let n: usize = self.parse(what)?;
        self.bounded(n, what, limit)
    }

    /// `n` when it does not exceed `limit`, else an error naming `what`.
    pub fn bounded(&self, n: usize, what: &str, limit: usize) -> Result<usize, String> {
        if n > limit {
            Err(self.error(format!("{what} {n} is larger than the file allows")))
        } else {
            Ok(n)
        }
    }

    /// Skips to the start of the next line.
    pub fn next_line(&mut self) {
        while self.at < self.bytes.len() && self.bytes[self.at] != b'\n' {
            self.at += 1;
        }
        self.at = (self.at + 1).min(self.bytes.len());
    }

    /// The rest of the current line, without its end.
    pub fn rest_of_line(&mut self) -> &'a str {
        let start = self.at;
        self.next_line();
        std::str::from_utf8(&self.bytes[start..self.at])
            .unwrap_or("")
            .trim_end()
    }

    /// Skips one line end (the newline between a text header and binary data).
    pub fn skip_newline(&mut self) {
        if self.bytes.get(self.at) == Some(&b'\r') {
            self.at += 1;
        }
        if self.bytes.get(self.at) == Some(&b'\n') {
            self.at += 1;
        }
    }

    /// Bytes left from the current position.
    pub fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.at)
    }

    /// The next `n` raw bytes.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if self.remaining() < n {
            return Err(self.error(format!("the file ends inside {what}")));
        }
        let out = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(out)
    }

    pub fn u64_le(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }

    pub fn i32_le(&mut self, what: &str) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }

    pub fn f64_le(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
}

/// 0-based index of a 1-based vertex number read from a file.
pub fn one_based(v: u64, cursor: &Cursor) -> Result<u32, String> {
    if v == 0 || v > u32::MAX as u64 {
        Err(cursor.error(format!("vertex number {v} is out of range")))
    } else {
        Ok((v - 1) as u32)
    }
}

/// A point with finite coordinates, else an error at the cursor.
pub fn finite_point(p: DVec3, cursor: &Cursor) -> Result<DVec3, String> {
    if p.is_finite() {
        Ok(p)
    } else {
        Err(cursor.error(format!("vertex ({}, {}, {}) is not finite", p.x, p.y, p.z)))
    }
}

/// A point with finite coordinates, else an error naming vertex `i` (0-based).
pub fn finite_point_at(p: DVec3, i: usize) -> Result<DVec3, String> {
    if p.is_finite() {
        Ok(p)
    } else {
        Err(format!(
            "vertex {i} ({}, {}, {}) is not finite",
            p.x, p.y, p.z
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cursor_reports_lines() {
        let mut c = Cursor::new(b"1 2\nx\n");
        assert_eq!(c.parse::<u32>("a").unwrap(), 1);
        assert_eq!(c.parse::<u32>("b").unwrap(), 2);
        assert_eq!(
            c.parse::<u32>("c").unwrap_err(),
            "line 2: expected c, found 'x'"
        );
        assert!(c.parse::<u32>("d").unwrap_err().contains("ends where d"));
        let mut c = Cursor::new(&[1, 0, 0]);
        assert!(
            c.u64_le("the count")
                .unwrap_err()
                .contains("ends inside the count")
        );
    }

    #[test]
    fn cells_become_a_mesh_with_facets() {
        let mut data = MeshData {
            points: vec![DVec3::ZERO, DVec3::X, DVec3::Y],
            ..MeshData::default()
        };
        data.push(3, &[0, 1, 2], &[1]);
        data.push(2, &[0, 1, 1, 2], &[5, 6]);
        data.names.push((1, 5, "bottom".into()));
        let AnyMesh::Tri(mesh) = data.clone().into_mesh().unwrap() else {
            panic!("expected triangles")
        };
        assert_eq!(mesh.elements, [[0, 1, 2]]);
        assert_eq!(mesh.regions, [Region::Interior]);
        assert_eq!(
            mesh.boundary_groups(),
            [(5, "bottom".to_owned()), (6, "boundary_6".to_owned())]
        );
        data.points[2].z = 1.0;
        assert!(data.into_mesh().unwrap_err().contains("not in a plane"));
        let mut bad = MeshData {
            points: vec![DVec3::ZERO],
            ..MeshData::default()
        };
        bad.push(4, &[0, 1, 2, 3], &[1]);
        assert!(bad.into_mesh().unwrap_err().contains("refers to vertex 2"));
    }
}
