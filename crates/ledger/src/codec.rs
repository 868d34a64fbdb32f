//! The canonical binary encoding of everything the ledger hashes, signs or sends.
//!
//! Rules (written out byte by byte in docs/FORMAT.md):
//! - integers are fixed-width little-endian (`u8`, `u16`, `u32`, `u64`); there are no floats:
//!   quality and stake are fixed-point integers (see [`crate::fixed`]);
//! - `bool` is one byte, 0 or 1 (anything else is refused);
//! - an optional value is a presence byte 0 or 1, then the value;
//! - a list is a `u32` element count, then the elements; each list has a named maximum
//!   ([`LIST_LEN_MAX`] and the constants beside each type) and decoding refuses a count
//!   above it, or above the bytes left in the input, before allocating anything;
//! - maps are encoded as lists sorted by key, so no hash-map order reaches a hash;
//! - every top-level structure (transaction, header, block, genesis, consensus message) starts
//!   with a version byte, [`VERSION`];
//! - `from_bytes` refuses trailing bytes, so each value has exactly one encoding.
//!
//! The consensus crate builds its messages with the same primitives: [`Encode`], [`Decode`],
//! [`Reader`], [`from_bytes`], [`put_list`], [`Reader::list`], [`put_version`],
//! [`Reader::version`].

use navchain_core::{HASH_LEN, Hash, LandmarkId, Quality, Recognition, RobotId, Stake};

use crate::error::DecodeError;

/// The encoding version written in front of every top-level structure.
pub const VERSION: u8 = 1;

/// The maximum element count of a list that has no tighter named bound.
pub const LIST_LEN_MAX: u32 = 1 << 16;

/// Most list elements reserved before any is decoded.
pub const PREALLOCATED_ELEMENTS_MAX: usize = 1024;

/// Writes a value in canonical form.
pub trait Encode {
    fn encode(&self, out: &mut Vec<u8>);

    fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.encode(&mut out);
        out
    }
}

/// Reads a value in canonical form. Implementations never panic and never allocate more than
/// the input could hold.
pub trait Decode: Sized {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError>;
}

/// Decodes a whole byte string, refusing trailing bytes.
pub fn from_bytes<T: Decode>(bytes: &[u8]) -> Result<T, DecodeError> {
    let mut r = Reader::new(bytes);
    let value = T::decode(&mut r)?;
    r.finish(std::any::type_name::<T>())?;
    Ok(value)
}

/// A cursor over input bytes.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Reader<'a> {
        Reader { bytes, pos: 0 }
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Bytes already read.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Fails unless the input is used up.
    pub fn finish(&self, what: &'static str) -> Result<(), DecodeError> {
        match self.remaining() {
            0 => Ok(()),
            remaining => Err(DecodeError::TrailingBytes { what, remaining }),
        }
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], DecodeError> {
        let remaining = self.remaining();
        if n > remaining {
            return Err(DecodeError::UnexpectedEnd {
                what,
                needed: n,
                remaining,
            });
        }
        let start = self.pos;
        self.pos += n;
        Ok(&self.bytes[start..start + n])
    }

    pub fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], DecodeError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N, what)?);
        Ok(out)
    }

    pub fn u8(&mut self, what: &'static str) -> Result<u8, DecodeError> {
        Ok(self.array::<1>(what)?[0])
    }

    pub fn u16(&mut self, what: &'static str) -> Result<u16, DecodeError> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }

    pub fn u32(&mut self, what: &'static str) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    pub fn u64(&mut self, what: &'static str) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    pub fn bool(&mut self, what: &'static str) -> Result<bool, DecodeError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(DecodeError::NonCanonical {
                what,
                reason: "a bool byte must be 0 or 1",
            }),
        }
    }

    /// Reads the version byte of a top-level structure and checks it is [`VERSION`].
    pub fn version(&mut self, what: &'static str) -> Result<u8, DecodeError> {
        let found = self.u8(what)?;
        if found != VERSION {
            return Err(DecodeError::BadVersion {
                what,
                found,
                expected: VERSION,
            });
        }
        Ok(found)
    }

    /// Reads a `u32` list length, refusing one above `max` or above the bytes left (every
    /// element takes at least one byte), so no allocation exceeds the input size.
    pub fn len(&mut self, max: u32, what: &'static str) -> Result<usize, DecodeError> {
        let len = self.u32(what)?;
        if len > max {
            return Err(DecodeError::TooLong {
                what,
                len: u64::from(len),
                max: u64::from(max),
            });
        }
        let len = len as usize;
        if len > self.remaining() {
            return Err(DecodeError::LengthBeyondInput {
                what,
                len: len as u64,
                remaining: self.remaining(),
            });
        }
        Ok(len)
    }

    /// Reads a list of at most `max` elements. The vector grows as elements decode (each one
    /// consumes input) instead of trusting the count up front: a count equal to the input size
    /// times a large element type would otherwise reserve many times the input's size.
    pub fn list<T: Decode>(&mut self, max: u32, what: &'static str) -> Result<Vec<T>, DecodeError> {
        let len = self.len(max, what)?;
        let mut out = Vec::with_capacity(len.min(PREALLOCATED_ELEMENTS_MAX));
        for _ in 0..len {
            out.push(T::decode(self)?);
        }
        Ok(out)
    }

    /// Reads a length-prefixed byte string of at most `max` bytes.
    pub fn bytes(&mut self, max: u32, what: &'static str) -> Result<Vec<u8>, DecodeError> {
        let len = self.len(max, what)?;
        Ok(self.take(len, what)?.to_vec())
    }

    /// Reads an optional value (presence byte 0 or 1).
    pub fn option<T: Decode>(&mut self, what: &'static str) -> Result<Option<T>, DecodeError> {
        if self.bool(what)? {
            Ok(Some(T::decode(self)?))
        } else {
            Ok(None)
        }
    }
}

