//! Inputs the fuzz targets (`fuzz/`) once crashed on, replayed through the same entry points
//! (`dcmesh::io::fuzz`): each must be refused or handled, never panic. The files live in
//! `tests/data/fuzz/<target>/`, one directory per target, named as the fuzz targets are.

use std::path::Path;

#[test]
fn every_kept_crash_input_runs_without_panicking() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    let mut replayed = 0;
    for target in dcmesh::io::fuzz::READERS.iter().chain(&["mesh"]) {
        let Ok(entries) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        for entry in entries.flatten() {
            let data = std::fs::read(entry.path()).unwrap();
            let name = entry.path().display().to_string();
            let outcome = std::panic::catch_unwind(|| {
                if *target == "mesh" {
                    dcmesh::io::fuzz::mesh(&data).map(|_| ())
                } else {
                    dcmesh::io::fuzz::read(target, &data).map(|_| ())
                }
            });
            assert!(outcome.is_ok(), "{name} panicked");
            replayed += 1;
        }
    }
    assert!(
        replayed > 0,
        "no regression inputs found under {}",
        root.display()
    );
}
