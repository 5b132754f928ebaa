# Sourced by the bring-up scripts: the venv, the colcon workspace, and DDS kept on loopback.
# ROS_DOMAIN_ID defaults to one derived from the process id so parallel runs do not meet.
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
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 101 ))}"
export PYTHONDONTWRITEBYTECODE=1
export MPLBACKEND=Agg
