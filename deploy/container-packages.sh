#!/bin/sh
# The Debian packages `make compose-check` needs to build the image and run the compose demo in real
# containers here (deploy/check_compose.sh): podman, runc (this host's cgroup layout defeats podman's
# default runtime crun) and debootstrap (the image's Debian base is built locally: no registry pulls).
# Installed if any is missing, as root with apt-get; otherwise it says what to run and fails.
set -eu
PACKAGES="podman runc debootstrap"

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
    echo "container-packages: installing$missing"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing
else
    echo "container-packages: missing$missing; the compose check needs them: sudo apt-get install -y$missing" >&2
    exit 1
fi
