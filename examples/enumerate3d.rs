//! The dense 3D enumeration (issue 8): every configuration class of a strongly balanced octree
//! around a vertex, cut by planes over the whole sphere of normals and a range of offsets,
//! meshed by the real stages; writes the guarantee table to `docs/guarantee-3d.md`.
//!
//! `cargo run --release --example enumerate3d [normals] [offsets]` (defaults 120 and 7; the
//! offsets are spread over ±1.5 fine cells around the block's centre vertex).

use std::io::Write;

use dcmesh::Options;
use dcmesh::enumerate3d::{Configuration, cuts, quick_cuts, sweep, table};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let normals: usize = args.next().map_or(Ok(120), |a| a.parse())?;
    let offset_count: usize = args.next().map_or(Ok(7), |a| a.parse())?;
    let offsets: Vec<f64> = (0..offset_count)
        .map(|i| {
            if offset_count == 1 {
                0.0
            } else {
                -1.5 + 3.0 * i as f64 / (offset_count - 1) as f64 + 0.0123
            }
        })
        .collect();
    let mut cuts = cuts(normals, &offsets);
    cuts.extend(quick_cuts().into_iter().skip(1));
    let options = Options {
        threads: 1,
        ..Options::tet()
    };
    let start = std::time::Instant::now();
    let classes = sweep(&Configuration::classes(), &cuts, &options)?;
    let problems: usize = classes.iter().map(|(_, o)| o.problems.len()).sum();
    let mut text = String::new();
    text.push_str("# The 3D guarantee, by enumeration\n\n");
    text.push_str(&format!(
        "Written by `cargo run --release --example enumerate3d {normals} {offset_count}` \
         ({} configuration classes x {} cuts: no cut, {normals} normals x {offset_count} \
         offsets, and the 24 cuts of the quick sweep in `tests/enumerate3d.rs`; {:.0} s). Each run meshes the configuration with the real stages after \
         refine (balance, adjust, minimize, extra minimizer, connect; no quality stage) and \
         measures the tets whose grid points lie in the block. Local validity problems \
         (non-positive tets, faces not shared by exactly two tets of opposite orientation, \
         faces between the regions off the plane): {problems}.\n\n",
        classes.len(),
        cuts.len(),
        start.elapsed().as_secs_f64()
    ));
    text.push_str(
        "How to read it. A configuration is a 2x2x2 block of cells around a vertex of which the \
         split ones (bits: x, y, z of the cell's place) are one level finer; the 22 classes \
         cover every ring a strongly balanced octree has around a finest edge. The rows without \
         a surface (cut \"no cut\") are the grid bound: level changes across faces, edges and \
         corners go through the face split (docs/design.md) and stay inside (30°, 114.09°). \
         The near-surface rows are the construction's own limits on exact planar cuts: where \
         a row shows inverted tets or 0°/180°, the quality stage, not the construction, has to \
         lift them.\n\n",
    );
    text.push_str(&table(&classes));
    let path = "docs/guarantee-3d.md";
    let mut file = std::fs::File::create(path)?;
    file.write_all(text.as_bytes())?;
    println!(
        "wrote {path} in {:.0} s, {problems} problems",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
