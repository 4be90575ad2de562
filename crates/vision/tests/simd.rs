//! Every vector path against the portable one, forced on the same input: all 2^24 colours in
//! both channel orders, and images of every small width (the vector loop's tails) and with
//! padded rows; and the gather that packs bit masks as it goes against the lookup then the
//! packing.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_vision::bits::BitMask;
use fruitcount_vision::hsv::{self, HsvRange};
use fruitcount_vision::simd::Isa;
use fruitcount_vision::{ChannelOrder, Image, Params, RgbView};
use proptest::prelude::*;
use std::sync::OnceLock;

fn ranges() -> [HsvRange; 7] {
    Params::default().colour_ranges()
}

fn colours() -> &'static hsv::ColourTable {
    static TABLE: OnceLock<hsv::ColourTable> = OnceLock::new();
    TABLE.get_or_init(|| hsv::ColourTable::new(&hsv::RangeTable::new(&ranges())))
}

/// The vector paths this test compares; on x86-64 the CPU must have AVX2 (every x86-64 CPU
/// since 2015 has), or the test fails rather than compare the portable path with itself.
fn vector_paths() -> Vec<Isa> {
    if cfg!(target_arch = "x86_64") {
        assert!(
            Isa::Avx2.available(),
            "this x86-64 CPU has no AVX2: the vector path cannot be tested here"
        );
        vec![Isa::Avx2]
    } else {
        Vec::new()
    }
}

#[test]
fn the_gather_paths_classify_every_colour_as_the_portable_ones() {
    let all: Vec<u8> = (0u32..1 << 24)
        .flat_map(|i| [(i >> 16) as u8, (i >> 8) as u8, i as u8])
        .collect();
    let view = RgbView::new(4096, 4096, &all).unwrap();
    let (mut portable, mut vector) = (Image::filled(0, 0, 0u8), Image::filled(0, 0, 0u8));
    let direct = hsv::RangeTable::new(&ranges());
    for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
        let view = view.with_order(order);
        colours().classify_into_on(Isa::Portable, &view, &mut portable);
        // The portable lookup is the portable two-table classification …
        hsv::classify_into_on(Isa::Portable, &view, &direct, &mut vector);
        assert!(portable == vector, "direct {order:?}");
        // … and each vector path of either is the portable lookup.
        for isa in vector_paths() {
            colours().classify_into_on(isa, &view, &mut vector);
            assert!(portable == vector, "colour table {isa:?} {order:?}");
            hsv::classify_into_on(isa, &view, &direct, &mut vector);
            assert!(portable == vector, "two tables {isa:?} {order:?}");
        }
    }
}

/// The selections the detector packs: the plant (white or green), the propellers, each fruit.
const PACKED: [u8; 5] = [1 | 2, 4 | 8, 16, 32, 64];

/// The classes and the masks of `PACKED` as the portable code gives them: the classes looked
/// up pixel by pixel, then each mask packed from them on its own.
fn packed_reference(view: &RgbView<'_>) -> (Image<u8>, Vec<BitMask>) {
    let mut classes = Image::filled(0, 0, 0u8);
    colours().classify_into_on(Isa::Portable, view, &mut classes);
    let masks = PACKED
        .iter()
        .map(|&b| {
            let mut m = BitMask::default();
            BitMask::from_classes_into(&classes, b, &mut m);
            m
        })
        .collect();
    (classes, masks)
}

/// [`hsv::ColourTable::classify_packed_into_on`] on `isa`, into masks left dirty by a frame of
/// another size (so a bit not written would show).
fn packed_on(isa: Isa, view: &RgbView<'_>) -> (Image<u8>, Vec<BitMask>) {
    let mut classes = Image::filled(3, 2, 0xFFu8);
    let mut masks: [BitMask; 5] = std::array::from_fn(|_| {
        let mut m = BitMask::default();
        m.reset_on(view.width() + 65, view.height() + 1);
        m
    });
    colours().classify_packed_into_on(isa, view, PACKED, &mut classes, masks.each_mut());
    (classes, masks.into())
}

#[test]
fn the_packing_gather_classifies_and_packs_every_colour_as_the_portable_code() {
    let all: Vec<u8> = (0u32..1 << 24)
        .flat_map(|i| [(i >> 16) as u8, (i >> 8) as u8, i as u8])
        .collect();
    let view = RgbView::new(4096, 4096, &all).unwrap();
    for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
        let view = view.with_order(order);
        let want = packed_reference(&view);
        assert!(
            packed_on(Isa::Portable, &view) == want,
            "portable {order:?}"
        );
        for isa in vector_paths() {
            assert!(packed_on(isa, &view) == want, "{isa:?} {order:?}");
        }
    }
}

