//! A small CDR encoder and decoder: the plain little-endian CDR (XCDR1, encapsulation
//! `CDR_LE`, bytes `00 01 00 00`) that ROS 2 serializes its messages in, as Fast-CDR writes it
//! for rmw_zenoh.
//!
//! Every value is aligned to its own size (up to 8) counted from the end of the 4-byte
//! encapsulation header; a string is a `u32` length that counts its NUL, its UTF-8 bytes and
//! the NUL; a sequence is a `u32` element count and the elements; a fixed array is its elements.
//!
//! The reader never trusts a length: a count larger than the bytes left, a string without its
//! NUL or not UTF-8, a header other than `CDR_LE`/`CDR_BE`, or bytes left over at the end are
//! [`CdrError`]s, and no allocation is larger than the payload.

use std::fmt;

/// The 4 bytes in front of every little-endian CDR payload.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a payload could not be decoded: what, and the byte offset (in the payload, header
/// included) where it went wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError {
    pub offset: usize,
    pub what: String,
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CDR byte {}: {}", self.offset, self.what)
    }
}

impl std::error::Error for CdrError {}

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
    pub fn new() -> CdrWriter {
        CdrWriter {
            buf: CDR_LE_HEADER.to_vec(),
        }
    }

    fn align(&mut self, size: usize) {
        let body = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (size - body % size) % size;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i64(&mut self, v: i64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn string(&mut self, v: &str) {
        self.len(v.len() + 1);
        self.buf.extend_from_slice(v.as_bytes());
        self.buf.push(0);
    }

    /// A sequence's element count.
    pub fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    pub fn bytes(&mut self, v: &[u8]) {
        self.len(v.len());
        self.buf.extend_from_slice(v);
    }

    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR payload (little- or big-endian, per its header).
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header.
    pub fn new(buf: &'a [u8]) -> Result<CdrReader<'a>, CdrError> {
        let header = buf.get(..4).ok_or_else(|| CdrError {
            offset: 0,
            what: format!(
                "{} bytes: shorter than the 4-byte encapsulation header",
                buf.len()
            ),
        })?;
        let little = match header[..2] {
            [0x00, 0x01] => true,
            [0x00, 0x00] => false,
            _ => {
                return Err(CdrError {
                    offset: 0,
                    what: format!(
                        "encapsulation {:02x}{:02x} is not plain CDR (0001 little-endian or 0000 big-endian)",
                        header[0], header[1]
                    ),
                });
            }
        };
        Ok(CdrReader {
            buf,
            pos: 4,
            little,
        })
    }

    fn error(&self, what: impl Into<String>) -> CdrError {
        CdrError {
            offset: self.pos,
            what: what.into(),
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CdrError> {
        let end = self.pos.checked_add(n).filter(|&end| end <= self.buf.len());
        let Some(end) = end else {
            return Err(self.error(format!(
                "{what}: needs {n} bytes, {} left",
                self.buf.len() - self.pos
            )));
        };
        let bytes = &self.buf[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    fn align(&mut self, size: usize, what: &str) -> Result<(), CdrError> {
        let body = self.pos - 4;
        let pad = (size - body % size) % size;
        self.take(pad, what).map(|_| ())
    }

    fn fixed<const N: usize>(&mut self, what: &str) -> Result<[u8; N], CdrError> {
        self.align(N, what)?;
        let bytes = self.take(N, what)?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    pub fn u8(&mut self, what: &str) -> Result<u8, CdrError> {
        Ok(self.take(1, what)?[0])
    }

    pub fn bool(&mut self, what: &str) -> Result<bool, CdrError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(CdrError {
                offset: self.pos - 1,
                what: format!("{what}: {other} is not a boolean (0 or 1)"),
            }),
        }
    }

    pub fn i32(&mut self, what: &str) -> Result<i32, CdrError> {
        self.fixed::<4>(what).map(i32::from_le_bytes)
    }

    pub fn u32(&mut self, what: &str) -> Result<u32, CdrError> {
        self.fixed::<4>(what).map(u32::from_le_bytes)
    }

    pub fn f32(&mut self, what: &str) -> Result<f32, CdrError> {
        self.fixed::<4>(what).map(f32::from_le_bytes)
    }

    pub fn i64(&mut self, what: &str) -> Result<i64, CdrError> {
        self.fixed::<8>(what).map(i64::from_le_bytes)
    }

    pub fn u64(&mut self, what: &str) -> Result<u64, CdrError> {
        self.fixed::<8>(what).map(u64::from_le_bytes)
    }

    pub fn f64(&mut self, what: &str) -> Result<f64, CdrError> {
        self.fixed::<8>(what).map(f64::from_le_bytes)
    }

    /// A sequence's element count, checked against the bytes left (each element takes at
    /// least `min_element_bytes`, so a count cannot make the caller allocate past the payload).
    pub fn len(&mut self, what: &str, min_element_bytes: usize) -> Result<usize, CdrError> {
        let n = self.u32(what)? as usize;
        let left = self.buf.len() - self.pos;
        if n.saturating_mul(min_element_bytes.max(1)) > left {
            return Err(self.error(format!(
                "{what}: {n} elements cannot fit in the {left} bytes left"
            )));
        }
        Ok(n)
    }

    pub fn string(&mut self, what: &str) -> Result<String, CdrError> {
        let n = self.len(what, 1)?;
        if n == 0 {
            return Err(self.error(format!(
                "{what}: a string length counts its NUL, 0 is not one"
            )));
        }
        let start = self.pos;
        let bytes = self.take(n, what)?;
        let (text, nul) = bytes.split_at(n - 1);
        if nul != [0] || text.contains(&0) {
            return Err(CdrError {
                offset: start,
                what: format!("{what}: the string is not NUL-terminated"),
            });
        }
        String::from_utf8(text.to_vec()).map_err(|_| CdrError {
            offset: start,
            what: format!("{what}: the string is not UTF-8"),
        })
    }

    pub fn bytes(&mut self, what: &str) -> Result<Vec<u8>, CdrError> {
        let n = self.len(what, 1)?;
        Ok(self.take(n, what)?.to_vec())
    }

    /// Every byte read: bytes left over mean the payload is not the type it claims.
    pub fn finish(self) -> Result<(), CdrError> {
        // Fast-CDR may pad the end to a multiple of 4; more than that is another type.
        let left = self.buf.len() - self.pos;
        if left >= 4 || self.buf[self.pos..].iter().any(|&b| b != 0) {
            return Err(self.error(format!("{left} bytes left over after the message")));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_aligned_from_the_end_of_the_header() {
        // Proves the layout Fast-CDR writes: a u8, then a u32 at body offset 4, then an f64 at 8.
        let mut w = CdrWriter::new();
        w.u8(7);
        w.u32(0x0102_0304);
        w.f64(1.5);
        w.string("ab");
        let bytes = w.finish();
        assert_eq!(&bytes[..4], &CDR_LE_HEADER);
        assert_eq!(bytes[4], 7);
        assert_eq!(&bytes[8..12], &[4, 3, 2, 1]);
        assert_eq!(&bytes[12..20], &1.5f64.to_le_bytes());
        assert_eq!(&bytes[20..27], &[3, 0, 0, 0, b'a', b'b', 0]);
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.u32("b").unwrap(), 0x0102_0304);
        assert_eq!(r.f64("c").unwrap(), 1.5);
        assert_eq!(r.string("d").unwrap(), "ab");
        r.finish().unwrap();
    }

    #[test]
    fn lying_lengths_and_truncation_are_errors_not_allocations() {
        // Proves a hostile count is refused before anything is allocated for it.
        let mut w = CdrWriter::new();
        w.u32(u32::MAX);
        let bytes = w.finish();
        let err = CdrReader::new(&bytes)
            .unwrap()
            .len("markers", 8)
            .unwrap_err();
        assert!(err.what.contains("cannot fit"), "{err}");
        let err = CdrReader::new(&bytes[..6]).unwrap().u32("x").unwrap_err();
        assert_eq!(err.offset, 4);
        assert!(CdrReader::new(&[1, 2]).is_err());
        assert!(CdrReader::new(&[0x00, 0x07, 0, 0]).is_err());
        // A string without its NUL.
        let bytes = [0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b'];
        assert!(CdrReader::new(&bytes).unwrap().string("s").is_err());
        // Trailing bytes.
        let mut w = CdrWriter::new();
        w.u64(1);
        w.u64(2);
        let bytes = w.finish();
        let mut r = CdrReader::new(&bytes).unwrap();
        r.u64("a").unwrap();
        assert!(r.finish().is_err());
    }
}
