#!/bin/sh
# The Debian/Ubuntu packages a part of gaitevo needs, installed if any is missing:
#   sh deploy/system-packages.sh rendering    Mesa's EGL and OpenGL on the CPU, for MuJoCo's offscreen
#                                             rendering (MUJOCO_GL=egl): `make setup` (so `make demo`,
#                                             `make test`, .ci/run) and the Dockerfile
#   sh deploy/system-packages.sh browser      Chromium and its driver, for the dashboard's browser test
#                                             (tests/test_dashboard_browser.py): `make setup`
#   sh deploy/system-packages.sh containers   podman, runc (this host's cgroup layout defeats podman's
#                                             default runtime crun) and debootstrap (the image's Debian
#                                             base is built locally: no registry pulls): `make compose-check`
# It installs only as root with apt-get. Otherwise it says what to run; for rendering and the browser it
# then lets the rest of the set-up go on (the base station alone needs none of them), for the containers
# it fails (the compose check cannot run without them).
set -eu
case "${1:-}" in
rendering)
    PACKAGES="libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2" NEEDED_BY="rendering" REQUIRED=0 ;;
browser)
    PACKAGES="chromium chromium-driver" NEEDED_BY="the browser test" REQUIRED=0 ;;
containers)
    PACKAGES="podman runc debootstrap" NEEDED_BY="the compose check" REQUIRED=1 ;;
*)
    echo "usage: sh deploy/system-packages.sh rendering|browser|containers" >&2
    exit 2 ;;
esac

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "system-packages: not a Debian-like system; $NEEDED_BY needs: $PACKAGES"
    exit "$REQUIRED"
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
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing
else
    echo "system-packages: missing$missing; $NEEDED_BY needs them: sudo apt-get install -y$missing" >&2
    exit "$REQUIRED"
fi
