//! `--allow-commands`: pHRI, hold, set-point and gains as Foxglove services. A call's JSON
//! becomes the same `steady_ipc::Command` steadyctl sends, and the daemon validates it as
//! it validates steadyctl's: the answer is the daemon's status, or its refusal with the
//! daemon's code and sentence. Unknown fields, a missing value or a non-number are refused
//! here, before anything is sent.

use crate::protocol::ServiceInfo;
use nalgebra::Vector3;
use serde::Deserialize;
use std::sync::mpsc;
use std::time::Duration;
use steady_ipc::GainsChange;
use steady_ipc::client::Clients;
use steady_ipc::{Command, DaemonStatus, Mode, ServiceNames, status_flags};

/// steadyctl's default transition time for `setpoint`.
const SET_POINT_OVER_S: f64 = 1.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Phri {
    on: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Hold {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SetPoint {
    x_m: f64,
    y_m: f64,
    z_m: f64,
    over_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Gains {
    stiffness_n_per_m: Option<f64>,
    damping_n_s_per_m: Option<f64>,
    eta: Option<f64>,
    gamma: Option<f64>,
    t_it_s: Option<f64>,
}

/// The services, their request schemas (JSON Schema) and how each call becomes a request.
const SERVICES: [(&str, &str); 4] = [
    (
        "/phri",
        r#"{"type":"object","properties":{"on":{"type":"boolean"}},"required":["on"],"additionalProperties":false}"#,
    ),
    (
        "/hold",
        r#"{"type":"object","properties":{},"additionalProperties":false}"#,
    ),
    (
        "/set_point",
        r#"{"type":"object","properties":{"x_m":{"type":"number"},"y_m":{"type":"number"},"z_m":{"type":"number"},"over_s":{"type":"number"}},"required":["x_m","y_m","z_m"],"additionalProperties":false}"#,
    ),
    (
        "/gains",
        r#"{"type":"object","properties":{"stiffness_n_per_m":{"type":"number"},"damping_n_s_per_m":{"type":"number"},"eta":{"type":"number"},"gamma":{"type":"number"},"t_it_s":{"type":"number"}},"additionalProperties":false}"#,
    ),
];

const RESPONSE_SCHEMA: &str = r#"{"type":"object","properties":{"mode":{"type":"string"},"phri_enabled":{"type":"boolean"},"set_point_m":{"type":"array","items":{"type":"number"}},"stiffness_n_per_m":{"type":"number"},"damping_n_s_per_m":{"type":"number"},"eta":{"type":"number"},"gamma":{"type":"number"},"t_it_s":{"type":"number"}}}"#;

/// Why a service call gets no state back: the sentence its caller is told.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CallError {
    #[error("{service}: {reason}")]
    Payload { service: String, reason: String },
    #[error("{0}: no such service")]
    NoService(String),
    #[error("this server is read-only (steadyctl foxglove without --allow-commands): refused")]
    ReadOnly,
    #[error("service {0} is not advertised: refused")]
    NotAdvertised(u32),
    #[error("encoding `{0}`: only json is served")]
    Encoding(String),
    #[error("{0} of your calls wait for the daemon already: refused")]
    TooManyWaiting(usize),
    #[error("the command thread has ended")]
    ThreadEnded,
    /// The daemon not reached: its client's error, in words (it crosses threads).
    #[error("{0}")]
    Unreached(String),
    #[error("refused (result {code}): {reason}")]
    Refused { code: u32, reason: String },
}

/// The request a call asks for, or why it is refused before sending.
pub fn request(service: &str, payload: &[u8]) -> Result<Command, CallError> {
    let parse_error = |e: serde_json::Error| CallError::Payload {
        service: service.into(),
        reason: e.to_string(),
    };
    Ok(match service {
        "/phri" => {
            let p: Phri = serde_json::from_slice(payload).map_err(parse_error)?;
            if p.on {
                Command::PhriOn
            } else {
                Command::PhriOff
            }
        }
        "/hold" => {
            let _: Hold = serde_json::from_slice(payload).map_err(parse_error)?;
            Command::Hold
        }
        "/set_point" => {
            let s: SetPoint = serde_json::from_slice(payload).map_err(parse_error)?;
            Command::SetPoint {
                target_m: Vector3::new(s.x_m, s.y_m, s.z_m),
                over_s: Some(s.over_s.unwrap_or(SET_POINT_OVER_S)),
            }
        }
        "/gains" => {
            let g: Gains = serde_json::from_slice(payload).map_err(parse_error)?;
            Command::SetGains(GainsChange {
                stiffness_n_per_m: g.stiffness_n_per_m,
                damping_n_s_per_m: g.damping_n_s_per_m,
                eta: g.eta,
                gamma: g.gamma,
                t_it_s: g.t_it_s,
            })
        }
        other => return Err(CallError::NoService(other.into())),
    })
}

/// The answer's JSON: the state the command left.
pub fn answer(s: &DaemonStatus) -> Vec<u8> {
    let mode = Mode::from_u32(s.mode).map_or("unknown", Mode::name);
    serde_json::json!({
        "mode": mode,
        "phri_enabled": s.flags & status_flags::PHRI_ENABLED != 0,
        "set_point_m": s.set_point_m,
        "stiffness_n_per_m": s.stiffness_n_per_m,
        "damping_n_s_per_m": s.damping_n_s_per_m,
        "eta": s.eta,
        "gamma": s.gamma,
        "t_it_s": s.t_it_s,
    })
    .to_string()
    .into_bytes()
}

pub type Call = (Command, mpsc::SyncSender<Result<DaemonStatus, CallError>>);

/// The thread that owns the daemon's client port (iceoryx2 ports stay on one thread):
/// services hand it their requests. Ends when every sender is dropped.
pub fn start_sender(
    names: ServiceNames,
    timeout: Duration,
) -> std::io::Result<(mpsc::Sender<Call>, std::thread::JoinHandle<()>)> {
    let (to_sender, calls) = mpsc::channel::<Call>();
    let thread = std::thread::Builder::new()
        .name("foxglove-commands".into())
        .spawn(move || {
            let clients =
                Clients::new(&names, timeout).map_err(|e| CallError::Unreached(e.to_string()));
            for (request, reply) in calls {
                let answer = match &clients {
                    Ok(c) => c
                        .request(&request)
                        .map_err(|e| CallError::Unreached(e.to_string())),
                    Err(e) => Err(e.clone()),
                };
                let _ = reply.send(answer);
            }
        })?;
    Ok((to_sender, thread))
}

/// The four services as advertised, ids from 1.
pub fn service_infos() -> Vec<ServiceInfo> {
    SERVICES
        .iter()
        .zip(1..)
        .map(|(&(name, request_schema), id)| ServiceInfo {
            id,
            name,
            request_schema,
            response_schema: RESPONSE_SCHEMA,
        })
        .collect()
}

/// A call's answer from the daemon's: the state it left, or the refusal with the
/// daemon's code and sentence.
pub fn outcome(answer: Result<DaemonStatus, CallError>) -> Result<Vec<u8>, CallError> {
    let status = answer?;
    if status.result != steady_ipc::RESULT_OK {
        return Err(CallError::Refused {
            code: status.result,
            reason: status.reason.text(),
        });
    }
    Ok(self::answer(&status))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_become_steadyctls_requests_and_anything_else_is_refused() {
        assert_eq!(request("/phri", br#"{"on":true}"#), Ok(Command::PhriOn));
        assert_eq!(request("/phri", br#"{"on":false}"#), Ok(Command::PhriOff));
        assert_eq!(request("/hold", b"{}"), Ok(Command::Hold));
        assert_eq!(
            request("/set_point", br#"{"x_m":0.01,"y_m":0.04,"z_m":0}"#),
            Ok(Command::SetPoint {
                target_m: Vector3::new(0.01, 0.04, 0.0),
                over_s: Some(1.0)
            })
        );
        assert_eq!(
            request("/gains", br#"{"damping_n_s_per_m":12}"#),
            Ok(Command::SetGains(GainsChange {
                stiffness_n_per_m: None,
                damping_n_s_per_m: Some(12.0),
                eta: None,
                gamma: None,
                t_it_s: None,
            }))
        );
        let refused =
            |service: &str, payload: &[u8]| request(service, payload).unwrap_err().to_string();
        assert!(refused("/phri", br#"{"on":1}"#).contains("invalid type"));
        assert!(
            refused("/set_point", br#"{"x_m":0.01,"y_m":0.04}"#).contains("missing field `z_m`")
        );
        assert!(refused("/gains", br#"{"km":300}"#).contains("unknown field `km`"));
        assert!(refused("/reset", b"{}").contains("no such service"));
        // A NaN cannot be written in JSON; the daemon refuses an empty gains call itself.
        assert!(refused("/gains", br#"{"eta":NaN}"#).starts_with("/gains:"));
    }
}
