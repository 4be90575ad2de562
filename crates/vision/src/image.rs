//! Image containers: a dense row-major single-channel [`Image`] (masks are `Image<u8>` with
//! values 0 and 1), an RGB view with an arbitrary row stride, and integer rectangles.

use crate::error::{Result, VisionError};

/// A dense, row-major, single-channel image.
#[derive(Clone, Debug, PartialEq)]
pub struct Image<T> {
    width: usize,
    height: usize,
    data: Vec<T>,
}

impl<T> Default for Image<T> {
    /// An empty (0 × 0) image.
    fn default() -> Self {
        Self {
            width: 0,
            height: 0,
            data: Vec::new(),
        }
    }
}

/// A binary mask: 0 (off) or 1 (on) per pixel. Kernels that take masks treat any non-zero
/// value as on and always write 0 or 1.
pub type Mask = Image<u8>;

impl<T: Copy> Image<T> {
    /// An image filled with `value`.
    pub fn filled(width: usize, height: usize, value: T) -> Self {
        Self {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// Makes this image `width × height`, every pixel `value`, reusing its buffer (no new
    /// allocation once the buffer is large enough).
    pub fn reset(&mut self, width: usize, height: usize, value: T) {
        self.width = width;
        self.height = height;
        self.data.clear();
        self.data.resize(width * height, value);
    }

    /// Makes this image `width × height` for a kernel that writes every pixel: the buffer is
    /// reused and, when it already has that many pixels, not cleared (its values are stale
    /// until overwritten).
    pub fn resize_for_overwrite(&mut self, width: usize, height: usize, value: T) {
        self.width = width;
        self.height = height;
        if self.data.len() != width * height {
            self.data.clear();
            self.data.resize(width * height, value);
        }
    }

    /// Wraps a row-major buffer.
    ///
    /// # Errors
    /// [`VisionError::BufferSize`] when `data.len() != width * height`.
    pub fn from_vec(width: usize, height: usize, data: Vec<T>) -> Result<Self> {
        if data.len() != width * height {
            return Err(VisionError::BufferSize {
                name: "image",
                width,
                height,
                expected: width * height,
                actual: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Builds an image from a function of the pixel coordinates.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> T) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major.
    pub fn data(&self) -> &[T] {
        &self.data
    }

    /// The pixels, row-major, mutable.
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Consumes the image and returns its buffer.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// The pixel at (x, y). Panics outside the image, like slice indexing.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> T {
        self.data[y * self.width + x]
    }

    /// Sets the pixel at (x, y).
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, value: T) {
        self.data[y * self.width + x] = value;
    }

    /// Row `y`.
    #[inline]
    pub fn row(&self, y: usize) -> &[T] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Row `y`, mutable.
    #[inline]
    pub fn row_mut(&mut self, y: usize) -> &mut [T] {
        &mut self.data[y * self.width..(y + 1) * self.width]
    }

    /// A copy of the rectangle `rect` (which must lie inside the image).
    pub fn crop(&self, rect: Rect) -> Self {
        let mut out = Self {
            width: 0,
            height: 0,
            data: Vec::new(),
        };
        self.crop_into(rect, &mut out);
        out
    }

    /// Copies the rectangle `rect` (which must lie inside the image) into `out`, reusing its
    /// buffer.
    pub fn crop_into(&self, rect: Rect, out: &mut Self) {
        out.width = rect.width();
        out.height = rect.height();
        out.data.clear();
        for y in rect.y0..rect.y1 {
            out.data.extend_from_slice(&self.row(y)[rect.x0..rect.x1]);
        }
    }
}

impl Mask {
    /// An empty (0 × 0) mask, to be filled by a kernel's `_into` form.
    pub fn empty() -> Self {
        Self {
            width: 0,
            height: 0,
            data: Vec::new(),
        }
    }

    /// The smallest rectangle holding every on pixel, if any.
    pub fn bounding_box(&self) -> Option<Rect> {
        let mut b: Option<Rect> = None;
        for y in 0..self.height {
            let row = self.row(y);
            let Some(first) = row.iter().position(|&v| v != 0) else {
                continue;
            };
            let last = row.iter().rposition(|&v| v != 0).unwrap_or(first);
            b = Some(match b {
                None => Rect {
                    x0: first,
                    y0: y,
                    x1: last + 1,
                    y1: y + 1,
                },
                Some(r) => Rect {
                    x0: r.x0.min(first),
                    y0: r.y0,
                    x1: r.x1.max(last + 1),
                    y1: y + 1,
                },
            });
        }
        b
    }

    /// Number of pixels that are on.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&v| v != 0).count()
    }

    /// Pixel-wise AND with `other` (same size), in place.
    pub fn and_assign(&mut self, other: &Mask) {
        for (a, &b) in self.data.iter_mut().zip(&other.data) {
            *a = u8::from((*a != 0) & (b != 0));
        }
    }

    /// Pixel-wise OR with `other` (same size), in place.
    pub fn or_assign(&mut self, other: &Mask) {
        for (a, &b) in self.data.iter_mut().zip(&other.data) {
            *a = u8::from((*a != 0) | (b != 0));
        }
    }

    /// Pixel-wise AND NOT `other` (same size), in place.
    pub fn and_not_assign(&mut self, other: &Mask) {
        for (a, &b) in self.data.iter_mut().zip(&other.data) {
            *a = u8::from((*a != 0) & (b == 0));
        }
    }
}

/// A half-open integer rectangle `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Rect {
    /// First column.
    pub x0: usize,
    /// First row.
    pub y0: usize,
    /// One past the last column.
    pub x1: usize,
    /// One past the last row.
    pub y1: usize,
}

impl Rect {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    /// Number of pixels.
    pub fn area(&self) -> usize {
        self.width() * self.height()
    }

