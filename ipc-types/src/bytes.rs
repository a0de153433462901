//! The daemon's and the plant's requests, statuses, telemetry and stats as bytes, for a transport beyond shared memory (the
//! remote bridge): each is plain data without padding (tested against the layouts), every
//! field an integer, a float or an array of them, so its bytes are its value and every
//! bit pattern of the right length is one.

use crate::messages::{
    DaemonRequest, DaemonStatus, LoopStats, PlantRequest, PlantStatus, Telemetry,
};

/// Bytes that are not one message: the length names what was expected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{message} takes {expected} bytes, got {got}")]
pub struct WrongSize {
    pub message: &'static str,
    pub expected: usize,
    pub got: usize,
}

macro_rules! plain_bytes {
    ($t:ty, $name:literal) => {
        impl $t {
            pub fn as_bytes(&self) -> &[u8] {
                // SAFETY: the type has no padding (`layouts_have_no_padding`), so every
                // byte of it is initialised; the slice lives as long as `self`.
                unsafe {
                    std::slice::from_raw_parts(
                        (self as *const Self).cast::<u8>(),
                        size_of::<Self>(),
                    )
                }
            }

            pub fn read_bytes(bytes: &[u8]) -> Result<Self, WrongSize> {
                if bytes.len() != size_of::<Self>() {
                    return Err(WrongSize {
                        message: $name,
                        expected: size_of::<Self>(),
                        got: bytes.len(),
                    });
                }
                // SAFETY: the length is the type's, and every bit pattern of it is a
                // value (integers, floats and arrays of them only); read unaligned.
                Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) })
            }
        }
    };
}

plain_bytes!(DaemonRequest, "DaemonRequest");
plain_bytes!(DaemonStatus, "DaemonStatus");
plain_bytes!(Telemetry, "Telemetry");
plain_bytes!(LoopStats, "LoopStats");
plain_bytes!(PlantRequest, "PlantRequest");
plain_bytes!(PlantStatus, "PlantStatus");

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::layouts;

    #[test]
    fn layouts_have_no_padding() {
        for name in [
            "DaemonRequest",
            "DaemonStatus",
            "Telemetry",
            "LoopStats",
            "PlantRequest",
            "PlantStatus",
        ] {
            let l = layouts().into_iter().find(|l| l.name == name).unwrap();
            let fields: usize = l.fields.iter().map(|f| f.2).sum();
            assert_eq!(
                fields,
                l.size,
                "{name} has {} bytes of padding",
                l.size - fields
            );
        }
    }

    #[test]
    fn a_status_round_trips_and_a_short_one_is_refused() {
        let mut s = DaemonStatus {
            cycle: 1234,
            x_m: [0.01, -0.02, 0.03],
            ..DaemonStatus::default()
        };
        s.reason = crate::Reason::new("refused: why");
        let back = DaemonStatus::read_bytes(s.as_bytes()).unwrap();
        assert_eq!(back, s);
        assert_eq!(
            DaemonStatus::read_bytes(&s.as_bytes()[1..]),
            Err(WrongSize {
                message: "DaemonStatus",
                expected: size_of::<DaemonStatus>(),
                got: size_of::<DaemonStatus>() - 1
            })
        );
        let r = DaemonRequest::encode(&crate::Command::Hold);
        assert_eq!(DaemonRequest::read_bytes(r.as_bytes()), Ok(r));
    }
}
