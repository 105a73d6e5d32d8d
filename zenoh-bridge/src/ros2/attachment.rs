//! The attachment rmw_zenoh requires on every sample (it drops samples without one).
//!
//! Layout (33 bytes, the `zenoh_ext::z_serialize` encoding of `(i64, i64, Vec<u8>)`): the sequence number
//! (`i64` little-endian, from 1 per publisher), the source timestamp (`i64` little-endian, ns since the Unix
//! epoch), the GID length as a LEB128 byte (always 16) and the 16-byte GID of the publisher.

use std::hash::{DefaultHasher, Hash, Hasher};

use super::Ros2Error;

/// The length of an rmw_zenoh attachment, bytes.
pub const ATTACHMENT_LEN: usize = 33;

/// The global id of a ROS 2 publisher (16 bytes), unique in the ROS graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Gid(pub [u8; 16]);

impl Gid {
    /// A GID derived from the Zenoh session id's bytes and a per-session entity number: the same inputs give the
    /// same GID, different publishers of one session get different ones.
    pub fn from_parts(session_id: &[u8], entity_id: u64) -> Self {
        let mut out = [0u8; 16];
        for (half, chunk) in out.chunks_exact_mut(8).enumerate() {
            let mut h = DefaultHasher::new();
            (b"teleglove-gid", half, session_id, entity_id).hash(&mut h);
            chunk.copy_from_slice(&h.finish().to_le_bytes());
        }
        Self(out)
    }
}

/// One rmw_zenoh attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number, from 1.
    pub sequence_number: i64,
    /// When the sample was published, ns since the Unix epoch.
    pub source_timestamp_ns: i64,
    /// The publisher's GID.
    pub gid: Gid,
}

impl Attachment {
    /// The 33 bytes on the wire.
    pub fn to_bytes(&self) -> [u8; ATTACHMENT_LEN] {
        let mut out = [0u8; ATTACHMENT_LEN];
        out[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        out[16] = 16;
        out[17..].copy_from_slice(&self.gid.0);
        out
    }

    /// Parses the 33 bytes of an attachment.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, Ros2Error> {
        if bytes.len() != ATTACHMENT_LEN || bytes[16] != 16 {
            return Err(Ros2Error::BadAttachment { len: bytes.len() });
        }
        let i64_at = |at: usize| i64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
        Ok(Self {
            sequence_number: i64_at(0),
            source_timestamp_ns: i64_at(8),
            gid: Gid(bytes[17..].try_into().expect("16 bytes")),
        })
    }
}
