//! A fixed-size, NUL-padded UTF-8 text field for the reason a request was refused.

use iceoryx2::prelude::*;

pub const REASON_BYTES: usize = 120;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("steady::Reason")]
#[repr(C)]
pub struct Reason {
    pub bytes: [u8; REASON_BYTES],
}

impl Default for Reason {
    fn default() -> Self {
        Self {
            bytes: [0; REASON_BYTES],
        }
    }
}

impl Reason {
    /// Truncated at a character boundary to fit.
    pub fn new(text: &str) -> Self {
        let mut r = Self::default();
        let mut end = text.len().min(REASON_BYTES);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        r.bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        r
    }

    /// The text up to the first NUL; invalid UTF-8 from a foreign sender reads lossily.
    pub fn text(&self) -> String {
        let end = self
            .bytes
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(REASON_BYTES);
        String::from_utf8_lossy(&self.bytes[..end]).into_owned()
    }
}
