#!/bin/sh
# `docker run IMAGE sim --duration 5 --out /runs/x` runs `auv-ftc sim ...`; a program on the PATH
# (auv-ftc, plant, controller, python, sh, ...) runs as itself.
set -e
if [ "$#" -eq 0 ]; then
  set -- auv-ftc --help
elif ! command -v "$1" >/dev/null 2>&1; then
  set -- auv-ftc "$@"
fi
exec "$@"
