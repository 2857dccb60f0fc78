//! Kill safety (issue 13 item 5): `dcmesh` killed with SIGKILL while it writes its output
//! leaves the earlier output intact and no temporary file. What makes this hold is described
//! at `dcmesh::io::write_atomic`. Linux only: the test watches `/proc/PID/fd` to kill the
//! process while the output file is open.
#![cfg(target_os = "linux")]

mod cli_support;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use cli_support::{BIN, files_in};

const CIRCLE: &str =
    r#"<svg xmlns="http://www.w3.org/2000/svg"><circle cx="50" cy="50" r="40"/></svg>"#;

/// `dcmesh tri INPUT -o OUTPUT -q EXTRA...`, not yet started.
fn tri(input: &Path, output: &Path, extra: &[&str]) -> Command {
    let mut command = Command::new(BIN);
    command
        .args([
            "tri",
            input.to_str().unwrap(),
            "-o",
            output.to_str().unwrap(),
            "-q",
        ])
        .args(extra);
    command
}

/// True when process `pid` has a file open in `dir` other than `except`: the output being
/// written (unnamed, shown as `dir/#INODE (deleted)`, or a named temporary file).
fn writes_into(pid: u32, dir: &Path, except: &Path) -> bool {
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
        return false;
    };
    fds.flatten().any(|fd| {
        std::fs::read_link(fd.path())
            .is_ok_and(|target| target.starts_with(dir) && target != except)
    })
}

#[test]
fn sigkill_while_writing_keeps_the_earlier_output() {
    let dir = tempfile::tempdir().unwrap();
    let dir_path = dir.path().canonicalize().unwrap();
    let input = dir_path.join("circle.svg");
    std::fs::write(&input, CIRCLE).unwrap();
    let output = dir_path.join("out.msh");
    let first = tri(&input, &output, &[]).status().unwrap();
    assert!(first.success());
    let earlier = std::fs::read(&output).unwrap();
    let files = files_in(&dir_path);

    // About 90k triangles, whose ASCII output (3.5 MB) takes a while to write.
    let mut child = tri(&input, &output, &["--min-level", "8", "--no-quality"])
        .spawn()
        .unwrap();
    let start = Instant::now();
    let mut caught = false;
    while start.elapsed() < Duration::from_secs(300) {
        if writes_into(child.id(), &dir_path, &input) {
            child.kill().unwrap();
            caught = true;
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let status = child.wait().unwrap();
    assert!(
        caught,
        "the run ended ({status:?}) before it was seen writing: make its output larger"
    );
    assert_eq!(
        std::fs::read(&output).unwrap(),
        earlier,
        "the earlier output changed"
    );
    assert_eq!(files_in(&dir_path), files, "a file was left behind");
}

#[test]
fn a_temporary_file_left_by_a_dead_process_is_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("circle.svg");
    std::fs::write(&input, CIRCLE).unwrap();
    let output = dir.path().join("out.vtu");
    // The name a run with an impossible pid would have used.
    let stale = dir.path().join(".out.vtu.4294967295.tmp");
    std::fs::write(&stale, "half a mesh").unwrap();
    let status = tri(&input, &output, &[]).status().unwrap();
    assert!(status.success());
    assert!(!stale.exists());
    assert_eq!(
        files_in(dir.path()),
        BTreeSet::from(["circle.svg".to_string(), "out.vtu".to_string()])
    );
}
