//! Makes the README's pictures: the 2D mesh of `examples/data/flower.svg` with its regions
//! and boundary, its angle histogram, and the dihedral histogram of `examples/data/torus.obj`.
//!
//! `cargo run --release --example pictures [DIR]` writes them to DIR (default `docs/img`).

use std::path::PathBuf;

use dcmesh::{Options, RegionSelection};

fn main() -> dcmesh::Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs/img".into()));
    std::fs::create_dir_all(&dir).map_err(|source| dcmesh::Error::Io {
        path: dir.clone(),
        source,
    })?;
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/data");

    // Level 7 keeps the picture small enough for the README.
    let options = Options {
        region: RegionSelection::Both,
        max_level: 7,
        ..Options::tri()
    };
    let contours = dcmesh::io::read_contours(&data.join("flower.svg"))?;
    let flower = dcmesh::tri::mesh_contours(&contours, &options)?;
    let report = flower.report();
    let label = format!(
        "flower.svg, --max-level 7 --region both: {} triangles",
        report.elements
    );
    dcmesh::io::write_atomic(&dir.join("flower-mesh.svg"), |w| {
        dcmesh::picture::mesh_svg(w, &flower.mesh, &label)
    })?;
    let label = format!(
        "flower.svg: triangle angles in [{:.2}°, {:.2}°]",
        report.angle_min_deg.unwrap_or(f64::NAN),
        report.angle_max_deg.unwrap_or(f64::NAN)
    );
    dcmesh::io::write_atomic(&dir.join("flower-angles.svg"), |w| {
        dcmesh::picture::histogram_svg(w, &report.histogram, report.target_deg, &label)
    })?;

    let options = Options::tet();
    let torus =
        dcmesh::tet::mesh_surface(dcmesh::io::read_surface(&data.join("torus.obj"))?, &options)?;
    let report = torus.report();
    let label = format!(
        "torus.obj: dihedral angles of {} tetrahedra in [{:.2}°, {:.2}°]",
        report.elements,
        report.angle_min_deg.unwrap_or(f64::NAN),
        report.angle_max_deg.unwrap_or(f64::NAN)
    );
    dcmesh::io::write_atomic(&dir.join("torus-dihedrals.svg"), |w| {
        dcmesh::picture::histogram_svg(w, &report.histogram, report.target_deg, &label)
    })?;
    for name in [
        "flower-mesh.svg",
        "flower-angles.svg",
        "torus-dihedrals.svg",
    ] {
        println!("{}", dir.join(name).display());
    }
    Ok(())
}
