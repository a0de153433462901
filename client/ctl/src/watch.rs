//! `steadyctl watch`: a live terminal view of the daemon: position against set-point,
//! learned force and payload estimate, mode, faults, timing. Keys: p toggles pHRI,
//! h holds, q quits.

use crate::commands::arm::Arm;
use crate::error::CtlError;
use crate::status::mode_name;
use crossterm::event::{self, Event, KeyCode};
use ratatui::backend::TestBackend;
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Paragraph, Sparkline};
use ratatui::{DefaultTerminal, Terminal};
use std::collections::VecDeque;
use std::time::Duration;
use steady_ipc::{Command, DaemonStatus, fault_bits, status_flags};

const HISTORY: usize = 200;

/// What the view shows: the last status and a history of the position error.
pub struct View {
    pub status: Option<DaemonStatus>,
    pub error_um: VecDeque<u64>,
    pub message: String,
}

impl View {
    pub fn new() -> Self {
        Self {
            status: None,
            error_um: VecDeque::with_capacity(HISTORY),
            message: "p: pHRI on/off  h: hold  q: quit".into(),
        }
    }

    pub fn update(&mut self, s: DaemonStatus) {
        let e: f64 = (0..3)
            .map(|i| (s.x_d_m[i] - s.x_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if self.error_um.len() == HISTORY {
            self.error_um.pop_front();
        }
        self.error_um.push_back((e * 1e6) as u64);
        self.status = Some(s);
    }

    pub fn draw(&self, frame: &mut ratatui::Frame) {
        let rows = Layout::vertical([
            Constraint::Length(9),
            Constraint::Min(4),
            Constraint::Length(1),
        ])
        .split(frame.area());
        let text = match &self.status {
            None => vec![Line::from("waiting for steadyd...")],
            Some(s) => status_lines(s),
        };
        frame.render_widget(Paragraph::new(text).block(boxed(" steady ")), rows[0]);
        let error_um: Vec<u64> = self.error_um.iter().copied().collect();
        frame.render_widget(
            Sparkline::default()
                .block(boxed(" |x_d - x| [um] "))
                .data(&error_um),
            rows[1],
        );
        frame.render_widget(Paragraph::new(self.message.as_str()), rows[2]);
    }
}

fn boxed(title: &str) -> Block<'_> {
    Block::default().borders(Borders::ALL).title(title)
}

/// The status panel: mode, motors, positions, learning, faults, timing.
fn status_lines(s: &DaemonStatus) -> Vec<Line<'static>> {
    let on = |flag: u32| s.flags & flag != 0;
    let mm = |a: &[f64; 3]| {
        format!(
            "[{:8.3} {:8.3} {:8.3}] mm",
            a[0] * 1e3,
            a[1] * 1e3,
            a[2] * 1e3
        )
    };
    vec![
        Line::from(format!(
            "mode {}   pHRI {}   learning {}",
            mode_name(s),
            if on(status_flags::PHRI_ENABLED) {
                "ON"
            } else {
                "off"
            },
            if on(status_flags::LEARNING_ENABLED) {
                "on"
            } else {
                "off"
            }
        )),
        Line::from(format!(
            "motors    winding heat {:.0} / {:.0} / {:.0} %{}",
            s.winding_heat[0] * 100.0,
            s.winding_heat[1] * 100.0,
            s.winding_heat[2] * 100.0,
            if on(status_flags::MOTOR_WARM) {
                "   MOTOR WARM: past 80 % of the allowed rise"
            } else {
                ""
            }
        )),
        Line::from(format!("set-point {}", mm(&s.set_point_m))),
        Line::from(format!("x         {}", mm(&s.x_m))),
        Line::from(format!("x_d       {}", mm(&s.x_d_m))),
        Line::from(format!(
            "learned u [{:.4} {:.4} {:.4}] N   payload estimate {:.1} g",
            s.learned_force_n[0],
            s.learned_force_n[1],
            s.learned_force_n[2],
            s.payload_estimate_kg * 1e3
        )),
        faults_line(s.fault_bits),
        Line::from(format!(
            "timing    wake p50 {:.1} us p99 {:.1} us max {:.1} us   compute p50 {:.1} us   cycles {}   overruns {}",
            s.wake_latency_ns[0] as f64 / 1e3,
            s.wake_latency_ns[1] as f64 / 1e3,
            s.wake_latency_ns[3] as f64 / 1e3,
            s.compute_ns[0] as f64 / 1e3,
            s.cycle,
            s.overruns
        )),
    ]
}

/// The latched faults in words, in red; "none" plain.
fn faults_line(bits: u32) -> Line<'static> {
    let faults = fault_bits::describe(bits);
    if faults.is_empty() {
        Line::from("faults    none")
    } else {
        Line::from(format!("faults    {}", faults.join(", ")))
            .style(Style::default().fg(Color::Red))
    }
}

/// Runs the live view until q or Esc.
pub fn run(terminal: &mut DefaultTerminal, clients: &Arm) -> Result<(), CtlError> {
    let mut view = View::new();
    loop {
        match clients.request(&Command::Status) {
            Ok(s) => view.update(s),
            Err(e) => view.message = format!("{e}  (q: quit)"),
        }
        terminal
            .draw(|f| view.draw(f))
            .map_err(CtlError::TerminalIo)?;
        if event::poll(Duration::from_millis(100)).map_err(CtlError::TerminalIo)?
            && let Event::Key(key) = event::read().map_err(CtlError::TerminalIo)?
        {
            let request = match key.code {
                KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                KeyCode::Char('p') => {
                    let on = view
                        .status
                        .is_some_and(|s| s.flags & status_flags::PHRI_ENABLED != 0);
                    Some(if on {
                        Command::PhriOff
                    } else {
                        Command::PhriOn
                    })
                }
                KeyCode::Char('h') => Some(Command::Hold),
                _ => None,
            };
            if let Some(request) = request {
                view.message = match clients.request(&request) {
                    Ok(s) if s.result == steady_ipc::RESULT_OK => {
                        "done  (p: pHRI  h: hold  q: quit)".into()
                    }
                    Ok(s) => format!("refused: {}", s.reason.text()),
                    Err(e) => e.to_string(),
                };
            }
        }
    }
}

/// One frame rendered to text (for `watch --once` and the tests).
pub fn snapshot(clients: &Arm, width: u16, height: u16) -> Result<String, CtlError> {
    let mut view = View::new();
    view.update(clients.request(&Command::Status)?);
    // The test backend cannot fail (its error type has no values).
    let Ok(mut terminal) = Terminal::new(TestBackend::new(width, height));
    let Ok(_) = terminal.draw(|f| view.draw(f));
    let buffer = terminal.backend().buffer().clone();
    let mut out = String::new();
    for y in 0..buffer.area.height {
        for x in 0..buffer.area.width {
            out.push_str(buffer[(x, y)].symbol());
        }
        out.push('\n');
    }
    Ok(out)
}
