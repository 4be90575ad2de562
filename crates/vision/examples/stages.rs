//! Times the detector's stages on one frame given as raw files: RGB bytes and little-endian
//! f32 depth, 640x480 (a developer's profiling tool; `cargo bench` is the measurement).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]
use fruitcount_vision::components::Components;
use fruitcount_vision::hsv;
use fruitcount_vision::median::median_mask;
use fruitcount_vision::morphology::{self, dilate};
use fruitcount_vision::*;
use std::time::Instant;

fn time<T>(name: &str, n: usize, mut f: impl FnMut() -> T) -> T {
    let t = Instant::now();
    let mut out = f();
    for _ in 1..n {
        out = std::hint::black_box(f());
    }
    println!(
        "{name:<14} {:8.1} us",
        t.elapsed().as_secs_f64() / n as f64 * 1e6
    );
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rgb = std::fs::read(&args[1]).unwrap();
    let depth: Vec<f32> = std::fs::read(&args[2])
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let (w, h) = (640, 480);
    let view = RgbView::new(w, h, &rgb).unwrap();
    let dv = DepthView::new(w, h, &depth).unwrap();
    let p = Params::default();
    let ranges = [
        p.white,
        p.green,
        p.propeller_red,
        p.propeller_blue,
        p.tomato,
        p.pepper,
        p.eggplant,
    ];
    let table = hsv::RangeTable::new(&ranges);
    let n = 300;
    let classes = time("classify", n, || hsv::classify(&view, &table, false));
    let plant = time("select", n, || hsv::select(&classes, 3));
    time("dilate 25x1", n, || dilate(&plant, 25, 1));
    let props = hsv::select(&classes, 12);
    time("dmask 5x5 pr", n, || morphology::dilate_mask(&props, 5, 5));
    time("dmask 5x1 pr", n, || morphology::dilate_mask(&props, 5, 1));
    time("dmask 1x5 pr", n, || morphology::dilate_mask(&props, 1, 5));
    time("dmask 25x25", n, || morphology::dilate_mask(&plant, 25, 25));
    time("dmask 25x1", n, || morphology::dilate_mask(&plant, 25, 1));
    time("dmask 1x25", n, || morphology::dilate_mask(&plant, 1, 25));
    time("dilate 1x25", n, || dilate(&plant, 1, 25));
    let d = dilate(&plant, 25, 25);
    time("median 5", n, || median_mask(&d, 5));
    time("components", n, || Components::label(&d));
    time("count_fruits", n, || count_fruits(&view, &dv, &p).unwrap());
}
