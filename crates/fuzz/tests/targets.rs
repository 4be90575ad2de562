//! Every fuzz target on its committed corpus and a few hundred mutations of it: no panic, no
//! slow input, bounded allocations, errors that name the input. `scripts/fuzz --seconds N`
//! runs the same for longer.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_fuzz::{Budget, alloc, run, targets};

#[global_allocator]
static ALLOC: alloc::Counting = alloc::Counting;

#[test]
fn every_target_survives_its_corpus_and_mutations() {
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
    let before = alloc::reset_peak();
    let v: Vec<u8> = Vec::with_capacity(64 << 20);
    assert!(alloc::peak() - before >= 64 << 20);
    assert!(alloc::in_use() >= before + (64 << 20));
    drop(v);
    assert!(alloc::in_use() < before + (1 << 20));
}

#[test]
fn a_check_reports_a_panic_a_large_allocation_and_an_unnamed_error() {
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
