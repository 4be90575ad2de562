//! End to end through the root package: every bed side of a scenario, rendered at the standard
//! viewpoint, shows exactly the fruit its plants' models show on that face.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use fruitcount::sim::camera::{AisleSide, ViewParams};
use fruitcount::sim::{BedId, Camera, RenderOptions, Renderer, World};
use fruitcount::view::FrameTruth;

#[test]
fn every_bed_side_shows_the_fruit_its_models_show_on_that_face() {
    for scenario in ["eval_4", "eval_5"] {
        let world = World::scenario(scenario).unwrap();
        let camera = Camera::default();
        let renderer = Renderer::new(&world, camera.clone());
        for bed in BedId::all() {
            for side in [AisleSide::West, AisleSide::East] {
                let pose = camera
                    .bed_view(&world.greenhouse, bed, side, &ViewParams::default())
                    .unwrap();
                let frame = renderer.render(&pose, &RenderOptions::default());
                let truth = FrameTruth::of(&frame, &world);
                // The face turned towards the camera: world -x for west, +x for east.
                let towards = if side == AisleSide::West { -1.0 } else { 1.0 };
                let mut want = [0usize; 3];
                for (i, plant) in world
                    .plants
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| p.bed == bed)
                {
                    let model = &world.config.plants[i].model;
                    let face = plant.plus_y_normal().x * towards;
                    if let Some(s) = plant.species {
                        want[s.index()] += model.fruit_count_seen_from(face);
                    }
                }
                let mut got = [0usize; 3];
                for f in truth.fruits.iter().filter(|f| f.bed == bed) {
                    assert!(
                        f.pixels >= 100,
                        "{scenario} bed {bed} {side:?}: fruit {} has {} px",
                        f.id,
                        f.pixels
                    );
                    assert!(f.depth_m.is_some_and(|d| d > 2.0 && d < 3.2));
                    got[f.species.index()] += 1;
                }
                assert_eq!(got, want, "{scenario} bed {bed} {side:?}");
            }
        }
    }
}
