#!/usr/bin/env bash
# The pumping task's five default evolutions (issue: pumping cycles), two at a
# time on a 2-core machine, each in two stages: results/pumping/seed<S>, 200
# generations from random with the defaults; then results/pumping-safe/seed<S>,
# 100 more from its final population with a crash cost
# (results/pumping-safe/stage.toml). Resumable: rerun it and unfinished runs
# continue from their checkpoints, finished ones are skipped.
# `kite-mj evolve --task pumping --seed S` runs the same two stages into one
# staged directory (kite_mj/stages.py; the same runs, tests/test_stages.py);
# this script keeps the committed results' layout, one directory per stage.
#   bash scripts/pumping_seeds.sh [SEEDS...]     (default 1 2 3 4 5)
set -u
cd "$(dirname "$0")/.."
KITE_MJ=${KITE_MJ:-.venv/bin/kite-mj}
seeds=${*:-1 2 3 4 5}
run() {
  first=results/pumping/seed$1 safe=results/pumping-safe/seed$1
  if [ ! -f "$first/champion.json" ]; then
    if [ -f "$first/checkpoint.json" ]; then
      "$KITE_MJ" evolve --resume "$first" --threads 1 || return
    else
      "$KITE_MJ" evolve --task pumping --single-stage --seed "$1" --out "$first" --threads 1 || return
    fi
  fi
  if [ -f "$safe/champion.json" ]; then echo "seed $1: done"; return; fi
  if [ -f "$safe/checkpoint.json" ]; then
    "$KITE_MJ" evolve --resume "$safe" --threads 1
  else
    "$KITE_MJ" evolve --config results/pumping-safe/stage.toml --single-stage --seed "$1" --init-from "$first" --out "$safe" --threads 1
  fi
}
running=0
for s in $seeds; do
  run "$s" > "/tmp/pumping_seed$s.log" 2>&1 &
  running=$((running + 1))
  if [ "$running" -ge "${JOBS:-2}" ]; then wait -n; running=$((running - 1)); fi
done
wait
