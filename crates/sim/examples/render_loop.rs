//! Renders the standard view of bed 14 (eval_4) repeatedly: a profiling target.
//! `cargo run --release -p fruitcount-sim --example render_loop -- [FRAMES]`
#![allow(clippy::unwrap_used, missing_docs)]

use fruitcount_sim::camera::{AisleSide, ViewParams};
use fruitcount_sim::{BedId, Camera, RenderOptions, Renderer, World};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let pose = camera
        .bed_view(
            &world.greenhouse,
            BedId::new(14).unwrap(),
            AisleSide::West,
            &ViewParams::default(),
        )
        .unwrap();
    renderer.render(&pose, &RenderOptions::default());
    let t = std::time::Instant::now();
    let mut sum = 0u64;
    for i in 0..n {
        let f = renderer.render(
            &pose,
            &RenderOptions {
                seed: i as u64,
                ..Default::default()
            },
        );
        sum += u64::from(f.rgb[1000]);
    }
    println!(
        "{:.2} ms/frame (checksum {sum})",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
}
