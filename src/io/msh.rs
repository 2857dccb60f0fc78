//! Gmsh MSH: a 4.1 writer (ASCII or binary) and a reader of 2.2 and 4.1, ASCII and binary.
//!
//! The writer makes one geometric entity per cell group (a surface per region for triangles, a
//! volume for tetrahedra) and one per boundary group (curves in 2D, surfaces in 3D), each with
//! the bounding box of its elements and a physical group of the same tag and name
//! (`interior`, `exterior`; `interface`…, `box`). All nodes go in one block attached to the
//! first cell entity. Node tags are the vertex indices + 1, element tags the element indices
//! + 1, then the boundary facets after them, so they match the order of the other formats.

use std::io::{self, Write};

use glam::DVec3;

use super::cells::{Cursor, MeshData, finite_point};
use super::medit::{Text, check_mesh};
use crate::mesh::Mesh;

/// Numbers in the text or in the binary form of MSH 4.1 (`size_t` = 8 bytes, `int` = 4).
struct Out<'w> {
    text: Text<'w>,
    binary: bool,
    /// No value on the current ASCII line yet.
    fresh: bool,
}

impl Out<'_> {
    fn sep(&mut self) {
        if !self.fresh {
            self.text.space();
        }
        self.fresh = false;
    }
    fn size(&mut self, v: u64) -> &mut Self {
        if self.binary {
            self.text.raw(&v.to_le_bytes());
        } else {
            self.sep();
            self.text.uint(v);
        }
        self
    }
    fn int(&mut self, v: u32) -> &mut Self {
        if self.binary {
            self.text.raw(&(v as i32).to_le_bytes());
        } else {
            self.sep();
            self.text.uint(v as u64);
        }
        self
    }
    fn double(&mut self, v: f64) -> &mut Self {
        if self.binary {
            self.text.raw(&v.to_le_bytes());
        } else {
            self.sep();
            self.text.float(v);
        }
        self
    }
    /// Ends an ASCII line; in binary, values simply follow each other.
    fn end(&mut self) -> io::Result<()> {
        self.fresh = true;
        if self.binary {
            self.text.spill()
        } else {
            self.text.end_line()
        }
    }
    /// Closes a section whose body may be binary.
    fn section_end(&mut self, name: &str) -> io::Result<()> {
        if self.binary {
            self.text.str("\n");
        }
        self.text.str("$End").str(name).str("\n");
        self.fresh = true;
        self.text.spill()
    }
}

/// One entity: its dimension, tag (= physical tag), element count and bounding box.
struct Entity {
    dim: u32,
    tag: u32,
    count: u64,
    lo: DVec3,
    hi: DVec3,
}

fn entities<'a>(
    dim: u32,
    groups: &[(u32, String)],
    items: impl Iterator<Item = (u32, &'a [u32])>,
    vertices: &[DVec3],
) -> Vec<Entity> {
    let mut out: Vec<Entity> = groups
        .iter()
        .map(|&(tag, _)| Entity {
            dim,
            tag,
            count: 0,
            lo: DVec3::INFINITY,
            hi: DVec3::NEG_INFINITY,
        })
        .collect();
    for (tag, nodes) in items {
        if let Some(e) = out.iter_mut().find(|e| e.tag == tag) {
            e.count += 1;
            for &v in nodes {
                let p = vertices[v as usize];
                e.lo = e.lo.min(p);
                e.hi = e.hi.max(p);
            }
        }
    }
    out
}