#[test]
fn the_active_path_is_the_best_unless_forced() {
    let forced = std::env::var("FRUITCOUNT_SIMD").is_ok_and(|v| v.trim() == "portable");
    let want = if forced || vector_paths().is_empty() {
        Isa::Portable
    } else {
        Isa::Avx2
    };
    assert_eq!(Isa::active(), want);
    assert_eq!(Isa::Portable.name(), "portable");
    assert!(Isa::Portable.available());
}

/// `n` bytes of a xorshift stream from `seed`.
fn random_bytes(n: usize, seed: u64) -> Vec<u8> {
    let mut s = seed | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 32) as u8
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn the_packing_gather_is_the_portable_code_on_every_size(
        w in 1usize..200,
        h in 1usize..4,
        pad in 0usize..7,
        bgr in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let stride = 3 * w + pad;
        let data = random_bytes(stride * h, seed);
        let order = if bgr { ChannelOrder::Bgr } else { ChannelOrder::Rgb };
        let view = RgbView::with_stride(w, h, stride, &data).unwrap().with_order(order);
        let want = packed_reference(&view);
        prop_assert_eq!(&packed_on(Isa::Portable, &view), &want);
        for isa in vector_paths() {
            prop_assert_eq!(&packed_on(isa, &view), &want);
        }
    }

    #[test]
    fn the_neutral_samples_are_the_straightforward_ones(
        w in 1usize..700,
        first in 0usize..5,
        step in 1usize..7,
        bgr in any::<bool>(),
        min_max in any::<u8>(),
        seed in any::<u64>(),
    ) {
        let mut s = seed | 1;
        // Near-grey pixels (a level, each channel a little below it) among any colours.
        let row: Vec<u8> = (0..w)
            .flat_map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let level = (s >> 8) as u8;
                if s & 3 == 0 {
                    [(s >> 16) as u8, (s >> 24) as u8, (s >> 32) as u8]
                } else {
                    [0, 1, 2].map(|k| level.saturating_sub((s >> (40 + 6 * k) & 0x1F) as u8))
                }
            })
            .collect();
        // (sample number, candidate) of every neutral sample.
        let want: Vec<(usize, u32)> = (first..w)
            .step_by(step)
            .enumerate()
            .filter_map(|(k, x)| {
                let p = &row[3 * x..3 * x + 3];
                let (r, g, b) = if bgr { (p[2], p[1], p[0]) } else { (p[0], p[1], p[2]) };
                let (max, min) = (r.max(g).max(b), r.min(g).min(b));
                (max >= min_max && 3 * u32::from(max - min) <= u32::from(max))
                    .then(|| (k, u32::from(r) | u32::from(g) << 8 | u32::from(b) << 16))
            })
            .collect();
        for isa in vector_paths() {
            let mut out = vec![0u32; want.len() + 8];
            let (done, n) = fruitcount_vision::simd::neutral_samples(
                isa, &row, first, step, bgr, min_max, &mut out,
            );
            // Every whole group of eight whose last read is inside the row.
            let samples = if w > first { (w - first - 1) / step + 1 } else { 0 };
            prop_assert!(done <= samples && done % 8 == 0);
            prop_assert!(samples < 16 || done + 9 >= samples, "{} of {}", done, samples);
            let taken: Vec<u32> = want.iter().filter(|&&(k, _)| k < done).map(|&(_, c)| c).collect();
            prop_assert_eq!(&out[..n], &taken[..]);
        }
    }

    #[test]
    fn the_gather_paths_are_the_portable_ones_on_every_size(
        w in 1usize..70,
        h in 1usize..4,
        pad in 0usize..7,
        bgr in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let stride = 3 * w + pad;
        let data = random_bytes(stride * h, seed);
        let order = if bgr { ChannelOrder::Bgr } else { ChannelOrder::Rgb };
        let view = RgbView::with_stride(w, h, stride, &data).unwrap().with_order(order);
        let (mut portable, mut vector) = (Image::filled(0, 0, 0u8), Image::filled(0, 0, 0u8));
        colours().classify_into_on(Isa::Portable, &view, &mut portable);
        let direct = hsv::RangeTable::new(&ranges());
        for isa in vector_paths() {
            colours().classify_into_on(isa, &view, &mut vector);
            prop_assert_eq!(&vector, &portable);
            hsv::classify_into_on(isa, &view, &direct, &mut vector);
            prop_assert_eq!(&vector, &portable);
        }
    }
}