    /// The rectangle grown by `m` pixels on every side, clipped to a `width × height` image.
    pub fn expand(&self, m: usize, width: usize, height: usize) -> Rect {
        Rect {
            x0: self.x0.saturating_sub(m),
            y0: self.y0.saturating_sub(m),
            x1: (self.x1 + m).min(width),
            y1: (self.y1 + m).min(height),
        }
    }
}

/// The order of the three channels of a colour pixel in memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ChannelOrder {
    /// Red, green, blue (PNG, numpy images from most readers, ROS `rgb8`).
    #[default]
    Rgb,
    /// Blue, green, red (OpenCV's `imread`, ROS `bgr8`).
    Bgr,
}

impl ChannelOrder {
    /// The byte offsets of red and blue within a pixel.
    #[inline]
    pub fn red_blue(self) -> (usize, usize) {
        match self {
            ChannelOrder::Rgb => (0, 2),
            ChannelOrder::Bgr => (2, 0),
        }
    }
}

/// A borrowed interleaved 8-bit colour image (3 channels), with a row stride in bytes so that
/// rows of a larger or padded buffer can be read without a copy, and the order of its channels.
///
/// ```
/// use fruitcount_vision::{ChannelOrder, RgbView};
/// let bgr = [0u8, 0, 255]; // one red pixel, stored blue-green-red
/// let view = RgbView::new(1, 1, &bgr)?.with_order(ChannelOrder::Bgr);
/// assert_eq!(view.rgb_pixel(0, 0), [255, 0, 0]);
/// # Ok::<(), fruitcount_vision::VisionError>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct RgbView<'a> {
    width: usize,
    height: usize,
    stride: usize,
    order: ChannelOrder,
    data: &'a [u8],
}

impl<'a> RgbView<'a> {
    /// A tightly packed image (`stride = 3 * width`).
    ///
    /// # Errors
    /// [`VisionError::BufferSize`] when the buffer does not hold `width * height` pixels.
    pub fn new(width: usize, height: usize, data: &'a [u8]) -> Result<Self> {
        Self::with_stride(width, height, 3 * width, data)
    }

    /// An image whose rows start `stride` bytes apart.
    ///
    /// # Errors
    /// [`VisionError::BufferSize`] when the stride is shorter than a row or the buffer is too
    /// short for the last row.
    pub fn with_stride(width: usize, height: usize, stride: usize, data: &'a [u8]) -> Result<Self> {
        let needed = if height == 0 {
            0
        } else {
            (height - 1) * stride + 3 * width
        };
        if stride < 3 * width || data.len() < needed {
            return Err(VisionError::BufferSize {
                name: "rgb",
                width,
                height,
                expected: needed.max(3 * width * height),
                actual: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            stride,
            order: ChannelOrder::Rgb,
            data,
        })
    }

    /// The same pixels, read in channel order `order` (a view is red-green-blue unless told).
    pub fn with_order(self, order: ChannelOrder) -> Self {
        Self { order, ..self }
    }

    /// The order of the channels in memory.
    pub fn order(&self) -> ChannelOrder {
        self.order
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Row `y` as `3 * width` bytes.
    #[inline]
    pub fn row(&self, y: usize) -> &'a [u8] {
        &self.data[y * self.stride..y * self.stride + 3 * self.width]
    }

    /// The three bytes at (x, y), in memory order.
    #[inline]
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = y * self.stride + 3 * x;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// The colour at (x, y) as red, green, blue, whatever the memory order.
    #[inline]
    pub fn rgb_pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let p = self.pixel(x, y);
        let (r, b) = self.order.red_blue();
        [p[r], p[1], p[b]]
    }
}
