#!/usr/bin/env bash
# Main demo job (`make demo`): runs the paper scenarios in-process, no ros2 CLI needed, and
# writes bags, figures and the report under out/. The lead finalises the exact command.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source tools/env.sh
OUT="${OUT:-out}"
mkdir -p "$OUT"
exec install/quad_control/lib/quad_control/run_scenario --paper --out "$OUT" "$@"