/// Writes `mesh` as Gmsh 4.1, ASCII or binary: element type 2 (triangle) or 4 (tetrahedron),
/// boundary facets as type 1 (line) or 2 (triangle).
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>, binary: bool) -> io::Result<()> {
    check_mesh(mesh)?;
    let dim = (N - 1) as u32;
    let (cell_type, facet_type) = if N == 3 { (2, 1) } else { (4, 2) };
    let cell_groups = mesh.cell_groups();
    let boundary_groups = mesh.boundary_groups();
    let cells = entities(
        dim,
        &cell_groups,
        mesh.cell_tags().zip(mesh.elements.iter().map(|e| &e[..])),
        &mesh.vertices,
    );
    let facets = entities(
        dim - 1,
        &boundary_groups,
        mesh.facets().map(|(f, t)| (t, f)),
        &mesh.vertices,
    );

    let mut out = Out {
        text: Text::new(w),
        binary,
        fresh: true,
    };
    out.text.str(if binary {
        "$MeshFormat\n4.1 1 8\n"
    } else {
        "$MeshFormat\n4.1 0 8\n"
    });
    if binary {
        out.text.raw(&1i32.to_le_bytes()).str("\n");
    }
    out.text.str("$EndMeshFormat\n$PhysicalNames\n");
    out.text
        .uint((cell_groups.len() + boundary_groups.len()) as u64);
    out.text.end_line()?;
    for (d, groups) in [(dim - 1, &boundary_groups), (dim, &cell_groups)] {
        for (tag, name) in groups.iter() {
            out.text.uint(d as u64).space().uint(*tag as u64);
            out.text.str(" \"").str(name).str("\"");
            out.text.end_line()?;
        }
    }
    out.text.str("$EndPhysicalNames\n$Entities\n");

    // numPoints numCurves numSurfaces numVolumes, then per entity: tag box(6)
    // numPhysicalTags physicalTag numBoundingEntities.
    let mut per_dim = [0u64; 4];
    per_dim[dim as usize] = cells.len() as u64;
    per_dim[dim as usize - 1] = facets.len() as u64;
    for n in per_dim {
        out.size(n);
    }
    out.end()?;
    for e in facets.iter().chain(&cells) {
        out.int(e.tag);
        for c in [e.lo.x, e.lo.y, e.lo.z, e.hi.x, e.hi.y, e.hi.z] {
            out.double(c);
        }
        out.size(1).int(e.tag).size(0);
        out.end()?;
    }
    out.section_end("Entities")?;

    // numEntityBlocks numNodes minNodeTag maxNodeTag; entityDim entityTag parametric
    // numNodesInBlock; the tags, then the coordinates.
    let nodes = mesh.vertices.len() as u64;
    out.text.str("$Nodes\n");
    match cells.first() {
        Some(first) if nodes > 0 => {
            out.size(1).size(nodes).size(1).size(nodes);
            out.end()?;
            out.int(dim).int(first.tag).int(0).size(nodes);
            out.end()?;
            for tag in 1..=nodes {
                out.size(tag);
                out.end()?;
            }
            for v in &mesh.vertices {
                out.double(v.x).double(v.y).double(v.z);
                out.end()?;
            }
        }
        // No element, hence no entity to hold nodes.
        _ => {
            out.size(0).size(0).size(0).size(0);
            out.end()?;
        }
    }
    out.section_end("Nodes")?;

    // numEntityBlocks numElements minElementTag maxElementTag; entityDim entityTag
    // elementType numElementsInBlock; elementTag nodeTag...
    let total = (mesh.elements.len() + mesh.facet_count()) as u64;
    out.text.str("$Elements\n");
    out.size((cells.len() + facets.len()) as u64).size(total);
    if total > 0 {
        out.size(1).size(total);
    } else {
        out.size(0).size(0);
    }
    out.end()?;
    for e in &cells {
        out.int(e.dim).int(e.tag).int(cell_type).size(e.count);
        out.end()?;
        for (i, (element, t)) in mesh.elements.iter().zip(mesh.cell_tags()).enumerate() {
            if t == e.tag {
                out.size(i as u64 + 1);
                for &v in element {
                    out.size(v as u64 + 1);
                }
                out.end()?;
            }
        }
    }
    let first_facet = mesh.elements.len() as u64 + 1;
    for e in &facets {
        out.int(e.dim).int(e.tag).int(facet_type).size(e.count);
        out.end()?;
        for (i, (facet, t)) in mesh.facets().enumerate() {
            if t == e.tag {
                out.size(first_facet + i as u64);
                for &v in facet {
                    out.size(v as u64 + 1);
                }
                out.end()?;
            }
        }
    }
    out.section_end("Elements")?;
    out.text.finish()
}

/// Nodes per element of the Gmsh element types the reader keeps (line, triangle,
/// tetrahedron); points (15) and other types are skipped.
fn kept_nodes(element_type: u32) -> Option<usize> {
    match element_type {
        1 => Some(2),
        2 => Some(3),
        4 => Some(4),
        _ => None,
    }
}

