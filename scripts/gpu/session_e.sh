#!/usr/bin/env bash
# GPU session E, in device calls on one warm machine (each call <= 10 min; logs stay in runs/gpu_e there):
#   OUT=$OUT bash scripts/gpu/session_e.sh vision    guidance + vision (render split into raytrace / shading,
#                                                    eager and compiled encoder) + PPO-vs-DexMani iteration bench
#                                                    (encoder every 1 / 4, compiled); then LEAP + cap throughput
#                                                    at 8192 for the defaults, collide_every=2 and the old
#                                                    settings (the first CUDA process also compiles the
#                                                    Warp/Newton kernels, ~4 min on a fresh machine)
#   OUT=$OUT bash scripts/gpu/session_e.sh sim       step profiles (defaults, collide_every=2); with TRAIN=1
#                                                    (default) starts PPO (defaults) and DexMani (encoder every 4,
#                                                    compiled) detached (setsid), same env-step budget; the dt
#                                                    check at scale
#   OUT=$OUT bash scripts/gpu/session_e.sh collect   waits for the two trainings (up to WAIT_S), packs
#   OUT=$OUT bash scripts/gpu/session_e.sh solver    (session F, one call on a fresh machine) LEAP + cap throughput
#                                                    at 8192 with the solver capped at 5 iterations (alone, with
#                                                    collide_every=2, with 5 line-search iterations too); then
#                                                    the dt check at scale for the same settings
#   OUT=$OUT bash scripts/gpu/session_e.sh solver2   (next session) the dt check at scale for the iteration caps
#                                                    (cut from solver), then throughput with caps of 3 and 4 and
#                                                    with a 3 mm contact gap
# Benchmarks run alone on the GPU; only the two trainings share it (with each other).
set -uo pipefail
OUT=${OUT:-runs/gpu}; LOG=runs/gpu_e; mkdir -p "$OUT" "$LOG"
export PYTHONUNBUFFERED=1
ITERS=${ITERS:-30}; BENCH_S=${BENCH_S:-540}; WAIT_S=${WAIT_S:-560}

source "$(dirname "$0")/common.sh"  # left, quiet, progress, pack_curves

trainings() {  # detached from the device call (setsid): outlives it while the machine stays warm
  python train/run.py --task cap --hand leap --method ppo --iterations "$ITERS" --max-minutes 6 --eval-envs 256 \
    --save-every 10 --out runs/cap_leap_ppo > "$LOG/train_ppo.log" 2>&1 &
  python train/run.py --task cap --hand leap --method dexmani --encode-every 4 --compile-encoder \
    --iterations "$ITERS" --max-minutes 6 --eval-envs 256 --save-every 10 --out runs/cap_leap_dexmani \
    > "$LOG/train_dexmani.log" 2>&1 &
  wait
  echo done > "$LOG/trainings.done"
}

pack() {
  pack_curves
  tar -czf "$OUT/logs.tgz" "$LOG"
}

throughput() {  # $1 = label, rest = --sim overrides
  local label=$1; shift
  [ $# -gt 0 ] && set -- --sim "$@"
  [ "$(left)" -gt 70 ] && timeout "$(left)" python bench/sim_throughput.py --hands leap --tasks --sizes 8192 \
    --steps 20 --out "$LOG/sim_$label.json" "$@" 2>&1 | tee "$LOG/sim_$label.txt" | grep "^|\|^device"
}

case "${1:-vision}" in
vision)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$LOG/gpu.txt"
  timeout $(($(left) - 150)) python bench/guidance.py --envs 8192 --vision-envs 8192 --steps 10 \
    --compile-encoder --iterations 2 --iter-envs 8192 --encode-every 4 --nan-check 2>&1 \
    | tee "$LOG/bench_guidance.txt" | quiet
  pack
  throughput defaults  # >= 150 s are kept for it
  pack
  throughput collide2 collide_every=2
  pack
  throughput old contact_gap=0.01 iterations=20 filter_fixed_bases=false  # = session D's settings
  pack
  ;;
sim)
  timeout "$(left)" python bench/sim_profile.py --steps 10 2>&1 | tee "$LOG/sim_profile.txt" | grep -v "^Module"
  pack
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_profile.py --steps 10 --sim collide_every=2 2>&1 \
    | tee "$LOG/sim_profile_collide2.txt" | grep -v "^Module"
  pack
  # the trainings (TRAIN=1) start now; the dt check runs beside them (its accuracy columns do not depend on
  # the GPU being shared, its env-steps/s column does)
  [ "${TRAIN:-1}" = 1 ] && setsid nohup bash "$0" _trainings > "$LOG/trainings.log" 2>&1 < /dev/null &
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/dt_accuracy.py --num-envs 256 --steps 100 \
    --dts 120 240 480 --ref 960 \
    --variants contact_gap=0.01,iterations=20,filter_fixed_bases=false collide_every=2 collide_every=3 2>&1 \
    | tee "$LOG/dt_accuracy.txt" | grep -v "^Module"
  progress; pack
  ;;
solver)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$LOG/gpu.txt"
  throughput it5_collide2 iterations=5 collide_every=2
  pack
  throughput it5 iterations=5
  pack
  throughput it5_ls5_collide2 iterations=5 ls_iterations=5 collide_every=2
  pack
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/dt_accuracy.py --num-envs 256 --steps 100 \
    --dts 240 --ref 960 --variants iterations=5 iterations=5,collide_every=2 2>&1 \
    | tee "$LOG/dt_accuracy_solver.txt" | grep -v "^Module"
  pack
  ;;
solver2)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$LOG/gpu.txt"
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/dt_accuracy.py --num-envs 256 --steps 100 \
    --dts 240 --ref 960 --variants iterations=5 iterations=5,collide_every=2 iterations=3 \
    iterations=4,collide_every=2 contact_gap=0.003,iterations=5 contact_gap=0.003,iterations=5,collide_every=2 \
    2>&1 | tee "$LOG/dt_accuracy_solver.txt" | grep -v "^Module"
  pack
  throughput it3 iterations=3
  pack
  throughput it4_collide2 iterations=4 collide_every=2
  pack
  throughput it3_collide2 iterations=3 collide_every=2
  pack
  throughput gap3_it5 contact_gap=0.003 iterations=5
  pack
  throughput gap3_it5_collide2 contact_gap=0.003 iterations=5 collide_every=2
  pack
  ;;
_trainings) trainings ;;
collect)
  while [ ! -f "$LOG/trainings.done" ] && [ "$SECONDS" -lt $((WAIT_S - 30)) ]; do
    sleep 30; progress; pack
  done
  progress; pack
  for m in ppo dexmani; do cat "runs/cap_leap_$m/eval.json" 2>/dev/null; echo; done
  tail -n 40 "$LOG/train_dexmani.log" | tr '\r' '\n' | grep -v "^Module" | tail -n 15
  ;;
*) echo "usage: session_e.sh {vision|sim|collect|solver|solver2}"; exit 2 ;;
esac
