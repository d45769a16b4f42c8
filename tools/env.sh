# Source this file (bash): `source tools/env.sh`. It
#  - activates .venv (made by tools/bootstrap.sh / `make setup`),
#  - puts the venv prefix on AMENT_PREFIX_PATH (the message and rclpy wheels register in
#    <venv>/share/ament_index), then sources install/setup.bash (our three packages),
#  - puts every package's executables (install/<pkg>/lib/<pkg>) on PATH, so that
#    `run_scenario`, `record`, `analyze`, `attitude_sim`, ... run by name (as `ros2 run` would),
#  - confines DDS to this host: discovery (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) and the
#    transports (FASTRTPS_DEFAULT_PROFILES_FILE and FASTDDS_DEFAULT_PROFILES_FILE, read by Fast
#    DDS 2.x and 3.x, = share/quad_msgs_util/config/fastdds_localhost.xml: shared memory and
#    loopback UDP only; LOCALHOST alone still lets a peer that names this host in its
#    ROS_STATIC_PEERS in). QUAD_DDS_CONFINE=0 leaves the profile out (and unsets both),
#    for DDS between hosts or network namespaces;
#  - keeps the caller's ROS_DOMAIN_ID, else picks one in 1..100 from this shell's pid,
#  - defaults RMW_IMPLEMENTATION=rmw_fastrtps_cpp, ROS_LOG_DIR=log/ros, MPLBACKEND=Agg
#    (each only when unset).
# Safe to source more than once, and from scripts running with `set -euo pipefail`.

_quad_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
# venv's activate and colcon's setup.bash read unset variables: relax `set -u` meanwhile.
case $- in *u*) _quad_nounset=1; set +u ;; *) _quad_nounset=0 ;; esac

if [ ! -x "$_quad_root/.venv/bin/python" ]; then
  echo "tools/env.sh: $_quad_root/.venv is missing: run 'make setup' first" >&2
  [ "$_quad_nounset" = 1 ] && set -u
  unset _quad_root _quad_nounset
  return 1 2>/dev/null || exit 1
fi

# shellcheck disable=SC1091
source "$_quad_root/.venv/bin/activate"

case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac

if [ -f "$_quad_root/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_quad_root/install/setup.bash"
else
  echo "tools/env.sh: no install/setup.bash yet: run 'make setup' to build the packages" >&2
fi

# Executables by name: install/<pkg>/lib/<pkg> of each package, once.
for _quad_bin in "$_quad_root"/install/*/lib/*/; do
  [ -d "$_quad_bin" ] || continue  # no install space yet: the glob stayed a pattern
  _quad_bin="${_quad_bin%/}"
  _quad_pkg="${_quad_bin#"$_quad_root"/install/}"
  [ "${_quad_pkg%%/*}" = "${_quad_bin##*/}" ] || continue  # lib/<same pkg> only, not lib/python3.x
  case ":$PATH:" in
    *":$_quad_bin:"*) ;;
    *) PATH="$_quad_bin:$PATH" ;;
  esac
done
export PATH

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
if [ "${QUAD_DDS_CONFINE:-1}" = 0 ]; then
  unset FASTRTPS_DEFAULT_PROFILES_FILE FASTDDS_DEFAULT_PROFILES_FILE
else
  _quad_profile="$_quad_root/install/quad_msgs_util/share/quad_msgs_util/config/fastdds_localhost.xml"
  [ -f "$_quad_profile" ] || _quad_profile="$_quad_root/quad_msgs_util/config/fastdds_localhost.xml"
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_quad_profile"
  export FASTDDS_DEFAULT_PROFILES_FILE="$_quad_profile"
fi
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  export ROS_DOMAIN_ID=$(( $$ % 100 + 1 ))
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_quad_root/log/ros}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
export QUAD_WS_ROOT="$_quad_root"

[ "$_quad_nounset" = 1 ] && set -u
unset _quad_root _quad_nounset _quad_bin _quad_pkg _quad_profile
