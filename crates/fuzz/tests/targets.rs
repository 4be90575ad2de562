//! Every fuzz target on its committed corpus and a few hundred mutations of it: no panic, no
//! slow input, bounded allocations, errors that name the input. `scripts/fuzz --seconds N`
//! runs the same for longer.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_fuzz::{Budget, alloc, run, targets};

#[global_allocator]
static ALLOC: alloc::Counting = alloc::Counting;

/// The allocator's counters are global: tests that read them run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[test]
fn every_target_survives_its_corpus_and_mutations() {
    let _one = serial();
    fruitcount_fuzz::install();
    let all = targets::all();
    assert_eq!(all.len(), 13);
    for t in &all {
        let r = run(t, Budget::Inputs(300), 1).unwrap();
        assert!(r.inputs > 300, "{}: {} inputs", t.name, r.inputs);
        assert!(r.findings.is_empty(), "{}: {:?}", t.name, r.findings);
    }
}

#[test]
fn the_allocator_counts_what_is_allocated() {
    let _one = serial();
    const BIG: usize = 64 << 20;
    // Other threads of the test process (libtest's, the harness's watchdog) allocate too, a
    // little: the counts are compared within 4 MiB.
    const SLACK: usize = 4 << 20;
    let before = alloc::reset_peak();
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(BIG));
    let during = alloc::in_use();
    assert!(during + SLACK >= before + BIG, "{before} → {during}");
    assert!(
        alloc::peak() + SLACK >= before + BIG,
        "peak {}",
        alloc::peak()
    );
    drop(std::hint::black_box(v));
    let after = alloc::in_use();
    assert!(after < before + SLACK, "{before} → {after}");
}

#[test]
fn a_check_reports_a_panic_a_large_allocation_and_an_unnamed_error() {
    let _one = serial();
    use fruitcount_fuzz::{Finding, Target, check};
    fruitcount_fuzz::install();
    let dir = std::env::temp_dir();
    let panics = Target {
        name: "panics",
        names_input: None,
        run: |_, _| panic!("boom"),
    };
    assert!(matches!(check(&panics, b"x", &dir), Some(Finding::Panic(m)) if m.contains("boom")));
    let greedy = Target {
        name: "greedy",
        names_input: None,
        run: |_, _| {
            let v: Vec<u8> = Vec::with_capacity(600 << 20);
            std::hint::black_box(&v);
            Ok(())
        },
    };
    assert!(matches!(
        check(&greedy, b"x", &dir),
        Some(Finding::Alloc(_))
    ));
    let vague = Target {
        name: "vague",
        names_input: Some("fuzz.toml"),
        run: |_, _| Err("something is wrong".into()),
    };
    assert!(matches!(
        check(&vague, b"x", &dir),
        Some(Finding::Unnamed(_))
    ));
}