/// Nodes per element of every first- and second-order type, to skip the ones not kept.
fn type_nodes(element_type: u32) -> Option<usize> {
    Some(match element_type {
        15 => 1,
        1 => 2,
        2 | 8 => 3,
        3 | 4 => 4,
        7 => 5,
        6 | 9 => 6,
        5 | 16 => 8,
        10 | 14 => 9,
        11 => 10,
        12 => 27,
        13 => 18,
        17 => 20,
        _ => return None,
    })
}

/// Reads a Gmsh 2.2 or 4.1 file, ASCII or binary. Lines, triangles and tetrahedra are kept
/// with their physical tag (2.2: the first tag; 4.1: the entity's first physical tag, else
/// the entity tag); other elements are skipped.
pub fn read(bytes: &[u8]) -> Result<MeshData, String> {
    let mut c = Cursor::new(bytes);
    let mut data = MeshData::default();
    let mut version = None;
    let mut binary = false;
    // Node tag -> index, and 4.1 entity (dim, tag) -> physical tag.
    let mut node_index: rustc_hash::FxHashMap<u64, u32> = Default::default();
    let mut physical: rustc_hash::FxHashMap<(u32, i32), u32> = Default::default();
    let limit = bytes.len();
    while let Some(token) = c.token() {
        let Some(section) = token.strip_prefix('$') else {
            return Err(c.error(format!("expected a $Section, found '{token}'")));
        };
        c.next_line();
        match section {
            "MeshFormat" => {
                let v: String = c.parse("the format version")?;
                let file_type: u32 = c.parse("the file type (0 ASCII, 1 binary)")?;
                let size: u32 = c.parse("the data size")?;
                version = Some(match v.as_str() {
                    "2.2" | "2.1" | "2" => 2,
                    "4.1" => 4,
                    other => {
                        return Err(
                            c.error(format!("MSH version {other} is not supported (2.2 or 4.1)"))
                        );
                    }
                });
                binary = file_type == 1;
                if binary {
                    if size != 8 {
                        return Err(c.error(format!("data size {size} is not supported (8)")));
                    }
                    c.next_line();
                    if c.i32_le("the endianness mark")? != 1 {
                        return Err(c.error("the binary file is not little-endian"));
                    }
                }
            }
            "PhysicalNames" => {
                let n = c.count("the number of physical names", limit)?;
                for _ in 0..n {
                    let dim: usize = c.parse("a physical dimension")?;
                    let tag: u32 = c.parse("a physical tag")?;
                    let name = c.rest_of_line().trim().trim_matches('"').to_owned();
                    data.names.push((dim, tag, name));
                }
            }
            "Entities" if version == Some(4) => {
                read_entities(&mut c, binary, &mut physical, limit)?;
            }
            "Nodes" => {
                let v = version.ok_or_else(|| c.error("$Nodes before $MeshFormat"))?;
                read_nodes(&mut c, v, binary, &mut data, &mut node_index, limit)?;
            }
            "Elements" => {
                let v = version.ok_or_else(|| c.error("$Elements before $MeshFormat"))?;
                read_elements(&mut c, v, binary, &mut data, &node_index, &physical, limit)?;
            }
            _ => {}
        }
        // Skip to the end of the section (binary data may hold anything but the marker).
        let end = format!("$End{section}");
        loop {
            match c.token() {
                Some(t) if t == end => break,
                Some(_) => c.next_line(),
                None => return Err(c.error(format!("the file ends before {end}"))),
            }
        }
    }
    if version.is_none() {
        return Err("no $MeshFormat section: not a Gmsh file".into());
    }
    Ok(data)
}

/// Reads a number that is a `size_t` in binary files.
fn size(c: &mut Cursor, binary: bool, what: &str) -> Result<u64, String> {
    if binary {
        c.u64_le(what)
    } else {
        c.parse(what)
    }
}

fn int(c: &mut Cursor, binary: bool, what: &str) -> Result<i32, String> {
    if binary {
        c.i32_le(what)
    } else {
        c.parse(what)
    }
}

