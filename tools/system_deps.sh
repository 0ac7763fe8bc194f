#!/usr/bin/env bash
# System tools the build and tests need: a C/C++ toolchain and CMake for the
# interfaces, strace for the loopback-only DDS test. Installs what is missing
# when run as root on Debian; otherwise says what to install.
set -euo pipefail
missing=()
command -v cmake >/dev/null || missing+=(cmake)
command -v g++ >/dev/null || missing+=(g++)
command -v strace >/dev/null || missing+=(strace)
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
else
  echo "toas_planner: please install: ${missing[*]}" >&2
  exit 1
fi
