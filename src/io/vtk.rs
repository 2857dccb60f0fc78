//! Legacy VTK (`.vtk`, `UNSTRUCTURED_GRID`): a writer (version 4.2, ASCII or binary) and a
//! reader of versions 2 to 5.1, ASCII or binary.
//!
//! The writer puts the elements first, then the boundary facets as cells of their own type
//! (lines in 2D, triangles in 3D). Two cell arrays follow: `region` (the cell tag, 0 on
//! facets) and `boundary` (the boundary tag, 0 on elements). Binary data is big-endian, as
//! the format requires.

use std::io::{self, Write};

use glam::DVec3;

use super::cells::{Cursor, MeshData, finite_point, from_vtk_cells};
use super::medit::{Text, check_mesh};
use crate::mesh::Mesh;

/// VTK cell types of the elements and of their facets.
fn cell_types(n: usize) -> (u32, u32) {
    if n == 3 { (5, 3) } else { (10, 5) }
}

/// Writes `mesh` as legacy VTK 4.2.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>, binary: bool) -> io::Result<()> {
    check_mesh(mesh)?;
    let (cell_type, facet_type) = cell_types(N);
    let cells = mesh.elements.len();
    let facets = mesh.facet_count();
    let mut out = Text::new(w);
    out.str("# vtk DataFile Version 4.2\ndcmesh\n")
        .str(if binary { "BINARY\n" } else { "ASCII\n" })
        .str("DATASET UNSTRUCTURED_GRID\nPOINTS ")
        .uint(mesh.vertices.len() as u64)
        .str(" double\n");
    // Values of one block: big-endian binary, or ASCII with one item per line.
    let int = |out: &mut Text, v: u32, last: bool| {
        if binary {
            out.raw(&(v as i32).to_be_bytes());
        } else {
            out.uint(v as u64);
            out.str(if last { "\n" } else { " " });
        }
    };
    for v in &mesh.vertices {
        for (k, c) in [v.x, v.y, v.z].into_iter().enumerate() {
            if binary {
                out.raw(&c.to_be_bytes());
            } else {
                out.float(c).str(if k == 2 { "\n" } else { " " });
            }
        }
        out.spill()?;
    }
    let size = cells * (N + 1) + facets * N;
    out.str(if binary { "\n" } else { "" })
        .str("CELLS ")
        .uint((cells + facets) as u64)
        .space()
        .uint(size as u64)
        .str("\n");
    let items = mesh
        .elements
        .iter()
        .map(|e| &e[..])
        .chain(mesh.facets().map(|(f, _)| f));
    for nodes in items {
        int(&mut out, nodes.len() as u32, false);
        for (k, &v) in nodes.iter().enumerate() {
            int(&mut out, v, k + 1 == nodes.len());
        }
        out.spill()?;
    }
    let block = |out: &mut Text, header: String, values: &mut dyn Iterator<Item = u32>| {
        out.str(if binary { "\n" } else { "" }).str(&header);
        for v in values {
            int(out, v, true);
            out.spill()?;
        }
        io::Result::Ok(())
    };
    let total = cells + facets;
    block(
        &mut out,
        format!("CELL_TYPES {total}\n"),
        &mut std::iter::repeat_n(cell_type, cells).chain(std::iter::repeat_n(facet_type, facets)),
    )?;
    block(
        &mut out,
        format!("CELL_DATA {total}\nSCALARS region int 1\nLOOKUP_TABLE default\n"),
        &mut mesh.cell_tags().chain(std::iter::repeat_n(0, facets)),
    )?;
    block(
        &mut out,
        "SCALARS boundary int 1\nLOOKUP_TABLE default\n".to_owned(),
        &mut std::iter::repeat_n(0, cells).chain(mesh.facets().map(|(_, t)| t)),
    )?;
    if binary {
        out.str("\n");
    }
    out.finish()
}

/// Size in bytes of a legacy VTK data type, and whether it is a float.
fn data_type(name: &str) -> Option<(usize, bool)> {
    Some(match name {
        "bit" | "unsigned_char" | "char" => (1, false),
        "short" | "unsigned_short" => (2, false),
        "int" | "unsigned_int" | "vtktypeint32" => (4, false),
        "long" | "unsigned_long" | "vtktypeint64" | "vtkidtype" => (8, false),
        "float" => (4, true),
        "double" => (8, true),
        _ => return None,
    })
}

