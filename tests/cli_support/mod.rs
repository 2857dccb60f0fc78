//! What the CLI test files share (`mod cli_support;`): running the binary, listing a
//! directory, and what a clean refusal of bad input looks like.

// Each test file uses a part of this module.
#![allow(dead_code)]

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_dcmesh");

/// `dcmesh MODE INPUT -o OUTPUT [extra...]`.
pub fn dcmesh(mode: &str, input: &Path, output: &Path, extra: &[&str]) -> Output {
    Command::new(BIN)
        .arg(mode)
        .arg(input)
        .arg("-o")
        .arg(output)
        .args(extra)
        .output()
        .expect("the dcmesh binary runs")
}

pub fn files_in(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Asserts that run `out` of case `name` refused its input cleanly: a non-zero exit code (not
/// a signal, not a panic's 101), an error on stderr containing `named`, no "panicked", and the
/// files of `dir` unchanged from `before` (no output, report or temporary file). Returns stderr.
pub fn assert_refused(
    name: &str,
    named: &str,
    out: &Output,
    dir: &Path,
    before: &BTreeSet<String>,
) -> String {
    let stderr = text(&out.stderr);
    assert!(
        !out.status.success(),
        "{name}: accepted\nstdout: {}\nstderr: {stderr}",
        text(&out.stdout)
    );
    assert!(
        matches!(out.status.code(), Some(1 | 2)),
        "{name}: killed or odd exit: {:?}\n{stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "{name}: panicked: {stderr}");
    assert!(
        stderr.contains(named),
        "{name}: the message does not name {named}: {stderr}"
    );
    assert!(stderr.contains("error"), "{name}: {stderr}");
    assert_eq!(
        &files_in(dir),
        before,
        "{name}: files left behind (stderr: {stderr})"
    );
    stderr
}