fn double(c: &mut Cursor, binary: bool, what: &str) -> Result<f64, String> {
    if binary {
        c.f64_le(what)
    } else {
        c.parse(what)
    }
}

fn read_entities(
    c: &mut Cursor,
    binary: bool,
    physical: &mut rustc_hash::FxHashMap<(u32, i32), u32>,
    limit: usize,
) -> Result<(), String> {
    let mut counts = [0usize; 4];
    for n in &mut counts {
        let v = size(c, binary, "an entity count")? as usize;
        *n = c.bounded(v, "the entity count", limit)?;
    }
    for (dim, &n) in counts.iter().enumerate() {
        for _ in 0..n {
            let tag = int(c, binary, "an entity tag")?;
            for _ in 0..if dim == 0 { 3 } else { 6 } {
                double(c, binary, "an entity bound")?;
            }
            let tags = size(c, binary, "a physical tag count")? as usize;
            let tags = c.bounded(tags, "the physical tag count", limit)?;
            for k in 0..tags {
                let p = int(c, binary, "a physical tag")?;
                if k == 0 {
                    physical.insert((dim as u32, tag), p.unsigned_abs());
                }
            }
            if dim > 0 {
                let bounding = size(c, binary, "a bounding entity count")? as usize;
                let bounding = c.bounded(bounding, "the bounding entity count", limit)?;
                for _ in 0..bounding {
                    int(c, binary, "a bounding entity")?;
                }
            }
        }
    }
    Ok(())
}

fn read_nodes(
    c: &mut Cursor,
    version: u32,
    binary: bool,
    data: &mut MeshData,
    node_index: &mut rustc_hash::FxHashMap<u64, u32>,
    limit: usize,
) -> Result<(), String> {
    let mut add = |tag: u64, p: DVec3, c: &Cursor| -> Result<(), String> {
        let p = finite_point(p, c)?;
        if node_index.insert(tag, data.points.len() as u32).is_some() {
            return Err(c.error(format!("node {tag} is given twice")));
        }
        data.points.push(p);
        Ok(())
    };
    if version == 2 {
        let n = c.count("the number of nodes", limit)?;
        if binary {
            c.skip_newline();
        }
        for _ in 0..n {
            let tag = if binary {
                c.i32_le("a node tag")? as u64
            } else {
                c.parse("a node tag")?
            };
            let p = DVec3::new(
                double(c, binary, "a coordinate")?,
                double(c, binary, "a coordinate")?,
                double(c, binary, "a coordinate")?,
            );
            add(tag, p, c)?;
        }
        return Ok(());
    }
    let blocks = size(c, binary, "the number of node blocks")? as usize;
    let blocks = c.bounded(blocks, "the number of node blocks", limit)?;
    for _ in 0..4 - 1 {
        size(c, binary, "a node count or tag")?;
    }
    for _ in 0..blocks {
        let _dim = int(c, binary, "an entity dimension")?;
        let _entity = int(c, binary, "an entity tag")?;
        let parametric = int(c, binary, "the parametric flag")?;
        if parametric != 0 {
            return Err(c.error("parametric nodes are not supported"));
        }
        let n = size(c, binary, "the nodes in a block")? as usize;
        let n = c.bounded(n, "the number of nodes in a block", limit)?;
        let mut tags = Vec::with_capacity(n);
        for _ in 0..n {
            tags.push(size(c, binary, "a node tag")?);
        }
        for tag in tags {
            let p = DVec3::new(
                double(c, binary, "a coordinate")?,
                double(c, binary, "a coordinate")?,
                double(c, binary, "a coordinate")?,
            );
            add(tag, p, c)?;
        }
    }
    Ok(())
}

