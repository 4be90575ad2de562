//! Every kernel against a brute-force reference (and imageproc where it has the operation), on
//! random images of random sizes including 1×1, 1×N, N×1, odd and even sizes, all-off and
//! all-on masks.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_vision::components::Components;
use fruitcount_vision::distance::squared_distance;
use fruitcount_vision::hsv::{self, Hsv, HsvRange};
use fruitcount_vision::median::{median_mask, median_u8};
use fruitcount_vision::morphology::{dilate, dilate_mask, erode, erode_mask};
use fruitcount_vision::{ChannelOrder, Image, Mask, RgbView};
use proptest::prelude::*;

/// A mask of the given size: density 0 = all off, 1 = all on, else random blobs.
fn mask_strategy(max: usize) -> impl Strategy<Value = Mask> {
    (
        1..=max,
        1..=max,
        prop_oneof![Just(0u8), Just(100u8), 1u8..100],
        any::<u64>(),
    )
        .prop_map(|(w, h, density, seed)| {
            let mut s = seed | 1;
            Image::from_fn(w, h, |_, _| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                u8::from(((s % 100) as u8) < density)
            })
        })
}

fn gray_strategy(max: usize) -> impl Strategy<Value = Image<u8>> {
    (1..=max, 1..=max).prop_flat_map(|(w, h)| {
        proptest::collection::vec(any::<u8>(), w * h)
            .prop_map(move |d| Image::from_vec(w, h, d).unwrap())
    })
}

// ---------- HSV ----------

/// OpenCV's RGB2HSV_b for 8 bits, written out from its definition (imgproc/color_hsv), with
/// the tables rounded with cvRound (round half to even).
fn opencv_hsv(r: i32, g: i32, b: i32) -> (u8, u8, u8) {
    let round_even = |x: f64| {
        let f = x.floor();
        let d = x - f;
        if d > 0.5 || (d == 0.5 && (f as i64) % 2 != 0) {
            f + 1.0
        } else {
            f
        }
    };
    let sdiv = |i: i32| {
        if i == 0 {
            0
        } else {
            round_even((255 << 12) as f64 / f64::from(i)) as i32
        }
    };
    let hdiv = |i: i32| {
        if i == 0 {
            0
        } else {
            round_even((180 << 12) as f64 / (6.0 * f64::from(i))) as i32
        }
    };
    let v = b.max(g).max(r);
    let vmin = b.min(g).min(r);
    let diff = v - vmin;
    let vr: i32 = if v == r { -1 } else { 0 };
    let vg: i32 = if v == g { -1 } else { 0 };
    let s = (diff * sdiv(v) + (1 << 11)) >> 12;
    let mut h = (vr & (g - b)) + (!vr & ((vg & (b - r + 2 * diff)) + (!vg & (r - g + 4 * diff))));
    h = (h * hdiv(diff) + (1 << 11)) >> 12;
    if h < 0 {
        h += 180;
    }
    (h.clamp(0, 255) as u8, s as u8, v as u8)
}

#[test]
fn hsv_is_bit_exact_over_all_colours() {
    let mut mismatches = 0u32;
    for r in 0..=255u8 {
        for g in 0..=255u8 {
            for b in 0..=255u8 {
                let c = hsv::rgb_to_hsv([r, g, b]);
                let (h, s, v) = opencv_hsv(i32::from(r), i32::from(g), i32::from(b));
                if (c.h, c.s, c.v) != (h, s, v) {
                    mismatches += 1;
                }
            }
        }
    }
    assert_eq!(mismatches, 0, "colours differing from OpenCV's formula");
}

#[test]
fn hsv_known_colours() {
    // Values printed by cv2 5.1 `cvtColor(…, COLOR_RGB2HSV)` for the Gazebo world's colours
    // (tomato, eggplant, shelf rim, black, white, blue, the two propellers).
    let cases = [
        ([255, 47, 48], (0, 208, 255)),
        ([115, 46, 255], (130, 209, 255)),
        ([255, 210, 42], (24, 213, 255)),
        ([0, 0, 0], (0, 0, 0)),
        ([255, 255, 255], (0, 0, 255)),
        ([0, 0, 255], (120, 255, 255)),
        ([118, 2, 2], (0, 251, 118)),
        ([4, 4, 213], (120, 250, 213)),
    ];
    for (rgb, (h, s, v)) in cases {
        assert_eq!(hsv::rgb_to_hsv(rgb), Hsv { h, s, v }, "{rgb:?}");
    }
}

