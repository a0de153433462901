//! The commands that change what the daemon does: status, pHRI, hold, reset, set-point,
//! trajectory and gains. Each is one request, validated by the daemon itself.

use super::request;
use crate::cli::{Cli, OnOff, Trajectory};
use crate::error::CtlError;
use nalgebra::Vector3;
use steady_ipc::Command;
use steady_ipc::GainsChange;

pub fn status(cli: &Cli) -> Result<(), CtlError> {
    request(cli, &Command::Status, "")
}

pub fn phri(cli: &Cli, state: OnOff) -> Result<(), CtlError> {
    match state {
        OnOff::On => request(cli, &Command::PhriOn, "pHRI on: move the tool by hand"),
        OnOff::Off => request(
            cli,
            &Command::PhriOff,
            "pHRI off: holding the pose at the switch",
        ),
    }
}

pub fn hold(cli: &Cli) -> Result<(), CtlError> {
    request(cli, &Command::Hold, "holding the current pose")
}

pub fn reset(cli: &Cli) -> Result<(), CtlError> {
    request(
        cli,
        &Command::ResetFault,
        "fault cleared: re-anchored at the measured pose, holding",
    )
}

pub fn setpoint(cli: &Cli, x: &[f64; 3], over_s: f64) -> Result<(), CtlError> {
    request(
        cli,
        &Command::SetPoint {
            target_m: Vector3::from(*x),
            over_s: Some(over_s),
        },
        "set-point moving",
    )
}

pub fn track(
    cli: &Cli,
    trajectory: Trajectory,
    radius_m: f64,
    period_s: f64,
) -> Result<(), CtlError> {
    match trajectory {
        Trajectory::ConcaveSquare => request(
            cli,
            &Command::Track { radius_m, period_s },
            "tracking the concave square",
        ),
    }
}

/// `set km=V dm=V ...`: any subset of the gains; the others stay.
pub fn set_gains(cli: &Cli, assignments: &[String]) -> Result<(), CtlError> {
    let gains = parse_gains(assignments)?;
    request(cli, &gains, "gains applied at the next cycle")
}

/// The gains given, each once; the ones not given are left out of the request (unchanged).
fn parse_gains(assignments: &[String]) -> Result<Command, CtlError> {
    if assignments.is_empty() {
        return Err(CtlError::NoGains);
    }
    let mut v: [Option<f64>; 5] = [None; 5];
    for a in assignments {
        let (k, x) = a
            .split_once('=')
            .ok_or_else(|| CtlError::NotKeyValue(a.clone()))?;
        let x: f64 = x.parse().map_err(|_| CtlError::NotANumber(x.into()))?;
        let slot = match k {
            "km" => 0,
            "dm" => 1,
            "eta" => 2,
            "gamma" => 3,
            "t_it" => 4,
            other => return Err(CtlError::UnknownGain(other.into())),
        };
        if v[slot].replace(x).is_some() {
            return Err(CtlError::GainTwice(k.into()));
        }
    }
    let [stiffness_n_per_m, damping_n_s_per_m, eta, gamma, t_it_s] = v;
    Ok(Command::SetGains(GainsChange {
        stiffness_n_per_m,
        damping_n_s_per_m,
        eta,
        gamma,
        t_it_s,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_given_are_sent_and_the_rest_left_unchanged() {
        let r = parse_gains(&["dm=12".into(), "t_it=0.5".into()]).unwrap();
        assert_eq!(
            r,
            Command::SetGains(GainsChange {
                stiffness_n_per_m: None,
                damping_n_s_per_m: Some(12.0),
                eta: None,
                gamma: None,
                t_it_s: Some(0.5),
            })
        );
        // On the wire: given bits for dm and t_it only, no NaN anywhere.
        let wire = steady_ipc::DaemonRequest::encode(&r);
        assert_eq!(wire.given, 0b1_0010);
        assert!(wire.values.iter().all(|v| v.is_finite()));
        let refused = |a: &[&str]| {
            let a: Vec<String> = a.iter().map(|s| s.to_string()).collect();
            parse_gains(&a).unwrap_err().to_string()
        };
        assert_eq!(
            refused(&[]),
            "set needs km=V, dm=V, eta=V, gamma=V or t_it=V"
        );
        assert_eq!(refused(&["km"]), "'km' is not key=value");
        assert_eq!(refused(&["km=x"]), "'x' is not a number");
        assert_eq!(
            refused(&["kp=1"]),
            "unknown gain 'kp': use km, dm, eta, gamma, t_it"
        );
        assert_eq!(refused(&["km=1", "km=2"]), "km is given twice");
    }
}
