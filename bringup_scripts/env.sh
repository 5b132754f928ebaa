# Sourced by the bring-up scripts: the venv, the colcon workspace, and DDS kept on loopback.
# ROS_DOMAIN_ID defaults to a fixed 42, so nodes started from two terminals see each other;
# set it yourself to keep parallel runs apart (the tests and CI pick their own).
_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$_root/.venv/bin/activate"
if [ -f "$_root/ros_ws/install/setup.bash" ]; then
  # colcon's scripts read unset variables; relax -u around them.
  _had_u=0; case $- in *u*) _had_u=1; set +u;; esac
  # shellcheck disable=SC1091
  source "$_root/ros_ws/install/setup.bash"
  [ $_had_u = 1 ] && set -u
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# the ROS wheels' bootstrapper (a .pth file in the venv) starts every Python process twice:
# it puts the venv's lib/ and its ros_*.libs directories on LD_LIBRARY_PATH and re-executes
# the interpreter, unless _ROS_WHEELS_BOOTSTRAP_COMPLETE is set (~20 ms of each `hydrig`):
# the same directories, set here once
if [ -z "${_ROS_WHEELS_BOOTSTRAP_COMPLETE:-}" ]; then
  _ld="$_root/.venv/lib"
  for _d in "$_root"/.venv/lib/python3*/site-packages/ros_*.libs; do
    [ -d "$_d" ] && _ld="$_ld:$_d"
  done
  export LD_LIBRARY_PATH="$_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  unset _ld _d
fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
# the ROS wheels install their ament index (share/<pkg>/msg/*.msg) into the venv itself:
# on AMENT_PREFIX_PATH, ros2 interface show and ros2 pkg list see every installed package
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$_root/.venv:"*) ;;
  *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$_root/.venv";;
esac
# bytecode goes to the venv, not the source tree: writing none (PYTHONDONTWRITEBYTECODE)
# made every process compile the package's ~60 modules from source, 0.1-0.15 s of a warm
# `hydrig simulate`'s start-up (numba's compile cache stays in __pycache__ beside the kernels)
unset PYTHONDONTWRITEBYTECODE
export PYTHONPYCACHEPREFIX="$_root/.venv/pycache"
export MPLBACKEND=Agg
