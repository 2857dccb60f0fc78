//! Whatever parses, meshed at a small level: the first byte picks the reader, the rest is the
//! file. Meshing may refuse the input, never panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = dcmesh::io::fuzz::mesh(data);
});
