//! The detector on synthetic frames whose answer is known by construction, and its errors.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_vision::{
    ChannelOrder, DepthView, Detector, EmptyReason, Frame, Fruit, Params, PlaneSource, RgbView,
    VisionError,
};

const W: usize = 320;
const H: usize = 240;
const TOMATO: [u8; 3] = [255, 47, 48];
const EGGPLANT: [u8; 3] = [115, 46, 255];
const PEPPER: [u8; 3] = [255, 222, 47];

/// A white card at 3 m filling the middle of a grey background at no return.
struct Scene {
    rgb: Vec<u8>,
    depth: Vec<f32>,
}

impl Scene {
    fn new() -> Self {
        let mut s = Self {
            rgb: vec![178; W * H * 3],
            depth: vec![f32::NAN; W * H],
        };
        s.rect(40, 40, 280, 200, [255, 255, 255], 3.0);
        s
    }

    fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: [u8; 3], d: f32) {
        for y in y0..y1 {
            for x in x0..x1 {
                self.put(x, y, c, d);
            }
        }
    }

    fn disk(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3], d: f32) {
        for y in 0..H {
            for x in 0..W {
                if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                    self.put(x, y, c, d);
                }
            }
        }
    }

    fn put(&mut self, x: usize, y: usize, c: [u8; 3], d: f32) {
        self.rgb[3 * (y * W + x)..3 * (y * W + x) + 3].copy_from_slice(&c);
        self.depth[y * W + x] = d;
    }

    fn count(&self, p: &Params) -> fruitcount_vision::FrameCount {
        let rgb = RgbView::new(W, H, &self.rgb).unwrap();
        let depth = DepthView::new(W, H, &self.depth).unwrap();
        let frame = Frame::new(rgb, Some(depth)).unwrap();
        Detector::new(p.clone()).unwrap().count(&frame).unwrap()
    }

    /// The colour image through a Gaussian defocus of `sigma` pixels (separable, edges
    /// clamped, in 8 bits).
    fn blurred(&self, sigma: f64) -> Scene {
        let r = (3.0 * sigma).ceil() as isize;
        let k: Vec<f64> = (-r..=r)
            .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f64 = k.iter().sum();
        let pass = |src: &[f64], horizontal: bool| -> Vec<f64> {
            let mut out = vec![0.0; src.len()];
            for y in 0..H as isize {
                for x in 0..W as isize {
                    for c in 0..3 {
                        let mut acc = 0.0;
                        for (j, kj) in k.iter().enumerate() {
                            let o = j as isize - r;
                            let (sx, sy) = if horizontal { (x + o, y) } else { (x, y + o) };
                            let (sx, sy) =
                                (sx.clamp(0, W as isize - 1), sy.clamp(0, H as isize - 1));
                            acc += kj * src[(sy as usize * W + sx as usize) * 3 + c];
                        }
                        out[(y as usize * W + x as usize) * 3 + c] = acc / sum;
                    }
                }
            }
            out
        };
        let src: Vec<f64> = self.rgb.iter().map(|&v| f64::from(v)).collect();
        let out = pass(&pass(&src, true), false);
        Scene {
            rgb: out
                .iter()
                .map(|v| v.round().clamp(0.0, 255.0) as u8)
                .collect(),
            depth: self.depth.clone(),
        }
    }

    fn count_rgb_only(&self, p: &Params) -> fruitcount_vision::FrameCount {
        let rgb = RgbView::new(W, H, &self.rgb).unwrap();
        let frame = Frame::new(rgb, None).unwrap();
        Detector::new(p.clone()).unwrap().count(&frame).unwrap()
    }
}

