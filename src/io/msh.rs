//! Gmsh MSH 4.1 ASCII writer.
//!
//! Each region present becomes one geometric entity (a surface for triangles, a volume for
//! tetrahedra) whose tag and physical group are the region tag (1 `"interior"`,
//! 2 `"exterior"`), with the bounding box of its elements. All nodes go in one block
//! attached to the entity of the first region present; elements go in one block per
//! region. Node tags are the vertex indices + 1 and element tags the element indices + 1,
//! so they match the order of the other output formats.

use std::io::{self, Write};

use glam::DVec3;

use super::medit::{Text, check_mesh};
use crate::mesh::{Mesh, Region};

/// Writes `mesh` as a Gmsh 4.1 ASCII mesh: element type 2 (3-node triangle) for N = 3,
/// 4 (4-node tetrahedron) for N = 4.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> io::Result<()> {
    check_mesh(mesh)?;
    let dim = (N - 1) as u64;
    let element_type = if N == 3 { 2 } else { 4 };

    // Bounding box and element count of each region, in one pass.
    let all = [Region::Interior, Region::Exterior];
    let mut boxes = [(DVec3::INFINITY, DVec3::NEG_INFINITY); 2];
    let mut counts = [0u64; 2];
    for (element, &region) in mesh.elements.iter().zip(&mesh.regions) {
        let slot = region as usize - 1;
        counts[slot] += 1;
        let (lo, hi) = &mut boxes[slot];
        for &v in element {
            let p = mesh.vertices[v as usize];
            *lo = lo.min(p);
            *hi = hi.max(p);
        }
    }
    let present: Vec<Region> = all
        .into_iter()
        .filter(|&r| counts[r as usize - 1] > 0)
        .collect();

    let mut out = Text::new(w);
    out.str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");

    out.str("$PhysicalNames\n").uint(present.len() as u64);
    out.end_line()?;
    for &region in &present {
        out.uint(dim).space().uint(region.tag() as u64).space();
        out.str(match region {
            Region::Interior => "\"interior\"",
            Region::Exterior => "\"exterior\"",
        });
        out.end_line()?;
    }
    out.str("$EndPhysicalNames\n");

    // numPoints numCurves numSurfaces numVolumes, then one line per entity:
    // tag minX minY minZ maxX maxY maxZ numPhysicalTags physicalTag numBoundingEntities
    out.str("$Entities\n0 0 ");
    let n = present.len() as u64;
    if N == 3 {
        out.uint(n).str(" 0");
    } else {
        out.str("0 ").uint(n);
    }
    out.end_line()?;
    for &region in &present {
        let (lo, hi) = boxes[region as usize - 1];
        out.uint(region.tag() as u64);
        for c in [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z] {
            out.space().float(c);
        }
        out.str(" 1 ").uint(region.tag() as u64).str(" 0");
        out.end_line()?;
    }
    out.str("$EndEntities\n");

    // numEntityBlocks numNodes minNodeTag maxNodeTag; entityDim entityTag parametric
    // numNodesInBlock; the tags, then the coordinates.
    let nodes = mesh.vertices.len() as u64;
    out.str("$Nodes\n");
    match present.first() {
        Some(first) if nodes > 0 => {
            out.str("1 ").uint(nodes).str(" 1 ").uint(nodes);
            out.end_line()?;
            out.uint(dim)
                .space()
                .uint(first.tag() as u64)
                .str(" 0 ")
                .uint(nodes);
            out.end_line()?;
            for tag in 1..=nodes {
                out.uint(tag);
                out.end_line()?;
            }
            for v in &mesh.vertices {
                out.float(v.x).space().float(v.y).space().float(v.z);
                out.end_line()?;
            }
        }
        // No element, hence no entity to hold nodes.
        _ => {
            out.str("0 0 0 0\n");
        }
    }
    out.str("$EndNodes\n");

    // numEntityBlocks numElements minElementTag maxElementTag; entityDim entityTag
    // elementType numElementsInBlock; elementTag nodeTag...
    let elements = mesh.elements.len() as u64;
    out.str("$Elements\n").uint(n).space().uint(elements);
    if elements > 0 {
        out.str(" 1 ").uint(elements);
    } else {
        out.str(" 0 0");
    }
    out.end_line()?;
    for &region in &present {
        out.uint(dim)
            .space()
            .uint(region.tag() as u64)
            .space()
            .uint(element_type)
            .space();
        out.uint(counts[region as usize - 1]);
        out.end_line()?;
        for (i, (element, &r)) in mesh.elements.iter().zip(&mesh.regions).enumerate() {
            if r != region {
                continue;
            }
            out.uint(i as u64 + 1);
            for &v in element {
                out.space().uint(v as u64 + 1);
            }
            out.end_line()?;
        }
    }
    out.str("$EndElements\n");
    out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::medit::tests::{two_tets, two_triangles};

    fn to_string<const N: usize>(mesh: &Mesh<N>) -> String {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh).unwrap();
        String::from_utf8(bytes).unwrap()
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
}