/// Checksums of cv2 5.1's `cvtColor(all 2^24 colours, COLOR_RGB2HSV)`, colour index
/// `r << 16 | g << 8 | b`: per channel the plain sum and the sum of `value · (index ·
/// 2654435761 + 1)` wrapping in 64 bits (the snippet that made them is in
/// `benches/compare_opencv.py --hsv-checksums`).
#[test]
fn hsv_matches_cv2_checksums_over_all_colours() {
    let expected: [(u64, u64); 3] = [
        (1501377885, 17590475771028325521),
        (2860642890, 17494565650493227821),
        (3212820480, 17037504047670636480),
    ];
    let mut sums = [(0u64, 0u64); 3];
    for i in 0u64..1 << 24 {
        let c = hsv::rgb_to_hsv([(i >> 16) as u8, (i >> 8) as u8, i as u8]);
        let w = i.wrapping_mul(2654435761).wrapping_add(1);
        for (s, v) in sums.iter_mut().zip([c.h, c.s, c.v]) {
            s.0 += u64::from(v);
            s.1 = s.1.wrapping_add(u64::from(v).wrapping_mul(w));
        }
    }
    assert_eq!(sums, expected);
}

fn range_strategy() -> impl Strategy<Value = HsvRange> {
    (
        0u8..180,
        0u8..180,
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
    )
        .prop_map(|(h0, h1, s0, s1, v0, v1)| HsvRange {
            h_min: h0,
            h_max: h1,
            s_min: s0.min(s1),
            s_max: s0.max(s1),
            v_min: v0.min(v1),
            v_max: v0.max(v1),
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn threshold_matches_per_pixel_reference(
        (w, h, data) in (1usize..24, 1usize..24).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(any::<u8>(), 3 * w * h))),
        ranges in proptest::collection::vec(range_strategy(), 1..6),
        bgr in any::<bool>(),
    ) {
        let view = RgbView::new(w, h, &data).unwrap();
        let order = if bgr { ChannelOrder::Bgr } else { ChannelOrder::Rgb };
        let view = view.with_order(order);
        let masks = hsv::threshold(&view, &ranges);
        let planes = hsv::convert_image(&view);
        for y in 0..h {
            for x in 0..w {
                let p = view.pixel(x, y);
                let (r, g, b) = if bgr { (p[2], p[1], p[0]) } else { (p[0], p[1], p[2]) };
                let (hh, ss, vv) = opencv_hsv(i32::from(r), i32::from(g), i32::from(b));
                prop_assert_eq!((planes[0].get(x, y), planes[1].get(x, y), planes[2].get(x, y)), (hh, ss, vv));
                for (m, rg) in masks.iter().zip(&ranges) {
                    let hue = if rg.h_min <= rg.h_max { hh >= rg.h_min && hh <= rg.h_max } else { hh >= rg.h_min || hh <= rg.h_max };
                    let inside = hue && (rg.s_min..=rg.s_max).contains(&ss) && (rg.v_min..=rg.v_max).contains(&vv);
                    prop_assert_eq!(m.get(x, y), u8::from(inside));
                }
            }
        }
    }

    #[test]
    fn strided_view_reads_the_same_pixels(w in 1usize..20, h in 1usize..20, pad in 0usize..7, seed in any::<u8>()) {
        let stride = 3 * w + pad;
        let data: Vec<u8> = (0..stride * h).map(|i| (i as u8).wrapping_mul(31).wrapping_add(seed)).collect();
        let packed: Vec<u8> = (0..h).flat_map(|y| data[y * stride..y * stride + 3 * w].to_vec()).collect();
        let a = hsv::convert_image(&RgbView::with_stride(w, h, stride, &data).unwrap());
        let b = hsv::convert_image(&RgbView::new(w, h, &packed).unwrap());
        prop_assert_eq!(a, b);
    }
}

