//! Helpers shared by the sim crate's integration tests.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, dead_code)]

use std::path::PathBuf;

/// The project's copy of the competition figures (`tests/fixtures/icuas24`, written by
/// `scripts/make_fixtures.py`; see its README for the provenance).
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/icuas24")
}

/// The array `key` of the fixture file `name` (e.g. `truths.toml`, `mission`): its tables.
pub fn records(name: &str, key: &str) -> Vec<toml::Table> {
    let path = fixtures().join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (the fixtures are part of the checkout)",
            path.display()
        )
    });
    let mut table: toml::Table = toml::from_str(&text).unwrap();
    match table.remove(key) {
        Some(toml::Value::Array(a)) => a
            .into_iter()
            .map(|v| match v {
                toml::Value::Table(t) => t,
                other => panic!("{name}: {key} holds {other}"),
            })
            .collect(),
        other => panic!("{name}: no array {key} ({other:?})"),
    }
}

/// A number of a record.
pub fn num(row: &toml::Table, key: &str) -> f64 {
    match &row[key] {
        toml::Value::Integer(i) => *i as f64,
        toml::Value::Float(f) => *f,
        other => panic!("{key} is {other}"),
    }
}

/// A text of a record.
pub fn text<'a>(row: &'a toml::Table, key: &str) -> &'a str {
    row[key].as_str().unwrap()
}

/// A list of numbers of a record.
pub fn nums(row: &toml::Table, key: &str) -> Vec<f64> {
    row[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap())
        .collect()
}
