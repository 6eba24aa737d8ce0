#!/usr/bin/env bash
# GPU session K: the defaults after session J (box hulls, gap 0.01 mm, njmax 200, nconmax 64, tolerance 1e-6)
# timed at last (198.5k-199.0k), against smaller buffers and a looser solver tolerance. njmax and nconmax are
# capacities: with no world past them the physics is the same (MuJoCo-Warp and Newton launch some kernels
# over every slot, so capacity costs time). Rows print the peaks each run asked for (rows peak: most
# constraint rows of one world at a step's end; contacts peak: most contacts per world, pooled, of one
# collision pass) beside the overflow count. K180 (tolerance 1e-4, njmax 180, nconmax 32) became the
# defaults. Logs go to runs/gpu_k; each call <= 10 min on one machine, in this order:
#   OUT=$OUT bash scripts/gpu/session_k.sh sweep    (third staging call, ~7.5 min: its first process compiles)
#                                                   LEAP + cap at 8192: J three times against njmax 160,
#                                                   nconmax 32 / 16 and tolerance 1e-4
#   OUT=$OUT bash scripts/gpu/session_k.sh confirm  K (160 rows, 32 contacts, tolerance 1e-4) three times
#                                                   against J and J + tolerance 1e-4; the dt check at scale
#                                                   of J, J + tolerance 1e-4 and K (~3.5 min)
#   OUT=$OUT bash scripts/gpu/session_k.sh ppo      PPO on LEAP + cap with K, 86 iterations (~3.5 min); its
#                                                   curve has rows_peak, contacts_peak and both overflow
#                                                   counts. ppo SIM for other settings (F=V,F=V; '' = the
#                                                   defaults), SEED=k for another seed
#   OUT=$OUT bash scripts/gpu/session_k.sh rows180  K180 twice against K and J (~2 min)
#   OUT=$OUT bash scripts/gpu/session_k.sh grid     not run yet: every hand and task at 8192 on the defaults
#                                                   (~7 min); then `session_k.sh ppo ''` (PPO on the defaults)
#   OUT=$OUT bash scripts/gpu/session_k.sh accuracy V ...  the dt check at scale of override sets
set -uo pipefail
export LOG=${LOG:-runs/gpu_k}
G="$(dirname "$0")/session_g.sh"
J=box_hulls=true,iterations=5,contact_gap=0.00001,njmax=200,nconmax=64,tolerance=1e-6  # after session J
K=$J,njmax=160,nconmax=32,tolerance=1e-4
K180=$J,njmax=180,nconmax=32,tolerance=1e-4  # the defaults after session K
phase=${1:-sweep}; shift || true
case "$phase" in
sweep)
  BENCH_S=${SWEEP_S:-545} bash "$G" sweep "$J" "$J,nconmax=32" "$J,njmax=160" "$J,njmax=160,nconmax=32" \
    "$J,njmax=160,nconmax=16" "$J" "$J,njmax=160,nconmax=32" "$J,tolerance=1e-4" "$J"
  ;;
confirm)
  BENCH_S=200 bash "$G" sweep "$K" "$J" "$K" "$J,tolerance=1e-4" "$K"
  BENCH_S=150 bash "$G" accuracy "$J" "$J,tolerance=1e-4" "$K"
  ;;
ppo)
  S=${1-$K}; S=${S//,/ }
  BENCH_S=${TRAIN_S:-340} ITERS=${ITERS:-86} MINUTES=${MINUTES:-3} bash "$G" train $S
  ;;
rows180) BENCH_S=170 bash "$G" sweep "$K180" "$K" "$K180" "$J" ;;
grid) BENCH_S=${GRID_S:-420} bash "$G" grid ;;
accuracy) BENCH_S=${ACC_S:-200} bash "$G" accuracy "$@" ;;
*) echo "usage: session_k.sh {sweep|confirm|ppo [SIM]|rows180|grid|accuracy V...}"; exit 2 ;;
esac
