#!/usr/bin/env bash
# Build and install toas_planner_interfaces into the virtual environment.
#
# ROS 2 Jazzy comes from PyPI wheels here, so the interfaces are built with
# plain CMake against the venv as the ament prefix. The wheels' exported
# CMake targets carry the build machine's Python include paths
# (/opt/python/cp311-cp311/...); they are rewritten to this venv's real ones
# first. Every step is idempotent.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
venv=${VENV:-$root/.venv}
py=$venv/bin/python
build=$root/build/toas_planner_interfaces
mkdir -p "$root/build"

py_include=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
np_include=$("$py" -c 'import numpy; print(numpy.get_include())')

# Rewrite the baked include paths, only inside the venv, only where present.
{ grep -rlZ --include='*.cmake' '/opt/python/cp311-cp311' "$venv/share" || true; } |
  xargs -0 -r sed -i \
    -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${np_include}#g" \
    -e "s#/opt/python/cp311-cp311/include/python3.11#${py_include}#g"

export AMENT_PREFIX_PATH=$venv
export CMAKE_PREFIX_PATH=$venv
export PATH=$venv/bin:$PATH
export PYTHONPATH=$venv/lib/python3.11/site-packages${PYTHONPATH:+:$PYTHONPATH}

# tf2_msgs (TFMessage for /tf, /tf_static) is not on PyPI. A real Jazzy
# install has it; only when it is not importable is the fallback in
# tools/tf2_msgs (Jazzy's one-line definition, same type hash) built.
if ! "$py" -c 'import tf2_msgs.msg' >/dev/null 2>&1; then
  tf_build=$root/build/tf2_msgs
  { cmake -S "$root/tools/tf2_msgs" -B "$tf_build" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$py" -DPYTHON_EXECUTABLE="$py" \
      -DBUILD_TESTING=OFF -Wno-dev &&
    cmake --build "$tf_build" -j"$(nproc)" && cmake --install "$tf_build"; } \
    >"$tf_build.log" 2>&1 || { tail -50 "$tf_build.log" >&2; exit 1; }
  echo "tf2_msgs (fallback, TFMessage only) installed into $venv"
fi

cmake -S "$root/toas_planner_interfaces" -B "$build" \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$venv" \
  -DPython3_EXECUTABLE="$py" \
  -DPYTHON_EXECUTABLE="$py" \
  -DBUILD_TESTING=OFF \
  -Wno-dev >"$build.log" 2>&1 || { tail -50 "$build.log" >&2; exit 1; }
cmake --build "$build" -j"$(nproc)" >>"$build.log" 2>&1 || { tail -50 "$build.log" >&2; exit 1; }
cmake --install "$build" >>"$build.log" 2>&1 || { tail -50 "$build.log" >&2; exit 1; }
echo "toas_planner_interfaces installed into $venv"
