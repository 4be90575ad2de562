//! Killed at any moment: `eval --out` and `mission --record` stopped by SIGKILL at random
//! moments, then run again, end with exactly what one undisturbed run writes, and never leave a
//! file under its final name that is incomplete. `scripts/kill_resume` runs the same for longer
//! (`FRUITCOUNT_KILLS` kills, default 20; `FRUITCOUNT_KILL_MISSIONS` missions, default 4).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

/// A count from the environment (the longer runs of `scripts/kill_resume`), else `default`.
fn knob(name: &str, default: usize) -> usize {
    std::env::var(name).map_or(default, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{name}={v}: not a count"))
    })
}

/// `n` moments in `0..span`, from a fixed seed (SplitMix64), so that a failure repeats.
fn moments(n: usize, span: Duration, seed: u64) -> Vec<Duration> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            span.mul_f64((z >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

/// Starts `fruitcount args`, SIGKILLs it after `after` (unless it ended first); whether it was
/// killed.
fn kill_after(args: &[&str], after: Duration) -> bool {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fruitcount"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while start.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // Child::kill is SIGKILL on Unix: no handler runs, no buffer is flushed.
    let killed = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    child.wait().unwrap();
    killed
}

fn timed(args: &[&str]) -> (Output, Duration) {
    let start = Instant::now();
    let out = fruitcount(args);
    (out, start.elapsed())
}

/// The complete lines of a results file, and the bytes after its last newline.
fn complete_lines(path: &std::path::Path) -> (Vec<String>, usize) {
    let bytes = std::fs::read(path).unwrap_or_default();
    let end = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    let text = String::from_utf8(bytes[..end].to_vec()).unwrap();
    (
        text.lines().map(str::to_string).collect(),
        bytes.len() - end,
    )
}

#[test]
fn eval_killed_at_20_moments_resumes_to_the_records_of_one_run() {
    let (kills, missions) = (
        knob("FRUITCOUNT_KILLS", 20),
        knob("FRUITCOUNT_KILL_MISSIONS", 4),
    );
    let seed = quick_seed(missions as u64).to_string();
    let n = missions.to_string();
    let (whole, parts) = (tmp("kill-whole.jsonl"), tmp("kill-parts.jsonl"));
    let _ = std::fs::remove_file(&whole);
    let _ = std::fs::remove_file(&parts);
    let args = |out: &std::path::Path| -> Vec<String> {
        [
            "eval",
            "--missions",
            &n,
            "--seed",
            &seed,
            "--jobs",
            "2",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.to_str().unwrap().to_string()])
        .collect()
    };
    let a = args(&whole);
    let (out, span) = timed(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_success(&out);
    let want: BTreeSet<String> = complete_lines(&whole).0.into_iter().collect();
    assert_eq!(want.len(), missions);

    let a = args(&parts);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    // `kills` kills, each of a run with missions left, at a moment drawn over the time those
    // missions take (start-up, mid-mission, between and inside writes); each run resumes from
    // what the last left. A run that ends unkilled completes the file: it is checked and the
    // next round starts from an empty file.
    // Runs that resumed from a file holding records.
    let (mut killed, mut rounds, mut runs, mut resumed) = (0, 0, 0u64, 0);
    let mut draws = moments(20 * kills, Duration::from_secs(1), 19).into_iter();
    while killed < kills {
        runs += 1;
        assert!(runs < 10 * kills as u64, "{killed} kills in {runs} runs");
        let have = complete_lines(&parts).0.len();
        resumed += usize::from(have > 0);
        let left = (missions - have) as f64 / missions as f64;
        let after = span.mul_f64(draws.next().unwrap().as_secs_f64() * left);
        killed += usize::from(kill_after(&a, after));
        // Every whole line is a record of the undisturbed run, none twice; at most the last is
        // cut short.
        let (lines, _) = complete_lines(&parts);
        let set: BTreeSet<String> = lines.iter().cloned().collect();
        assert_eq!(set.len(), lines.len(), "run {runs}: a record twice");
        assert!(set.is_subset(&want), "run {runs}: a record of no run");
        if set == want {
            rounds += 1;
            std::fs::remove_file(&parts).unwrap();
        }
    }
    eprintln!(
        "{killed} kills in {runs} runs ({resumed} resumed from records), {rounds} rounds \
         completed; one run {span:?}"
    );
    assert!(resumed > 0, "no run was killed after a mission was written");
    assert_success(&fruitcount(&a));
    assert_eq!(
        complete_lines(&parts)
            .0
            .into_iter()
            .collect::<BTreeSet<_>>(),
        want,
        "after {rounds} complete rounds"
    );

    // A write cut short, as a kill inside `write` leaves it: the resume cuts it off and flies
    // that mission again.
    let (lines, _) = complete_lines(&parts);
    std::fs::write(&parts, lines[..2].join("\n") + "\n" + &lines[2][..100]).unwrap();
    let out = fruitcount(&a);
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cut off an incomplete last line") && err.contains("flown again"),
        "{err}"
    );
    let (lines, torn) = complete_lines(&parts);
    assert_eq!(torn, 0);
    assert_eq!(lines.len(), missions);
    assert_eq!(lines.into_iter().collect::<BTreeSet<_>>(), want);
    // The tables are those of the undisturbed run.
    let tables = |o: &Output| {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .take(12)
            .collect::<Vec<_>>()
            .join("\n")
    };
    let again = fruitcount(&["eval", "--summarize", parts.to_str().unwrap()]);
    let first = fruitcount(&["eval", "--summarize", whole.to_str().unwrap()]);
    assert_success(&again);
    assert_eq!(tables(&again), tables(&first));

    // A whole last record without its newline (a file edited by hand) is kept, and terminated.
    let text = std::fs::read_to_string(&parts).unwrap();
    std::fs::write(&parts, text.trim_end()).unwrap();
    let out = fruitcount(&a);
    assert_success(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("eval: 0 missions flown"));
    assert_eq!(std::fs::read_to_string(&parts).unwrap(), text);
}

#[test]
fn a_recording_killed_at_20_moments_is_whole_or_absent() {
    let kills = knob("FRUITCOUNT_KILLS", 20);
    let path = tmp("kill.mcap");
    let part = tmp("kill.mcap.part");
    let want_path = tmp("kill-whole.mcap");
    let mission = ["mission", "Tomato", "2", "--seed", "3", "--record"];
    let a: Vec<&str> = mission
        .iter()
        .copied()
        .chain([want_path.to_str().unwrap()])
        .collect();
    let (out, span) = timed(&a);
    assert_success(&out);
    let want = std::fs::read(&want_path).unwrap();
    let a: Vec<&str> = mission
        .iter()
        .copied()
        .chain([path.to_str().unwrap()])
        .collect();
    let mut killed = 0;
    for (k, after) in moments(kills, span, 20).into_iter().enumerate() {
        let _ = std::fs::remove_file(&path);
        killed += usize::from(kill_after(&a, after));
        // Under its own name a recording is the whole recording, or nothing.
        if let Ok(bytes) = std::fs::read(&path) {
            assert!(
                bytes == want,
                "kill {k}: {} bytes, not the whole",
                bytes.len()
            );
        }
    }
    assert!(
        killed >= kills / 2,
        "only {killed} of {kills} runs were still running"
    );
    // A leftover .part does not stop the next run, which replaces it.
    std::fs::write(&part, b"left by a killed run").unwrap();
    let _ = std::fs::remove_file(&path);
    assert_success(&fruitcount(&a));
    assert_eq!(std::fs::read(&path).unwrap(), want);
    assert!(!part.exists());
    let out = fruitcount(&["replay", path.to_str().unwrap()]);
    assert_success(&out);
}