#[test]
fn colour_table_equals_the_direct_classification() {
    let ranges = [
        HsvRange {
            h_min: 170,
            h_max: 8,
            s_min: 140,
            s_max: 235,
            v_min: 110,
            v_max: 255,
        },
        HsvRange {
            h_min: 24,
            h_max: 32,
            s_min: 140,
            s_max: 235,
            v_min: 120,
            v_max: 255,
        },
        HsvRange {
            h_min: 0,
            h_max: 179,
            s_min: 0,
            s_max: 40,
            v_min: 200,
            v_max: 255,
        },
        HsvRange {
            h_min: 30,
            h_max: 95,
            s_min: 40,
            s_max: 255,
            v_min: 40,
            v_max: 255,
        },
    ];
    let table = hsv::RangeTable::new(&ranges);
    let colours = hsv::ColourTable::new(&table);
    // Every colour once: a 4096 x 4096 image of all 2^24.
    let all: Vec<u8> = (0u32..1 << 24)
        .flat_map(|i| [(i >> 16) as u8, (i >> 8) as u8, i as u8])
        .collect();
    let view = RgbView::new(4096, 4096, &all).unwrap();
    let mut direct = Image::filled(0, 0, 0u8);
    let mut looked_up = Image::filled(0, 0, 0u8);
    for bgr in [false, true] {
        let order = if bgr {
            ChannelOrder::Bgr
        } else {
            ChannelOrder::Rgb
        };
        let view = view.with_order(order);
        hsv::classify_into(&view, &table, &mut direct);
        colours.classify_into(&view, &mut looked_up);
        assert!(direct == looked_up, "bgr = {bgr}");
    }
    // Through per-channel maps (the colour constancy's), against the mapped image classified.
    let luts: [[u8; 256]; 3] = [
        std::array::from_fn(|v| ((v * 200) / 255) as u8),
        std::array::from_fn(|v| (v as u8).saturating_add(17)),
        std::array::from_fn(|v| 255 - v as u8),
    ];
    let mapped: Vec<u8> = all
        .chunks_exact(3)
        .flat_map(|p| {
            [
                luts[0][usize::from(p[0])],
                luts[1][usize::from(p[1])],
                luts[2][usize::from(p[2])],
            ]
        })
        .collect();
    hsv::classify_into(
        &RgbView::new(4096, 4096, &mapped).unwrap(),
        &table,
        &mut direct,
    );
    colours.classify_mapped_into(&view, &luts, &mut looked_up);
    assert!(direct == looked_up, "mapped");
    // And both agree with the per-range masks of `threshold`.
    let masks = hsv::threshold(&view, &ranges);
    hsv::classify_into(&view, &table, &mut direct);
    for (i, m) in masks.iter().enumerate() {
        assert!(
            m.data()
                .iter()
                .zip(direct.data())
                .all(|(&a, &c)| a == (c >> i) & 1),
            "range {i}"
        );
    }
}

// ---------- morphology ----------

