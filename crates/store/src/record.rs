//! The byte layout of one stored record, and its checksum. Pure: no database in here.
//!
//! ```text
//! record   = version:u8 || payload_len:u32 LE || payload || checksum:[u8; 32]
//! checksum = blake3( "navchain-store/record/v1" || table name || 0x00 || key bytes || payload )
//! ```
//!
//! The checksum covers the table and the key as well as the payload, so a record that redb
//! returns for the wrong key (a damaged branch page) fails verification just as a flipped payload
//! byte does.

/// The version byte at the front of every record.
pub const RECORD_VERSION: u8 = 1;

/// Bytes before the payload: the version byte and the payload length.
pub const RECORD_HEADER_BYTES: usize = 1 + 4;

/// Bytes of the trailing checksum.
pub const CHECKSUM_BYTES: usize = 32;

const CHECKSUM_DOMAIN: &[u8] = b"navchain-store/record/v1";

/// Why a record did not verify. The store adds the table, key and path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordFault {
    /// Fewer bytes than the fixed header and checksum.
    TooShort { len_bytes: usize },
    /// The version byte is not one this build reads.
    Version { found: u8, expected: u8 },
    /// The length field disagrees with the record's size.
    Length {
        declared_bytes: usize,
        actual_bytes: usize,
    },
    /// The checksum does not match the content.
    Checksum { stored: String, computed: String },
}

impl std::fmt::Display for RecordFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordFault::TooShort { len_bytes } => {
                write!(
                    f,
                    "record of {len_bytes} bytes is shorter than header and checksum"
                )
            }
            RecordFault::Version { found, expected } => {
                write!(f, "record version {found}, expected {expected}")
            }
            RecordFault::Length {
                declared_bytes,
                actual_bytes,
            } => write!(
                f,
                "record declares a {declared_bytes}-byte payload but holds {actual_bytes} bytes"
            ),
            RecordFault::Checksum { stored, computed } => {
                write!(f, "checksum mismatch: stored {stored}, computed {computed}")
            }
        }
    }
}

fn checksum(table: &str, key: &[u8], payload: &[u8]) -> [u8; CHECKSUM_BYTES] {
    let mut hasher = blake3::Hasher::new();
    hasher.update(CHECKSUM_DOMAIN);
    hasher.update(table.as_bytes());
    hasher.update(&[0]);
    hasher.update(key);
    hasher.update(payload);
    *hasher.finalize().as_bytes()
}

/// Wraps `payload` into a record for `table` at `key`. The caller bounds the payload size
/// (`u32` length), see `RECORD_PAYLOAD_BYTES_MAX` in the store.
pub fn seal(table: &str, key: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(RECORD_HEADER_BYTES + payload.len() + CHECKSUM_BYTES);
    out.push(RECORD_VERSION);
    // Truncation cannot happen: the store rejects payloads above u32::MAX long before this.
    let len = u32::try_from(payload.len()).unwrap_or(u32::MAX);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&checksum(table, key, payload));
    out
}

/// Checks a record read from `table` at `key` and returns its payload.
pub fn open<'a>(table: &str, key: &[u8], record: &'a [u8]) -> Result<&'a [u8], RecordFault> {
    if record.len() < RECORD_HEADER_BYTES + CHECKSUM_BYTES {
        return Err(RecordFault::TooShort {
            len_bytes: record.len(),
        });
    }
    if record[0] != RECORD_VERSION {
        return Err(RecordFault::Version {
            found: record[0],
            expected: RECORD_VERSION,
        });
    }
    let declared_bytes = u32::from_le_bytes([record[1], record[2], record[3], record[4]]) as usize;
    let actual_bytes = record.len() - RECORD_HEADER_BYTES - CHECKSUM_BYTES;
    if declared_bytes != actual_bytes {
        return Err(RecordFault::Length {
            declared_bytes,
            actual_bytes,
        });
    }
    let payload = &record[RECORD_HEADER_BYTES..RECORD_HEADER_BYTES + actual_bytes];
    let stored = &record[RECORD_HEADER_BYTES + actual_bytes..];
    let computed = checksum(table, key, payload);
    if stored != computed {
        return Err(RecordFault::Checksum {
            stored: hex32(stored),
            computed: hex32(&computed),
        });
    }
    Ok(payload)
}

fn hex32(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    // A sealed record opens to the same payload under the same table and key.
    #[test]
    fn seal_then_open_roundtrips() {
        let record = seal("blocks", &7u64.to_be_bytes(), b"payload");
        assert_eq!(
            open("blocks", &7u64.to_be_bytes(), &record),
            Ok(&b"payload"[..])
        );
    }

    // Every single flipped bit is caught, whether in header, payload or checksum.
    #[test]
    fn every_bit_flip_is_detected() {
        let key = 3u64.to_be_bytes();
        let record = seal("certificates", &key, b"some certificate bytes");
        for i in 0..record.len() * 8 {
            let mut bad = record.clone();
            bad[i / 8] ^= 1 << (i % 8);
            assert!(
                open("certificates", &key, &bad).is_err(),
                "flip of bit {i} passed"
            );
        }
    }

    // A record moved to another key or table does not verify there.
    #[test]
    fn record_is_bound_to_table_and_key() {
        let record = seal("blocks", &1u64.to_be_bytes(), b"x");
        assert!(matches!(
            open("blocks", &2u64.to_be_bytes(), &record),
            Err(RecordFault::Checksum { .. })
        ));
        assert!(matches!(
            open("snapshots", &1u64.to_be_bytes(), &record),
            Err(RecordFault::Checksum { .. })
        ));
    }

    // Truncated records are reported as such, never read out of bounds.
    #[test]
    fn truncated_records_are_rejected() {
        let record = seal("blocks", &1u64.to_be_bytes(), b"abcdef");
        for len in 0..record.len() {
            assert!(open("blocks", &1u64.to_be_bytes(), &record[..len]).is_err());
        }
    }
}