#[test]
fn a_dark_warm_frame_is_corrected_the_same_way_before_and_after_the_colour_table() {
    // The scene through a camera 40 % darker with a warm balance: the constancy corrects it,
    // first through a corrected copy and the small tables, then in one pass through the big
    // table; both count the same, and as the ideal frame does.
    let mut s = Scene::new();
    s.disk(80.0, 80.0, 11.0, TOMATO, 2.9);
    s.disk(150.0, 120.0, 11.0, TOMATO, 2.9);
    s.disk(170.0, 120.0, 11.0, TOMATO, 2.9);
    s.rect(230, 100, 241, 130, EGGPLANT, 2.95);
    s.disk(100.0, 160.0, 10.0, PEPPER, 2.9);
    let ideal = s.count(&Params::default());
    let gains = [0.6 * 1.15, 0.6, 0.6 / 1.15];
    let dark: Vec<u8> = s
        .rgb
        .chunks(3)
        .flat_map(|c| [0, 1, 2].map(|k| (f32::from(c[k]) * gains[k] + 0.5) as u8))
        .collect();
    let detector = Detector::default();
    let frame = Frame::new(
        RgbView::new(W, H, &dark).unwrap(),
        Some(DepthView::new(W, H, &s.depth).unwrap()),
    )
    .unwrap();
    let off = Detector::new(Params {
        colour_constancy: false,
        ..Params::default()
    })
    .unwrap();
    assert_ne!(off.count(&frame).unwrap().counts, ideal.counts);
    let mut results = vec![detector.count(&frame).unwrap()];
    while !detector.uses_colour_table() {
        assert!(results.len() < 500, "the colour table never came into use");
        results.push(detector.count(&frame).unwrap());
    }
    results.push(detector.count(&frame).unwrap());
    assert!(results[0].white_gains.is_some());
    assert_eq!(results[0].counts, ideal.counts);
    for r in &results[1..] {
        assert_eq!(r, &results[0]);
    }
}

#[test]
fn touching_fruit_are_split_through_a_defocus_of_1_5_px() {
    // Two touching tomatoes, two touching peppers, a lone eggplant; then the lens defocused by
    // σ 1.5 px: the blurred neck between each pair still splits it.
    let mut s = Scene::new();
    s.disk(90.0, 90.0, 11.0, TOMATO, 2.9);
    s.disk(110.0, 90.0, 11.0, TOMATO, 2.9);
    s.disk(180.0, 150.0, 10.0, PEPPER, 2.9);
    s.disk(198.0, 150.0, 10.0, PEPPER, 2.9);
    s.rect(230, 80, 241, 110, EGGPLANT, 2.95);
    assert_eq!(s.count(&Params::default()).counts, [2, 2, 1]);
    let soft = s.blurred(1.5);
    assert_ne!(soft.rgb, s.rgb);
    let got = soft.count(&Params::default());
    assert_eq!(got.counts, [2, 2, 1], "{:#?}", got.fruits);
    // More blur merges the pairs: the test can tell.
    assert_ne!(s.blurred(4.0).count(&Params::default()).counts, [2, 2, 1]);
}

#[test]
fn separate_and_touching_fruit_are_counted_one_each() {
    let mut s = Scene::new();
    s.disk(80.0, 80.0, 11.0, TOMATO, 2.9);
    // Two tomatoes touching: one component, split by the distance transform.
    s.disk(150.0, 120.0, 11.0, TOMATO, 2.9);
    s.disk(170.0, 120.0, 11.0, TOMATO, 2.9);
    s.rect(230, 100, 241, 130, EGGPLANT, 2.95);
    s.disk(100.0, 160.0, 10.0, PEPPER, 2.9);
    let got = s.count(&Params::default());
    assert_eq!(got.counts, [3, 1, 1], "{:#?}", got.fruits);
    let split: Vec<_> = got
        .fruits
        .iter()
        .filter(|f| f.fruit == Fruit::Tomato && f.center_px[1] > 100.0)
        .collect();
    assert_eq!(split.len(), 2);
    for f in &split {
        assert!(
            f.area_px > 300 && f.area_px < 420,
            "each half of the pair gets its own pixels: {f:?}"
        );
    }
    // Positions: centroid, median depth and the pinhole back-projection.
    let t = got.fruits.iter().find(|f| f.center_px[1] < 100.0).unwrap();
    assert!((t.center_px[0] - 80.0).abs() < 0.5 && (t.center_px[1] - 80.0).abs() < 0.5);
    assert_eq!(t.depth_m, Some(2.9));
    let p = t.position_m.unwrap();
    let k = Params::default().camera;
    let d = f64::from(2.9f32);
    assert!(
        (p[0] - (t.center_px[0] - k.cx) / k.fx * d).abs() < 1e-12,
        "{p:?}"
    );
    assert!(
        (p[1] - (t.center_px[1] - k.cy) / k.fy * d).abs() < 1e-12 && p[2] == d,
        "{p:?}"
    );
    // Without the split the pair is one fruit.
    let no_split = Params {
        split_fraction: 0.01,
        ..Params::default()
    };
    assert_eq!(s.count(&no_split).counts[0], 2);
}

