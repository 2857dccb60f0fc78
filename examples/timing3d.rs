use dcmesh::*;
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let level: u8 = std::env::args().nth(2).unwrap().parse().unwrap();
    let t = Instant::now();
    let s = io::read_surface(std::path::Path::new(&path)).unwrap();
    println!("read {:?}", t.elapsed());
    let o = Options { region: RegionSelection::Both, max_level: level, threads: 2, ..Options::default_3d() };
    let t = Instant::now();
    let r = tet::mesh_surface(s, &o).unwrap();
    println!("mesh {:?}", t.elapsed());
    let t = Instant::now();
    let c = r.check();
    println!("check {:?} valid {}", t.elapsed(), c.is_valid());
    let t = Instant::now();
    let h = r.hausdorff_rel();
    println!("hausdorff {:?} {h}", t.elapsed());
    let t = Instant::now();
    io::write_mesh(std::path::Path::new("/tmp/t.vtu"), &r.mesh).unwrap();
    println!("write {:?}", t.elapsed());
}
