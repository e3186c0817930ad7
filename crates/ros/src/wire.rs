//! A bounds-checked byte cursor and writer shared by the ROS 1 and CDR codecs: every read says
//! how much it needs and fails with [`DecodeError::Truncated`] instead of panicking.

use crate::DecodeError;

/// Reads primitives from a message. `align` is false for ROS 1 (packed) and true for CDR,
/// where a primitive of size n starts at a multiple of n counted from `origin`.
pub(crate) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    origin: usize,
    big: bool,
    align: bool,
}

impl<'a> Cursor<'a> {
    /// ROS 1: little-endian, packed.
    pub fn ros1(buf: &'a [u8]) -> Self {
        Cursor {
            buf,
            pos: 0,
            origin: 0,
            big: false,
            align: false,
        }
    }

    /// CDR body starting at `origin` (after the 4-byte encapsulation header).
    pub fn cdr(buf: &'a [u8], origin: usize, big: bool) -> Self {
        Cursor {
            buf,
            pos: origin,
            origin,
            big,
            align: true,
        }
    }

    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if self.remaining() < n {
            return Err(DecodeError::Truncated {
                offset: self.pos,
                needed: n,
                available: self.remaining(),
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn pad(&mut self, size: usize) -> Result<(), DecodeError> {
        if self.align {
            let rel = self.pos - self.origin;
            let skip = (size - rel % size) % size;
            self.take(skip)?;
        }
        Ok(())
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        self.pad(N)?;
        let mut b = [0u8; N];
        b.copy_from_slice(self.take(N)?);
        if self.big {
            b.reverse();
        }
        Ok(b)
    }

    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1)?[0])
    }

    pub fn bool(&mut self) -> Result<bool, DecodeError> {
        Ok(self.u8()? != 0)
    }

    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    /// A sequence length, checked against what is left so garbage cannot ask for gigabytes.
    /// `min_elem` is the least number of bytes one element takes.
    pub fn seq_len(&mut self, what: &'static str, min_elem: usize) -> Result<usize, DecodeError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(min_elem.max(1)) > self.remaining() {
            return Err(DecodeError::BadLength {
                what,
                value: n as u64,
                len: self.buf.len(),
            });
        }
        Ok(n)
    }

    /// A string: ROS 1 is length + bytes, CDR is length (with the NUL) + bytes + NUL.
    pub fn string(&mut self, what: &'static str) -> Result<String, DecodeError> {
        let n = self.seq_len(what, 1)?;
        let mut bytes = self.take(n)?;
        if self.align
            && let Some((&0, rest)) = bytes.split_last()
        {
            bytes = rest;
        }
        String::from_utf8(bytes.to_vec()).map_err(|_| DecodeError::NotText { what })
    }

    /// Where a length-prefixed byte sequence lies in the buffer (consumed, not copied).
    pub fn bytes_range(
        &mut self,
        what: &'static str,
    ) -> Result<std::ops::Range<usize>, DecodeError> {
        let n = self.seq_len(what, 1)?;
        let start = self.pos;
        self.take(n)?;
        Ok(start..start + n)
    }
}

/// Writes primitives; the mirror of [`Cursor`] (ROS 1 is always little-endian).
pub(crate) struct Writer {
    pub buf: Vec<u8>,
    origin: usize,
    align: bool,
    big: bool,
}

impl Writer {
    pub fn ros1(capacity: usize) -> Self {
        Writer {
            buf: Vec::with_capacity(capacity),
            origin: 0,
            align: false,
            big: false,
        }
    }

    /// CDR in either byte order, encapsulation header included.
    pub fn cdr(capacity: usize, big: bool) -> Self {
        let mut buf = Vec::with_capacity(capacity + 4);
        buf.extend_from_slice(&[0, if big { 0 } else { 1 }, 0, 0]);
        Writer {
            buf,
            origin: 4,
            align: true,
            big,
        }
    }

    fn pad(&mut self, size: usize) {
        if self.align {
            while !(self.buf.len() - self.origin).is_multiple_of(size) {
                self.buf.push(0);
            }
        }
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn u32(&mut self, v: u32) {
        self.pad(4);
        let b = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.buf.extend_from_slice(&b);
    }

    pub fn i32(&mut self, v: i32) {
        self.u32(v as u32);
    }

    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }

    pub fn f64(&mut self, v: f64) {
        self.pad(8);
        let b = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.buf.extend_from_slice(&b);
    }

    pub fn string(&mut self, s: &str) {
        if self.align {
            self.u32(s.len() as u32 + 1);
            self.buf.extend_from_slice(s.as_bytes());
            self.buf.push(0);
        } else {
            self.u32(s.len() as u32);
            self.buf.extend_from_slice(s.as_bytes());
        }
    }

    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
    }
}
