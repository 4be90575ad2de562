//! OMG CDR as ROS 2 puts it on the wire (and in MCAP files with the `cdr` message encoding).
//!
//! A payload starts with a 4-byte encapsulation header: a big-endian 16-bit representation
//! identifier and two option bytes. ROS 2 (Fast DDS, Cyclone DDS) writes `CDR_LE` (`00 01 00
//! 00`); the reader also takes `CDR_BE` and the XCDR2 plain kinds (`PLAIN_CDR2_LE/BE`, 8-byte
//! primitives aligned to 4). After the header every primitive is aligned to its own size,
//! counted from the first byte after the header; strings are a `u32` length that includes a
//! terminating NUL, the bytes and the NUL; sequences are a `u32` element count then the
//! elements; fixed arrays are the elements alone.

use thiserror::Error;

/// What can be wrong with a CDR payload.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    /// The payload ended before a field did.
    #[error("CDR payload ends at byte {len} but a field needs {needed} bytes from byte {at}")]
    Truncated {
        /// Where the field starts (from the start of the payload, header included).
        at: usize,
        /// How many bytes it needs.
        needed: usize,
        /// The payload's length.
        len: usize,
    },
    /// An encapsulation this decoder does not read (parameter lists, delimited XCDR2).
    #[error("unsupported CDR encapsulation 0x{0:04x} (expected CDR or plain XCDR2)")]
    Encapsulation(u16),
    /// A string that is not NUL-terminated UTF-8.
    #[error("bad string at byte {at}: {what}")]
    BadString {
        /// Where the string's length starts.
        at: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// A bool other than 0 or 1.
    #[error("bad bool {value} at byte {at}")]
    BadBool {
        /// Where.
        at: usize,
        /// The byte.
        value: u8,
    },
    /// Bytes left over after the message (a schema mismatch).
    #[error("{0} bytes left after the message (wrong message type?)")]
    Trailing(usize),
}

/// The CDR result type.
pub type Result<T> = std::result::Result<T, CdrError>;

/// The encapsulation identifiers.
pub mod encapsulation {
    /// Classic CDR, big-endian.
    pub const CDR_BE: u16 = 0x0000;
    /// Classic CDR, little-endian (what ROS 2 writes).
    pub const CDR_LE: u16 = 0x0001;
    /// XCDR2 plain, big-endian.
    pub const PLAIN_CDR2_BE: u16 = 0x0006;
    /// XCDR2 plain, little-endian.
    pub const PLAIN_CDR2_LE: u16 = 0x0007;
}

/// Writes one CDR_LE payload.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A payload holding only the `CDR_LE` encapsulation header.
    pub fn new() -> Self {
        Self::with_capacity(64)
    }

    /// The same with room for `n` bytes.
    pub fn with_capacity(n: usize) -> Self {
        let mut buf = Vec::with_capacity(n + 4);
        buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        Self { buf }
    }

    /// Pads with zeros to a multiple of `n` past the header.
    pub fn align(&mut self, n: usize) {
        let off = self.buf.len() - 4;
        let pad = (n - off % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// Writes raw bytes (no alignment).
    pub fn bytes(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }

    /// A `u8` (also `byte`, `char`).
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// A `bool`.
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    /// A `u32` (aligned to 4).
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.bytes(&v.to_le_bytes());
    }

    /// A length or element count: a `u32`.
    ///
    /// # Panics
    /// Never for in-memory data: lengths above `u32::MAX` cannot be encoded and are clamped
    /// by the callers' types (images are far smaller).
    pub fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// The bytes written, header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// The payload length so far, header included.
    pub fn position(&self) -> usize {
        self.buf.len()
    }
}

macro_rules! put {
    ($($name:ident: $t:ty),*) => {
        impl CdrWriter {
            $(
                #[doc = concat!("A `", stringify!($t), "`, aligned to its size.")]
                pub fn $name(&mut self, v: $t) {
                    self.align(std::mem::size_of::<$t>());
                    self.bytes(&v.to_le_bytes());
                }
            )*
        }
    };
}
put!(i8: i8, i16: i16, u16: u16, i32: i32, i64: i64, u64: u64, f32: f32, f64: f64);

/// Byte order and largest alignment of an encapsulation kind.
fn kind_layout(kind: u16) -> Result<(bool, usize)> {
    Ok(match kind {
        encapsulation::CDR_BE => (false, 8),
        encapsulation::CDR_LE => (true, 8),
        encapsulation::PLAIN_CDR2_BE => (false, 4),
        encapsulation::PLAIN_CDR2_LE => (true, 4),
        other => return Err(CdrError::Encapsulation(other)),
    })
}

/// Reads one CDR payload (any endianness, classic or plain XCDR2).
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
    little: bool,
    max_align: usize,
    /// Where the body starts in `buf` (alignment counts from there): 4 after the header.
    base: usize,
}

