# Helpers shared by the session scripts (sourced; they read BENCH_S, LOG and OUT from the caller).
# left: seconds of the phase's budget left; quiet: drops module-load and model-print lines;
# progress: last curve row of the two LEAP + cap trainings; pack_curves: copy their curves and evals into $LOG.

left() { echo $((BENCH_S - SECONDS)); }
quiet() { grep -v "^Module\|^ \|^)\|Model:\|MLP\|Linear\|ELU"; }

progress() { for m in ppo dexmani; do echo "$m: $(tail -n 1 runs/cap_leap_$m/curve.csv 2>/dev/null)"; done; }

pack_curves() {
  for m in ppo dexmani; do
    for f in curve.csv eval.json; do cp "runs/cap_leap_$m/$f" "$LOG/${f%.*}_$m.${f##*.}" 2>/dev/null; done
  done
}
