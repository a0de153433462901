//! `model`, `run` and `certify`: each prints one JSON object with --json.

use crate::cli::{CertifyArgs, ModelArgs, RunArgs, preset_gains};
use crate::error::LabError;
use crate::metrics::{Metrics, metrics};
use crate::output::{plot_run, write_csv};
use crate::sim::RunResult;
use nalgebra::{Matrix3, Vector3};
use serde_json::json;
use steady_control::certificate::{GravityScope, WorkspaceRegion, certify as evaluate};
use steady_model::PhantomModel;

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub fn model(args: &ModelArgs) -> Result<(), LabError> {
    steady_model::validate::finite_vector("q", &args.q)?;
    let qd = args.qd.unwrap_or_else(Vector3::zeros);
    steady_model::validate::finite_vector("qd", &qd)?;
    let model = PhantomModel::default().with_payload(args.payload)?;
    let t = model.terms(&args.q, &qd);
    let out = json!({
        "x": arr(&t.x_m),
        "J": rows(&t.jacobian),
        "M": rows(&t.mass),
        "C": rows(&t.coriolis),
        "G": arr(&t.gravity),
    });
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    Ok(())
}

pub fn run(args: &RunArgs) -> Result<(), LabError> {
    let scenario = args.scenario()?;
    let result = crate::sim::run(&scenario)?;
    let m = metrics(&result);
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| LabError::io(dir, e))?;
        write_csv(&result, &dir.join("run.csv"))?;
        plot_run(&result, "steady-lab run", &dir.join("run.png"))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&m).unwrap_or_default());
    } else {
        print_accuracy(&m, &result);
        print_motors(&m, &result);
    }
    Ok(())
}

/// How close the tool came, what was learned, and how quiet the hold and the velocity were.
fn print_accuracy(m: &Metrics, result: &RunResult) {
    let [ox, oy, oz] = m.steady_offset_m.map(|x| x * 1e3);
    println!(
        "final error {:.4} mm, steady offset [{ox:.4}, {oy:.4}, {oz:.4}] mm, rmse {:.4} mm",
        m.final_error_m * 1e3,
        m.rmse_m * 1e3
    );
    let [ux, uy, uz] = m.learned_force_n;
    println!(
        "learned force [{ux:.4}, {uy:.4}, {uz:.4}] N: payload estimate {:.1} g (attached {:.1} g)",
        m.payload_estimate_kg * 1e3,
        m.payload_attached_kg * 1e3
    );
    let settled = match m.settle_time_s {
        Some(t) => format!("settled within 0.5 mm at {t:.3} s"),
        None => "never settled within 0.5 mm".into(),
    };
    println!("{settled}; max error {:.3} mm", m.max_error_m * 1e3);
    if let Some(sd) = m.hold_torque_sd_nm {
        let [a, b, c] = sd.map(|x| x * 1e3);
        println!(
            "torque on the hold (last {:.0} s): sd {a:.1} / {b:.1} / {c:.1} mN m",
            crate::metrics::HOLD_WINDOW_S
        );
    }
    if let Some(e) = m.velocity_error_rms_rad_per_s {
        let [a, b, c] = e.map(|x| x * 1e3);
        println!(
            "velocity estimate ({}) off the true one by {a:.2} / {b:.2} / {c:.2} mrad/s rms",
            result.scenario.velocity.name()
        );
    }
}

/// The motors' heat, the start-up, a fault steadyd would have stopped at, and the speed.
fn print_motors(m: &Metrics, result: &RunResult) {
    let pose = result
        .samples
        .last()
        .map_or([f64::NAN; 3], |x| x.x_m.into());
    let [px, py, pz] = pose.map(|x| x * 1e3);
    let at = format!(
        "{:.0} g at [{px:.0}, {py:.0}, {pz:.0}] mm",
        m.payload_attached_kg * 1e3
    );
    let held = match m.hold_from_cold_s {
        Some(s) => format!(
            "held about {:.1} min from cold before a motor winding reaches its maximum",
            s / 60.0
        ),
        None => "within the motors' continuous ratings, held for ever".into(),
    };
    println!(
        "{at}: {held} (hottest winding now {:.0} degC)",
        m.hottest_winding_c
    );
    if let Some(overshoot) = m.startup_overshoot_m {
        println!(
            "start-up overshoot {:.3} mm past the set-point",
            overshoot * 1e3
        );
    }
    if let Some(t) = m.fault_at_s {
        println!(
            "FAULT at {t:.3} s ({}): steadyd would have stopped here (--ideal-actuator runs without its limits)",
            steady_control::cycle::fault_bits::describe(m.fault_bits).join(", ")
        );
    }
    println!(
        "{} steps in {:.3} s: {:.0}x real time",
        m.steps, m.wall_s, m.realtime_factor
    );
}

pub fn certify(args: &CertifyArgs) -> Result<(), LabError> {
    let gains = preset_gains(args.preset, args.km, None)?;
    steady_model::validate::non_negative("payload_kg", args.payload)?;
    let scope = if args.all_gravity {
        GravityScope::AllGravity {
            payload_kg: args.payload,
        }
    } else {
        GravityScope::PayloadOnly {
            payload_kg: args.payload,
        }
    };
    let region = WorkspaceRegion::default();
    let c = evaluate(&PhantomModel::default(), scope, &gains, args.gamma, &region)?;
    if args.json {
        let out = json!({
            "alpha": c.alpha, "alpha_at_m": arr(&c.alpha_at_m),
            "b": c.b, "b_at_m": arr(&c.b_at_m),
            "lambda_min_km": c.lambda_min_stiffness, "gamma": c.gamma,
            "stiffness_condition_holds": c.stiffness_condition_holds(),
            "stiffness_margin": c.stiffness_margin,
            "gamma_condition_holds": c.gamma_condition_holds(),
            "gamma_margin": c.gamma_margin,
            "holds": c.holds(), "points": c.points,
            "region_min_m": arr(&region.min_m), "region_max_m": arr(&region.max_m),
        });
        println!("{out}");
    } else {
        println!(
            "region x [{:.3}, {:.3}] y [{:.3}, {:.3}] z [{:.3}, {:.3}] m, {} points",
            region.min_m.x,
            region.max_m.x,
            region.min_m.y,
            region.max_m.y,
            region.min_m.z,
            region.max_m.z,
            c.points
        );
        println!(
            "lambda_min(Km) = {:.3} > alpha = {:.4} N m/rad: {} (margin {:.3})",
            c.lambda_min_stiffness,
            c.alpha,
            holds(c.stiffness_condition_holds()),
            c.stiffness_margin
        );
        println!(
            "gamma = {:.3} >= 2 b = {:.3}: {} (margin {:.3})",
            c.gamma,
            2.0 * c.b,
            holds(c.gamma_condition_holds()),
            c.gamma_margin
        );
        println!(
            "the sufficient condition {}; it is only sufficient, and Git may converge without it",
            if c.holds() { "holds" } else { "does not hold" }
        );
    }
    Ok(())
}

fn holds(condition: bool) -> &'static str {
    if condition { "holds" } else { "fails" }
}