pub fn put_u8(out: &mut Vec<u8>, v: u8) {
    out.push(v);
}

pub fn put_u16(out: &mut Vec<u8>, v: u16) {
    out.extend_from_slice(&v.to_le_bytes());
}

pub fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

pub fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

pub fn put_bool(out: &mut Vec<u8>, v: bool) {
    out.push(u8::from(v));
}

/// Writes [`VERSION`], the first byte of every top-level structure.
pub fn put_version(out: &mut Vec<u8>) {
    out.push(VERSION);
}

/// Writes a `u32` length. Callers keep lengths within their named maximum (checked in
/// validation), so a length never exceeds `u32::MAX`; saturating keeps the writer total.
pub fn put_len(out: &mut Vec<u8>, len: usize) {
    put_u32(out, u32::try_from(len).unwrap_or(u32::MAX));
}

/// Writes a list: `u32` count, then each element.
pub fn put_list<T: Encode>(out: &mut Vec<u8>, items: &[T]) {
    put_len(out, items.len());
    for item in items {
        item.encode(out);
    }
}

/// Writes a length-prefixed byte string.
pub fn put_bytes(out: &mut Vec<u8>, bytes: &[u8]) {
    put_len(out, bytes.len());
    out.extend_from_slice(bytes);
}

/// Writes an optional value.
pub fn put_option<T: Encode>(out: &mut Vec<u8>, value: &Option<T>) {
    match value {
        Some(v) => {
            put_bool(out, true);
            v.encode(out);
        }
        None => put_bool(out, false),
    }
}

macro_rules! int_codec {
    ($t:ty, $put:ident, $get:ident) => {
        impl Encode for $t {
            fn encode(&self, out: &mut Vec<u8>) {
                $put(out, *self);
            }
        }
        impl Decode for $t {
            fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
                r.$get(stringify!($t))
            }
        }
    };
}

int_codec!(u8, put_u8, u8);
int_codec!(u16, put_u16, u16);
int_codec!(u32, put_u32, u32);
int_codec!(u64, put_u64, u64);
int_codec!(bool, put_bool, bool);

/// A robot id is its `u32` position in the genesis.
impl Encode for RobotId {
    fn encode(&self, out: &mut Vec<u8>) {
        put_u32(out, self.0);
    }
}

impl Decode for RobotId {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(RobotId(r.u32("robot id")?))
    }
}

/// A landmark id is its `u32` index in the world.
impl Encode for LandmarkId {
    fn encode(&self, out: &mut Vec<u8>) {
        put_u32(out, self.0);
    }
}

impl Decode for LandmarkId {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(LandmarkId(r.u32("landmark id")?))
    }
}

/// A quality is its `u16` count of 1/10000 units.
impl Encode for Quality {
    fn encode(&self, out: &mut Vec<u8>) {
        put_u16(out, self.0);
    }
}

impl Decode for Quality {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Quality(r.u16("quality")?))
    }
}

/// A stake is its `u64` count of micro-units.
impl Encode for Stake {
    fn encode(&self, out: &mut Vec<u8>) {
        put_u64(out, self.0);
    }
}

impl Decode for Stake {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Stake(r.u64("stake")?))
    }
}

/// A recognition: landmark `u32`, then quality `u16`.
impl Encode for Recognition {
    fn encode(&self, out: &mut Vec<u8>) {
        self.landmark.encode(out);
        self.quality.encode(out);
    }
}

impl Decode for Recognition {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Recognition {
            landmark: LandmarkId(r.u32("recognition landmark")?),
            quality: Quality::decode(r)?,
        })
    }
}

impl Encode for Hash {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.0);
    }
}

impl Decode for Hash {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Hash(r.array::<HASH_LEN>("hash")?))
    }
}

impl<A: Encode, B: Encode> Encode for (A, B) {
    fn encode(&self, out: &mut Vec<u8>) {
        self.0.encode(out);
        self.1.encode(out);
    }
}

impl<A: Decode, B: Decode> Decode for (A, B) {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok((A::decode(r)?, B::decode(r)?))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // Proves integers are little-endian and fixed width, and round-trip.
    #[test]
    fn ints_little_endian() {
        let mut out = Vec::new();
        0x0102_0304u32.encode(&mut out);
        assert_eq!(out, [4, 3, 2, 1]);
        assert_eq!(from_bytes::<u32>(&out).unwrap(), 0x0102_0304);
        assert_eq!(from_bytes::<u64>(&u64::MAX.to_bytes()).unwrap(), u64::MAX);
    }

    // Proves trailing bytes, short input and non-canonical bools are refused.
    #[test]
    fn refuses_non_canonical() {
        assert!(matches!(
            from_bytes::<u16>(&[1, 2, 3]),
            Err(DecodeError::TrailingBytes { .. })
        ));
        assert!(matches!(
            from_bytes::<u32>(&[1, 2, 3]),
            Err(DecodeError::UnexpectedEnd { .. })
        ));
        assert!(from_bytes::<bool>(&[2]).is_err());
    }

    // Proves a list length larger than the input is refused before allocating.
    #[test]
    fn list_length_bounded_by_input() {
        let mut bytes = Vec::new();
        put_u32(&mut bytes, 60_000);
        bytes.extend_from_slice(&[0; 10]);
        let mut r = Reader::new(&bytes);
        assert!(matches!(
            r.list::<u64>(LIST_LEN_MAX, "xs"),
            Err(DecodeError::LengthBeyondInput { .. })
        ));
        let mut r = Reader::new(&bytes);
        assert!(matches!(
            r.list::<u8>(100, "xs"),
            Err(DecodeError::TooLong { .. })
        ));
    }
}
