#!/usr/bin/env bash
# A Debian bookworm base image for the Dockerfile, built here from Debian's packages with debootstrap and
# imported into podman, for machines that can pull no registry image:
#
#   deploy/debian-base.sh [IMAGE]          # default IMAGE: localhost/gaitevo-base:bookworm
#   podman build --build-arg BASE=localhost/gaitevo-base:bookworm -t gaitevo .
#
# The image has Python 3.11 with venv (what the Dockerfile needs of python:3.11-slim-bookworm) and
# nothing else beyond Debian's minimal base. It is built once: an existing IMAGE is kept (podman rmi it
# to rebuild). Needs root, debootstrap and podman (deploy/system-packages.sh containers).
set -euo pipefail
image=${1:-localhost/gaitevo-base:bookworm}
mirror=${DEBIAN_MIRROR:-http://deb.debian.org/debian}

if podman image exists "$image"; then
    exit 0
fi
root=$(mktemp -d /var/tmp/gaitevo-base.XXXXXX)
trap 'rm -rf "$root"' EXIT
echo "debian-base: debootstrap bookworm into $root"
debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$root" "$mirror" \
    >"$root.log" 2>&1 || { tail -20 "$root.log" >&2; exit 1; }
rm -f "$root.log"
rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
tar -C "$root" -c . | podman import --change 'CMD ["/bin/bash"]' - "$image" >/dev/null
echo "debian-base: $image ($(podman image inspect --format '{{.Size}}' "$image") bytes)"