/// Reads `n` values of type `kind`, ASCII or big-endian binary, as f64.
fn values(c: &mut Cursor, kind: &str, n: usize, binary: bool) -> Result<Vec<f64>, String> {
    let (size, float) = data_type(&kind.to_ascii_lowercase())
        .ok_or_else(|| c.error(format!("unknown data type '{kind}'")))?;
    if !binary {
        return (0..n).map(|_| c.parse::<f64>("a number")).collect();
    }
    c.skip_newline();
    let unsigned = kind.starts_with("unsigned");
    let bytes = c.take(
        n.checked_mul(size)
            .ok_or_else(|| c.error("too many values"))?,
        &format!("{n} values of type {kind}"),
    )?;
    Ok(bytes
        .chunks_exact(size)
        .map(|b| match (size, float) {
            (4, true) => f32::from_be_bytes(b.try_into().unwrap()) as f64,
            (8, true) => f64::from_be_bytes(b.try_into().unwrap()),
            (1, _) => b[0] as f64,
            (2, _) if unsigned => u16::from_be_bytes([b[0], b[1]]) as f64,
            (2, _) => i16::from_be_bytes([b[0], b[1]]) as f64,
            (4, _) if unsigned => u32::from_be_bytes(b.try_into().unwrap()) as f64,
            (4, _) => i32::from_be_bytes(b.try_into().unwrap()) as f64,
            _ => i64::from_be_bytes(b.try_into().unwrap()) as f64,
        })
        .collect())
}

/// Non-negative whole numbers (indices, offsets, types) from `values`.
fn indices(values: Vec<f64>, what: &str) -> Result<Vec<u64>, String> {
    values
        .into_iter()
        .map(|v| {
            if v >= 0.0 && v.fract() == 0.0 && v < u64::MAX as f64 {
                Ok(v as u64)
            } else {
                Err(format!("{what} {v} is not a valid index"))
            }
        })
        .collect()
}

