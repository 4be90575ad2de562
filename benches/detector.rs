//! The detector and each of its kernels on a rendered 640x480 frame (bed 14 of eval_4 seen from
//! the west aisle, with noise and propellers), on one thread; and the batch API on all threads.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fruitcount::sim::camera::{AisleSide, ViewParams};
use fruitcount::sim::{BedId, Camera, Frame, RenderOptions, Renderer, World};
use fruitcount::vision::bits;
use fruitcount::vision::components::Components;
use fruitcount::vision::distance::squared_distance;
use fruitcount::vision::hsv;
use fruitcount::vision::median::{median_mask, median_u8};
use fruitcount::vision::morphology::{dilate, dilate_mask, erode, erode_mask};
use fruitcount::vision::simd::Isa;
use fruitcount::vision::{self as vision, DepthView, Detector, Params, RgbView};
use std::hint::black_box;

fn frames() -> Vec<Frame> {
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    [
        (14, AisleSide::West),
        (5, AisleSide::East),
        (20, AisleSide::West),
        (23, AisleSide::East),
    ]
    .into_iter()
    .map(|(bed, side)| {
        let pose = camera
            .bed_view(
                &world.greenhouse,
                BedId::new(bed).unwrap(),
                side,
                &ViewParams::default(),
            )
            .unwrap();
        renderer.render(&pose, &RenderOptions::default())
    })
    .collect()
}

