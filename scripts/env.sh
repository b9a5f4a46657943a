# Source me (bash): the environment the project's commands run in, after scripts/setup.sh has run.
#   source scripts/env.sh
# Project venv by default, system ROS 2 when HEXAGLIDE_USE_SYSTEM_ROS=1; then ros2_ws/install/setup.bash.
# Exports HEXAGLIDE_PY: the interpreter the project runs with (venv python, or python3 with system ROS).
_hx_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_hx_had_u=0; [[ $- == *u* ]] && _hx_had_u=1; set +u
if [[ "${HEXAGLIDE_USE_SYSTEM_ROS:-0}" == 1 ]]; then
    # shellcheck disable=SC1091
    source "${ROS_DISTRO_DIR:-/opt/ros/jazzy}/setup.bash"
    export HEXAGLIDE_PY=python3
else
    export VIRTUAL_ENV="${HEXAGLIDE_VENV:-$_hx_root/.venv}"
    export PATH="$VIRTUAL_ENV/bin:$PATH"
    export HEXAGLIDE_PY="$VIRTUAL_ENV/bin/python"
fi
if [[ -f "$_hx_root/ros2_ws/install/setup.bash" ]]; then
    # shellcheck disable=SC1091
    source "$_hx_root/ros2_ws/install/setup.bash"
else
    echo "[env] $_hx_root/ros2_ws/install/setup.bash missing: run bash scripts/setup.sh" >&2
fi
export PYTHONUNBUFFERED=1
: "${ROS_AUTOMATIC_DISCOVERY_RANGE:=LOCALHOST}"; export ROS_AUTOMATIC_DISCOVERY_RANGE
((_hx_had_u)) && set -u
unset _hx_root _hx_had_u
