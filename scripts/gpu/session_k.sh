#!/usr/bin/env bash
# GPU session K: the defaults after session J (box hulls, gap 0.01 mm, njmax 200, nconmax 64) timed at last,
# against smaller buffers. njmax and nconmax are capacities: with no world past them the physics is the same
# (MuJoCo-Warp and Newton launch some kernels over every slot, so capacity costs time), and the rows now print
# the peaks each run asked for (rows peak: most constraint rows of one world; contacts peak: most contacts per
# world, pooled, of one collision pass) beside the overflow count. Logs go to runs/gpu_k; each call <= 10 min:
#   OUT=$OUT bash scripts/gpu/session_k.sh sweep     LEAP + cap at 8192: the defaults (three times) against
#                                                    njmax 160, nconmax 32 / 16 and tolerance 1e-4 (~8 min on
#                                                    a fresh machine: its first process compiles)
#   OUT=$OUT bash scripts/gpu/session_k.sh ppo SIM   PPO on LEAP + cap, 86 iterations, --sim SIM (F=V,F=V; ''
#                                                    = the defaults); its curve has rows_peak, contacts_peak
#                                                    and both overflow counts; SEED=k for another seed
#   OUT=$OUT bash scripts/gpu/session_k.sh accuracy V ...  the dt check at scale of override sets
#   OUT=$OUT bash scripts/gpu/session_k.sh grid      every hand and task at 8192 on the defaults
set -uo pipefail
export LOG=${LOG:-runs/gpu_k}
G="$(dirname "$0")/session_g.sh"
J=box_hulls=true,iterations=5,contact_gap=0.00001,njmax=200,nconmax=64  # the defaults after session J
phase=${1:-sweep}; shift || true
case "$phase" in
sweep)
  BENCH_S=${SWEEP_S:-560} bash "$G" sweep "$J" "$J,nconmax=32" "$J,njmax=160" "$J,njmax=160,nconmax=32" \
    "$J,njmax=160,nconmax=16" "$J" "$J,njmax=160,nconmax=32" "$J,tolerance=1e-4" "$J"
  ;;
ppo)
  S=${1:-}; S=${S//,/ }
  BENCH_S=${TRAIN_S:-330} ITERS=${ITERS:-86} MINUTES=${MINUTES:-3} bash "$G" train $S
  ;;
accuracy) BENCH_S=${ACC_S:-200} bash "$G" accuracy "$@" ;;
grid) BENCH_S=${GRID_S:-420} bash "$G" grid ;;
*) echo "usage: session_k.sh {sweep|ppo SIM|accuracy V...|grid}"; exit 2 ;;
esac
