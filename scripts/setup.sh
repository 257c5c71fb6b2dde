#!/usr/bin/env bash
# Set up the workspace with no hand steps: a project venv (.venv) with the pinned dependencies,
# then `colcon build`. Idempotent: when requirements and sources are unchanged, it does nothing.
#
#   ROS 2 from the wheels (default, no ROS on the machine): ros-jazzy-* from requirements-ros.txt.
#   System ROS 2 Jazzy: if /opt/ros/jazzy/setup.bash exists (or ROS_DISTRO=jazzy is sourced), the
#   venv sees the system rclpy (--system-site-packages) and only requirements.txt is installed.
#   ROBOTURB_USE_WHEELS=1 forces the wheels even when a system ROS is present.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${PYTHON:-python3}"
UV_VERSION=0.13.15     # the installer, pinned like the dependencies

mode=wheels
if [ "${ROBOTURB_USE_WHEELS:-0}" != 1 ] && { [ "${ROS_DISTRO:-}" = jazzy ] || [ -f /opt/ros/jazzy/setup.bash ]; }; then
  mode=system
fi

if [ "$mode" = system ] && [ "${ROS_DISTRO:-}" != jazzy ]; then
  set +u; source /opt/ros/jazzy/setup.bash; set -u
fi

reqs=(requirements.txt)
[ "$mode" = wheels ] && reqs+=(requirements-ros.txt)
stamp_want="$mode $("$PYTHON" -c 'import sys; print(sys.version.split()[0])') $( (cat "${reqs[@]}"; echo "uv $UV_VERSION") | sha256sum | cut -c1-16)"

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv ($mode ROS 2)"
  if [ "$mode" = system ]; then
    "$PYTHON" -m venv --system-site-packages .venv
  else
    "$PYTHON" -m venv .venv
  fi
fi
if [ "$(cat .venv/.roboturb-stamp 2>/dev/null)" != "$stamp_want" ]; then
  echo "[setup] installing pinned dependencies: ${reqs[*]}"
  if [ "$mode" = wheels ]; then
    # uv (from PyPI) installs the same pins as pip would, its downloads in parallel: from empty
    # caches 28 s here against pip's 77 s. The bytecode is compiled now, as pip does (this
    # machine sets PYTHONDONTWRITEBYTECODE: every process would compile its imports again).
    .venv/bin/python -m pip install --disable-pip-version-check -q "uv==$UV_VERSION"
    .venv/bin/python -m uv pip install --python .venv/bin/python --compile-bytecode -q \
      "${reqs[@]/#/-r}"
  else
    # pip, which sees the system's site-packages (uv does not: it would shadow the system ROS 2's
    # Python dependencies with copies of its own; astral-sh/uv#4466)
    .venv/bin/python -m pip install --disable-pip-version-check -q "${reqs[@]/#/-r}"
  fi
  echo "$stamp_want" > .venv/.roboturb-stamp
else
  echo "[setup] dependencies up to date"
fi

# Rebuild only when a file under src/ (or colcon.meta) changed since the last successful build.
src_hash="$( (find src -type f -not -path '*/__pycache__/*' -not -name '*.pyc' -print0 | sort -z | xargs -0 sha256sum; sha256sum colcon.meta) | sha256sum | cut -c1-16)"
if [ -f install/setup.bash ] && [ "$(cat build/.roboturb-src-hash 2>/dev/null)" = "$src_hash" ]; then
  echo "[setup] workspace build up to date"
else
  echo "[setup] colcon build"
  (
    set +u
    source .venv/bin/activate
    mkdir -p log
    colcon build --base-paths src > log/setup-build.txt 2>&1 \
      || { tail -n 40 log/setup-build.txt >&2; echo "[setup] colcon build failed; see log/latest_build" >&2; exit 1; }
  )
  # compile and cache every numba kernel now, so that no node compiles at run time. The caches
  # of a package whose modules (or whose dependencies' modules) changed go first: numba checks
  # only the content of a kernel's own file, so a kernel that inlines a function changed in
  # another module would load its stale machine code (scripts/kernel_caches.py).
  .venv/bin/python scripts/kernel_caches.py stale
  (
    set +u
    source scripts/env.sh
    python -m roboturb_bringup.warmup
  ) || { echo "[setup] kernel warm-up failed" >&2; exit 1; }
  .venv/bin/python scripts/kernel_caches.py record
  mkdir -p build && echo "$src_hash" > build/.roboturb-src-hash
  echo "[setup] built: $(cd src && ls -d */ | tr -d / | tr '\n' ' ')"
fi
