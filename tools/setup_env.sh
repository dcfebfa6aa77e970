#!/usr/bin/env bash
# Create (or refresh) the B2P2 environment and build the workspace. Idempotent:
# with nothing changed it only checks stamps and returns in about a second.
#
#   tools/setup_env.sh            # venv + dependencies + colcon build
#   B2P2_FORCE_BUILD=1 tools/setup_env.sh
#
# ROS 2 comes from a real Jazzy install when there is one (/opt/ros/jazzy, or
# ROS_DISTRO=jazzy already sourced); otherwise from PyPI wheels into .venv
# (the wheels' pitfalls are handled below, each where it bites).
set -euo pipefail
trap 'printf "b2p2 setup: error: failed at line %s (see above)\n" "$LINENO" >&2' ERR

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${B2P2_VENV:-$ROOT/.venv}"
STAMPS="$VENV/.b2p2-stamps"

die() { printf 'b2p2 setup: error: %s\n' "$*" >&2; exit 1; }
say() { printf 'b2p2 setup: %s\n' "$*" >&2; }

# --- prerequisites, each with a clear message -------------------------------
PYTHON="${B2P2_PYTHON:-python3}"
command -v "$PYTHON" >/dev/null 2>&1 || die "no $PYTHON found: install CPython 3.10-3.13 (ROS 2 Jazzy wheels exist for those)"
pyver="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
case "$pyver" in
  3.10|3.11|3.12|3.13) ;;
  *) die "Python $pyver is not supported: ROS 2 Jazzy needs CPython 3.10-3.13 (set B2P2_PYTHON)";;
esac
"$PYTHON" -c 'import venv, ensurepip' 2>/dev/null || die "Python $pyver lacks venv/ensurepip (Debian: apt-get install python3-venv)"
command -v cmake >/dev/null 2>&1 || die "cmake not found (Debian: apt-get install cmake); b2p2_msgs is built with rosidl/CMake"
command -v "${CC:-cc}" >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || die "no C compiler found (Debian: apt-get install build-essential)"
command -v "${CXX:-c++}" >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || die "no C++ compiler found (Debian: apt-get install g++)"

# --- which ROS ---------------------------------------------------------------
ROS_MODE=wheels
if [ "${ROS_DISTRO:-}" = "jazzy" ] && [ -n "${AMENT_PREFIX_PATH:-}" ]; then
  ROS_MODE=system
elif [ -f /opt/ros/jazzy/setup.bash ]; then
  ROS_MODE=system
  set +u; source /opt/ros/jazzy/setup.bash; set -u
fi

# One setup at a time (parallel shells, test runs): pip and colcon must not race.
mkdir -p "$VENV"
exec 9>"$ROOT/.setup.lock"
flock 9

hash_of() { cat "$@" | sha256sum | cut -c1-16; }

# --- the venv ----------------------------------------------------------------
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV (Python $pyver, ROS from: $ROS_MODE)"
  if [ "$ROS_MODE" = system ]; then
    # Keep the system's rclpy visible: the Jazzy Debian packages live in the system Python.
    "$PYTHON" -m venv --system-site-packages "$VENV"
  else
    "$PYTHON" -m venv "$VENV"
  fi
fi
mkdir -p "$STAMPS"
# colcon crawls every folder below the workspace: keep it out of the venv's share/.
touch "$VENV/COLCON_IGNORE"

reqs=("$ROOT/tools/requirements.txt")
cons=()
if [ "$ROS_MODE" = wheels ]; then
  reqs+=("$ROOT/tools/requirements-ros.txt")
  cons+=("$ROOT/tools/constraints-ros.txt")  # the wheels' whole dependency tree, pinned
fi
want="$(hash_of "${reqs[@]}" "${cons[@]}")-$ROS_MODE"
if [ "$(cat "$STAMPS/pip" 2>/dev/null)" != "$want" ]; then
  say "installing Python dependencies (pinned, tools/requirements*.txt)"
  pip_args=(-q --disable-pip-version-check)
  if [ "$ROS_MODE" = system ]; then
    # A real Jazzy's Python message packages are compiled against the system numpy
    # (1.x on Ubuntu 24.04) and fail to import under numpy 2: keep the system numpy and
    # let the other pins resolve against it.
    sysnp="$("$VENV/bin/python" -c 'import numpy; print(numpy.__version__)' 2>/dev/null || true)"
    if [ -n "$sysnp" ]; then
      say "keeping the system numpy $sysnp (the Jazzy packages are built against it)"
      grep -v -i '^numpy==' "$ROOT/tools/requirements.txt" > "$STAMPS/requirements-system.txt"
      printf 'numpy==%s\n' "$sysnp" > "$STAMPS/constraints-system.txt"
      reqs=("$STAMPS/requirements-system.txt")
      cons=("$STAMPS/constraints-system.txt")
    fi
  fi
  for r in "${reqs[@]}"; do pip_args+=(-r "$r"); done
  for c in "${cons[@]}"; do pip_args+=(-c "$c"); done
  "$VENV/bin/python" -m pip install "${pip_args[@]}" || die "pip install failed (see above)"
  if [ "$ROS_MODE" = wheels ]; then
    # The wheels' exported CMake targets name the include directories of the machine
    # that built them (/opt/python/cpXY-cpXY/...): rewrite them to this interpreter's
    # Python and numpy include dirs, or interface packages fail at CMake generate.
    "$VENV/bin/python" "$ROOT/tools/fix_wheel_cmake_paths.py" "$VENV"
  fi
  echo "$want" > "$STAMPS/pip"
  rm -f "$STAMPS/build"
