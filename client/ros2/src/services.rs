//! The standard services steady answers (std_srvs/srv/SetBool and Trigger) and the
//! standard message it takes a set-point goal in, in CDR: requests read, responses made.
//! The service hashes are ROS's for the service type (its request, response and event
//! together, REP-2016), as rmw_zenoh puts them in the service's key.
//!
//! Requests come from the network, so they are read by hand against their exact size: a
//! general CDR decoder reserves a string's declared length before it looks at the bytes,
//! and a 30-byte goal could ask it for 4 GiB.

use crate::messages::cdr as to_cdr;
use crate::{Ros2Error, RosType};
use serde::Serialize;

/// std_srvs/srv/SetBool: rmw_zenoh names a service by its response type less `Response_`.
pub const SET_BOOL: RosType = RosType {
    name: "std_srvs::srv::dds_::SetBool_",
    hash: "RIHS01_abe9e4bb6b41b40e6789712c00ec8871923e089af3f667a79992a428cff2da0a",
};
pub const TRIGGER: RosType = RosType {
    name: "std_srvs::srv::dds_::Trigger_",
    hash: "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f",
};

/// Classic CDR, little-endian, no options: what every ROS 2 middleware on a
/// little-endian machine sends.
const CDR_LE: [u8; 4] = [0, 1, 0, 0];
/// The header, then the request's one byte (SetBool's `data`, Trigger's placeholder); a
/// sender may pad the end to four bytes.
const ONE_BYTE_REQUEST: std::ops::RangeInclusive<usize> = 5..=8;
/// A goal's frame name at most this long (ROS frame names are short).
pub const MAX_FRAME_ID: usize = 255;

fn malformed(message: &'static str, reason: String) -> Ros2Error {
    Ros2Error::Malformed {
        message,
        cause: reason,
    }
}

fn body<'a>(bytes: &'a [u8], message: &'static str) -> Result<&'a [u8], Ros2Error> {
    match bytes.split_first_chunk::<4>() {
        Some((header, body)) if *header == CDR_LE => Ok(body),
        _ => Err(malformed(
            message,
            format!(
                "{} bytes without the little-endian CDR header 00 01 00 00",
                bytes.len()
            ),
        )),
    }
}

/// The one byte of a one-field request, its size checked.
fn one_byte(bytes: &[u8], message: &'static str) -> Result<u8, Ros2Error> {
    if !ONE_BYTE_REQUEST.contains(&bytes.len()) {
        return Err(malformed(
            message,
            format!("{} bytes, not 5 to 8", bytes.len()),
        ));
    }
    Ok(body(bytes, message)?[0])
}

/// The `data` of a SetBool request.
pub fn read_set_bool(bytes: &[u8]) -> Result<bool, Ros2Error> {
    const MESSAGE: &str = "std_srvs/srv/SetBool_Request";
    match one_byte(bytes, MESSAGE)? {
        0 => Ok(false),
        1 => Ok(true),
        b => Err(malformed(MESSAGE, format!("data {b}, not a bool (0 or 1)"))),
    }
}

/// A Trigger request, checked to be one (no field: the IDL's one placeholder byte).
pub fn read_trigger(bytes: &[u8]) -> Result<(), Ros2Error> {
    one_byte(bytes, "std_srvs/srv/Trigger_Request").map(drop)
}

/// std_srvs/srv/SetBool_Response and Trigger_Response (the same fields).
#[derive(Serialize)]
struct Outcome<'a> {
    success: bool,
    message: &'a str,
}

/// The response of either service: whether the daemon did it, and its words.
pub fn response(ros_type: &RosType, success: bool, message: &str) -> Result<Vec<u8>, Ros2Error> {
    let name = if *ros_type == SET_BOOL {
        "std_srvs/srv/SetBool_Response"
    } else {
        "std_srvs/srv/Trigger_Response"
    };
    to_cdr(&Outcome { success, message }, name)
}