/// The OpenCV-anchored window of output `x` for a line of `k`: `[x − k/2, x − k/2 + k − 1]`.
fn brute_morph(src: &Image<u8>, kw: usize, kh: usize, max: bool) -> Image<u8> {
    let (kw, kh) = (kw.max(1), kh.max(1));
    Image::from_fn(src.width(), src.height(), |x, y| {
        let mut acc: Option<u8> = None;
        for dy in 0..kh {
            for dx in 0..kw {
                let (xx, yy) = (
                    x as isize + dx as isize - (kw / 2) as isize,
                    y as isize + dy as isize - (kh / 2) as isize,
                );
                if xx >= 0 && yy >= 0 && (xx as usize) < src.width() && (yy as usize) < src.height()
                {
                    let v = src.get(xx as usize, yy as usize);
                    acc = Some(acc.map_or(v, |a| if max { a.max(v) } else { a.min(v) }));
                }
            }
        }
        acc.unwrap_or(0)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn dilate_and_erode_match_brute_force(src in gray_strategy(30), kw in 0usize..14, kh in 0usize..14) {
        prop_assert_eq!(dilate(&src, kw, kh), brute_morph(&src, kw, kh, true));
        prop_assert_eq!(erode(&src, kw, kh), brute_morph(&src, kw, kh, false));
    }

    #[test]
    fn mask_morphology_matches_brute_force(src in mask_strategy(40), kw in 0usize..30, kh in 0usize..30) {
        let dilated = brute_morph(&src, kw, kh, true);
        let eroded = brute_morph(&src, kw, kh, false);
        prop_assert_eq!(&dilate(&src, kw, kh), &dilated);
        prop_assert_eq!(&erode(&src, kw, kh), &eroded);
        prop_assert_eq!(&dilate_mask(&src, kw, kh), &dilated);
        prop_assert_eq!(&erode_mask(&src, kw, kh), &eroded);
    }

    #[test]
    fn windows_longer_than_the_image_cover_it_and_do_not_overflow(src in mask_strategy(12), huge in prop::sample::select(vec![25usize, 1 << 40, usize::MAX])) {
        // Fuzzing found a camera_info focal length of 6e233 scaling a window to usize::MAX.
        // A window of twice a side (plus one) already covers the whole line from every pixel.
        let (w, h) = (2 * src.width() + 2, 2 * src.height() + 2);
        let (kw, kh) = (huge.max(w), huge.max(h));
        let dilated = brute_morph(&src, w, h, true);
        let eroded = brute_morph(&src, w, h, false);
        prop_assert_eq!(&dilate(&src, kw, kh), &dilated);
        prop_assert_eq!(&erode(&src, kw, kh), &eroded);
        prop_assert_eq!(&dilate_mask(&src, kw, kh), &dilated);
        prop_assert_eq!(&erode_mask(&src, kw, kh), &eroded);
    }

    #[test]
    fn square_dilation_matches_imageproc(src in mask_strategy(30), r in 0u8..6) {
        // imageproc 0.27 turns an all-off mask fully on (its distance to "no foreground" is
        // its maximum); the brute-force test covers that case.
        prop_assume!(src.count() > 0);
        let k = 2 * usize::from(r) + 1;
        let gray = image::GrayImage::from_raw(src.width() as u32, src.height() as u32, src.data().iter().map(|&v| v * 255).collect()).unwrap();
        let theirs = imageproc::morphology::dilate(&gray, imageproc::distance_transform::Norm::LInf, r);
        let ours = dilate(&src, k, k);
        prop_assert_eq!(ours.data().iter().map(|&v| v * 255).collect::<Vec<u8>>(), theirs.into_raw());
    }
}

// ---------- median ----------

fn brute_median(src: &Image<u8>, k: usize) -> Image<u8> {
    let r = (k / 2) as isize;
    Image::from_fn(src.width(), src.height(), |x, y| {
        let mut v = Vec::new();
        for dy in -r..=r {
            for dx in -r..=r {
                let xx = (x as isize + dx).clamp(0, src.width() as isize - 1) as usize;
                let yy = (y as isize + dy).clamp(0, src.height() as isize - 1) as usize;
                v.push(src.get(xx, yy));
            }
        }
        v.sort_unstable();
        v[v.len() / 2]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn mask_median_matches_brute_force(src in mask_strategy(40), r in 0usize..5) {
        let k = 2 * r + 1;
        prop_assert_eq!(median_mask(&src, k), brute_median(&src, k));
    }

    #[test]
    fn u8_median_matches_brute_force(src in gray_strategy(24), r in 0usize..4) {
        let k = 2 * r + 1;
        prop_assert_eq!(median_u8(&src, k), brute_median(&src, k));
    }

    #[test]
    fn u8_median_matches_imageproc(src in gray_strategy(24), r in 1u32..4) {
        let gray = image::GrayImage::from_raw(src.width() as u32, src.height() as u32, src.data().to_vec()).unwrap();
        let theirs = imageproc::filter::median_filter(&gray, r, r);
        prop_assert_eq!(median_u8(&src, 2 * r as usize + 1).into_vec(), theirs.into_raw());
    }
}

// ---------- distance transform ----------

fn brute_edt(m: &Mask) -> Image<u32> {
    let (w, h) = (m.width() as i64, m.height() as i64);
    Image::from_fn(m.width(), m.height(), |x, y| {
        if m.get(x, y) == 0 {
            return 0;
        }
        let (x, y) = (x as i64, y as i64);
        // Outside the mask is background: the nearest outside pixel is straight across a side.
        let mut best = [x + 1, w - x, y + 1, h - y]
            .iter()
            .map(|d| d * d)
            .min()
            .unwrap();
        for yy in 0..h {
            for xx in 0..w {
                if m.get(xx as usize, yy as usize) == 0 {
                    best = best.min((xx - x).pow(2) + (yy - y).pow(2));
                }
            }
        }
        best as u32
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn distance_matches_brute_force(m in mask_strategy(28)) {
        prop_assert_eq!(squared_distance(&m), brute_edt(&m));
    }

    #[test]
    fn distance_matches_imageproc(m in mask_strategy(28)) {
        // imageproc measures to the nearest non-zero pixel: pass it the complement with a ring
        // of background around the image, then crop.
        let (w, h) = (m.width() as u32, m.height() as u32);
        let padded = image::GrayImage::from_fn(w + 2, h + 2, |x, y| {
            let inside = x >= 1 && y >= 1 && x <= w && y <= h && m.get(x as usize - 1, y as usize - 1) != 0;
            image::Luma([if inside { 0 } else { 255 }])
        });
        let theirs = imageproc::distance_transform::euclidean_squared_distance_transform(&padded);
        let ours = squared_distance(&m);
        for y in 0..h {
            for x in 0..w {
                prop_assert_eq!(f64::from(ours.get(x as usize, y as usize)), theirs.get_pixel(x + 1, y + 1)[0]);
            }
        }
    }
}

// ---------- connected components ----------

/// Flood-fill labelling with 8-connectivity, components numbered in raster order.
fn brute_components(m: &Mask) -> Image<u32> {
    let (w, h) = (m.width(), m.height());
    let mut labels = Image::filled(w, h, 0u32);
    let mut next = 0;
    for y0 in 0..h {
        for x0 in 0..w {
            if m.get(x0, y0) == 0 || labels.get(x0, y0) != 0 {
                continue;
            }
            next += 1;
            let mut stack = vec![(x0, y0)];
            labels.set(x0, y0, next);
            while let Some((x, y)) = stack.pop() {
                for dy in -1isize..=1 {
                    for dx in -1isize..=1 {
                        let (xx, yy) = (x as isize + dx, y as isize + dy);
                        if xx < 0 || yy < 0 || xx as usize >= w || yy as usize >= h {
                            continue;
                        }
                        let (xx, yy) = (xx as usize, yy as usize);
                        if m.get(xx, yy) != 0 && labels.get(xx, yy) == 0 {
                            labels.set(xx, yy, next);
                            stack.push((xx, yy));
                        }
                    }
                }
            }
        }
    }
    labels
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn components_match_flood_fill(m in mask_strategy(48)) {
        let c = Components::label(&m);
        let reference = brute_components(&m);
        prop_assert_eq!(c.label_image(), reference.clone());
        // Stats against the reference labels.
        prop_assert_eq!(c.len() as u32, reference.data().iter().copied().max().unwrap_or(0));
        for (l, s) in c.stats.iter().enumerate() {
            let pix: Vec<(usize, usize)> = (0..m.height())
                .flat_map(|y| (0..m.width()).map(move |x| (x, y)))
                .filter(|&(x, y)| reference.get(x, y) == l as u32 + 1)
                .collect();
            prop_assert_eq!(s.area, pix.len());
            prop_assert_eq!(s.sum_x, pix.iter().map(|p| p.0 as u64).sum::<u64>());
            prop_assert_eq!(s.sum_y, pix.iter().map(|p| p.1 as u64).sum::<u64>());
            prop_assert_eq!(s.bbox.x0, pix.iter().map(|p| p.0).min().unwrap());
            prop_assert_eq!(s.bbox.x1, pix.iter().map(|p| p.0).max().unwrap() + 1);
            prop_assert_eq!(s.bbox.y0, pix.iter().map(|p| p.1).min().unwrap());
            prop_assert_eq!(s.bbox.y1, pix.iter().map(|p| p.1).max().unwrap() + 1);
            let (cm, rect) = c.component_mask(l, 1);
            prop_assert_eq!(cm.count(), s.area);
            prop_assert_eq!(rect, s.bbox.expand(1, m.width(), m.height()));
        }
    }

    #[test]
    fn components_partition_like_imageproc(m in mask_strategy(40)) {
        // imageproc 0.27 panics on a 1×1 image (its union–find asserts); flood fill covers it.
        prop_assume!(m.width() * m.height() > 1);
        let gray = image::GrayImage::from_raw(m.width() as u32, m.height() as u32, m.data().iter().map(|&v| v * 255).collect()).unwrap();
        let theirs = imageproc::region_labelling::connected_components(&gray, imageproc::region_labelling::Connectivity::Eight, image::Luma([0u8]));
        let ours = Components::label(&m).label_image();
        // Same partition: a bijection between the two labelings.
        let mut map = std::collections::HashMap::new();
        for (a, b) in ours.data().iter().zip(theirs.pixels()) {
            let e = map.entry(*a).or_insert(b[0]);
            prop_assert_eq!(*e, b[0]);
        }
        let distinct: std::collections::HashSet<u32> = map.values().copied().collect();
        prop_assert_eq!(distinct.len(), map.len());
    }
}

#[test]
fn edge_cases_one_pixel_and_lines() {
    for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 2)] {
        for v in [0u8, 1] {
            let m = Image::filled(w, h, v);
            assert_eq!(dilate(&m, 5, 5), m);
            assert_eq!(erode(&m, 5, 5), m, "erosion ignores the outside");
            assert_eq!(dilate_mask(&m, 5, 5), m);
            assert_eq!(erode_mask(&m, 5, 5), m);
            assert_eq!(median_mask(&m, 5), m);
            let c = Components::label(&m);
            assert_eq!(c.len(), usize::from(v));
            let d = squared_distance(&m);
            assert_eq!(d.get(0, 0), u32::from(v));
        }
    }
    let empty = Image::filled(0, 0, 0u8);
    assert_eq!(Components::label(&empty).len(), 0);
    assert_eq!(median_mask(&empty, 3).width(), 0);
    assert_eq!(dilate(&empty, 3, 3).width(), 0);
    assert_eq!(squared_distance(&empty).width(), 0);
}
