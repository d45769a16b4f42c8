#!/usr/bin/env bash
# `make demo`: the paper's scenarios (run_scenario --paper) with the real nodes over DDS, in
# lockstep, each recorded to a bag and analysed: bags, figures and out/report.md under $OUT
# (default out/). Extra arguments go to run_scenario (e.g. --composed, --in-process).
# Needs only this workspace (`make setup`), no ros2 CLI.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source tools/env.sh
OUT="${OUT:-out}"
mkdir -p "$OUT"
exec install/quad_control/lib/quad_control/run_scenario --paper --out "$OUT" "$@"
