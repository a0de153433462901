//! rmw_zenoh's attachment: what every sample, service call and reply carries beside its
//! CDR payload, by which a receiver counts losses and matches a reply to its call.

/// rmw_zenoh's attachment on every sample, request and reply (a receiver drops one
/// without it): the sender's sequence number and the source time, i64 little-endian
/// each, then the 16-byte GID after the length 16 as a one-byte varint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub sequence: i64,
    pub source_time_ns: i64,
    pub gid: [u8; 16],
}

impl Attachment {
    pub const LEN: usize = 33;

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut a = Vec::with_capacity(Self::LEN);
        a.extend_from_slice(&self.sequence.to_le_bytes());
        a.extend_from_slice(&self.source_time_ns.to_le_bytes());
        a.push(16);
        a.extend_from_slice(&self.gid);
        a
    }

    /// None for bytes that are not one (another length, or not a 16-byte GID).
    pub fn read(a: &[u8]) -> Option<Self> {
        if a.len() != Self::LEN || a[16] != 16 {
            return None;
        }
        Some(Self {
            sequence: i64::from_le_bytes(a[..8].try_into().ok()?),
            source_time_ns: i64::from_le_bytes(a[8..16].try_into().ok()?),
            gid: a[17..].try_into().ok()?,
        })
    }
}

pub fn attachment(sequence: i64, source_time_ns: i64, gid: &[u8; 16]) -> Vec<u8> {
    Attachment {
        sequence,
        source_time_ns,
        gid: *gid,
    }
    .to_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_attachment_is_33_bytes_in_rmw_zenohs_order() {
        let gid: [u8; 16] = std::array::from_fn(|i| 0x10 + i as u8);
        let a = attachment(1, 1_700_000_000_123_456_789, &gid);
        assert_eq!(a.len(), 33);
        assert_eq!(&a[..8], &1i64.to_le_bytes());
        assert_eq!(&a[8..16], &1_700_000_000_123_456_789i64.to_le_bytes());
        assert_eq!(a[16], 0x10);
        assert_eq!(&a[17..], &gid);
        let read = Attachment::read(&a).unwrap();
        assert_eq!((read.sequence, read.gid), (1, gid));
        assert_eq!(Attachment::read(&a[..32]), None);
    }
}
