#!/usr/bin/env bash
# Install every Debian 12 package mhslam builds, tests or plots with.
# Idempotent: when everything is present it checks and exits in well under a second.
# apt-get update runs only when a package is missing and the package lists are
# older than a day (or absent). Needs root (or sudo) only when something is missing.
set -euo pipefail

PACKAGES=(
  # toolchain and test/bench frameworks
  build-essential cmake pkg-config clang ccache
  # the suite records the commit and whether the tree had local changes
  git
  libgtest-dev libgmock-dev libbenchmark-dev
  # core libraries
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  # vision and optimisation
  libopencv-dev libopencv-contrib-dev libceres-dev
  # rendering: Embree ray tracer, offscreen OpenGL (OSMesa)
  libembree-dev libosmesa6-dev libglu1-mesa-dev
  # point clouds (PCL pulls VTK, whose MPI target needs an MPI C library)
  libpcl-dev mpi-default-dev
  # ROS1 bags without a ROS install
  librosbag-storage-dev libroscpp-core-dev libroscpp-serialization0d librostime1d
  libcpp-common0d libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  libstd-msgs-dev
  # plots: Debian's python3 (/usr/bin/python3) with numpy + matplotlib
  python3 python3-numpy python3-matplotlib
)

# One dpkg-query for all: it prints "name status" for every package it knows of.
declare -A state=()
while read -r pkg status; do
  state[$pkg]=$status
done < <(dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${PACKAGES[@]}" 2>/dev/null || true)
missing=()
for pkg in "${PACKAGES[@]}"; do
  [ "${state[$pkg]:-}" = "installed" ] || missing+=("$pkg")
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: missing packages (${missing[*]}) and not root; install them as root" >&2; exit 1; }
  SUDO=sudo
fi

echo "install-deps: installing ${#missing[@]} package(s): ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
lists=/var/lib/apt/lists
if [ -z "$(find "$lists" -maxdepth 1 -name '*Packages*' -mmin -1440 2>/dev/null | head -n1)" ]; then
  $SUDO apt-get update -qq
fi
if ! $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/tmp/mhslam-install-deps.log 2>&1; then
  # stale lists are the usual cause: refresh once and retry
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/tmp/mhslam-install-deps.log 2>&1 ||
    { tail -n 30 /tmp/mhslam-install-deps.log >&2; echo "install-deps: apt-get install failed (log: /tmp/mhslam-install-deps.log)" >&2; exit 1; }
fi
echo "install-deps: done" >&2
