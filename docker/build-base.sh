#!/bin/bash
# A Debian bookworm base image with Python 3.11, for hosts that reach no image registry (the
# Dockerfile's default base, python:3.11-slim-bookworm, needs Docker Hub):
#   docker/build-base.sh [IMAGE]        (as root; default IMAGE auv-ftc-base:bookworm)
# debootstrap fetches the packages from the Debian mirror this host's apt already uses; about
# two minutes and 230 MB, once: the image stays in the engine's store.
set -euo pipefail
image="${1:-auv-ftc-base:bookworm}"
mirror="$(grep -hoE '^(URIs:|deb) +https?://[^ ]+' /etc/apt/sources.list /etc/apt/sources.list.d/*.list \
  /etc/apt/sources.list.d/*.sources 2>/dev/null | grep -v security | head -1 | awk '{print $NF}' || true)"
mirror="${mirror:-http://deb.debian.org/debian}"
rootfs="$(mktemp -d /tmp/auv-ftc-base.XXXXXX)"
trap 'rm -rf "$rootfs"' EXIT
echo "build-base: debootstrap bookworm from $mirror into $rootfs" >&2
debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates \
  bookworm "$rootfs" "$mirror" > "$rootfs.log" 2>&1 || { tail -20 "$rootfs.log" >&2; exit 1; }
rm -f "$rootfs.log"
rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
tar -C "$rootfs" -c . | docker import - "$image" > /dev/null
echo "build-base: $image ($(docker image inspect -f '{{.Size}}' "$image" | awk '{printf "%.0f MB", $1/1e6}'))" >&2