fn read_elements(
    c: &mut Cursor,
    version: u32,
    binary: bool,
    data: &mut MeshData,
    node_index: &rustc_hash::FxHashMap<u64, u32>,
    physical: &rustc_hash::FxHashMap<(u32, i32), u32>,
    limit: usize,
) -> Result<(), String> {
    let node = |tag: u64, c: &Cursor| {
        node_index.get(&tag).copied().ok_or_else(|| {
            c.error(format!(
                "an element refers to node {tag}, which is not given"
            ))
        })
    };
    let mut nodes: Vec<u32> = Vec::new();
    if version == 2 {
        let n = c.count("the number of elements", limit)?;
        if binary {
            c.skip_newline();
            let mut done = 0;
            while done < n {
                let element_type = c.i32_le("an element type")? as u32;
                let count = c.i32_le("an element count")? as usize;
                let count = c.bounded(count, "the element count", limit)?;
                let tags = c.i32_le("a tag count")? as usize;
                let tags = c.bounded(tags, "the tag count", limit)?;
                let per = type_nodes(element_type)
                    .ok_or_else(|| c.error(format!("unknown element type {element_type}")))?;
                for _ in 0..count {
                    c.i32_le("an element tag")?;
                    let mut tag = 0;
                    for k in 0..tags {
                        let t = c.i32_le("a tag")?;
                        if k == 0 {
                            tag = t.unsigned_abs();
                        }
                    }
                    nodes.clear();
                    for _ in 0..per {
                        let v = c.i32_le("an element node")? as u64;
                        nodes.push(node(v, c)?);
                    }
                    if let Some(k) = kept_nodes(element_type) {
                        data.push(k, &nodes, &[tag]);
                    }
                }
                done += count;
            }
        } else {
            for _ in 0..n {
                let _tag: u64 = c.parse("an element tag")?;
                let element_type: u32 = c.parse("an element type")?;
                let tags = c.count("the tag count", limit)?;
                let mut tag = 0;
                for k in 0..tags {
                    let t: i64 = c.parse("a tag")?;
                    if k == 0 {
                        tag = t.unsigned_abs() as u32;
                    }
                }
                let per = type_nodes(element_type)
                    .ok_or_else(|| c.error(format!("unknown element type {element_type}")))?;
                nodes.clear();
                for _ in 0..per {
                    let v: u64 = c.parse("an element node")?;
                    nodes.push(node(v, c)?);
                }
                if let Some(k) = kept_nodes(element_type) {
                    data.push(k, &nodes, &[tag]);
                }
            }
        }
        return Ok(());
    }
    let blocks = size(c, binary, "the number of element blocks")? as usize;
    let blocks = c.bounded(blocks, "the number of element blocks", limit)?;
    for _ in 0..3 {
        size(c, binary, "an element count or tag")?;
    }
    for _ in 0..blocks {
        let dim = int(c, binary, "an entity dimension")? as u32;
        let entity = int(c, binary, "an entity tag")?;
        let element_type = int(c, binary, "an element type")? as u32;
        let n = size(c, binary, "the elements in a block")? as usize;
        let n = c.bounded(n, "the number of elements in a block", limit)?;
        let per = type_nodes(element_type)
            .ok_or_else(|| c.error(format!("unknown element type {element_type}")))?;
        let tag = physical
            .get(&(dim, entity))
            .copied()
            .unwrap_or(entity.unsigned_abs());
        let keep = kept_nodes(element_type);
        let mut block: Vec<u32> = Vec::with_capacity(if keep.is_some() { n * per } else { 0 });
        for _ in 0..n {
            size(c, binary, "an element tag")?;
            for _ in 0..per {
                let v = size(c, binary, "an element node")?;
                let v = node(v, c)?;
                if keep.is_some() {
                    block.push(v);
                }
            }
        }
        if let Some(k) = keep {
            data.push(k, &block, &vec![tag; n]);
        }
    }
    Ok(())
}

