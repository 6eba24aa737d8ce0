#!/usr/bin/env bash
# GPU session I: the narrow phase again, now from a kernel trace of the session-H defaults (gap 1 mm, cap of 5):
# Newton's overlap-refinement distance kernel, which every overlapping hand-box/object-hull pair pays for its
# exact box-hull depth certificate, led it. Levers: a contact gap of 0 (the same physics with a collision pass
# every substep), the hand's boxes as 8-vertex hulls (SimCfg.box_hulls: the same boxes, resolved as any hull
# pair) and constraint/contact buffers sized from measured peaks (njmax 128, nconmax 64). The GPU rows ran with
# a gap of exactly 0; a CPU check afterwards found that 0 loses touching contacts (3 of 16 worlds diverge, one
# force spike of 1983 N at 1/960) while 0.1 mm steps exactly as 1 mm, so the defaults became box hulls, the
# buffers and a 0.1 mm gap, which the `defaults` phase (the next session's first) times and checks. Every row
# spells its settings out, so it reruns the same on any defaults; REF_SIM gives the
# dt check's reference and 1/240 row the session-H settings it ran with. Logs go to runs/gpu_i; each call
# <= 10 min on a warm machine:
#   OUT=$OUT bash scripts/gpu/session_i.sh profile   step profile + kernel trace of the session-H defaults, solver
#                                                    loop unrolled (all solver passes traced), then gap 1 mm vs 0
#   OUT=$OUT bash scripts/gpu/session_i.sh levers    LEAP + cap at 8192: gap 0 and box hulls, alone and together,
#                                                    then their dt check at scale (256 worlds, 100 steps, 1/960)
#   OUT=$OUT bash scripts/gpu/session_i.sh buffers   box hulls + gap 0 with the line search at 6 and with the
#                                                    smaller buffers (the session's defaults), against session H
#   OUT=$OUT bash scripts/gpu/session_i.sh confirm   the defaults' row again, then PPO on LEAP + cap (86 iterations)
#                                                    with box hulls + gap 0, then the dt check of the defaults
#   OUT=$OUT bash scripts/gpu/session_i.sh defaults  (ran in session J) the session-I defaults (gap 0.1 mm) against
#                                                    the gap-0 row, a 0.01 mm gap and session H, their dt check
#   OUT=$OUT bash scripts/gpu/session_i.sh grid      every hand on cap and every task on LEAP at 8192 (defaults;
#                                                    session_j.sh grid spells session J's settings out)
#   OUT=$OUT bash scripts/gpu/session_i.sh <phase of session_g.sh> ...   anything else, logged to runs/gpu_i
set -uo pipefail
export LOG=${LOG:-runs/gpu_i}
G="$(dirname "$0")/session_g.sh"
B=njmax=200,nconmax=100  # the buffers until session I
H=box_hulls=false,iterations=5,contact_gap=0.001,$B  # the defaults of session H
HULL0=box_hulls=true,iterations=5,contact_gap=0
I0=$HULL0,njmax=128,nconmax=64  # as timed in session I (gap 0)
I=box_hulls=true,iterations=5,contact_gap=0.0001,njmax=128,nconmax=64  # the defaults of session I
I10=box_hulls=true,iterations=5,contact_gap=0.00001,njmax=128,nconmax=64  # a 0.01 mm gap (gap 0's pairs, CPU)
export REF_SIM=${REF_SIM:-box_hulls=false,contact_gap=0.001,$B}
phase=${1:-levers}; shift || true
case "$phase" in
profile)
  FAST=solver_loop=unrolled,${H} BENCH_S=${PROFILE_S:-400} bash "$(dirname "$0")/session_h.sh" profile
  BENCH_S=${SWEEP_S:-170} bash "$G" sweep "$H" "box_hulls=false,iterations=5,contact_gap=0,$B"
  ;;
levers)
  BENCH_S=${SWEEP_S:-330} bash "$G" sweep "$H" "box_hulls=false,iterations=5,contact_gap=0,$B" \
    "box_hulls=true,iterations=5,contact_gap=0.001,$B" "$HULL0,$B"
  BENCH_S=${ACC_S:-200} bash "$G" accuracy "$H" "box_hulls=true,iterations=5,contact_gap=0.001,$B" "$HULL0,$B"
  ;;
buffers)
  BENCH_S=${SWEEP_S:-250} bash "$G" sweep "$HULL0,$B" "$HULL0,ls_iterations=6,$B" "$I0" "$H"
  ;;
confirm)
  BENCH_S=${SWEEP_S:-80} bash "$G" sweep "$I0" "$HULL0,$B"
  BENCH_S=${TRAIN_S:-250} ITERS=${ITERS:-86} MINUTES=${MINUTES:-3} bash "$G" train ${HULL0//,/ } ${B//,/ }
  BENCH_S=${ACC_S:-110} bash "$G" accuracy "$I0"
  ;;
defaults)  # ~7 min on a fresh machine (its first CUDA process also compiles, ~2 min); then `grid` (~4 min)
  BENCH_S=${SWEEP_S:-300} bash "$G" sweep "$I" "$I0" "$I10" "$H" "$I"
  BENCH_S=${ACC_S:-130} bash "$G" accuracy "$I" "$I0" "$I10"
  ;;
*) BENCH_S=${BENCH_S:-560} bash "$G" "$phase" "$@" ;;
esac
