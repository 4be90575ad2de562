//! The bit-packed masks' kernels against the byte-mask kernels (which `kernels.rs` checks
//! against brute force), on widths around a word's (1, 63, 64, 65, 127, 128, 129, …), with
//! solid blocks (so that words with an all-off or all-on neighbourhood take the short way) and
//! noise (so that the others are counted).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_vision::bits::{self, BitMask};
use fruitcount_vision::components::Components;
use fruitcount_vision::hsv;
use fruitcount_vision::median::median_mask;
use fruitcount_vision::morphology::{dilate_mask, erode_mask};
use fruitcount_vision::{Image, Mask};
use proptest::prelude::*;

/// Widths at and around word boundaries, and any other.
fn width() -> impl Strategy<Value = usize> {
    prop_oneof![
        prop::sample::select(vec![1usize, 2, 63, 64, 65, 127, 128, 129, 191, 192, 193]),
        1usize..260,
    ]
}

/// A mask of up to six filled rectangles over noise of some density (0 %, 2 %, 30 % or 100 %).
fn structured() -> impl Strategy<Value = Mask> {
    (
        width(),
        1usize..40,
        prop::collection::vec(any::<(u16, u16, u16, u16)>(), 0..6),
        prop::sample::select(vec![0u64, 2, 30, 100]),
        any::<u64>(),
    )
        .prop_map(|(w, h, rects, density, seed)| {
            let mut s = seed | 1;
            let mut m = Image::from_fn(w, h, |_, _| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                u8::from(s % 100 < density)
            });
            for (a, b, c, d) in rects {
                let (x0, y0) = (usize::from(a) % w, usize::from(b) % h);
                let (x1, y1) = (
                    (x0 + usize::from(c) % w).min(w),
                    (y0 + usize::from(d) % h).min(h),
                );
                for y in y0..y1 {
                    m.row_mut(y)[x0..x1].fill(1);
                }
            }
            m
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn packing_round_trips_and_keeps_the_tail_off(m in structured()) {
        let b = BitMask::from_mask(&m);
        prop_assert_eq!(b.to_mask(), m.clone());
        prop_assert_eq!(b.count(), m.count());
        prop_assert_eq!(b.bounding_box(), m.bounding_box());
        let w = m.width();
        for y in 0..m.height() {
            let last = b.row(y)[b.stride() - 1];
            if w % 64 != 0 {
                prop_assert_eq!(last >> (w % 64), 0);
            }
        }
    }

    #[test]
    fn dilation_is_the_byte_masks(m in structured(), kw in prop_oneof![0usize..70, 60usize..200], kh in 0usize..50) {
        let mut d = BitMask::default();
        bits::dilate_into(&BitMask::from_mask(&m), kw, kh, &mut d);
        prop_assert_eq!(d.to_mask(), dilate_mask(&m, kw, kh));
    }

    #[test]
    fn erosion_is_the_byte_masks(m in structured(), kw in 0usize..12, kh in 0usize..12) {
        let mut e = BitMask::default();
        bits::erode_into(&BitMask::from_mask(&m), kw, kh, &mut e);
        prop_assert_eq!(e.to_mask(), erode_mask(&m, kw, kh));
    }

    #[test]
    fn crops_are_the_byte_masks(m in structured(), a in any::<(u16, u16, u16, u16)>()) {
        let (w, h) = (m.width(), m.height());
        let (x0, y0) = (usize::from(a.0) % w, usize::from(a.1) % h);
        let rect = fruitcount_vision::Rect {
            x0,
            y0,
            x1: x0 + usize::from(a.2) % (w - x0 + 1),
            y1: y0 + usize::from(a.3) % (h - y0 + 1),
        };
        let mut c = BitMask::default();
        BitMask::from_mask(&m).crop_into(rect, &mut c);
        prop_assert_eq!(c.to_mask(), m.crop(rect));
    }

    #[test]
    fn median_is_the_byte_masks(m in structured(), k in 0usize..20) {
        // Up to 15 counted in bits; 16..20 (17, 19, 21 after rounding to odd) through bytes.
        let mut f = BitMask::default();
        bits::median_into(&BitMask::from_mask(&m), k, &mut f);
        prop_assert_eq!(f.to_mask(), median_mask(&m, k.max(1)));
    }

    #[test]
    fn runs_and_labels_are_the_byte_masks(m in structured()) {
        let b = BitMask::from_mask(&m);
        let (from_bytes, from_bits) = (Components::label(&m), Components::label_bits(&b));
        prop_assert_eq!(&from_bits.runs, &from_bytes.runs);
        prop_assert_eq!(&from_bits.run_label, &from_bytes.run_label);
        prop_assert_eq!(&from_bits.stats, &from_bytes.stats);
        for y in 0..m.height() {
            let mut filled = BitMask::new(m.width(), 1);
            for (x0, x1) in b.runs(y) {
                prop_assert!(x0 < x1 && x1 <= m.width());
                filled.fill_run(0, x0, x1);
            }
            prop_assert_eq!(filled.row(0), b.row(y));
        }
    }

    #[test]
    fn selecting_classes_is_hsv_select(
        w in width(),
        h in 1usize..8,
        bits in any::<u8>(),
        seed in any::<u64>(),
    ) {
        let mut s = seed | 1;
        let classes = Image::from_fn(w, h, |_, _| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 24) as u8
        });
        let mut b = BitMask::default();
        BitMask::from_classes_into(&classes, bits, &mut b);
        prop_assert_eq!(b.to_mask(), hsv::select(&classes, bits));
        // Three selections in one read, on some rows only.
        let (lo, hi) = ((seed % 3) as usize % h, h - (seed % 2) as usize);
        let sels = [bits, !bits, bits | 1];
        let [mut a0, mut a1, mut a2] = [BitMask::default(), BitMask::default(), BitMask::default()];
        bits::classes_into_many(&classes, lo..hi, sels, [&mut a0, &mut a1, &mut a2]);
        for (m, sel) in [a0, a1, a2].iter().zip(sels) {
            let mut want = hsv::select(&classes, sel);
            for y in (0..lo).chain(hi.max(lo)..h) {
                want.row_mut(y).fill(0);
            }
            prop_assert_eq!(m.to_mask(), want);
        }
    }
}

#[test]
fn the_all_on_mask_and_fills_at_word_edges() {
    for w in [1usize, 63, 64, 65, 128, 130] {
        let mut on = BitMask::default();
        on.reset_on(w, 3);
        assert_eq!(on.count(), 3 * w);
        assert_eq!(on.runs(1).collect::<Vec<_>>(), vec![(0, w)]);
        for (x0, x1) in [(0, 1), (0, w), (w - 1, w), (w / 2, w)] {
            let mut m = BitMask::new(w, 1);
            m.fill_run(0, x0, x1);
            assert_eq!(m.runs(0).collect::<Vec<_>>(), vec![(x0, x1)], "w {w}");
            assert_eq!(m.count(), x1 - x0);
        }
    }
    // The empty mask.
    let e = BitMask::new(0, 0);
    assert_eq!(e.count(), 0);
    assert_eq!(e.bounding_box(), None);
    let mut d = BitMask::default();
    bits::dilate_into(&e, 5, 5, &mut d);
    bits::median_into(&e, 5, &mut d);
    assert_eq!(d.count(), 0);
}
