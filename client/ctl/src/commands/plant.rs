//! The simulation's events, sent to the plant and only to a simulated one: payloads and
//! pushes.

use super::arm::Arm;
use super::connect;
use crate::cli::Cli;
use crate::error::CtlError;
use serde_json::json;
use steady_ipc::{RESULT_OK, plant_request as pr};

/// `payload attach KG` (the total payload) or `payload detach`.
pub fn payload(cli: &Cli, action: &str, kg: Option<f64>) -> Result<(), CtlError> {
    let c = connect(cli)?;
    let request = match (action, kg) {
        ("attach", Some(kg)) => (pr::ATTACH_PAYLOAD, [kg, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ("detach", None) => (pr::DETACH_PAYLOAD, [0.0; 6]),
        (a, _) => return Err(CtlError::PayloadUsage(a.into())),
    };
    send(cli, &c, request)
}

/// `push FX,FY,FZ --for S`: a hand pushing the tool.
pub fn push(cli: &Cli, force_n: &[f64; 3], for_s: f64) -> Result<(), CtlError> {
    let c = connect(cli)?;
    send(
        cli,
        &c,
        (
            pr::PUSH,
            [force_n[0], force_n[1], force_n[2], for_s, 0.0, 0.0],
        ),
    )
}

fn send(cli: &Cli, c: &Arm, (kind, values): (u32, [f64; 6])) -> Result<(), CtlError> {
    let s = c.plant(pr::STATUS, [0.0; 6])?;
    if s.backend != steady_ipc::plant_backend::SIMULATION {
        return Err(CtlError::HardwarePlant);
    }
    let r = c.plant(kind, values)?;
    if r.result != RESULT_OK {
        return Err(CtlError::Refused(r.reason.text()));
    }
    if cli.json {
        println!(
            "{}",
            json!({"ok": true, "payload_kg": r.payload_kg, "x_m": r.x_m})
        );
    } else {
        println!("done: payload {:.1} g", r.payload_kg * 1e3);
    }
    Ok(())
}