impl<'a> CdrReader<'a> {
    /// Reads the encapsulation header.
    ///
    /// # Errors
    /// [`CdrError::Truncated`] for fewer than 4 bytes; [`CdrError::Encapsulation`] for kinds
    /// other than classic CDR and plain XCDR2.
    pub fn new(buf: &'a [u8]) -> Result<Self> {
        if buf.len() < 4 {
            return Err(CdrError::Truncated {
                at: 0,
                needed: 4,
                len: buf.len(),
            });
        }
        let (little, max_align) = kind_layout(u16::from_be_bytes([buf[0], buf[1]]))?;
        Ok(Self {
            buf,
            pos: 4,
            little,
            max_align,
            base: 4,
        })
    }

    /// Reads a body whose encapsulation header was taken off (as DDS delivers it: the
    /// representation identifier apart from the bytes), `kind` being that identifier.
    ///
    /// ```
    /// use fruitcount_ros::{CdrReader, CdrWriter};
    /// let mut w = CdrWriter::new();
    /// w.u8(7);
    /// w.f64(2.5);
    /// let bytes = w.into_bytes();
    /// let mut r = CdrReader::with_kind(0x0001, &bytes[4..]).unwrap();
    /// assert_eq!((r.u8().unwrap(), r.f64().unwrap()), (7, 2.5));
    /// ```
    ///
    /// # Errors
    /// [`CdrError::Encapsulation`] for kinds other than classic CDR and plain XCDR2.
    pub fn with_kind(kind: u16, body: &'a [u8]) -> Result<Self> {
        let (little, max_align) = kind_layout(kind)?;
        Ok(Self {
            buf: body,
            pos: 0,
            little,
            max_align,
            base: 0,
        })
    }

    /// Whether the payload is little-endian.
    pub fn is_little_endian(&self) -> bool {
        self.little
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Where the next read starts, header included.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Fails unless every byte was read (alignment padding at the end is allowed).
    ///
    /// # Errors
    /// [`CdrError::Trailing`].
    pub fn finish(&self) -> Result<()> {
        // Writers may pad the payload to a multiple of 4.
        let rest = self.remaining();
        if rest == 0 || (rest < 4 && self.buf[self.pos..].iter().all(|&b| b == 0)) {
            Ok(())
        } else {
            Err(CdrError::Trailing(rest))
        }
    }

    fn align(&mut self, n: usize) -> Result<()> {
        let n = n.min(self.max_align);
        let off = self.pos - self.base;
        let pad = (n - off % n) % n;
        self.take(pad).map(|_| ())
    }

    /// `n` raw bytes.
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if n > self.remaining() {
            return Err(CdrError::Truncated {
                at: self.pos,
                needed: n,
                len: self.buf.len(),
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// A `u8`.
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }

    /// A `bool` (0 or 1).
    ///
    /// # Errors
    /// [`CdrError::Truncated`], [`CdrError::BadBool`].
    pub fn bool(&mut self) -> Result<bool> {
        let at = self.pos;
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            value => Err(CdrError::BadBool { at, value }),
        }
    }

    /// A sequence length, checked against the bytes left (each element takes at least
    /// `min_size` bytes), so a corrupt length cannot make the caller allocate.
    ///
    /// # Errors
    /// [`CdrError::Truncated`] when the elements cannot fit.
    pub fn len(&mut self, min_size: usize) -> Result<usize> {
        let at = self.pos;
        let n = self.u32()? as usize;
        let needed = n.saturating_mul(min_size.max(1));
        if needed > self.remaining() && min_size > 0 {
            return Err(CdrError::Truncated {
                at,
                needed: needed.saturating_add(4),
                len: self.buf.len(),
            });
        }
        Ok(n)
    }

    /// A string.
    ///
    /// # Errors
    /// [`CdrError::Truncated`], [`CdrError::BadString`].
    pub fn string(&mut self) -> Result<String> {
        let at = self.pos;
        let n = self.len(1)?;
        let bytes = self.take(n)?;
        let text = match bytes.split_last() {
            // Some writers emit a zero length for the empty string.
            None => &[][..],
            Some((0, text)) => text,
            Some(_) => {
                return Err(CdrError::BadString {
                    at,
                    what: "no terminating NUL",
                });
            }
        };
        String::from_utf8(text.to_vec()).map_err(|_| CdrError::BadString {
            at,
            what: "not UTF-8",
        })
    }
}

macro_rules! get {
    ($($name:ident: $t:ty),*) => {
        impl CdrReader<'_> {
            $(
                #[doc = concat!("A `", stringify!($t), "`, aligned to its size.")]
                ///
                /// # Errors
                /// [`CdrError::Truncated`].
                pub fn $name(&mut self) -> Result<$t> {
                    const N: usize = std::mem::size_of::<$t>();
                    self.align(N)?;
                    let b: [u8; N] = self.take(N)?.try_into().map_err(|_| CdrError::Truncated {
                        at: self.pos,
                        needed: N,
                        len: self.buf.len(),
                    })?;
                    Ok(if self.little { <$t>::from_le_bytes(b) } else { <$t>::from_be_bytes(b) })
                }
            )*
        }
    };
}
get!(i8: i8, i16: i16, u16: u16, i32: i32, u32: u32, i64: i64, u64: u64, f32: f32, f64: f64);

impl CdrWriter {
    /// A string (length with NUL, bytes, NUL).
    pub fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.bytes(s.as_bytes());
        self.u8(0);
    }
}
