# Source this file (bash) after scripts/setup.sh: it activates .venv, the system ROS 2 if used,
# and the colcon install space, so `ros2 run`-style executables and the packages are found.
_roboturb_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_roboturb_nounset=0; case $- in *u*) _roboturb_nounset=1; set +u;; esac
if [ "${ROBOTURB_USE_WHEELS:-0}" != 1 ] && [ "${ROS_DISTRO:-}" != jazzy ] && [ -f /opt/ros/jazzy/setup.bash ]; then
  source /opt/ros/jazzy/setup.bash
fi
source "$_roboturb_root/.venv/bin/activate"
source "$_roboturb_root/install/setup.bash"
# Discovery stays on this machine: no multicast onto the network, tests and demos are local.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
[ "$_roboturb_nounset" = 1 ] && set -u
unset _roboturb_root _roboturb_nounset
