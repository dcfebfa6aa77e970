# Source this file to use the B2P2 environment in a shell:  source tools/env.sh
# It activates the venv, puts the ROS 2 underlay (a real Jazzy install, or the venv's
# PyPI wheels, which form an ament prefix themselves) on the path, then the workspace.
_b2p2_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_b2p2_venv="${B2P2_VENV:-$_b2p2_root/.venv}"
if [ -f /opt/ros/jazzy/setup.bash ] && [ "${ROS_DISTRO:-}" != "jazzy" ]; then
  set +u; source /opt/ros/jazzy/setup.bash; set -u 2>/dev/null || true
fi
if [ -x "$_b2p2_venv/bin/python" ]; then
  export VIRTUAL_ENV="$_b2p2_venv"
  case ":$PATH:" in *":$_b2p2_venv/bin:"*) ;; *) export PATH="$_b2p2_venv/bin:$PATH";; esac
  if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
    # PyPI wheels: the venv prefix is the ament underlay.
    export AMENT_PREFIX_PATH="$_b2p2_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$_b2p2_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  fi
fi
if [ -z "${B2P2_SKIP_INSTALL_SETUP:-}" ] && [ -f "$_b2p2_root/install/setup.bash" ]; then
  set +u 2>/dev/null; source "$_b2p2_root/install/setup.bash"
fi
export B2P2_ROOT="$_b2p2_root"
unset _b2p2_root _b2p2_venv
