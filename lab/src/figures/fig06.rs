//! Fig. 6: Git on the concave square at three rates and three payloads attached at
//! `ATTACH_S`; learning.rs reads, judges and draws them.

use super::runs::{eta_payload_runs, track};
use super::{Job, learning};

pub fn job() -> Job {
    Job {
        name: "fig06",
        title: "Git, concave-square tracking, eta = 0.001 / 0.005 / 0.025",
        paper_figure: true,
        runs: eta_payload_runs(track),
        finish: |done| learning::finish(done, "Fig. 6: Git trajectory tracking"),
    }
}
