//! Plain CDR (XCDR1, as ROS 2 uses it) with its 4-byte encapsulation header.
//!
//! A serialized message is `[0x00, 0x01, 0x00, 0x00]` (CDR little-endian, no options) followed by the body.
//! Every primitive is aligned to its own size, counted from the start of the body (after the header).
//! Strings are a `u32` length that counts the terminating NUL, the UTF-8 bytes, then the NUL; sequences are a
//! `u32` element count followed by the elements. The writer always writes little-endian; the reader also accepts
//! big-endian bodies (`[0x00, 0x00, ..]`), which some DDS vendors send.

use super::Ros2Error;

/// The encapsulation header of a little-endian plain CDR message.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Builds one CDR message.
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
    /// A writer holding only the little-endian encapsulation header.
    pub fn new() -> Self {
        let mut buf = Vec::with_capacity(256);
        buf.extend_from_slice(&CDR_LE_HEADER);
        Self { buf }
    }

    /// Pads with zeros so that the next value starts at a multiple of `n` bytes from the body's start.
    fn align(&mut self, n: usize) {
        let body_len = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (n - body_len % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// Writes an `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Writes a `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Writes a `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Writes a sequence length; fails when it does not fit the `u32` of the format.
    pub fn len(&mut self, n: usize) -> Result<(), Ros2Error> {
        let n = u32::try_from(n).map_err(|_| Ros2Error::TooLong { len: n })?;
        self.u32(n);
        Ok(())
    }

    /// Writes a `string`: it must not hold a NUL byte, which would end it early for every reader.
    pub fn string(&mut self, s: &str) -> Result<(), Ros2Error> {
        if s.as_bytes().contains(&0) {
            return Err(Ros2Error::NulInString { value: s.to_owned() });
        }
        self.len(s.len() + 1)?;
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }

    /// Writes a `string[]`.
    pub fn strings<S: AsRef<str>>(&mut self, items: &[S]) -> Result<(), Ros2Error> {
        self.len(items.len())?;
        items.iter().try_for_each(|s| self.string(s.as_ref()))
    }

    /// Writes a `float64[]`.
    pub fn f64s(&mut self, items: &[f64]) -> Result<(), Ros2Error> {
        self.len(items.len())?;
        items.iter().for_each(|&v| self.f64(v));
        Ok(())
    }

    /// The finished message, header included.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR message, checking every length against the bytes that are left.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
    little_endian: bool,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header (plain CDR, either byte order) and starts at the body.
    pub fn new(bytes: &'a [u8]) -> Result<Self, Ros2Error> {
        let header: [u8; 4] =
            bytes.get(..4).and_then(|h| h.try_into().ok()).ok_or(Ros2Error::Truncated { offset: 0, needed: 4 })?;
        let little_endian = match header[..2] {
            [0x00, 0x01] => true,
            [0x00, 0x00] => false,
            _ => return Err(Ros2Error::Encapsulation { header }),
        };
        Ok(Self { body: &bytes[4..], pos: 0, little_endian })
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], Ros2Error> {
        self.pos = self.pos.next_multiple_of(N);
        let bytes =
            self.body.get(self.pos..self.pos + N).ok_or(Ros2Error::Truncated { offset: self.pos + 4, needed: N })?;
        self.pos += N;
        let mut out: [u8; N] = bytes.try_into().expect("slice of length N");
        if !self.little_endian {
            out.reverse();
        }
        Ok(out)
    }

    /// Reads an `int32`.
    pub fn i32(&mut self) -> Result<i32, Ros2Error> {
        self.take::<4>().map(i32::from_le_bytes)
    }

    /// Reads a `uint32`.
    pub fn u32(&mut self) -> Result<u32, Ros2Error> {
        self.take::<4>().map(u32::from_le_bytes)
    }

    /// Reads a `float64`.
    pub fn f64(&mut self) -> Result<f64, Ros2Error> {
        self.take::<8>().map(f64::from_le_bytes)
    }

    /// Reads a sequence length whose elements take at least `min_elem_size` bytes each, refusing a count that the
    /// remaining bytes cannot hold (so that a corrupt length never allocates gigabytes).
    pub fn len(&mut self, min_elem_size: usize) -> Result<usize, Ros2Error> {
        let offset = self.pos + 4;
        let n = self.u32()? as usize;
        let left = self.body.len().saturating_sub(self.pos);
        if n.saturating_mul(min_elem_size) > left {
            return Err(Ros2Error::BadLength { offset, len: n });
        }
        Ok(n)
    }

    /// Reads a `string` (UTF-8, NUL-terminated).
    pub fn string(&mut self) -> Result<String, Ros2Error> {
        let offset = self.pos + 4;
        let n = self.len(1)?;
        if n == 0 {
            return Err(Ros2Error::BadLength { offset, len: 0 });
        }
        let bytes = &self.body[self.pos..self.pos + n];
        self.pos += n;
        let (text, nul) = bytes.split_at(n - 1);
        if nul != [0] {
            return Err(Ros2Error::BadString { offset });
        }
        String::from_utf8(text.to_vec()).map_err(|_| Ros2Error::BadString { offset })
    }

    /// Reads a `string[]`.
    pub fn strings(&mut self) -> Result<Vec<String>, Ros2Error> {
        let n = self.len(5)?;
        (0..n).map(|_| self.string()).collect()
    }

    /// Reads a `float64[]`.
    pub fn f64s(&mut self) -> Result<Vec<f64>, Ros2Error> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// Fails unless the whole body was read (up to 3 bytes of final padding are allowed).
    pub fn finish(self) -> Result<(), Ros2Error> {
        let left = self.body.len() - self.pos;
        if left > 3 {
            return Err(Ros2Error::TrailingBytes { len: left });
        }
        Ok(())
    }
}
