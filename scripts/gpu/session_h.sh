#!/usr/bin/env bash
# GPU session H: the narrow phase (the largest part of a LEAP + cap step at 8192 worlds, session G) — smaller
# contact gaps (fewer shape pairs reach GJK/MPR) with solver caps of 5, 4 and 3, and once lean colliders (no
# capsules: Newton's lean GJK/MPR kernels). It made gap 1 mm and 5 iterations the defaults; the rows spell
# every setting out, so they rerun the same way on any defaults. The phases are session_g.sh's, logged to
# runs/gpu_h (each call <= 10 min on a warm machine):
#   OUT=$OUT bash scripts/gpu/session_h.sh narrow    LEAP + cap throughput at 8192, first set of rows (the first
#                                                    CUDA process of a fresh machine also compiles, ~2 min)
#   OUT=$OUT bash scripts/gpu/session_h.sh narrow2   the second set (gaps of 1 and 0.5 mm, caps of 4 and 3)
#   OUT=$OUT bash scripts/gpu/session_h.sh accuracy  the dt check at scale (256 worlds, 100 steps, 1/960) of both
#   OUT=$OUT bash scripts/gpu/session_h.sh profile   step profile + kernel trace of the defaults (FAST=... for others)
#   OUT=$OUT bash scripts/gpu/session_h.sh train     PPO on LEAP + cap with the defaults (FAST=...), resumes
#   OUT=$OUT bash scripts/gpu/session_h.sh <phase of session_g.sh> ...   anything else, logged to runs/gpu_h
set -uo pipefail
export LOG=${LOG:-runs/gpu_h}
G="$(dirname "$0")/session_g.sh"
FAST=${FAST:-}  # comma-separated SimCfg overrides for profile / train ("" = the defaults)
OLD=iterations=10,contact_gap=0.005  # the defaults until session H
phase=${1:-narrow}; shift || true
case "$phase" in
narrow)  # rows in order of importance (a row is kept as soon as it is measured)
  BENCH_S=${BENCH_S:-560} bash "$G" sweep "$OLD" iterations=5,contact_gap=0.002 iterations=5,contact_gap=0.005 \
    iterations=10,contact_gap=0.002 iterations=4,contact_gap=0.002 iterations=5,contact_gap=0.001 \
    iterations=5,contact_gap=0.002,njmax=128,nconmax=64 "lean_colliders=true,$OLD"
  ;;
narrow2)
  BENCH_S=${BENCH_S:-300} bash "$G" sweep iterations=4,contact_gap=0.001 iterations=3,contact_gap=0.001 \
    iterations=5,contact_gap=0.0005 iterations=4,contact_gap=0.0005 iterations=5,contact_gap=0.001,ls_iterations=6
  ;;
accuracy)
  BENCH_S=${BENCH_S:-560} bash "$G" accuracy "$OLD" iterations=5,contact_gap=0.001 iterations=5,contact_gap=0.002 \
    iterations=4,contact_gap=0.002 iterations=5,contact_gap=0.005 iterations=4,contact_gap=0.001 \
    iterations=3,contact_gap=0.001 iterations=5,contact_gap=0.0005 iterations=4,contact_gap=0.0005
  ;;
profile)
  mkdir -p "$LOG"
  timeout "${BENCH_S:-300}" python bench/sim_profile.py --steps 10 --trace "$LOG/trace_h.json" --sim ${FAST//,/ } \
    2>&1 | tee "$LOG/sim_profile_h.txt" | grep -v "^Module" | head -32
  tar -czf "${OUT:-runs/gpu}/logs.tgz" --exclude='trace_*.json' "$LOG"
  gzip -c "$LOG/trace_h.json" > "${OUT:-runs/gpu}/trace_h.json.gz" 2>/dev/null
  ;;
train)
  BENCH_S=${BENCH_S:-560} ITERS=${ITERS:-200} MINUTES=${MINUTES:-7} bash "$G" train ${FAST//,/ }
  ;;
*) BENCH_S=${BENCH_S:-560} bash "$G" "$phase" "$@" ;;
esac
