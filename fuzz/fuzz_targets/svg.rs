//! The svg reader on arbitrary bytes: it may refuse them, never panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = dcmesh::io::fuzz::read("svg", data);
});
