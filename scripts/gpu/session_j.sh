#!/usr/bin/env bash
# GPU session J: the session-I defaults timed (box hulls, 0.1 mm gap, njmax 128 / nconmax 64) against a gap of 0
# and of 0.01 mm; 0.01 mm (the same physics as 1 mm on the CPU) became the gap. Then the grid and PPO, where
# njmax 128 overflowed early in training (140 world-steps of 11.3 M) and the mean-action policy came out
# weaker (0.66 / 0.71) than session H's settings (0.96 / 0.98) and box hulls at 1 mm with njmax 200 (1.00 /
# 1.00), so njmax went back to 200. Every row spells its settings out. Logs go to runs/gpu_j*; each call
# <= 10 min on a warm machine (run `session_i.sh defaults` first on a fresh one: it also compiles):
#   OUT=$OUT bash scripts/gpu/session_j.sh gap     0.01 mm against 0.1 mm, alternating (5 rows)
#   OUT=$OUT bash scripts/gpu/session_j.sh grid    every hand on cap and every task on LEAP at 8192, gap 0.01 mm,
#                                                  njmax 128 / nconmax 64 (as timed)
#   OUT=$OUT bash scripts/gpu/session_j.sh ppo S   PPO on LEAP + cap, 86 iterations (11.3 M env-steps), for S =
#                                                  j (gap 0.01 mm, 128/64), h (session H), hulls (box hulls,
#                                                  1 mm, 200/100); SEED=k for another seed
#   OUT=$OUT bash scripts/gpu/session_j.sh next    not run yet: the defaults (njmax 200) against njmax 128 and
#                                                  160 and tolerance 1e-4 at 8192, the dt check of two of them
#   OUT=$OUT bash scripts/gpu/session_j.sh next_ppo  not run yet: PPO of the defaults (rows_peak in its curve)
set -uo pipefail
G="$(dirname "$0")/session_g.sh"
I=box_hulls=true,iterations=5,contact_gap=0.0001,njmax=128,nconmax=64  # the defaults of session I
J128=box_hulls=true,iterations=5,contact_gap=0.00001,njmax=128,nconmax=64  # 0.01 mm, as timed in session J
J=box_hulls=true,iterations=5,contact_gap=0.00001,njmax=200,nconmax=64  # the defaults after session J
H=box_hulls=false,iterations=5,contact_gap=0.001,njmax=200,nconmax=100  # the defaults of session H
HULLS=box_hulls=true,iterations=5,contact_gap=0.001,njmax=200,nconmax=100
phase=${1:-gap}; shift || true
case "$phase" in
gap) LOG=${LOG:-runs/gpu_j} BENCH_S=${SWEEP_S:-200} bash "$G" sweep "$J128" "$I" "$J128" "$I" "$J128" ;;
grid)
  export LOG=${LOG:-runs/gpu_j}; mkdir -p "$LOG" "${OUT:=runs/gpu}"
  timeout "${BENCH_S:-400}" python bench/sim_throughput.py --sizes 8192 --steps 20 --out "$LOG/grid.json" \
    --sim ${J128//,/ } 2>&1 | tee "$LOG/grid.txt" | grep "^|\|^device"
  tar -czf "$OUT/logs.tgz" "$LOG"
  ;;
ppo)
  case "${1:-j}" in
  j) S=$J128; L=runs/gpu_j ;;
  h) S=$H; L=runs/gpu_j2 ;;
  hulls) S=$HULLS; L=runs/gpu_j3 ;;
  *) S=$1; L=runs/gpu_j4 ;;
  esac
  LOG=${LOG:-$L} BENCH_S=${TRAIN_S:-330} ITERS=${ITERS:-86} MINUTES=${MINUTES:-3} bash "$G" train ${S//,/ }
  ;;
next)  # ~5 min on a warm machine: the defaults against 128 / 160 rows and a looser solver tolerance
  LOG=${LOG:-runs/gpu_k} BENCH_S=${SWEEP_S:-200} bash "$G" sweep "$J" "$J128" \
    "${J/njmax=200/njmax=160}" "$J,tolerance=1e-4" "$J"
  LOG=${LOG:-runs/gpu_k} BENCH_S=${ACC_S:-150} bash "$G" accuracy "$J" "$J,tolerance=1e-4"
  ;;
next_ppo)  # ~4 min: PPO on the defaults; its curve's rows_peak column sizes njmax from training
  LOG=${LOG:-runs/gpu_k} BENCH_S=${TRAIN_S:-300} ITERS=86 MINUTES=3 bash "$G" train ${J//,/ }
  ;;
*) echo "usage: session_j.sh {gap|grid|ppo j|h|hulls|SIM|next|next_ppo}"; exit 2 ;;
esac
