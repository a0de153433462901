#!/usr/bin/env bash
# The soak run (not a CI test): steadyd and the simulated plant free-running under random
# commands, payloads, pushes and injected plant crashes. Usage: scripts/soak.sh [SECONDS] [DIR]
# It prints the summary and exits 1 if a check failed; DIR/soak.json keeps it.
set -euo pipefail
cd "$(dirname "$0")/.."
# steadyctl runs the steadyd and steady-plant next to it, so all three are built first.
cargo build --release
exec target/release/steadyctl soak --seconds "${1:-1800}" --out "${2:-runs/soak}"
