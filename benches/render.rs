//! Renderer throughput: one 640x480 RGB + depth + ids frame at the standard view of a bed,
//! through the tile lists (the renderer), the BVH's packets and single rays (the references).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use fruitcount::sim::camera::{AisleSide, ViewParams};
use fruitcount::sim::{BedId, Camera, RenderOptions, Renderer, World};

fn render(c: &mut Criterion) {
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
    let options = RenderOptions::default();
    let mut g = c.benchmark_group("render");
    g.throughput(criterion::Throughput::Elements(1));
    g.bench_function("vga_frame_all_threads", |b| {
        b.iter(|| renderer.render(&pose, &options))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("vga_frame_one_thread", |b| {
        b.iter(|| one.install(|| renderer.render(&pose, &options)))
    });
    let wfc = camera.world_from_camera(&pose);
    g.bench_function("vga_frame_one_thread_bvh_packets", |b| {
        b.iter(|| one.install(|| renderer.render_from_bvh_packets(&wfc, &options)))
    });
    g.bench_function("vga_frame_all_threads_single_rays", |b| {
        b.iter(|| renderer.render_from_single_rays(&wfc, &options))
    });
    g.bench_function("vga_frame_one_thread_single_rays", |b| {
        b.iter(|| one.install(|| renderer.render_from_single_rays(&wfc, &options)))
    });
    g.bench_function("scene_build", |b| {
        b.iter(|| Renderer::new(&world, camera.clone()))
    });
    g.bench_function("leaf_texture_generate", |b| {
        b.iter(|| fruitcount::sim::render::LeafTexture::generate(std::hint::black_box(3)))
    });
    g.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
