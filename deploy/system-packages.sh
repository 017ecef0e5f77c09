#!/bin/sh
# The Debian/Ubuntu packages offscreen rendering needs (Mesa's EGL and OpenGL on the CPU, for MuJoCo with
# MUJOCO_GL=egl), installed if any is missing. `make setup` (and so `make demo`, `make test`, .ci/run)
# and the Dockerfile run this. It installs only as root with apt-get; otherwise it says what to run and
# leaves the rest of the set-up to go on (the base station alone needs none of these).
set -eu
PACKAGES="libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2"

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "system-packages: not a Debian-like system; rendering needs Mesa's EGL and OpenGL ($PACKAGES)"
    exit 0
fi
missing=""
for package in $PACKAGES; do
    if ! dpkg-query -W -f '${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $package"
    fi
done
if [ -z "$missing" ]; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "system-packages: installing$missing"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $missing
else
    echo "system-packages: missing$missing; rendering needs them: sudo apt-get install -y$missing"
fi
