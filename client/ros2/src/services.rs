//! The standard services steady answers (std_srvs/srv/SetBool and Trigger) and the
//! standard message it takes a set-point in, in CDR: requests read, responses made. The
//! service hashes are REP-2016's for the service type (its request, response and event
//! together), as rmw_zenoh puts them in the service's key.

use crate::messages::cdr as to_cdr;
use crate::{Ros2Error, RosType};
use serde::{Deserialize, Serialize};

/// std_srvs/srv/SetBool: rmw_zenoh names a service by its response type less `Response_`.
pub const SET_BOOL: RosType = RosType {
    name: "std_srvs::srv::dds_::SetBool_",
    hash: "RIHS01_abe9e4bb6b41b40e6789712c00ec8871923e089af3f667a79992a428cff2da0a",
};
pub const TRIGGER: RosType = RosType {
    name: "std_srvs::srv::dds_::Trigger_",
    hash: "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f",
};

/// Why a request's bytes were not the request they came as.
fn malformed(message: &'static str, e: cdr::Error) -> Ros2Error {
    Ros2Error::Malformed {
        message,
        cause: e.to_string(),
    }
}

/// std_srvs/srv/SetBool_Request.
#[derive(Deserialize)]
struct SetBoolRequest {
    data: bool,
}

/// The `data` of a SetBool request.
pub fn read_set_bool(bytes: &[u8]) -> Result<bool, Ros2Error> {
    cdr::deserialize::<SetBoolRequest>(bytes)
        .map(|r| r.data)
        .map_err(|e| malformed("std_srvs/srv/SetBool_Request", e))
}

/// std_srvs/srv/Trigger_Request: no field, so the IDL's one placeholder byte.
#[derive(Deserialize)]
struct TriggerRequest {
    _structure_needs_at_least_one_member: u8,
}

/// A Trigger request, checked to be one.
pub fn read_trigger(bytes: &[u8]) -> Result<(), Ros2Error> {
    cdr::deserialize::<TriggerRequest>(bytes)
        .map(drop)
        .map_err(|e| malformed("std_srvs/srv/Trigger_Request", e))
}

/// std_srvs/srv/SetBool_Response and Trigger_Response (the same fields).
#[derive(Serialize)]
struct Outcome<'a> {
    success: bool,
    message: &'a str,
}

/// The response of either service: whether the daemon did it, and its words.
pub fn response(success: bool, message: &str) -> Result<Vec<u8>, Ros2Error> {
    to_cdr(
        &Outcome { success, message },
        "std_srvs/srv/SetBool_Response",
    )
}

/// builtin_interfaces/msg/Time, std_msgs/msg/Header, geometry_msgs/msg/PointStamped.
#[derive(Deserialize)]
struct Stamp {
    _sec: i32,
    _nanosec: u32,
}
#[derive(Deserialize)]
struct Header {
    _stamp: Stamp,
    frame_id: String,
}
#[derive(Deserialize)]
struct PointStamped {
    header: Header,
    x: f64,
    y: f64,
    z: f64,
}

/// A set-point goal: the point and the frame it is given in.
pub fn read_point_stamped(bytes: &[u8]) -> Result<([f64; 3], String), Ros2Error> {
    cdr::deserialize::<PointStamped>(bytes)
        .map(|p| ([p.x, p.y, p.z], p.header.frame_id))
        .map_err(|e| malformed("geometry_msgs/msg/PointStamped", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_read_as_rclcpp_writes_them_and_others_are_refused() {
        // CDR little-endian header, then the bool.
        assert!(read_set_bool(&[0, 1, 0, 0, 1]).unwrap());
        assert!(!read_set_bool(&[0, 1, 0, 0, 0]).unwrap());
        assert!(read_trigger(&[0, 1, 0, 0, 0]).is_ok());
        let short = read_set_bool(&[0, 1, 0]).unwrap_err().to_string();
        assert!(short.contains("SetBool_Request"), "{short}");
        assert!(read_trigger(&[]).is_err());
    }

    #[test]
    fn a_response_is_a_bool_then_a_sized_string() {
        let b = response(false, "no").unwrap();
        // header, success, 3 bytes of padding, length 3 (with the NUL), "no\0".
        assert_eq!(b, [0, 1, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0, b'n', b'o', 0]);
    }

    #[test]
    fn a_point_stamped_reads_back_its_point_and_frame() {
        #[derive(Serialize)]
        struct Out<'a> {
            sec: i32,
            nanosec: u32,
            frame_id: &'a str,
            x: f64,
            y: f64,
            z: f64,
        }
        let b = to_cdr(
            &Out {
                sec: 1,
                nanosec: 2,
                frame_id: "base",
                x: 0.01,
                y: -0.02,
                z: 0.03,
            },
            "test",
        )
        .unwrap();
        let (p, frame) = read_point_stamped(&b).unwrap();
        assert_eq!((p, frame.as_str()), ([0.01, -0.02, 0.03], "base"));
        assert!(read_point_stamped(&b[..b.len() - 4]).is_err());
    }
}