fn detector(c: &mut Criterion) {
    let frames = frames();
    let f = &frames[0];
    let (w, h) = (f.width, f.height);
    let rgb = RgbView::new(w, h, &f.rgb).unwrap();
    let depth = DepthView::new(w, h, &f.depth).unwrap();
    let p = Params::default();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();

    let ranges = p.colour_ranges();
    let masks = hsv::threshold(&rgb, &ranges);
    let mut plant = masks[0].clone();
    plant.or_assign(&masks[1]);
    let region = dilate_mask(&plant, 25, 25);
    let gray = hsv::convert_image(&rgb)[2].clone();
    let comps = Components::label(&masks[4]);
    let biggest = (0..comps.len())
        .max_by_key(|&l| comps.stats[l].area)
        .unwrap();
    let (fruit_crop, _) = comps.component_mask(biggest, 1);

    let mut g = c.benchmark_group("kernels_vga");
    g.throughput(Throughput::Elements((w * h) as u64));
    let table = hsv::RangeTable::new(&ranges);
    let colours = hsv::ColourTable::new(&table);
    let mut classes = vision::Image::filled(0, 0, 0u8);
    g.bench_function("hsv_classify_7_ranges_two_tables", |b| {
        b.iter(|| hsv::classify_into(black_box(&rgb), &table, &mut classes))
    });
    g.bench_function("hsv_classify_7_ranges_two_tables_portable", |b| {
        b.iter(|| hsv::classify_into_on(Isa::Portable, black_box(&rgb), &table, &mut classes))
    });
    g.bench_function("hsv_classify_7_ranges_colour_table", |b| {
        b.iter(|| colours.classify_into(black_box(&rgb), &mut classes))
    });
    g.bench_function("hsv_classify_7_ranges_colour_table_portable", |b| {
        b.iter(|| colours.classify_into_on(Isa::Portable, black_box(&rgb), &mut classes))
    });
    // The detector's five masks (plant, propellers, three fruit) from the classes: packed
    // after the lookup, or by the lookup itself as it goes.
    const PACKED: [u8; 5] = [1 | 2, 4 | 8, 16, 32, 64];
    let mut packed: [bits::BitMask; 5] = Default::default();
    g.bench_function("hsv_classify_colour_table_then_pack_5", |b| {
        b.iter(|| {
            colours.classify_into(black_box(&rgb), &mut classes);
            let h = classes.height();
            bits::classes_into_many(&classes, 0..h, PACKED, packed.each_mut());
        })
    });
    g.bench_function("hsv_classify_colour_table_packing_5", |b| {
        b.iter(|| {
            colours.classify_packed_into(black_box(&rgb), PACKED, &mut classes, packed.each_mut())
        })
    });
    g.bench_function("white_estimate", |b| {
        b.iter(|| vision::detector::constancy::estimate(black_box(&rgb), &p))
    });
    g.bench_function("hsv_threshold_7_masks", |b| {
        b.iter(|| hsv::threshold(black_box(&rgb), &ranges))
    });
    g.bench_function("hsv_convert", |b| {
        b.iter(|| hsv::convert_image(black_box(&rgb)))
    });
    g.bench_function("dilate_mask_25x25", |b| {
        b.iter(|| dilate_mask(black_box(&plant), 25, 25))
    });
    g.bench_function("erode_mask_3x3", |b| {
        b.iter(|| erode_mask(black_box(&plant), 3, 3))
    });
    g.bench_function("dilate_u8_25x25_van_herk", |b| {
        b.iter(|| dilate(black_box(&gray), 25, 25))
    });
    g.bench_function("erode_u8_3x3", |b| b.iter(|| erode(black_box(&gray), 3, 3)));
    let plant_bits = bits::BitMask::from_mask(&plant);
    let region_bits = bits::BitMask::from_mask(&region);
    let mut out_bits = bits::BitMask::default();
    g.bench_function("bits_dilate_25x25", |b| {
        b.iter(|| bits::dilate_into(black_box(&plant_bits), 25, 25, &mut out_bits))
    });
    g.bench_function("bits_median_5x5", |b| {
        b.iter(|| bits::median_into(black_box(&region_bits), 5, &mut out_bits))
    });
    g.bench_function("bits_components_region", |b| {
        b.iter(|| Components::label_bits(black_box(&region_bits)))
    });
    g.bench_function("median_5x5_mask", |b| {
        b.iter(|| median_mask(black_box(&region), 5))
    });
    g.bench_function("median_3x3_mask", |b| {
        b.iter(|| median_mask(black_box(&masks[4]), 3))
    });
    g.bench_function("median_3x3_u8", |b| {
        b.iter(|| median_u8(black_box(&gray), 3))
    });
    g.bench_function("median_5x5_u8", |b| {
        b.iter(|| median_u8(black_box(&gray), 5))
    });
    g.bench_function("components_region", |b| {
        b.iter(|| Components::label(black_box(&region)))
    });
    g.bench_function("distance_whole_region", |b| {
        b.iter(|| squared_distance(black_box(&region)))
    });
    g.finish();

    let mut g = c.benchmark_group("kernels_small");
    g.bench_function("distance_one_fruit_box", |b| {
        b.iter(|| squared_distance(black_box(&fruit_crop)))
    });
    g.finish();

    let mut g = c.benchmark_group("count_fruits");
    g.throughput(Throughput::Elements(1));
    let detector = Detector::new(p.clone()).unwrap();
    let frame = vision::Frame::new(rgb, Some(depth)).unwrap();
    g.bench_function("vga_frame_one_thread", |b| {
        one.install(|| b.iter(|| detector.count(black_box(&frame)).unwrap()))
    });
    // The colour constancy's cost: the same frame without the step, and a darker frame (the
    // camera's exposure ×0.6) that the step measures and corrects.
    let without = Detector::new(Params {
        colour_constancy: false,
        ..p.clone()
    })
    .unwrap();
    g.bench_function("vga_frame_one_thread_constancy_off", |b| {
        one.install(|| b.iter(|| without.count(black_box(&frame)).unwrap()))
    });
    let old = Detector::new(Params {
        colour_constancy: false,
        support_gap_px: 0,
        ..p.clone()
    })
    .unwrap();
    g.bench_function("vga_frame_one_thread_old_rules", |b| {
        one.install(|| b.iter(|| old.count(black_box(&frame)).unwrap()))
    });
    let dark_rgb: Vec<u8> = f
        .rgb
        .iter()
        .map(|&v| (f32::from(v) * 0.6 + 0.5) as u8)
        .collect();
    let dark = vision::Frame::new(RgbView::new(w, h, &dark_rgb).unwrap(), Some(depth)).unwrap();
    assert!(detector.count(&dark).unwrap().white_gains.is_some());
    g.bench_function("vga_dark_frame_one_thread_corrected", |b| {
        one.install(|| b.iter(|| detector.count(black_box(&dark)).unwrap()))
    });
    let batch: Vec<vision::Frame<'_>> = (0..8)
        .map(|i| {
            let f = &frames[i % frames.len()];
            vision::Frame::new(
                RgbView::new(w, h, &f.rgb).unwrap(),
                Some(DepthView::new(w, h, &f.depth).unwrap()),
            )
            .unwrap()
        })
        .collect();
    g.throughput(Throughput::Elements(batch.len() as u64));
    g.bench_function("batch_8_frames_all_threads", |b| {
        b.iter(|| detector.count_batch(black_box(&batch)))
    });
    g.finish();

    // Frame throughput of the batch API (what `count_fruits_batch` runs from Python) on one and
    // two threads: criterion prints it in frames per second ("elem/s").
    let mut g = c.benchmark_group("throughput");
    let batch16: Vec<vision::Frame<'_>> = (0..16).map(|i| batch[i % batch.len()]).collect();
    g.throughput(Throughput::Elements(batch16.len() as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("count_batch_16_frames_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| detector.count_batch(black_box(&batch16))))
        });
    }
    g.finish();
}

criterion_group!(benches, detector);
criterion_main!(benches);
