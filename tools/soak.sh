#!/usr/bin/env bash
# Soak test (not run in CI): the reliability tests, longer and repeated.
#
#  1. the load test (tests/reliability/test_reliability_load.py) for SOAK_DURATION seconds of flight:
#     SOAK_VEHICLES vehicles (plant + controller each) at SOAK_RATE Hz and one recorder; every
#     message published must be in the bag and every vehicle must hold its setpoint;
#  2. SOAK_ROUNDS rounds of the fault injections: SIGKILL + restart of controller and plant,
#     SIGINT/SIGTERM of every process, SIGKILL of the recorder + recovery, the 2 s network cut
#     (needs root and iproute2, skipped otherwise), and the property-based bad-input tests with
#     SOAK_EXAMPLES examples per callback.
#
# Usage: tools/soak.sh                      (30 min of load, then 10 rounds: about 45 min)
#        SOAK_DURATION=7200 SOAK_ROUNDS=50 tools/soak.sh
# Environment (defaults): SOAK_DURATION=1800 SOAK_VEHICLES=8 SOAK_RATE=50.0 SOAK_ROUNDS=10
#   SOAK_EXAMPLES=2000 SOAK_LOG=out/soak/<date>. ROS_DOMAIN_ID etc. come from the tests'
#   fixtures (each test its own domain, LOCALHOST discovery, the Fast DDS profile that keeps
#   the transports on loopback and shared memory; the network cut opts out of it itself).
# Output: one log per run in SOAK_LOG, a summary at the end; exit code 0 only if every run passed.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source tools/env.sh

DURATION="${SOAK_DURATION:-1800}"
VEHICLES="${SOAK_VEHICLES:-8}"
RATE="${SOAK_RATE:-50.0}"
ROUNDS="${SOAK_ROUNDS:-10}"
EXAMPLES="${SOAK_EXAMPLES:-2000}"
LOG="${SOAK_LOG:-out/soak/$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$LOG"

passed=0
failed=()
run() {  # run NAME COMMAND...: log to $LOG/NAME.log, count the outcome
  local name=$1
  shift
  local t0=$SECONDS
  echo "[soak] $name ..."
  if "$@" >"$LOG/$name.log" 2>&1; then
    passed=$((passed + 1))
    echo "[soak] $name passed in $((SECONDS - t0)) s"
  else
    failed+=("$name")
    echo "[soak] $name FAILED after $((SECONDS - t0)) s: see $LOG/$name.log"
  fi
}

PYTEST=(python -m pytest -ra -s -p no:cacheprovider)

run "load-${VEHICLES}x${RATE}Hz-${DURATION}s" env QUAD_LOAD_SECONDS="$DURATION" \
  QUAD_LOAD_VEHICLES="$VEHICLES" QUAD_LOAD_RATE="$RATE" \
  "${PYTEST[@]}" tests/reliability/test_reliability_load.py

for round in $(seq 1 "$ROUNDS"); do
  run "faults-$round" "${PYTEST[@]}" tests/reliability/test_reliability_faults.py
  run "netcut-$round" "${PYTEST[@]}" tests/reliability/test_reliability_netcut.py
  run "inputs-$round" env QUAD_PROPERTY_EXAMPLES="$EXAMPLES" "${PYTEST[@]}" \
    tests/reliability/test_reliability_inputs.py
done

# the measured numbers of every run, in one place
grep -h -o -E '(/v[0-9]+: imu|[0-9]+ vehicles at|(controller|plant|recorder) SIGKILL:|network cut|bag:|bag after|diagnostics in the bag|(motor_command|imu|setpoint|trajectory): \{).*' \
  "$LOG"/*.log >"$LOG/numbers.txt" 2>/dev/null || true
echo "[soak] $passed passed, ${#failed[@]} failed${failed[*]:+: ${failed[*]}}; logs and numbers.txt in $LOG"
[ "${#failed[@]}" -eq 0 ]
