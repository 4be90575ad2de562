//! Helpers shared by the CLI tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub use std::path::PathBuf;
pub use std::process::{Command, Output};

pub fn fruitcount(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fruitcount"))
        .args(args)
        .output()
        .unwrap()
}

pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fruitcount-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The command succeeded (else fail, showing its stderr).
pub fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Exit code 2 and exactly one line on stderr, starting `error:` and containing `needle`.
pub fn assert_usage_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error:") && err.contains(needle), "{err}");
}

/// clap's own usage errors: exit 2, the first line `error: ...` naming the problem (clap adds
/// its usual hint line after it).
pub fn assert_clap_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    let first = err.lines().next().unwrap_or_default();
    assert!(first.starts_with("error:") && err.contains(needle), "{err}");
}

/// The seed (of the first 300) whose first `n` missions have the fewest beds: it keeps these
/// tests quick without changing what they check.
pub fn quick_seed(n: u64) -> u64 {
    (0..300)
        .min_by_key(|&s| {
            (0..n)
                .map(|i| fruitcount::eval::schedule(s, i).spec.beds.len())
                .sum::<usize>()
        })
        .unwrap()
}
