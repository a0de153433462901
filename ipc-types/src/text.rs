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

    /// Formats `what` straight into the buffer, truncated at a character boundary: no
    /// allocation, so the RT thread may use it.
    pub fn from_display(what: &dyn core::fmt::Display) -> Self {
        struct Fill<'a>(&'a mut [u8; REASON_BYTES], usize);
        impl core::fmt::Write for Fill<'_> {
            fn write_str(&mut self, s: &str) -> core::fmt::Result {
                let room = REASON_BYTES - self.1;
                let mut end = s.len().min(room);
                while !s.is_char_boundary(end) {
                    end -= 1;
                }
                self.0[self.1..self.1 + end].copy_from_slice(&s.as_bytes()[..end]);
                self.1 += end;
                Ok(())
            }
        }
        let mut r = Self::default();
        let _ = core::fmt::write(&mut Fill(&mut r.bytes, 0), format_args!("{what}"));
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
