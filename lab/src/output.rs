//! Files a run leaves behind: the time series as CSV and its plots.

use crate::error::LabError;
use crate::sim::{RunResult, Sample};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;
use steady_plot::{Figure, Panel, Series, decimate, render_png};

const PLOT_POINTS: usize = 2500;

/// t, x_d, x, u, tau, f_ext, (where an NDOB ran) d_hat and (on the encoder path) the
/// true and the estimated joint velocity, one row per period. Values
/// are written in Rust's shortest round-trip form, so they read back bit for bit.
pub fn write_csv(run: &RunResult, path: &Path) -> Result<(), LabError> {
    write_csv_strided(run, path, 1)
}

/// The same, keeping every `stride`-th period.
pub fn write_csv_strided(run: &RunResult, path: &Path, stride: usize) -> Result<(), LabError> {
    let file = std::fs::File::create(path).map_err(|e| LabError::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let with_ndob = run.samples.first().is_some_and(|s| s.d_hat_n.is_some());
    let mut header = String::from(
        "t_s,x_d_x_m,x_d_y_m,x_d_z_m,x_x_m,x_y_m,x_z_m,u_x_n,u_y_n,u_z_n,tau_1_nm,tau_2_nm,tau_3_nm,f_ext_x_n,f_ext_y_n,f_ext_z_n",
    );
    if with_ndob {
        header.push_str(",d_hat_x_n,d_hat_y_n,d_hat_z_n");
    }
    let with_estimate = run.scenario.encoder;
    if with_estimate {
        header.push_str(",qd_1_rad_per_s,qd_2_rad_per_s,qd_3_rad_per_s");
        header.push_str(",qd_est_1_rad_per_s,qd_est_2_rad_per_s,qd_est_3_rad_per_s");
    }
    let io = |e| LabError::io(path, e);
    writeln!(w, "{header}").map_err(io)?;
    for s in run.samples.iter().step_by(stride.max(1)) {
        let mut row = format!("{:.3}", s.t_s);
        let estimate = with_estimate.then_some([&s.qd_rad_per_s, &s.qd_used_rad_per_s]);
        let columns = [&s.x_d_m, &s.x_m, &s.u_n, &s.tau_nm, &s.f_ext_n]
            .into_iter()
            .chain(s.d_hat_n.as_ref())
            .chain(estimate.into_iter().flatten());
        for c in columns.flat_map(|v| v.iter()) {
            let _ = write!(row, ",{c:e}");
        }
        writeln!(w, "{row}").map_err(io)?;
    }
    w.flush().map_err(io)
}

/// A series of one component of a sample against time.
pub fn series_t(
    samples: &[Sample],
    label: &str,
    color: usize,
    dashed: bool,
    value: impl Fn(&Sample) -> f64,
) -> Series {
    let points: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s, value(s))).collect();
    Series {
        label: label.into(),
        points: decimate(&points, PLOT_POINTS),
        color,
        dashed,
    }
}

/// The three joint torques against time.
pub fn torque_series(samples: &[Sample]) -> Vec<Series> {
    (0..3)
        .map(|j| {
            series_t(samples, &format!("tau_{}", j + 1), j, false, move |x| {
                x.tau_nm[j]
            })
        })
        .collect()
}

/// The tip's x, y and z against time.
pub fn position_series(samples: &[Sample]) -> Vec<Series> {
    (0..3)
        .map(|i| series_t(samples, ["x", "y", "z"][i], i, false, move |x| x.x_m[i]))
        .collect()
}

/// The y-z or x-y path of the tip against the desired one.
pub fn series_xy(samples: &[Sample], label: &str, color: usize, desired: bool) -> Series {
    let points: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| {
            if desired {
                (s.x_d_m.x, s.x_d_m.y)
            } else {
                (s.x_m.x, s.x_m.y)
            }
        })
        .collect();
    Series {
        label: label.into(),
        points: decimate(&points, PLOT_POINTS),
        color,
        dashed: desired,
    }
}

/// A panel against time.
pub fn time_panel(title: impl Into<String>, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series,
        ..Panel::default()
    }
}

/// Position against set-point per axis, learned force, torques: the plots of one run.
pub fn plot_run(run: &RunResult, title: &str, path: &Path) -> Result<(), LabError> {
    let s = &run.samples;
    let axis = |i: usize, name: &str| {
        let series = vec![
            series_t(s, &format!("{name}_d"), 1, true, |x| x.x_d_m[i]),
            series_t(s, name, 0, false, |x| x.x_m[i]),
        ];
        time_panel(format!("{name} position"), &format!("{name} [m]"), series)
    };
    let mut force = vec![
        series_t(s, "u_x", 0, false, |x| x.u_n.x),
        series_t(s, "u_y", 1, false, |x| x.u_n.y),
        series_t(s, "u_z", 2, false, |x| x.u_n.z),
    ];
    if s.first().is_some_and(|x| x.d_hat_n.is_some()) {
        force.push(series_t(s, "NDOB y", 3, true, |x| {
            x.d_hat_n.map_or(f64::NAN, |d| d.y)
        }));
    }
    let figure = Figure {
        title: title.into(),
        cols: 3,
        panels: vec![
            axis(0, "x"),
            axis(1, "y"),
            axis(2, "z"),
            time_panel("learned force", "u [N]", force),
            time_panel("joint torque", "tau [N m]", torque_series(s)),
            Panel {
                title: "path in the x-y plane".into(),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                series: vec![
                    series_xy(s, "desired", 1, true),
                    series_xy(s, "actual", 0, false),
                ],
                ..Panel::default()
            },
        ],
    };
    Ok(render_png(&figure, path)?)
}
