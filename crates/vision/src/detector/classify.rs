//! Phase 1: every pixel's colour classes in one pass.
//!
//! A [`Classifier`] holds the compiled ranges of one [`Params`]: a small two-level table
//! ([`hsv::RangeTable`]) from the first frame, and after a few frames the 16 MiB table of every
//! colour ([`hsv::ColourTable`], built once by one thread while the others go on with the small
//! table). Both give exactly the same bits.
//!
//! Bit layout of the classes image: white, green, the two propeller colours, then one bit per
//! species in [`Fruit::index`] order, whatever species a call asks for.

use super::params::Params;
use super::types::Fruit;
use crate::bits::BitMask;
use crate::hsv;
use crate::image::{Image, RgbView};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// White plant card.
pub(super) const WHITE: u8 = 1;
/// Green leaves.
pub(super) const GREEN: u8 = 2;
/// Either propeller colour.
pub(super) const PROPS: u8 = 4 | 8;
/// The bit of the first species.
const FRUIT0: usize = 4;

/// The class bit of a species.
pub(super) fn fruit_bit(fruit: Fruit) -> u8 {
    1 << (FRUIT0 + fruit.index())
}

/// Frames classified (by every detector of the process with the same colours) before the
/// 16 MiB colour table is built. A frame through the two small tables costs about 0.7 ms more
/// than through the big one, and building the big one about 50 ms of one core: it pays after
/// some 70 frames, so a single mission's few frames never build it and an evaluation builds it
/// once.
const COLOUR_TABLE_AFTER: usize = 64;

/// Compiled classifiers kept for reuse, most recent last.
const KEEP: usize = 4;

/// The compiled colour classes of one set of parameters, shared by the threads that detect with
/// one [`Detector`](super::Detector).
pub(super) struct Classifier {
    table: hsv::RangeTable,
    colours: OnceLock<hsv::ColourTable>,
    building: AtomicBool,
    frames: AtomicUsize,
}

impl Classifier {
    /// The classifier of `p`'s colour ranges, shared by every detector of the process that
    /// has the same ranges (the last [`KEEP`] sets of ranges compiled are kept), so that the
    /// many detectors of an evaluation (one per mission) compile their tables once.
    pub(super) fn shared(p: &Params) -> Arc<Self> {
        static CACHE: Mutex<Vec<Arc<Classifier>>> = Mutex::new(Vec::new());
        let ranges = p.colour_ranges();
        // A poisoned lock only means another thread panicked while holding it: the list of
        // compiled classifiers is still whole.
        let mut cache = CACHE
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(i) = cache.iter().position(|c| c.table.ranges() == ranges) {
            let c = cache.remove(i);
            cache.push(c.clone());
            return c;
        }
        let c = Arc::new(Self::new(p));
        if cache.len() >= KEEP {
            cache.remove(0);
        }
        cache.push(c.clone());
        c
    }

    /// The classifier of `p`'s colour ranges, in the bit layout above.
    fn new(p: &Params) -> Self {
        Self {
            table: hsv::RangeTable::new(&p.colour_ranges()),
            colours: OnceLock::new(),
            building: AtomicBool::new(false),
            frames: AtomicUsize::new(0),
        }
    }

    /// The classes of every pixel of `rgb` (its channels multiplied by `gains` when given: the
    /// colour constancy) into `out`, and the pixels having any of `bits[k]` into `masks[k]`,
    /// 64 per word. A frame that needs no correction goes through the big table in one pass
    /// that packs the masks too, once the table is built; the others are classified first and
    /// packed after. Every way gives the same bits.
    pub(super) fn classify_packed_into<const N: usize>(
        &self,
        rgb: &RgbView<'_>,
        gains: Option<&[f32; 3]>,
        bits: [u8; N],
        corrected: &mut Vec<u8>,
        out: &mut Image<u8>,
        masks: [&mut BitMask; N],
    ) -> crate::error::Result<()> {
        match gains {
            None => match self.colours.get() {
                Some(colours) => {
                    colours.classify_packed_into(rgb, bits, out, masks);
                    return Ok(());
                }
                None => self.classify_into(rgb, out),
            },
            Some(g) => self.classify_corrected_into(rgb, g, corrected, out)?,
        }
        crate::bits::classes_into_many(out, 0..out.height(), bits, masks);
        Ok(())
    }

    /// The classes of every pixel of `rgb` with its channels multiplied by `gains` (the colour
    /// constancy): through the big table in one pass when it is built, else by way of the
    /// corrected image in `corrected`. Both give the same bits.
    fn classify_corrected_into(
        &self,
        rgb: &RgbView<'_>,
        gains: &[f32; 3],
        corrected: &mut Vec<u8>,
        out: &mut Image<u8>,
    ) -> crate::error::Result<()> {
        if let Some(colours) = self.colours.get() {
            colours.classify_mapped_into(rgb, &super::constancy::luts(gains), out);
            return Ok(());
        }
        super::constancy::apply(rgb, gains, corrected);
        let view = RgbView::new(rgb.width(), rgb.height(), corrected)?.with_order(rgb.order());
        self.classify_into(&view, out);
        Ok(())
    }

    /// Whether the 16 MiB table is built.
    pub(super) fn has_colour_table(&self) -> bool {
        self.colours.get().is_some()
    }

    /// The classes of every pixel of `rgb`, in the view's channel order.
    fn classify_into(&self, rgb: &RgbView<'_>, out: &mut Image<u8>) {
        if let Some(colours) = self.colours.get() {
            return colours.classify_into(rgb, out);
        }
        let seen = self.frames.fetch_add(1, Ordering::Relaxed);
        // One thread builds the big table; the others go on with the small ones meanwhile.
        if seen + 1 >= COLOUR_TABLE_AFTER && !self.building.swap(true, Ordering::AcqRel) {
            let colours = self
                .colours
                .get_or_init(|| hsv::ColourTable::new(&self.table));
            return colours.classify_into(rgb, out);
        }
        hsv::classify_into(rgb, &self.table, out);
    }
}
