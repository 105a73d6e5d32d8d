//! The serialised FMU state: self-contained bytes, restorable in another instance, another process, and the next
//! version of this FMU.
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
//! | next n       | payload: CBOR (RFC 8949) of [`crate::instance::Core`] and the variable names |
//! | last 8       | FNV-1a 64 checksum of every byte before it                       |
//!
//! The payload holds plain values only (no pointers): the state-machine state, time, every variable's value,
//! counters and the whole pipeline state. CBOR is self-describing: structs are maps keyed by field name, and
//! `f64` is stored as its IEEE 754 bit pattern, so a restored instance continues bit-identically.
//!
//! **A state written by one version loads in the next.** The variables' values are stored with their names and
//! restored by name, so variables may be added, removed or renumbered; a field added to any state type later
//! needs `#[serde(default)]` (a field removed is ignored). The fixture test
//! `test_a_state_of_an_earlier_version_loads` (tests/python/test_fmu_state.py) loads a state committed by an
//! earlier version, so a change that breaks this fails there. A state from another build (another GUID) is
//! accepted on these terms and the restore says so in the log.
//!
//! Versions: 2 was bincode 1 (unmaintained, RUSTSEC-2025-0141); 3 was postcard of `Core` alone, by value
//! reference, so only the build that wrote it could read it (no reader is kept); 4 is CBOR with names. A later
//! format version keeps a reader for 4.

use serde::{Deserialize, Serialize};

use crate::instance::{Core, Values};
use crate::variables::{Type, table};

/// The first bytes of every serialised state.
pub const MAGIC: &[u8; 8] = b"TGLVSTAT";
/// The version of the format this FMU writes.
pub const VERSION: u32 = 4;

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
    let mut payload = Vec::new();
    ciborium::into_writer(&Saved { core, names: Names::of_table() }, &mut payload)
        .map_err(|e| StateError::Codec(e.to_string()))?;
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

/// A decoded state.
#[derive(Debug)]
pub struct Decoded {
    pub core: Core,
    /// The GUID of the FMU that wrote it, when that is not this build.
    pub other_build: Option<String>,
}

/// Decodes and checks a state written by this FMU (`guid`), or by another version of it.
pub fn decode(bytes: &[u8], guid: &str) -> Result<Decoded, StateError> {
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
    let loaded: Loaded = ciborium::from_reader(payload).map_err(|e| StateError::Codec(e.to_string()))?;
    Ok(Decoded { core: loaded.restore(), other_build: (got != guid).then_some(got) })
}

/// The names of the variables, by base type and value reference: what the stored values belong to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Names {
    reals: Vec<String>,
    integers: Vec<String>,
    booleans: Vec<String>,
    strings: Vec<String>,
}

impl Names {
    fn of_table() -> Names {
        let t = table();
        let names = |ty: Type| -> Vec<String> {
            (0..t.count(ty) as u32).map(|vr| t.get(ty, vr).map_or_else(String::new, |v| v.name.clone())).collect()
        };
        Names {
            reals: names(Type::Real),
            integers: names(Type::Integer),
            booleans: names(Type::Boolean),
            strings: names(Type::String),
        }
    }
}

#[derive(Serialize)]
struct Saved<'a> {
    core: &'a Core,
    names: Names,
}

#[derive(Deserialize)]
struct Loaded {
    core: Core,
    names: Names,
}

impl Loaded {
    /// The core with its values moved by name onto this build's variables: a variable this build no longer has
    /// is dropped, one the writer did not have keeps its start value.
    fn restore(self) -> Core {
        let Loaded { mut core, names } = self;
        let mut values = Values::start();
        remap(&names.reals, &core.values.reals, Type::Real, &mut values.reals);
        remap(&names.integers, &core.values.integers, Type::Integer, &mut values.integers);
        remap(&names.booleans, &core.values.booleans, Type::Boolean, &mut values.booleans);
        remap(&names.strings, &core.values.strings, Type::String, &mut values.strings);
        core.values = values;
        core
    }
}

fn remap<T: Clone>(names: &[String], stored: &[T], ty: Type, into: &mut [T]) {
    let t = table();
    for (name, value) in names.iter().zip(stored) {
        if let Some(var) = t.by_name(name).filter(|v| v.ty == ty) {
            into[var.vr as usize] = value.clone();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn core() -> Core {
        Core::new()
    }

    #[test]
    fn a_state_round_trips_and_says_which_build_wrote_it() {
        let mut c = core();
        c.time = 1.25;
        c.values.reals[0] = f64::from_bits(0x3ff0_0000_0000_0001);
        let bytes = encode(&c, "this").unwrap();
        let same = decode(&bytes, "this").unwrap();
        assert_eq!(same.other_build, None);
        assert_eq!(same.core.values, c.values);
        assert_eq!(same.core.time.to_bits(), c.time.to_bits());
        let other = decode(&bytes, "next").unwrap();
        assert_eq!(other.other_build.as_deref(), Some("this"));
        assert_eq!(other.core.values, c.values);
    }

    #[test]
    fn values_are_restored_by_name() {
        let mut c = core();
        let t = table();
        let last = t.count(Type::Real) - 1;
        c.values.reals[last] = 42.0;
        // The writer had the variables in the reverse order, and one this build does not know.
        let mut names = Names::of_table();
        names.reals.reverse();
        names.reals.push("removed.variable".into());
        let mut reals = c.values.reals.clone();
        reals.reverse();
        reals.push(7.0);
        c.values.reals = reals;
        let restored = Loaded { core: c, names }.restore();
        assert_eq!(restored.values.reals[last], 42.0);
        assert_eq!(restored.values.reals.len(), t.count(Type::Real));
    }

    #[test]
    fn bad_bytes_are_refused_with_their_reason() {
        let bytes = encode(&core(), "g").unwrap();
        let mut future = bytes.clone();
        future[8..12].copy_from_slice(&(VERSION + 1).to_le_bytes());
        type Check = fn(&StateError) -> bool;
        let cases: [(&[u8], Check); 4] = [
            (&bytes[..10], |e| matches!(e, StateError::Truncated { .. })),
            (b"NOTSTATEAAAAAAAAAAAAAAAA", |e| matches!(e, StateError::BadMagic)),
            (&future, |e| matches!(e, StateError::BadVersion { .. })),
            (&bytes[..bytes.len() - 1], |e| matches!(e, StateError::Truncated { .. } | StateError::BadChecksum)),
        ];
        for (bad, expected) in cases {
            let e = decode(bad, "g").unwrap_err();
            assert!(expected(&e), "{e}");
        }
        let mut flipped = bytes.clone();
        let mid = flipped.len() / 2;
        flipped[mid] ^= 0x40;
        assert_eq!(decode(&flipped, "g").unwrap_err(), StateError::BadChecksum);
    }
}
