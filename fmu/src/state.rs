//! The serialised FMU state: self-contained bytes, restorable in another instance or another process.
//!
//! Layout (all integers little-endian):
//!
//! | bytes        | content                                                          |
//! |--------------|------------------------------------------------------------------|
//! | 0..8         | magic `TGLVSTAT`                                                 |
//! | 8..12        | format version, `u32` ([`VERSION`])                              |
//! | 12..16       | GUID length `g`, `u32`                                           |
//! | 16..16+g     | the GUID of the FMU that wrote it (ASCII)                        |
//! | next 8       | payload length `n`, `u64`                                        |
//! | next n       | payload: postcard 1 of [`crate::instance::Core`]                 |
//! | last 8       | FNV-1a 64 checksum of every byte before it                       |
//!
//! The payload holds plain values only (no pointers): the state-machine state, time, every variable's value,
//! counters and the whole pipeline state. postcard (a stable, documented wire format: varint integers,
//! little-endian IEEE 754 floats) stores `f64` as its bit pattern, so a restored instance continues bit-identically.
//! Version 2 was bincode 1's encoding (unmaintained, RUSTSEC-2025-0141); version 3 is postcard's.

use crate::instance::Core;

/// The first bytes of every serialised state.
pub const MAGIC: &[u8; 8] = b"TGLVSTAT";
/// The version of the format; bumped whenever [`Core`] or the pipeline state changes shape.
pub const VERSION: u32 = 3;

/// Why bytes are not a state this FMU can restore.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    #[error("the serialized FMU state is truncated ({len} bytes)")]
    Truncated { len: usize },
    #[error("the serialized FMU state does not start with the magic {MAGIC:?}")]
    BadMagic,
    #[error("the serialized FMU state has format version {got}, this FMU reads version {VERSION}")]
    BadVersion { got: u32 },
    #[error("the serialized FMU state was written by the FMU with GUID {got:?}, not this one ({expected:?})")]
    WrongGuid { got: String, expected: String },
    #[error("the serialized FMU state's checksum does not match: the bytes are corrupt")]
    BadChecksum,
    #[error("the serialized FMU state cannot be encoded or decoded: {0}")]
    Codec(String),
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Encodes a state.
pub fn encode(core: &Core, guid: &str) -> Result<Vec<u8>, StateError> {
    let payload = postcard::to_allocvec(core).map_err(|e| StateError::Codec(e.to_string()))?;
    let mut out = Vec::with_capacity(payload.len() + guid.len() + 40);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(out)
}

fn take<'a>(bytes: &'a [u8], at: &mut usize, n: usize) -> Result<&'a [u8], StateError> {
    let end = at.checked_add(n).filter(|&e| e <= bytes.len()).ok_or(StateError::Truncated { len: bytes.len() })?;
    let s = &bytes[*at..end];
    *at = end;
    Ok(s)
}

/// Decodes and checks a state written by the FMU with this GUID.
pub fn decode(bytes: &[u8], guid: &str) -> Result<Core, StateError> {
    let mut at = 0;
    if take(bytes, &mut at, 8)? != MAGIC {
        return Err(StateError::BadMagic);
    }
    let version = u32::from_le_bytes(take(bytes, &mut at, 4)?.try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(StateError::BadVersion { got: version });
    }
    let g = u32::from_le_bytes(take(bytes, &mut at, 4)?.try_into().expect("4 bytes")) as usize;
    let got = String::from_utf8_lossy(take(bytes, &mut at, g)?).into_owned();
    if got != guid {
        return Err(StateError::WrongGuid { got, expected: guid.into() });
    }
    let n = u64::from_le_bytes(take(bytes, &mut at, 8)?.try_into().expect("8 bytes"));
    let n = usize::try_from(n).map_err(|_| StateError::Truncated { len: bytes.len() })?;
    let payload = take(bytes, &mut at, n)?;
    let body_end = at;
    let sum = u64::from_le_bytes(take(bytes, &mut at, 8)?.try_into().expect("8 bytes"));
    if at != bytes.len() {
        return Err(StateError::Codec(format!("{} trailing bytes", bytes.len() - at)));
    }
    if fnv1a(&bytes[..body_end]) != sum {
        return Err(StateError::BadChecksum);
    }
    postcard::from_bytes(payload).map_err(|e| StateError::Codec(e.to_string()))
}