fi

# --- the workspace -----------------------------------------------------------
# shellcheck source=tools/env.sh
B2P2_SKIP_INSTALL_SETUP=1 source "$ROOT/tools/env.sh"
cd "$ROOT"
pkgs=(src b2p2_msgs b2p2_description b2p2_control b2p2_planning b2p2_sim)
need_build=1
if [ -z "${B2P2_FORCE_BUILD:-}" ] && [ -f "$STAMPS/build" ] && [ -d "$ROOT/install" ]; then
  # Python sources are symlinked (--symlink-install): only build inputs call for a rebuild
  # (package metadata, interfaces, data files, and node modules, which are entry points).
  newer="$(find "${pkgs[@]}" colcon.meta -newer "$STAMPS/build" -not -path '*/__pycache__*' \
           \( -name package.xml -o -name setup.py -o -name setup.cfg -o -name CMakeLists.txt \
              -o -name '*.msg' -o -name '*.srv' -o -name colcon.meta -o -path '*/nodes/*.py' \
              -o -path '*/config/*' -o -path '*/launch/*' -o -path '*/urdf/*' -o -path '*/resource/*' \) \
           -print -quit 2>/dev/null)"
  # A deleted or renamed node also changes the entry points.
  nodes_now="$({ ls "${pkgs[@]/%//*/nodes}" 2>/dev/null || true; } | sha256sum)"
  if [ -z "$newer" ] && [ "$nodes_now" = "$(cat "$STAMPS/nodes" 2>/dev/null)" ]; then
    need_build=0
  fi
fi
if [ "$need_build" = 1 ]; then
  say "colcon build (log: log/latest_build)"
  touch "$STAMPS/build.start"
  if ! colcon --log-base "$ROOT/log" build --base-paths "${pkgs[@]}" --symlink-install \
       --metas "$ROOT/colcon.meta" --event-handlers console_cohesion- summary+ >"$STAMPS/colcon.out" 2>&1; then
    cat "$STAMPS/colcon.out" >&2
    die "colcon build failed (full logs under log/latest_build)"
  fi
  tail -n 3 "$STAMPS/colcon.out" >&2
  mv "$STAMPS/build.start" "$STAMPS/build"
  { ls "${pkgs[@]/%//*/nodes}" 2>/dev/null || true; } | sha256sum > "$STAMPS/nodes"
fi
# Byte-code of our Python sources, as an install writes it: colcon links the sources instead,
# and where PYTHONDONTWRITEBYTECODE is set (as on these machines) every process would compile
# them again at each import, 0.1-0.2 s of CPU per node start. Up-to-date files are skipped; a
# source changed since is compiled in memory by Python as usual.
"$VENV/bin/python" -m compileall -q -j 0 "${pkgs[@]}" "$ROOT/tests" >/dev/null \
  || say "warning: compileall failed: our modules compile at each import"
# The planner's compiled loops (numba, cached on disk next to their sources), as compileall does
# for byte-code: compiled here once after a change of their sources (about 15 s) rather than by
# the first processes that use them, each on its own (the planner node, the paving worker,
# the test workers at once).
kernels=($(grep -l "^from numba import njit" -r src --include='*.py'))
if [ ! -f "$STAMPS/kernels" ] || [ -n "$(find "${kernels[@]}" -newer "$STAMPS/kernels" -print -quit)" ]; then
  say "compiling the planner's loops (numba)"
  touch "$STAMPS/kernels.start"
  if PYTHONPATH="$ROOT/src${PYTHONPATH:+:$PYTHONPATH}" "$VENV/bin/python" -c \
       "from b2p2_core.planning.planner import warm_up; warm_up()"; then
    mv "$STAMPS/kernels.start" "$STAMPS/kernels"
  else
    say "warning: the planner's loops did not compile here: each process compiles them on first use"
  fi
fi
say "ready (ROS from $ROS_MODE; source tools/env.sh to use it in a shell)"
