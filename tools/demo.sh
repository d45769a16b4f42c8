#!/usr/bin/env bash
# `make demo`: the paper's scenarios (run_scenario --paper) with the real nodes over DDS, in
# lockstep, each recorded to a bag and analysed: bags, figures and out/report.md under $OUT
# (default out/). Extra arguments go to run_scenario (e.g. --composed, --in-process).
# Needs only this workspace (`make setup`), no ros2 CLI.
#
# The report's 'Controller comparison' section: six tasks (the paper's step and tracking,
# the 60 deg step, the disturbance pulse, the inertia mismatch, and the roll step again with
# the realism models on: IMU noise and delay, battery, a 20 % motor loss, Dryden wind), each
# flown by every law of $COMPARE_LAWS (COMPARE_LAWS= leaves the comparison out). These runs go in-process
# (--compare-in-process): over DDS in lockstep they give the same numbers
# (tests/integration/test_lockstep_equivalence.py) at 1.0-1.7x real time, in-process at about 11x: the
# 1236 s of simulated time took 110 s of simulation plus ~50 s of analysis in-process (make
# demo went from 174 s to 310 s on the shared 2-core box, 2026-12-15), against an estimated
# 12-20 min over DDS. The report says which way they ran.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source tools/env.sh
OUT="${OUT:-out}"
mkdir -p "$OUT"
COMPARE_LAWS="${COMPARE_LAWS-lyapunov,fuzzy,fuzzy_from_rest,pid,lqr,geometric}"
COMPARE=()
if [ -n "$COMPARE_LAWS" ]; then
    COMPARE=(--compare "$COMPARE_LAWS" --compare-in-process
             scenarios/paper_roll_step_lyapunov.yaml scenarios/paper_tracking_lyapunov.yaml
             scenarios/large_step_60deg_lyapunov.yaml scenarios/disturbance_pulse_lyapunov.yaml
             scenarios/inertia_mismatch_lyapunov.yaml
             scenarios/realism_roll_step_pid.yaml)  # the roll step with sensors, battery, a fault, wind
fi
exec install/quad_control/lib/quad_control/run_scenario --paper --out "$OUT" "${COMPARE[@]}" "$@"
