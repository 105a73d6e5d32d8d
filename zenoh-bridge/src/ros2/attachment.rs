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
    /// same GID, different publishers of one session get different ones. For profiles without liveliness tokens
    /// (ros2dds); rmw_zenoh's entities use [`Gid::of_token`].
    pub fn from_parts(session_id: &[u8], entity_id: u64) -> Self {
        let mut out = [0u8; 16];
        for (half, chunk) in out.chunks_exact_mut(8).enumerate() {
            let mut h = DefaultHasher::new();
            (b"teleglove-gid", half, session_id, entity_id).hash(&mut h);
            chunk.copy_from_slice(&h.finish().to_le_bytes());
        }
        Self(out)
    }

    /// The GID rmw_zenoh gives the entity whose liveliness token is `token` (`liveliness_utils.cpp`,
    /// `Entity::Entity`): the XXH3 128-bit hash (seed 0) of the token's key expression, its low 64 bits then its
    /// high 64 bits, each little-endian (the `memcpy` of `simplified_XXH128_hash_t.low64` and `.high64` on a
    /// little-endian machine).
    pub fn of_token(token: &str) -> Self {
        Self(xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gids_are_rmw_zenohs_xxh3_of_the_token() {
        // Worked out with the xxHash project's own C library (libxxhash 0.8.1, `XXH3_128bits`, through Python's
        // ctypes): the empty input (xxHash's documented XXH3-128 of nothing, 99aa06d3014798d8 6001c324468d497f) and
        // a publisher token of rmw_zenoh's shape, 184 bytes (the 129-240 byte branch of the algorithm).
        let cases = [
            ("", "7f498d4624c30160d8984701d306aa99"),
            (
                "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/\
                 RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,",
                "eb85fa883b7846dc448a4501890ad062",
            ),
        ];
        for (token, want) in cases {
            let got: String = Gid::of_token(token).0.iter().map(|b| format!("{b:02x}")).collect();
            assert_eq!(got, want, "{token}");
        }
    }
}