/// Reads the triangles of a `.msh` file as a surface (for `dcmesh tet`).
pub fn read_surface(bytes: &[u8]) -> Result<crate::geometry::surface::Surface, String> {
    let data = read(bytes)?;
    let n = data.points.len();
    let triangles: Vec<[u32; 3]> = data
        .blocks
        .iter()
        .filter(|b| b.nodes_per_cell == 3)
        .flat_map(|b| b.nodes.chunks_exact(3).map(|t| [t[0], t[1], t[2]]))
        .collect();
    if triangles.is_empty() {
        return Err("the file has no triangles".into());
    }
    debug_assert!(triangles.iter().flatten().all(|&v| (v as usize) < n));
    Ok(crate::geometry::surface::Surface::new(
        data.points,
        triangles,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::cells::AnyMesh;
    use crate::io::medit::tests::{two_tets, two_triangles};
    use crate::mesh::{BoundaryFacets, Region};

    fn to_bytes<const N: usize>(mesh: &Mesh<N>, binary: bool) -> Vec<u8> {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh, binary).unwrap();
        bytes
    }

    fn to_string<const N: usize>(mesh: &Mesh<N>) -> String {
        String::from_utf8(to_bytes(mesh, false)).unwrap()
    }

    /// The lines between `$name` and `$Endname`.
    fn section<'t>(text: &'t str, name: &str) -> Vec<&'t str> {
        let lines: Vec<&str> = text.lines().collect();
        let start = lines.iter().position(|l| *l == format!("${name}")).unwrap();
        let end = lines
            .iter()
            .position(|l| *l == format!("$End{name}"))
            .unwrap();
        lines[start + 1..end].to_vec()
    }

    /// The unit square's two triangles with its diagonal as interface and two box sides.
    fn tagged_triangles() -> Mesh<3> {
        let mut mesh = two_triangles();
        mesh.boundary = BoundaryFacets {
            indices: vec![0, 2, 0, 1, 1, 2],
            tags: vec![1, 2, 2],
            names: BoundaryFacets::names_for(1),
        };
        mesh
    }

    #[test]
    fn triangles() {
        let text = to_string(&two_triangles());
        assert!(text.starts_with("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n"));
        assert!(text.ends_with("$EndElements\n"));
        assert_eq!(
            section(&text, "PhysicalNames"),
            ["2", "2 1 \"interior\"", "2 2 \"exterior\""]
        );
        assert_eq!(
            section(&text, "Entities"),
            [
                "0 0 2 0",
                "1 0.0 0.0 0.0 1.0 1.0 0.0 1 1 0",
                "2 0.0 0.0 0.0 1.0 1.0 0.0 1 2 0"
            ]
        );
        let nodes = section(&text, "Nodes");
        assert_eq!(&nodes[..6], ["1 4 1 4", "2 1 0 4", "1", "2", "3", "4"]);
        assert_eq!(nodes[6], "0.0 0.0 0.0");
        assert_eq!(nodes.len(), 10);
        assert_eq!(
            section(&text, "Elements"),
            ["2 2 1 2", "2 1 2 1", "1 1 2 3", "2 2 2 1", "2 1 3 4"]
        );
    }

    #[test]
    fn boundary_groups_are_written_one_dimension_lower() {
        let text = to_string(&tagged_triangles());
        assert_eq!(
            section(&text, "PhysicalNames"),
            [
                "4",
                "1 1 \"interface\"",
                "1 2 \"box\"",
                "2 1 \"interior\"",
                "2 2 \"exterior\""
            ]
        );
        assert_eq!(section(&text, "Entities")[0], "0 2 2 0");
        assert_eq!(
            section(&text, "Entities")[1],
            "1 0.0 0.0 0.0 1.0 1.0 0.0 1 1 0"
        );
        let elements = section(&text, "Elements");
        assert_eq!(elements[0], "4 5 1 5");
        assert_eq!(
            &elements[5..],
            ["1 1 1 1", "3 1 3", "1 2 1 2", "4 1 2", "5 2 3"]
        );
    }

    #[test]
    fn tetrahedra_and_missing_regions() {
        let text = to_string(&two_tets());
        assert_eq!(section(&text, "Entities")[0], "0 0 0 2");
        assert_eq!(
            section(&text, "Entities")[2],
            "2 0.0 0.0 -1.5e-7 1.0 1.0 0.0 1 2 0"
        );
        assert_eq!(
            section(&text, "Elements"),
            ["2 2 1 2", "3 1 4 1", "1 1 2 3 4", "3 2 4 1", "2 1 3 2 5"]
        );

        // Only the exterior: its entity holds the nodes.
        let outer = two_tets().region(Region::Exterior);
        let text = to_string(&outer);
        assert_eq!(section(&text, "PhysicalNames"), ["1", "3 2 \"exterior\""]);
        assert_eq!(section(&text, "Nodes")[1], "3 2 0 4");
        assert_eq!(section(&text, "Elements")[..2], ["1 1 1 1", "3 2 4 1"]);

        let empty = to_string(&Mesh::<4>::default());
        assert_eq!(section(&empty, "Nodes"), ["0 0 0 0"]);
        assert_eq!(section(&empty, "Elements"), ["0 0 0 0"]);
    }

    #[test]
    fn ascii_and_binary_read_back() {
        let mesh = tagged_triangles();
        for binary in [false, true] {
            let data = read(&to_bytes(&mesh, binary)).unwrap();
            assert_eq!(data.points, mesh.vertices);
            let AnyMesh::Tri(back) = data.into_mesh().unwrap() else {
                panic!("expected triangles")
            };
            assert_eq!(back.elements, mesh.elements);
            assert_eq!(back.regions, mesh.regions);
            assert_eq!(back.boundary_groups(), mesh.boundary_groups());
            assert_eq!(back.facet_count(), 3);
        }
        let mut tets = two_tets();
        tets.boundary = BoundaryFacets {
            indices: vec![0, 1, 3],
            tags: vec![2],
            names: BoundaryFacets::names_for(1),
        };
        for binary in [false, true] {
            let AnyMesh::Tet(back) = read(&to_bytes(&tets, binary)).unwrap().into_mesh().unwrap()
            else {
                panic!("expected tetrahedra")
            };
            assert_eq!(back.elements, tets.elements);
            assert_eq!(back.boundary.indices, [0, 1, 3]);
            assert_eq!(back.boundary_groups(), [(2, "box".to_owned())]);
        }
    }

    #[test]
    fn reads_version_2_2() {
        let text = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n\
                    3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n3\n1 15 2 0 1 1\n\
                    2 2 2 7 1 1 2 3\n3 4 2 1 1 1 2 3 4\n$EndElements\n";
        let AnyMesh::Tet(mesh) = read(text.as_bytes()).unwrap().into_mesh().unwrap() else {
            panic!("expected tetrahedra")
        };
        assert_eq!(mesh.elements, [[0, 1, 2, 3]]);
        assert_eq!(mesh.boundary.tags, [7]);
        // Binary 2.2: the same tetrahedron.
        let mut b = b"$MeshFormat\n2.2 1 8\n".to_vec();
        b.extend(1i32.to_le_bytes());
        b.extend(b"\n$EndMeshFormat\n$Nodes\n4\n");
        for (i, p) in [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ]
        .iter()
        .enumerate()
        {
            b.extend((i as i32 + 1).to_le_bytes());
            p.iter().for_each(|c: &f64| b.extend(c.to_le_bytes()));
        }
        b.extend(b"\n$EndNodes\n$Elements\n1\n");
        for v in [4i32, 1, 2, 1, 3, 0, 1, 2, 3, 4] {
            b.extend(v.to_le_bytes());
        }
        b.extend(b"\n$EndElements\n");
        let AnyMesh::Tet(mesh) = read(&b).unwrap().into_mesh().unwrap() else {
            panic!("expected tetrahedra")
        };
        assert_eq!(mesh.elements, [[0, 1, 2, 3]]);
        assert_eq!(mesh.regions, [Region::Interior]);
    }

    #[test]
    fn bad_files_are_errors() {
        let good = String::from_utf8(to_bytes(&two_tets(), false)).unwrap();
        for (text, expected) in [
            ("hello", "expected a $Section"),
            ("$MeshFormat\n3.0 0 8\n$EndMeshFormat\n", "version 3.0"),
            ("$Nodes\n1\n$EndNodes\n", "before $MeshFormat"),
            (&good[..good.len() / 2], "ends"),
            (&good.replace("1 1 2 3 4", "1 1 2 3 9"), "node 9"),
            (
                &good.replace("$EndElements\n", ""),
                "ends before $EndElements",
            ),
            (
                &good.replace("3 1 4 1\n", "3 1 4 99999999999\n"),
                "larger than the file",
            ),
            ("$Comments\nhi\n$EndComments\n", "no $MeshFormat"),
        ] {
            let error = read(text.as_bytes()).unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
        let binary = to_bytes(&two_tets(), true);
        for cut in [30, binary.len() / 2, binary.len() - 20] {
            assert!(read(&binary[..cut]).is_err());
        }
    }
}
