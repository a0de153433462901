#!/usr/bin/env bash
# The soak run (not a CI test): steadyd and the simulated plant free-running under random
# commands, payloads, pushes and injected plant crashes. Usage: scripts/soak.sh [SECONDS] [DIR]
# It prints the summary and exits 1 if a check failed; DIR/soak.json keeps it.
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run --release -p steady-client -- soak --seconds "${1:-1800}" --out "${2:-runs/soak}"