/// A set-point goal, geometry_msgs/msg/PointStamped: the point, and the frame it is in.
/// Read as CDR lays it out after the header: stamp (i32, u32), frame_id (u32 length with
/// its NUL, the bytes), padding to 8, then x, y, z (f64); nothing before or after.
pub fn read_point_stamped(bytes: &[u8]) -> Result<([f64; 3], String), Ros2Error> {
    const MESSAGE: &str = "geometry_msgs/msg/PointStamped";
    let b = body(bytes, MESSAGE)?;
    let short = || malformed(MESSAGE, format!("{} bytes, cut short", bytes.len()));
    let u32_at = |at: usize| -> Result<u32, Ros2Error> {
        let chunk = b.get(at..at + 4).ok_or_else(short)?;
        Ok(u32::from_le_bytes(chunk.try_into().map_err(|_| short())?))
    };
    let length = u32_at(8)? as usize;
    if length == 0 || length > MAX_FRAME_ID + 1 {
        return Err(malformed(
            MESSAGE,
            format!(
                "a frame_id of {length} bytes (with its NUL), not 1 to {}",
                MAX_FRAME_ID + 1
            ),
        ));
    }
    let name = b.get(12..12 + length).ok_or_else(short)?;
    let (nul, name) = name.split_last().ok_or_else(short)?;
    let frame = std::str::from_utf8(name)
        .ok()
        .filter(|_| *nul == 0)
        .ok_or_else(|| malformed(MESSAGE, "a frame_id that is not UTF-8 ending in NUL".into()))?;
    let point_at = (12 + length).next_multiple_of(8);
    if b.len() != point_at + 24 {
        return Err(malformed(
            MESSAGE,
            format!(
                "{} bytes, not the {} its frame_id makes it",
                bytes.len(),
                point_at + 28
            ),
        ));
    }
    let f64_at = |at: usize| f64::from_le_bytes(b[at..at + 8].try_into().unwrap_or([0; 8]));
    let point = [
        f64_at(point_at),
        f64_at(point_at + 8),
        f64_at(point_at + 16),
    ];
    Ok((point, frame.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_read_as_rclcpp_writes_them_and_others_are_refused() {
        assert!(read_set_bool(&[0, 1, 0, 0, 1]).unwrap());
        assert!(!read_set_bool(&[0, 1, 0, 0, 0, 0, 0, 0]).unwrap());
        assert!(read_trigger(&[0, 1, 0, 0, 0]).is_ok());
        for (bad, why) in [
            (&[0, 1, 0][..], "3 bytes"),
            (&[0, 1, 0, 0, 2], "data 2"),
            (&[0, 0, 0, 0, 1], "header"),
            (&[0; 9], "9 bytes"),
        ] {
            let e = read_set_bool(bad).unwrap_err().to_string();
            assert!(e.contains("SetBool_Request") && e.contains(why), "{e}");
        }
        assert!(read_trigger(&[]).is_err());
    }

    #[test]
    fn a_response_is_a_bool_then_a_sized_string_named_by_its_service() {
        let b = response(&SET_BOOL, false, "no").unwrap();
        // header, success, 3 bytes of padding, length 3 (with the NUL), "no\0".
        assert_eq!(b, [0, 1, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0, b'n', b'o', 0]);
        assert_eq!(response(&TRIGGER, false, "no").unwrap(), b);
    }

    #[derive(Serialize)]
    struct Goal<'a> {
        sec: i32,
        nanosec: u32,
        frame_id: &'a str,
        x: f64,
        y: f64,
        z: f64,
    }

    fn goal(frame_id: &str) -> Vec<u8> {
        let g = Goal {
            sec: 1,
            nanosec: 2,
            frame_id,
            x: 0.01,
            y: -0.02,
            z: 0.03,
        };
        to_cdr(&g, "test").unwrap()
    }

    #[test]
    fn a_point_stamped_reads_back_its_point_and_frame_in_every_padding() {
        for frame in ["", "b", "base", "phantom_base", "seven77"] {
            let (p, read) = read_point_stamped(&goal(frame)).unwrap();
            assert_eq!((p, read.as_str()), ([0.01, -0.02, 0.03], frame));
        }
    }

    #[test]
    fn a_goal_cut_short_padded_or_claiming_a_huge_frame_is_refused_without_reading_it() {
        let b = goal("base");
        assert!(read_point_stamped(&b[..b.len() - 4]).is_err());
        let mut longer = b.clone();
        longer.extend_from_slice(&[0; 8]);
        assert!(read_point_stamped(&longer).is_err());
        // The frame's length says 4 GiB: refused by its bound, nothing reserved.
        let mut huge = b.clone();
        huge[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read_point_stamped(&huge).unwrap_err().to_string();
        assert!(e.contains("4294967295 bytes"), "{e}");
        let mut no_nul = b;
        no_nul[16 + 4] = b'x';
        assert!(read_point_stamped(&no_nul).is_err());
    }
}
