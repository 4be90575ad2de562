//! The robustness matrix at the goal levels (issue 14) on a subset of the standard views: every
//! effect of the real-camera table, and the harsh camera with all of them at once, must leave
//! the counts exact on at least 95 % of the views with depth, 90 % without and 85 % for the
//! harsh camera. The whole matrix is `cargo bench --bench robustness` (docs/cameras.md).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use fruitcount::robustness::{every_view, goal_effects, matrix};
use fruitcount::sim::{PlantConfig, World};
use fruitcount::vision::Params;

#[test]
fn the_goal_levels_count_exactly_and_the_constancy_is_what_saves_them() {
    let worlds: Vec<World> = PlantConfig::builtin_names()
        .into_iter()
        .map(|n| World::scenario(n).unwrap())
        .collect();
    // Every 47th view: 9 views spread over the seven scenarios, both sides, every row of beds.
    let views: Vec<_> = every_view(&worlds).into_iter().step_by(47).collect();
    assert_eq!(views.len(), 9);
    let effects = goal_effects().unwrap();
    let rows = matrix(&worlds, &views, &effects, &Params::default()).unwrap();
    let mut report = String::new();
    for (e, r) in effects.iter().zip(&rows) {
        assert_eq!(r.views, views.len());
        let (with, without) = (r.share(r.depth_on), r.share(r.rgb_on));
        let (need_with, need_without) = if e.name == "harsh.toml" {
            (0.85, 0.85)
        } else {
            (0.95, 0.90)
        };
        if with < need_with || without < need_without {
            report.push_str(&format!(
                "{} {}: {:.0} % with depth (goal {:.0} %), {:.0} % without (goal {:.0} %): {:?}\n",
                e.name,
                e.level,
                100.0 * with,
                100.0 * need_with,
                100.0 * without,
                100.0 * need_without,
                r.failed
            ));
        }
    }
    assert!(report.is_empty(), "{report}");
    // The effects bite: without the constancy the darker, the cooler and the harsh frames lose
    // views.
    let lost = |name: &str| {
        let r = &rows[effects.iter().position(|e| e.name == name).unwrap()];
        r.depth_off < r.depth_on
    };
    assert!(lost("exposure") && lost("white balance cool") && lost("harsh.toml"));
}
