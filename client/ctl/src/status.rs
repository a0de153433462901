//! The daemon's status as a person and as a machine read it.

use serde_json::{Value, json};
use steady_ipc::{DaemonStatus, Mode, fault_bits, status_flags};

pub fn mode_name(s: &DaemonStatus) -> &'static str {
    Mode::from_u32(s.mode).map_or("unknown", Mode::name)
}

fn norm(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

pub fn to_json(s: &DaemonStatus) -> Value {
    json!({
        "mode": mode_name(s),
        "phri_enabled": s.flags & status_flags::PHRI_ENABLED != 0,
        "learning_enabled": s.flags & status_flags::LEARNING_ENABLED != 0,
        "lockstep": s.flags & status_flags::LOCKSTEP != 0,
        "sched_fifo": s.flags & status_flags::SCHED_FIFO != 0,
        "memory_locked": s.flags & status_flags::MEMORY_LOCKED != 0,
        "hold_settled": s.flags & status_flags::HOLD_SETTLED != 0,
        "motor_warm": s.flags & status_flags::MOTOR_WARM != 0,
        "winding_heat": s.winding_heat,
        "plant": {
            "simulated": s.flags & status_flags::PLANT_SIMULATED != 0,
            "watchdog_tripped": s.flags & status_flags::PLANT_WATCHDOG_TRIPPED != 0,
            "dac_saturated": s.flags & status_flags::PLANT_DAC_SATURATED != 0,
            "calibration_id": format!("{:#018x}", s.calibration_id),
        },
        "set_point_m": s.set_point_m,
        "x_m": s.x_m,
        "x_d_m": s.x_d_m,
        "error_m": norm(&s.x_d_m, &s.x_m),
        "learned_force_n": s.learned_force_n,
        "payload_estimate_g": s.payload_estimate_kg * 1e3,
        "fault_bits": s.fault_bits,
        "faults": fault_bits::describe(s.fault_bits),
        "fault_reason": s.fault_reason.text(),
        "cycle": s.cycle,
        "overruns": s.overruns,
        "stale_samples": s.stale_samples,
        "plant_restarts": s.plant_restarts,
        "rejected_messages": s.rejected_messages,
        "gains": {"km": s.stiffness_n_per_m, "dm": s.damping_n_s_per_m, "eta": s.eta, "gamma": s.gamma, "t_it": s.t_it_s},
        "wake_latency_ns": {"p50": s.wake_latency_ns[0], "p99": s.wake_latency_ns[1], "p999": s.wake_latency_ns[2], "max": s.wake_latency_ns[3]},
        "compute_ns": {"p50": s.compute_ns[0], "p99": s.compute_ns[1], "p999": s.compute_ns[2], "max": s.compute_ns[3]},
    })
}

/// The line steadyctl adds while a motor is warm (status flag 1024).
pub const MOTOR_WARM_LINE: &str = "warning     a motor winding is past 80 % of its allowed temperature rise: lighten the tool or rest the arm before it faults at 100 %";

pub fn to_text(s: &DaemonStatus) -> String {
    let warm = if s.flags & status_flags::MOTOR_WARM != 0 {
        format!("{MOTOR_WARM_LINE}\n")
    } else {
        String::new()
    };
    warm + &to_text_lines(s)
}

fn to_text_lines(s: &DaemonStatus) -> String {
    let v3 =
        |a: &[f64; 3], k: f64| format!("[{:8.3}, {:8.3}, {:8.3}]", a[0] * k, a[1] * k, a[2] * k);
    let faults = fault_bits::describe(s.fault_bits);
    format!(
        "mode        {}{}\n\
         pHRI        {}\n\
         learning    {}\n\
         plant       {}  calibration {:#018x}\n\
         set-point   {} mm\n\
         x           {} mm\n\
         x_d         {} mm (error {:.3} mm)\n\
         learned u   {} N  payload estimate {:.1} g\n\
         gains       Km {} N/m  Dm {} N s/m  eta {}  gamma {}  T_it {} s\n\
         motors      winding heat {:.0} / {:.0} / {:.0} % of the allowed rise\n\
         faults      {}\n\
         cycles      {}  overruns {}  stale samples {}  rejected messages {}\n\
         wake        p50 {:.1} us  p99 {:.1} us  p99.9 {:.1} us  max {:.1} us\n\
         compute     p50 {:.1} us  p99 {:.1} us  max {:.1} us",
        mode_name(s),
        if s.flags & status_flags::LOCKSTEP != 0 {
            " (lockstep)"
        } else {
            ""
        },
        if s.flags & status_flags::PHRI_ENABLED != 0 {
            "on"
        } else {
            "off"
        },
        if s.flags & status_flags::LEARNING_ENABLED != 0 {
            "on"
        } else {
            "off"
        },
        plant_text(s.flags),
        s.calibration_id,
        v3(&s.set_point_m, 1e3),
        v3(&s.x_m, 1e3),
        v3(&s.x_d_m, 1e3),
        norm(&s.x_d_m, &s.x_m) * 1e3,
        v3(&s.learned_force_n, 1.0),
        s.payload_estimate_kg * 1e3,
        s.stiffness_n_per_m,
        s.damping_n_s_per_m,
        s.eta,
        s.gamma,
        s.t_it_s,
        s.winding_heat[0] * 100.0,
        s.winding_heat[1] * 100.0,
        s.winding_heat[2] * 100.0,
        if faults.is_empty() {
            "none".to_string()
        } else {
            format!("{}: {}", faults.join(", "), s.fault_reason.text())
        },
        s.cycle,
        s.overruns,
        s.stale_samples,
        s.rejected_messages,
        s.wake_latency_ns[0] as f64 / 1e3,
        s.wake_latency_ns[1] as f64 / 1e3,
        s.wake_latency_ns[2] as f64 / 1e3,
        s.wake_latency_ns[3] as f64 / 1e3,
        s.compute_ns[0] as f64 / 1e3,
        s.compute_ns[1] as f64 / 1e3,
        s.compute_ns[3] as f64 / 1e3,
    )
}

/// The plant's own bits, as its last sample said them.
fn plant_text(flags: u32) -> String {
    let mut words = vec![if flags & status_flags::PLANT_SIMULATED != 0 {
        "simulation"
    } else {
        "hardware"
    }];
    if flags & status_flags::PLANT_WATCHDOG_TRIPPED != 0 {
        words.push("WATCHDOG TRIPPED (outputs at zero)");
    }
    if flags & status_flags::PLANT_DAC_SATURATED != 0 {
        words.push("DAC saturated");
    }
    words.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plant_bits_are_shown_in_words_and_in_json() {
        let s = DaemonStatus {
            flags: status_flags::PLANT_WATCHDOG_TRIPPED | status_flags::PLANT_DAC_SATURATED,
            calibration_id: 0xcce3d42ae4df1e70,
            ..DaemonStatus::default()
        };
        let text = to_text(&s);
        assert!(
            text.contains(
                "plant       hardware, WATCHDOG TRIPPED (outputs at zero), DAC saturated  calibration 0xcce3d42ae4df1e70"
            ),
            "{text}"
        );
        let j = to_json(&s);
        assert_eq!(j["plant"]["watchdog_tripped"], true);
        assert_eq!(j["plant"]["simulated"], false);
        assert_eq!(j["plant"]["calibration_id"], "0xcce3d42ae4df1e70");
    }

    /// A warm motor is said before anything else, in words and in JSON.
    #[test]
    fn a_warm_motor_is_the_first_line_and_a_json_flag() {
        let warm = DaemonStatus {
            flags: status_flags::MOTOR_WARM,
            winding_heat: [0.1, 0.85, 0.2],
            ..DaemonStatus::default()
        };
        let text = to_text(&warm);
        assert!(text.starts_with(MOTOR_WARM_LINE), "{text}");
        assert!(
            text.contains("motors      winding heat 10 / 85 / 20 % of the allowed rise"),
            "{text}"
        );
        assert_eq!(to_json(&warm)["motor_warm"], true);
        assert_eq!(to_json(&warm)["winding_heat"][1], 0.85);
        let cool = DaemonStatus::default();
        assert!(!to_text(&cool).contains("warning"));
        assert_eq!(to_json(&cool)["motor_warm"], false);
    }
}
