#!/usr/bin/env bash
# `make test` from a fresh clone N times in a row (default 20): the odd runs on an idle machine,
# the even ones beside two busy loops (the loaded two-core CI runner a hang was seen on), each
# run on its own ROS_DOMAIN_ID, each bounded; one line per run (time, exit code, what it was),
# then the count of hangs and failures. Exits 0 only when every run passed.
#
#   test/soak/make_test_repeat.sh [-n N] [--dry-run] [-- MAKE ARGS...]
#     -n N       runs (default 20)
#     --dry-run  print the plan, run nothing
#     MAKE ARGS  passed to make, e.g. -- PYTEST_ARGS=test/test_harness.py for a short check
#   SOURCE=...   what to clone (default: this repository; its HEAD: commit what you measure)
#   OUT=...      where the clones' logs go (default: a new directory under /tmp)
#   RUN_LIMIT=.. seconds a run may take before it counts as a hang (default 5400, CI's 90 min)
#
# A hang is a run this script had to kill or whose log shows a time limit hit (pytest-timeout's
# "Failed: Timeout", faulthandler's "Timeout (h:mm:ss)!"); a failure any other non-zero exit.
# A failed run's clone is kept beside its log.
set -uo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
runs=20
dry=0
make_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    -n) runs="$2"; shift 2 ;;
    --dry-run) dry=1; shift ;;
    --) shift; make_args=("$@"); break ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
source_repo="${SOURCE:-$(git -C "$here" rev-parse --show-toplevel)}"
out="${OUT:-$(mktemp -d /tmp/make-test-repeat.XXXXXX)}"
run_limit="${RUN_LIMIT:-5400}"
base_domain=$(( 100 + RANDOM % 50 ))  # a stretch of 100-229 the conftest's fresh domains follow

busy=()
stop_busy() {
  for pid in "${busy[@]}"; do kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; done
  busy=()
}
trap stop_busy EXIT
trap 'stop_busy; exit 130' INT TERM

echo "make test x $runs from a fresh clone of $source_repo ($(git -C "$source_repo" rev-parse --short HEAD)); logs in $out"
hangs=0
failures=0
mkdir -p "$out"
for i in $(seq 1 "$runs"); do
  load=idle
  [ $(( i % 2 )) -eq 0 ] && load="2 busy loops"
  domain=$(( base_domain + (i * 3) % 80 ))  # 3 apart: a run's SIL tests take the next few ids
  tag=$(printf 'run-%02d' "$i")
  if [ "$dry" -eq 1 ]; then
    echo "$tag: $load, ROS_DOMAIN_ID=$domain: git clone $source_repo $out/$tag; make test ${make_args[*]}"
    continue
  fi
  clone="$out/$tag"
  git clone --quiet "$source_repo" "$clone"
  if [ "$load" != idle ]; then
    for _ in 1 2; do yes > /dev/null & busy+=($!); done
  fi
  start=$(date +%s)
  ROS_DOMAIN_ID=$domain MPLBACKEND=Agg timeout -s ABRT -k 30 "$run_limit" \
    make -C "$clone" test "${make_args[@]}" > "$out/$tag.log" 2>&1
  code=$?
  took=$(( $(date +%s) - start ))
  stop_busy
  what=passed
  if [ "$code" -eq 124 ] || [ "$code" -eq 137 ] \
    || grep -qE 'Failed: Timeout|^Timeout \([0-9]+:[0-9]{2}:[0-9]{2}\)!' "$out/$tag.log"; then
    what="HANG (log: $out/$tag.log)"; hangs=$(( hangs + 1 ))
  elif [ "$code" -ne 0 ]; then
    what="FAILED (log: $out/$tag.log)"; failures=$(( failures + 1 ))
  fi
  summary=$(grep -E '^(=+ )?[0-9]+ (passed|failed)' "$out/$tag.log" | tail -1 | tr -d '=')
  printf '%s  %-12s  domain %3d  %5d s  exit %3d  %s  %s\n' \
    "$tag" "$load" "$domain" "$took" "$code" "$what" "${summary# }"
  [ "$what" = passed ] && rm -rf "$clone"
done
[ "$dry" -eq 1 ] && { rmdir "$out" 2>/dev/null; exit 0; }
echo "$runs runs: $hangs hangs, $failures failures"
[ "$hangs" -eq 0 ] && [ "$failures" -eq 0 ]
