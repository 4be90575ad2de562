//! The robustness matrix (docs/cameras.md): every camera effect at several levels, on every bed
//! side of the seven built-in scenarios, the share of views counted exactly with depth and
//! without, with the colour constancy on and off.
//!
//! `cargo bench --bench robustness` (the whole matrix, about 10 minutes on 2 cores);
//! `FRUITCOUNT_MATRIX=goal` for the goal levels only; `FRUITCOUNT_MATRIX_OUT=FILE` also writes
//! the Markdown table there.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use fruitcount::robustness::{all_effects, every_view, goal_effects, markdown, matrix};
use fruitcount::sim::{PlantConfig, World};
use fruitcount::vision::Params;

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is not used.
    let goal = std::env::var("FRUITCOUNT_MATRIX").is_ok_and(|v| v == "goal");
    let only = std::env::var("FRUITCOUNT_MATRIX_ONLY").ok();
    let effects: Vec<_> = if goal { goal_effects() } else { all_effects() }
        .unwrap()
        .into_iter()
        .filter(|e| only.as_ref().is_none_or(|o| e.name.contains(o.as_str())))
        .collect();
    let every: usize = std::env::var("FRUITCOUNT_MATRIX_EVERY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let worlds: Vec<World> = PlantConfig::builtin_names()
        .into_iter()
        .map(|n| World::scenario(n).unwrap())
        .collect();
    if let Ok(path) = std::env::var("FRUITCOUNT_MATRIX_FIGURE") {
        // eval_4 bed 20 west: tomatoes, peppers and eggplants on one side.
        let world = World::scenario("eval_4").unwrap();
        let (rgba, w, h) = fruitcount::robustness::harsh_figure(
            &world,
            fruitcount::sim::BedId::new(20).unwrap(),
            fruitcount::sim::camera::AisleSide::West,
        )
        .unwrap();
        fruitcount::figure::write_rgba_png(std::path::Path::new(&path), &rgba, w, h).unwrap();
        println!("wrote {path}");
        return;
    }
    let views: Vec<_> = every_view(&worlds).into_iter().step_by(every).collect();
    let started = std::time::Instant::now();
    let params = match std::env::var("FRUITCOUNT_MATRIX_PARAMS") {
        Ok(path) => Params::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap(),
        Err(_) => Params::default(),
    };
    let rows = matrix(&worlds, &views, &effects, &params).unwrap();
    let table = markdown(&effects, &rows);
    println!(
        "{} views x {} effects in {:.0} s\n\n{table}",
        views.len(),
        effects.len(),
        started.elapsed().as_secs_f64()
    );
    if std::env::var_os("FRUITCOUNT_MATRIX_FAILURES").is_some() {
        for (e, r) in effects.iter().zip(&rows) {
            for f in &r.failed {
                println!("{} {}: {f}", e.name, e.level);
            }
        }
    }
    if let Ok(path) = std::env::var("FRUITCOUNT_MATRIX_OUT") {
        std::fs::write(path, table).unwrap();
    }
}
