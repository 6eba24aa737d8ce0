#!/usr/bin/env bash
# GPU session G: where the physics step of LEAP + cap at 8192 worlds goes, and the levers toward 200k control
# env-steps/s. Device calls on one warm machine (each call <= 10 min; logs stay in $LOG there, default runs/gpu_g):
#   OUT=$OUT bash scripts/gpu/session_g.sh profile        step profile + kernel trace of the defaults (the first
#                                                         CUDA process also compiles, ~4 min on a fresh machine),
#                                                         then of iterations=5 collide_every=2 with the solver
#                                                         loop unrolled (every solver pass a plain graph node, so
#                                                         the trace shows all of them)
#   OUT=$OUT bash scripts/gpu/session_g.sh sweep V ...    LEAP + cap throughput at 8192, one row per override set
#                                                         V (comma-separated SimCfg fields; "" = defaults), one
#                                                         process
#   OUT=$OUT bash scripts/gpu/session_g.sh grid           every hand on cap and every task on LEAP at 8192
#   OUT=$OUT bash scripts/gpu/session_g.sh accuracy V ... the dt check at scale (256 worlds, 100 steps, against
#                                                         1/960) for the override sets V; REF_SIM=F=V,... gives
#                                                         the reference (and the 1/240 row) its own settings
#   OUT=$OUT bash scripts/gpu/session_g.sh train SIM ...  PPO on LEAP + cap with --sim SIM (resumes when a
#                                                         checkpoint exists; ITERS, MINUTES, SEED), packs its curve
#   OUT=$OUT bash scripts/gpu/session_g.sh pyramid        sweep + train + accuracy of the pyramidal cone at
#                                                         impratio 1 (njmax 300, collide_every=2), one call
# Every phase packs $LOG into $OUT/logs.tgz when it ends.
set -uo pipefail
OUT=${OUT:-runs/gpu}; LOG=${LOG:-runs/gpu_g}; mkdir -p "$OUT" "$LOG"
export PYTHONUNBUFFERED=1
BENCH_S=${BENCH_S:-540}

source "$(dirname "$0")/common.sh"  # left, quiet

pack() {
  tar -czf "$OUT/logs.tgz" --exclude='trace_*.json' "$LOG"
  for t in "$LOG"/trace_*.json; do [ -f "$t" ] && gzip -c "$t" > "$OUT/$(basename "$t").gz"; done
  return 0
}

phase=${1:-profile}; shift || true
case "$phase" in
profile)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$LOG/gpu.txt"
  timeout "$(left)" python bench/sim_profile.py --steps 10 --trace "$LOG/trace_defaults.json" 2>&1 \
    | tee "$LOG/sim_profile_defaults.txt" | grep -v "^Module" | head -32
  pack
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_profile.py --steps 5 \
    --trace "$LOG/trace_it5_collide2_unrolled.json" --sim iterations=5 collide_every=2 solver_loop=unrolled 2>&1 \
    | tee "$LOG/sim_profile_it5_collide2_unrolled.txt" | grep -v "^Module" | head -32
  pack
  ;;
sweep)
  n=$(ls "$LOG"/sweep_*.txt 2>/dev/null | wc -l)
  timeout "$(left)" python bench/sim_throughput.py --hands leap --tasks --sizes 8192 --steps 20 \
    --out "$LOG/sweep.json" --variants "$@" 2>&1 | tee "$LOG/sweep_$n.txt" | grep "^|\|^device"
  pack
  ;;
grid)
  timeout "$(left)" python bench/sim_throughput.py --sizes 8192 --steps 20 --out "$LOG/grid.json" 2>&1 \
    | tee "$LOG/grid.txt" | grep "^|\|^device"
  pack
  ;;
accuracy)
  n=$(ls "$LOG"/accuracy_*.txt 2>/dev/null | wc -l)
  timeout "$(left)" python bench/dt_accuracy.py --num-envs 256 --steps 100 --dts 240 --ref 960 \
    --ref-sim "${REF_SIM:-}" --variants "$@" 2>&1 | tee "$LOG/accuracy_$n.txt" | grep "^|\|^device\|^reference"
  pack
  ;;
train)
  tag=$(echo "${*:-defaults}" | tr ' =,.' '____')${SEED:+_seed$SEED}; run=runs/cap_leap_ppo_g_$tag  # one per SIM
  resume=(); [ -f "$run/checkpoint.pt" ] && resume=(--resume)
  timeout "$(left)" python train/run.py --task cap --hand leap --method ppo --iterations "${ITERS:-60}" \
    --max-minutes "${MINUTES:-8}" --eval-envs 256 --save-every 5 --out "$run" --sim "$@" "${resume[@]}" \
    --seed "${SEED:-0}" \
    > "$LOG/train_ppo_$tag.log" 2>&1
  cp "$run/curve.csv" "$LOG/curve_ppo_$tag.csv" 2>/dev/null
  cp "$run/eval.json" "$LOG/eval_ppo_$tag.json" 2>/dev/null
  tail -n 3 "$LOG/curve_ppo_$tag.csv" 2>/dev/null; cat "$LOG/eval_ppo_$tag.json" 2>/dev/null
  pack
  ;;
pyramid)  # the next session's first call, ~10 min on a fresh machine: the pyramidal option at impratio 1
  P=cone=pyramidal,impratio=1,njmax=300
  BENCH_S=240 bash "$0" sweep "$P,collide_every=2" "$P,iterations=5,collide_every=2" ""
  BENCH_S=200 ITERS=60 MINUTES=2.5 bash "$0" train ${P//,/ } collide_every=2
  REF_SIM=$P BENCH_S=140 bash "$0" accuracy "$P,collide_every=2"
  ;;
*) echo "usage: session_g.sh {profile|sweep V...|grid|accuracy V...|train SIM...|pyramid}"; exit 2 ;;
esac
