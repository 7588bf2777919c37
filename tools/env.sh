# Source me (bash). Puts the workspace's ROS environment in this shell:
# the ROS prefix (system Jazzy or the .venv wheels), the colcon install/ overlay, and
# network hygiene (DDS discovery limited to this host, a per-run domain id).
_l3_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_l3_venv="$_l3_root/.venv"
if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
  # PyPI wheels: the venv prefix is the ROS prefix (install/setup.bash does not chain to it).
  case ":${AMENT_PREFIX_PATH:-}:" in *":$_l3_venv:"*) ;; *)
    export AMENT_PREFIX_PATH="$_l3_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$_l3_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
  esac
fi
export PATH="$_l3_venv/bin:$PATH"
export VIRTUAL_ENV="$_l3_venv"
if [ -f "$_l3_root/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  . "$_l3_root/install/setup.bash"
fi
# the `l3` command (ament_python installs console scripts under lib/<package>)
[ -d "$_l3_root/install/l3_bringup/lib/l3_bringup" ] && export PATH="$_l3_root/install/l3_bringup/lib/l3_bringup:$PATH"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# One domain per run so parallel runs never cross-talk (1..100 keeps Fast DDS ports valid).
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$_l3_root/.cache/numba}"
export MPLBACKEND=Agg
unset _l3_root _l3_venv