/// Reads a legacy VTK unstructured grid.
pub fn read(bytes: &[u8]) -> Result<MeshData, String> {
    let mut c = Cursor::new(bytes);
    let first = c.rest_of_line();
    let Some(version) = first.strip_prefix("# vtk DataFile Version ") else {
        return Err("the file does not start with '# vtk DataFile Version'".into());
    };
    let new_cells = version.trim().starts_with('5');
    c.rest_of_line();
    let binary = match c.rest_of_line().trim() {
        "ASCII" => false,
        "BINARY" => true,
        other => return Err(c.error(format!("expected ASCII or BINARY, found '{other}'"))),
    };
    let limit = bytes.len();
    let mut points = Vec::new();
    let mut offsets: Vec<u64> = Vec::new();
    let mut connectivity: Vec<u64> = Vec::new();
    let mut types: Vec<u8> = Vec::new();
    let mut arrays: Vec<(String, Vec<f64>)> = Vec::new();
    let mut in_cell_data = false;
    let mut count = 0usize;
    while let Some(keyword) = c.token() {
        match keyword.to_ascii_uppercase().as_str() {
            "DATASET" => {
                let kind: String = c.parse("the dataset type")?;
                if kind != "UNSTRUCTURED_GRID" {
                    return Err(c.error(format!("dataset {kind} (expected UNSTRUCTURED_GRID)")));
                }
            }
            "POINTS" => {
                let n = c.count("the number of points", limit)?;
                let kind: String = c.parse("the point type")?;
                let v = values(&mut c, &kind, n * 3, binary)?;
                for p in v.chunks_exact(3) {
                    points.push(finite_point(DVec3::new(p[0], p[1], p[2]), &c)?);
                }
            }
            "CELLS" if new_cells => {
                let n_offsets = c.count("the number of offsets", limit)?;
                let n_connectivity = c.count("the connectivity size", limit)?;
                for (name, n) in [("OFFSETS", n_offsets), ("CONNECTIVITY", n_connectivity)] {
                    let found: String = c.parse(name)?;
                    if !found.eq_ignore_ascii_case(name) {
                        return Err(c.error(format!("expected {name}, found '{found}'")));
                    }
                    let kind: String = c.parse("the data type")?;
                    let v = indices(values(&mut c, &kind, n, binary)?, name)?;
                    if name == "OFFSETS" {
                        offsets = v.into_iter().skip(1).collect();
                    } else {
                        connectivity = v;
                    }
                }
            }
            "CELLS" => {
                let n = c.count("the number of cells", limit)?;
                let size = c.count("the cell list size", limit)?;
                let list = indices(values(&mut c, "int", size, binary)?, "a cell entry")?;
                let mut at = 0usize;
                for _ in 0..n {
                    let k = *list
                        .get(at)
                        .ok_or("the cell list is shorter than its cells")?
                        as usize;
                    let cell = list
                        .get(at + 1..at + 1 + k)
                        .ok_or("the cell list is shorter than its cells")?;
                    connectivity.extend_from_slice(cell);
                    offsets.push(connectivity.len() as u64);
                    at += 1 + k;
                }
            }
            "CELL_TYPES" => {
                let n = c.count("the number of cell types", limit)?;
                types = indices(values(&mut c, "int", n, binary)?, "a cell type")?
                    .into_iter()
                    .map(|t| t.min(255) as u8)
                    .collect();
            }
            "CELL_DATA" | "POINT_DATA" => {
                in_cell_data = keyword.eq_ignore_ascii_case("CELL_DATA");
                count = c.count("the number of data values", limit)?;
            }
            "SCALARS" => {
                let name: String = c.parse("the array name")?;
                let kind: String = c.parse("the data type")?;
                let rest = c.rest_of_line();
                let components: usize = rest.trim().parse().unwrap_or(1).max(1);
                let table: String = c.parse("LOOKUP_TABLE")?;
                if !table.eq_ignore_ascii_case("LOOKUP_TABLE") {
                    return Err(c.error(format!("expected LOOKUP_TABLE, found '{table}'")));
                }
                c.token();
                let v = values(&mut c, &kind, count * components, binary)?;
                if in_cell_data && components == 1 {
                    arrays.push((name, v));
                }
            }
            "VECTORS" | "NORMALS" | "TENSORS" => {
                c.token();
                let kind: String = c.parse("the data type")?;
                let per = if keyword.eq_ignore_ascii_case("TENSORS") {
                    9
                } else {
                    3
                };
                values(&mut c, &kind, count * per, binary)?;
            }
            "FIELD" => {
                c.token();
                let n = c.count("the number of field arrays", limit)?;
                for _ in 0..n {
                    let name: String = c.parse("the array name")?;
                    let components = c.count("the number of components", limit)?;
                    let tuples = c.count("the number of tuples", limit)?;
                    let kind: String = c.parse("the data type")?;
                    let v = values(&mut c, &kind, components * tuples, binary)?;
                    if in_cell_data && components == 1 {
                        arrays.push((name, v));
                    }
                }
            }
            "METADATA" => {
                // Information records end at a blank line.
                c.next_line();
                while !c.at_end() && !c.rest_of_line().trim().is_empty() {}
            }
            other => return Err(c.error(format!("unknown keyword '{other}'"))),
        }
    }
    if points.is_empty() {
        return Err("no POINTS: the file has no vertices".into());
    }
    from_vtk_cells(points, &offsets, &connectivity, &types, &arrays)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::medit::tests::{
        assert_same_cells, tagged_tets, tets_of, tris_of, two_tets, two_triangles,
    };

    fn to_bytes<const N: usize>(mesh: &Mesh<N>, binary: bool) -> Vec<u8> {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh, binary).unwrap();
        bytes
    }

    #[test]
    fn writes_and_reads_back() {
        let mesh = tagged_tets();
        let text = String::from_utf8(to_bytes(&mesh, false)).unwrap();
        assert!(text.contains("CELLS 4 18\n4 0 1 2 3\n4 0 2 1 4\n3 0 1 3\n3 0 3 2\n"));
        assert!(text.contains("CELL_TYPES 4\n10\n10\n5\n5\n"));
        assert!(text.contains("SCALARS region int 1\nLOOKUP_TABLE default\n1\n2\n0\n0\n"));
        assert!(text.ends_with("SCALARS boundary int 1\nLOOKUP_TABLE default\n0\n0\n1\n2\n"));
        for binary in [false, true] {
            assert_same_cells(&tets_of(read(&to_bytes(&mesh, binary)).unwrap()), &mesh);
        }
        let back = tris_of(read(&to_bytes(&two_triangles(), true)).unwrap());
        assert_eq!(back, two_triangles());
    }

    #[test]
    fn reads_version_5_and_rejects_bad_files() {
        let text = "# vtk DataFile Version 5.1\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n\
                    POINTS 3 float\n0 0 0 1 0 0 0 1 0\nCELLS 2 3\nOFFSETS vtktypeint64\n0 3\n\
                    CONNECTIVITY vtktypeint64\n0 1 2\nCELL_TYPES 1\n5\n";
        assert_eq!(
            tris_of(read(text.as_bytes()).unwrap()).elements,
            [[0, 1, 2]]
        );
        let good = String::from_utf8(to_bytes(&two_tets(), false)).unwrap();
        for (text, expected) in [
            ("hello", "does not start"),
            ("# vtk DataFile Version 4.2\nx\nTEXT\n", "ASCII or BINARY"),
            (
                &good.replace("UNSTRUCTURED_GRID", "POLYDATA"),
                "dataset POLYDATA",
            ),
            (
                &good.replace("4 0 2 1 4", "4 0 2 1 7"),
                "refers to vertex 7",
            ),
            (
                &good.replace("CELL_TYPES 2", "CELL_TYPES 1"),
                "unknown keyword",
            ),
            (&good[..good.len() - 3], "ends where"),
            (
                &good.replace("POINTS 5 double", "POINTS 5 quad"),
                "unknown data type",
            ),
        ] {
            let error = read(text.as_bytes()).unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
        let binary = to_bytes(&two_tets(), true);
        assert!(read(&binary[..binary.len() / 2]).is_err());
    }
}
