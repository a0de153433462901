//! The commands that change what the daemon does: status, pHRI, hold, reset, set-point,
//! trajectory and gains. Each is one request, validated by the daemon itself.

use super::{ask, connect, report, request};
use crate::cli::{Cli, OnOff, Trajectory};
use steady_ipc::daemon_request as dr;

pub fn status(cli: &Cli) -> Result<(), String> {
    request(cli, dr::STATUS, [0.0; 6], "")
}

pub fn phri(cli: &Cli, state: OnOff) -> Result<(), String> {
    match state {
        OnOff::On => request(cli, dr::PHRI_ON, [0.0; 6], "pHRI on: move the tool by hand"),
        OnOff::Off => request(
            cli,
            dr::PHRI_OFF,
            [0.0; 6],
            "pHRI off: holding the pose at the switch",
        ),
    }
}

pub fn hold(cli: &Cli) -> Result<(), String> {
    request(cli, dr::HOLD, [0.0; 6], "holding the current pose")
}

pub fn reset(cli: &Cli) -> Result<(), String> {
    request(
        cli,
        dr::RESET_FAULT,
        [0.0; 6],
        "fault cleared: re-anchored at the measured pose, holding",
    )
}

pub fn setpoint(cli: &Cli, x: &[f64; 3], over_s: f64) -> Result<(), String> {
    request(
        cli,
        dr::SET_POINT,
        [x[0], x[1], x[2], over_s, 0.0, 0.0],
        "set-point moving",
    )
}

pub fn track(
    cli: &Cli,
    trajectory: Trajectory,
    radius_m: f64,
    period_s: f64,
) -> Result<(), String> {
    match trajectory {
        Trajectory::ConcaveSquare => request(
            cli,
            dr::TRACK_CONCAVE_SQUARE,
            [radius_m, period_s, 0.0, 0.0, 0.0, 0.0],
            "tracking the concave square",
        ),
    }
}

/// `set km=V dm=V ...`: any subset of the gains; the others stay (NaN: unchanged).
pub fn set_gains(cli: &Cli, assignments: &[String]) -> Result<(), String> {
    let c = connect(cli)?;
    let gains = parse_gains(assignments)?;
    report(
        cli,
        ask(&c, dr::SET_GAINS, gains)?,
        "gains applied at the next cycle",
    )
}

/// km, dm, eta, gamma, t_it in the request's slots 0 to 4, NaN where not given.
fn parse_gains(assignments: &[String]) -> Result<[f64; 6], String> {
    if assignments.is_empty() {
        return Err("set needs km=V, dm=V, eta=V, gamma=V or t_it=V".into());
    }
    let mut v = [f64::NAN; 6];
    for a in assignments {
        let (k, x) = a.split_once('=').ok_or(format!("'{a}' is not key=value"))?;
        let x: f64 = x.parse().map_err(|_| format!("'{x}' is not a number"))?;
        let slot = match k {
            "km" => 0,
            "dm" => 1,
            "eta" => 2,
            "gamma" => 3,
            "t_it" => 4,
            other => {
                return Err(format!(
                    "unknown gain '{other}': use km, dm, eta, gamma, t_it"
                ));
            }
        };
        v[slot] = x;
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_fill_their_slots_and_leave_the_rest_unchanged() {
        let v = parse_gains(&["dm=12".into(), "t_it=0.5".into()]).unwrap();
        assert_eq!((v[1], v[4]), (12.0, 0.5));
        assert!(v[0].is_nan() && v[2].is_nan() && v[3].is_nan() && v[5].is_nan());
        assert!(parse_gains(&[]).unwrap_err().contains("set needs"));
        assert!(
            parse_gains(&["km".into()])
                .unwrap_err()
                .contains("not key=value")
        );
    }
}