#[test]
fn results_do_not_change_when_the_colour_table_takes_over() {
    // A detector's first frames use the small tables, later ones the 16 MiB one.
    let mut s = Scene::new();
    s.disk(80.0, 80.0, 11.0, TOMATO, 2.9);
    s.rect(230, 100, 241, 130, EGGPLANT, 2.95);
    let detector = Detector::new(Params::default()).unwrap();
    let rgb = RgbView::new(W, H, &s.rgb).unwrap();
    let depth = DepthView::new(W, H, &s.depth).unwrap();
    let frame = Frame::new(rgb, Some(depth)).unwrap();
    let first = detector.count(&frame).unwrap();
    let mut frames = 1;
    while !detector.uses_colour_table() {
        assert!(frames < 500, "the colour table never came into use");
        assert_eq!(detector.count(&frame).unwrap(), first);
        frames += 1;
    }
    assert_eq!(detector.count(&frame).unwrap(), first);
    // And from many threads at once while the table is being built: colours of their own (a
    // propeller range one level narrower, which this scene does not show), so that the
    // detector does not share the compiled tables of the others.
    let mut own = Params::default();
    own.propeller_blue.v_min += 1;
    let fresh = Detector::new(own).unwrap();
    assert!(!fresh.uses_colour_table());
    std::thread::scope(|scope| {
        let runs: Vec<_> = (0..4)
            .map(|_| {
                scope.spawn(|| {
                    (0..40)
                        .map(|_| fresh.count(&frame).unwrap())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for r in runs {
            assert!(r.join().unwrap().iter().all(|c| *c == first));
        }
    });
    assert!(fresh.uses_colour_table());
    assert_eq!(first.counts, [1, 0, 1]);
}

#[test]
fn fruit_off_the_plant_plane_are_not_counted() {
    let mut s = Scene::new();
    // A far card with a big tomato, 6 m behind the near plane: rejected by the depth gate.
    s.rect(240, 150, 300, 230, [255, 255, 255], 9.0);
    s.disk(270.0, 190.0, 14.0, TOMATO, 8.9);
    s.disk(80.0, 80.0, 11.0, TOMATO, 2.9);
    assert_eq!(s.count(&Params::default()).counts, [1, 0, 0]);
    // Off the card (on the grey background): no plant region around it.
    let mut s = Scene::new();
    s.disk(20.0, 20.0, 11.0, TOMATO, 2.9);
    assert_eq!(s.count(&Params::default()).total(), 0);
}

#[test]
fn a_frame_with_only_far_plants_has_no_plane() {
    let mut s = Scene {
        rgb: vec![178; W * H * 3],
        depth: vec![f32::NAN; W * H],
    };
    s.rect(40, 40, 280, 200, [255, 255, 255], 9.0);
    s.disk(80.0, 80.0, 11.0, TOMATO, 8.9);
    let got = s.count(&Params::default());
    assert_eq!((got.total(), got.plane_depth_m), (0, None));
}

#[test]
fn propellers_and_wood_do_not_count() {
    let mut s = Scene::new();
    // Saturated dark-red and blue propeller blades over the card's corners.
    s.rect(40, 40, 100, 60, [118, 2, 2], 0.5);
    s.rect(220, 40, 280, 60, [4, 4, 213], 0.5);
    // A strip of shelf-rim wood along the card's bottom edge.
    s.rect(60, 200, 260, 207, [255, 210, 42], 3.5);
    assert_eq!(s.count(&Params::default()).total(), 0);
}

/// A pixel of the blue blade's colour inside an eggplant: the bright shade of a rendered
/// eggplant (H 126, S 200) is in both ranges. Mission 57 of seed 1 through the D435 counted one
/// eggplant twice when that one pixel, grown as a propeller, cut the fruit in two.
const BLADE_AND_EGGPLANT: [u8; 3] = [92, 52, 243];

#[test]
fn a_propeller_coloured_pixel_inside_a_fruit_does_not_split_it() {
    let mut s = Scene::new();
    // An eggplant 20 × 38 px (a D435 frame's at 2.7 m), its shade of the renderer's.
    for y in 0..H {
        for x in 0..W {
            let (u, v) = ((x as f64 - 160.0) / 10.0, (y as f64 - 120.0) / 19.0);
            if u * u + v * v <= 1.0 {
                s.put(x, y, [109, 45, 237], 2.9);
            }
        }
    }
    let one = s.count(&Params::default());
    assert_eq!((one.counts, one.fruits.len()), ([0, 0, 1], 1));
    s.put(160, 120, BLADE_AND_EGGPLANT, 2.9);
    let with_pixel = s.count(&Params::default());
    assert_eq!(with_pixel.counts, [0, 0, 1]);
    assert_eq!(with_pixel.fruits[0].center_px, one.fruits[0].center_px);
}

#[test]
fn a_blade_entering_from_the_edge_is_cut_out_even_in_a_fruit_colour() {
    // With depth the blades fall out at the gate (nearer than any camera's range); a colour
    // image alone keeps them to the propeller rule. The card up to the top edge, and a blade of
    // the colour both ranges hold entering from that edge over it: a propeller, so not an
    // eggplant, though it has a fruit's size.
    let mut s = Scene::new();
    s.rect(40, 0, 280, 40, [255, 255, 255], 3.0);
    s.rect(60, 0, 82, 22, BLADE_AND_EGGPLANT, f32::NAN);
    assert_eq!(s.count(&Params::default()).total(), 0);
    assert_eq!(s.count_rgb_only(&Params::default()).total(), 0);
    // The same patch away from the edge is a fruit on the card.
    let mut s = Scene::new();
    s.rect(60, 60, 82, 82, BLADE_AND_EGGPLANT, 2.9);
    assert_eq!(s.count(&Params::default()).counts, [0, 0, 1]);
    assert_eq!(s.count_rgb_only(&Params::default()).counts, [0, 0, 1]);
}

#[test]
fn without_depth_the_plane_is_taken_at_the_reference_distance() {
    let mut s = Scene::new();
    s.disk(80.0, 80.0, 11.0, TOMATO, 2.9);
    s.disk(150.0, 120.0, 11.0, TOMATO, 2.9);
    s.disk(170.0, 120.0, 11.0, TOMATO, 2.9);
    s.rect(230, 100, 241, 130, EGGPLANT, 2.95);
    let p = Params::default();
    let with = s.count(&p);
    let without = s.count_rgb_only(&p);
    assert_eq!(without.counts, [3, 0, 1]);
    assert_eq!(without.plane_depth_m, None);
    // The same fruit, found at the same pixels, with no depth and no 3-D point.
    assert_eq!(with.fruits.len(), without.fruits.len());
    for (a, b) in with.fruits.iter().zip(&without.fruits) {
        assert_eq!(
            (a.fruit, a.center_px, a.bbox),
            (b.fruit, b.center_px, b.bbox)
        );
        assert!(b.depth_m.is_none() && b.position_m.is_none());
    }
    // A fruit half the size (as if twice as far) is below the size rule at the reference distance.
    let mut far = Scene::new();
    far.disk(80.0, 80.0, 5.5, TOMATO, 6.0);
    assert_eq!(far.count_rgb_only(&p).total(), 0);
}

#[test]
fn bgr_input_and_single_species() {
    let mut s = Scene::new();
    s.disk(80.0, 80.0, 11.0, TOMATO, 2.9);
    s.rect(230, 100, 241, 130, EGGPLANT, 2.95);
    let bgr: Vec<u8> = s
        .rgb
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect();
    let depth = DepthView::new(W, H, &s.depth).unwrap();
    let detector = Detector::new(Params::default()).unwrap();
    let bgr_view = RgbView::new(W, H, &bgr)
        .unwrap()
        .with_order(ChannelOrder::Bgr);
    let a = detector
        .count(&Frame::new(bgr_view, Some(depth)).unwrap())
        .unwrap();
    assert_eq!(a.counts, [1, 0, 1]);
    // Read as RGB, the swapped channels are other colours: the order is the view's.
    let swapped = detector
        .count(&Frame::new(RgbView::new(W, H, &bgr).unwrap(), Some(depth)).unwrap())
        .unwrap();
    assert_ne!(swapped.counts, a.counts);
    let rgb = Frame::new(RgbView::new(W, H, &s.rgb).unwrap(), Some(depth)).unwrap();
    let only = detector.count_species(&rgb, &[Fruit::Eggplant]).unwrap();
    assert_eq!(only.counts, [0, 0, 1]);
    // Each species alone finds what it finds among all, with the same detections.
    let all = detector.count(&rgb).unwrap();
    for fruit in Fruit::ALL {
        let one = detector.count_species(&rgb, &[fruit]).unwrap();
        let theirs: Vec<_> = all.fruits.iter().filter(|d| d.fruit == fruit).collect();
        assert_eq!(one.fruits.iter().collect::<Vec<_>>(), theirs, "{fruit}");
    }
    assert!(only.fruits.iter().all(|f| f.fruit == Fruit::Eggplant));
}

#[test]
fn bad_inputs_are_clear_errors() {
    let rgb = vec![0u8; 30 * 20 * 3];
    let depth = vec![1.0f32; 30 * 20];
    assert!(matches!(
        RgbView::new(30, 21, &rgb),
        Err(VisionError::BufferSize { name: "rgb", .. })
    ));
    assert!(matches!(
        DepthView::new(31, 20, &depth),
        Err(VisionError::BufferSize { name: "depth", .. })
    ));
    let small_depth = vec![1.0f32; 10 * 10];
    let e = Frame::new(
        RgbView::new(30, 20, &rgb).unwrap(),
        Some(DepthView::new(10, 10, &small_depth).unwrap()),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("depth: size 10x10 does not match the colour image's 30x20"),
        "{e}"
    );
    let e = Frame::new(RgbView::new(0, 0, &[]).unwrap(), None).unwrap_err();
    assert!(matches!(e, VisionError::Empty { .. }), "{e}");
    assert!(
        "Banana"
            .parse::<Fruit>()
            .unwrap_err()
            .to_string()
            .contains("expected tomato, pepper or eggplant")
    );
    assert_eq!("EggPlant".parse::<Fruit>().unwrap(), Fruit::Eggplant);
    let bad = Params {
        region_median_px: 4,
        ..Params::default()
    };
    // Parameters are checked once, when the detector is built.
    let e = Detector::new(bad).unwrap_err();
    assert!(e.to_string().contains("region_median_px"), "{e}");
}

#[test]
fn params_toml_round_trip_and_errors() {
    let p = Params::default();
    let text = toml::to_string(&p).unwrap();
    assert_eq!(Params::from_toml_str(&text).unwrap(), p);
    // Partial files keep the other defaults.
    let q = Params::from_toml_str("fruit_min_area_px = 50.0\n[pepper]\nh_min = 25\nh_max = 33\ns_min = 150\ns_max = 235\nv_min = 120\nv_max = 255\n").unwrap();
    assert_eq!(q.fruit_min_area_px, 50.0);
    assert_eq!(q.pepper.h_min, 25);
    assert_eq!(q.tomato, p.tomato);
    let e = Params::from_toml_str("fruit_min_aera_px = 50.0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field"), "{e}");
    let e = Params::from_toml_str(
        "[tomato]\nh_min = 200\nh_max = 8\ns_min = 0\ns_max = 255\nv_min = 0\nv_max = 255",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("tomato") && e.contains("180"), "{e}");
}

#[test]
fn a_frame_without_a_bed_gives_zero_and_says_why() {
    let (w, h) = (160, 120);
    let d = Detector::default();
    let count = |rgb: &[u8], depth: Option<&[f32]>| {
        let rgb = RgbView::new(w, h, rgb).unwrap();
        let depth = depth.map(|z| DepthView::new(w, h, z).unwrap());
        d.count(&Frame::new(rgb, depth).unwrap()).unwrap()
    };
    // Earth only, with a red disc on it: no card, no leaves, so nothing is counted.
    let mut earth: Vec<u8> = (0..w * h).flat_map(|_| [95u8, 70, 50]).collect();
    for y in 50..70 {
        for x in 70..90 {
            earth[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&[200, 20, 20]);
        }
    }
    let near = vec![2.5f32; w * h];
    for z in [None, Some(near.as_slice())] {
        let r = count(&earth, z);
        assert_eq!(
            (r.total(), r.empty_reason),
            (0, Some(EmptyReason::NoPlantInView))
        );
    }
    // A white card, but 9 m away: beyond any bed being looked at.
    let card: Vec<u8> = vec![250; w * h * 3];
    let far = vec![9.0f32; w * h];
    let r = count(&card, Some(&far));
    assert_eq!(r.empty_reason, Some(EmptyReason::NoPlaneInDepth));
    assert_eq!(r.plane_source, None);
    // A 4x4 px white speck 3 m away: a plant region far too small to be a bed.
    let mut speck = earth.clone();
    for y in 8..12 {
        for x in 8..12 {
            speck[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&[250, 250, 250]);
        }
    }
    let r = count(&speck, Some(&near));
    assert_eq!(r.empty_reason, Some(EmptyReason::RegionsTooSmall));
    assert_eq!(r.plane_source, Some(PlaneSource::Depth));
    // A frame with its bed has no reason.
    let mut bed = card.clone();
    for y in 50..70 {
        for x in 70..90 {
            bed[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&[200, 20, 20]);
        }
    }
    let r = count(&bed, Some(&near));
    assert_eq!((r.total(), r.empty_reason), (1, None));
}

#[test]
fn without_depth_the_plane_is_measured_from_the_cards_width() {
    let (w, h) = (320, 240);
    let tray = [110u8, 80, 40];
    let mut rgb: Vec<u8> = (0..w * h).flat_map(|_| tray).collect();
    let put = |rgb: &mut Vec<u8>, x: usize, y: usize, c: [u8; 3]| {
        rgb[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&c);
    };
    // A white wall strip behind (no plant on it), from border to border but for a post.
    for y in 30..60 {
        for x in 10..310 {
            put(&mut rgb, x, y, [250, 250, 250]);
        }
    }
    // Two cards 100 px wide, each with leaves, standing in the tray.
    for x0 in [40, 180] {
        for y in 90..190 {
            for x in x0..x0 + 100 {
                let (dx, dy) = (x as f64 - (x0 + 50) as f64, y as f64 - 130.0);
                let leaf = dx * dx + dy * dy <= 30.0 * 30.0;
                put(
                    &mut rgb,
                    x,
                    y,
                    if leaf { [60, 140, 50] } else { [250, 250, 250] },
                );
            }
        }
    }
    let count = |rgb: &[u8], p: Params| {
        let d = Detector::new(p).unwrap();
        d.count(&Frame::new(RgbView::new(w, h, rgb).unwrap(), None).unwrap())
            .unwrap()
    };
    let r = count(&rgb, Params::default());
    assert_eq!(r.plane_source, Some(PlaneSource::Card));
    let want = 381.362 / 100.0;
    let got = r.plane_depth_m.unwrap();
    assert!((got - want).abs() < 0.01 * want, "{got} m, not {want} m");
    // Turned off, the plane is at the reference distance.
    let off = count(
        &rgb,
        Params {
            card_width_m: 0.0,
            ..Params::default()
        },
    );
    assert_eq!(
        (off.plane_source, off.plane_depth_m),
        (Some(PlaneSource::Reference), None)
    );
    // Cards without plants (the wall, bare cards) measure nothing.
    let bare: Vec<u8> = rgb
        .chunks(3)
        .flat_map(|c| {
            if c == [60, 140, 50] {
                [250, 250, 250]
            } else {
                [c[0], c[1], c[2]]
            }
        })
        .collect();
    assert_eq!(
        count(&bare, Params::default()).plane_source,
        Some(PlaneSource::Reference)
    );
}
