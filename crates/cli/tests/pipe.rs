//! Output to a reader that has gone away (`fruitcount … | head`) ends the program quietly, as
//! ripgrep does: status 0, nothing on standard error.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Read;
use std::process::{Command, Stdio};

/// Runs `args`, reads the first bytes of its output and closes the pipe; the program, blocked
/// on a full pipe (its output is far larger than the pipe's 64 KiB), then meets the closed end.
fn close_early(args: &[&str]) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fruitcount"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 16];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    // `plan --json` writes about 1.2 MB.
    let (status, stderr) = close_early(&["plan", "Tomato", "2", "3", "8", "--json"]);
    assert!(status.success(), "status {status:?}, stderr: {stderr}");
    assert!(stderr.is_empty(), "stderr: {stderr}");
}
