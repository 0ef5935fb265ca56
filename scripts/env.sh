# Source this file (bash) to get a shell where `import rclpy`, colcon and the built packages work:
#   source scripts/env.sh
# It activates the project's .venv (which holds the ROS 2 Jazzy prefix from PyPI wheels), points
# AMENT_PREFIX_PATH / CMAKE_PREFIX_PATH at it, and overlays the colcon install/ space when it exists.
_gp2_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -x "${_gp2_root}/.venv/bin/python" ]; then
  echo "scripts/env.sh: ${_gp2_root}/.venv is missing; run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="${_gp2_root}/.venv"
case ":${PATH}:" in
  *":${VIRTUAL_ENV}/bin:"*) ;;
  *) export PATH="${VIRTUAL_ENV}/bin:${PATH}" ;;
esac
export AMENT_PREFIX_PATH="${VIRTUAL_ENV}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}"
export CMAKE_PREFIX_PATH="${VIRTUAL_ENV}${CMAKE_PREFIX_PATH:+:${CMAKE_PREFIX_PATH}}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Fast DDS discovery in well under a second on this host: the repository's profile, unless you
# chose a profile or another RMW of your own (the rule and why: sim_drake/sim_drake/discovery.py,
# run as a plain script: it needs nothing but the standard library).
eval "$("${VIRTUAL_ENV}/bin/python" "${_gp2_root}/sim_drake/sim_drake/discovery.py")"
if [ -f "${_gp2_root}/install/local_setup.bash" ] && [ -z "${GP2_ENV_NO_OVERLAY:-}" ]; then
  # colcon's generated scripts read unset variables; tolerate that even under `set -u`.
  case $- in *u*) _gp2_nounset=1; set +u ;; *) _gp2_nounset= ;; esac
  # shellcheck disable=SC1091
  source "${_gp2_root}/install/local_setup.bash"
  [ -n "${_gp2_nounset}" ] && set -u
  unset _gp2_nounset
fi
unset _gp2_root
