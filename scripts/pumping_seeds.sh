#!/usr/bin/env bash
# The pumping task's five default evolutions (issue: pumping cycles), two at a
# time on a 2-core machine. Resumable: rerun it and unfinished seeds continue
# from their checkpoints, finished ones are skipped.
#   bash scripts/pumping_seeds.sh [SEEDS...]     (default 1 2 3 4 5)
set -u
cd "$(dirname "$0")/.."
KITE_MJ=${KITE_MJ:-.venv/bin/kite-mj}
seeds=${*:-1 2 3 4 5}
run() {
  dir=results/pumping/seed$1
  if [ -f "$dir/champion.json" ]; then echo "seed $1: done"; return; fi
  if [ -f "$dir/checkpoint.json" ]; then
    "$KITE_MJ" evolve --resume "$dir" --threads 1
  else
    "$KITE_MJ" evolve --task pumping --seed "$1" --out "$dir" --threads 1
  fi
}
running=0
for s in $seeds; do
  run "$s" > "/tmp/pumping_seed$s.log" 2>&1 &
  running=$((running + 1))
  if [ "$running" -ge "${JOBS:-2}" ]; then wait -n; running=$((running - 1)); fi
done
wait
