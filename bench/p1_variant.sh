#!/usr/bin/env bash
# Issue 11 item 5: train P1 seeds 0-4 under a config variant in both worlds and measure it.
#   bench/p1_variant.sh NAME 'TOML LINES' DEMO_SOURCE_DIR
# Worlds: /tmp/p1v-NAME-demo (user_model.json + ar_predictions.h5 from DEMO_SOURCE_DIR) and
# /tmp/p1v-NAME-stand (user_model.json only: the stand-in recognizer).
set -euo pipefail
name=$1; toml=$2; src=${3:-/tmp/m-demo}
here=$(cd "$(dirname "$0")/.." && pwd)
for w in demo stand; do
  d=/tmp/p1v-$name-$w; rm -rf "$d"; mkdir -p "$d/data/processed"
  cp "$src/data/processed/user_model.json" "$d/data/processed/"
  [ $w = demo ] && cp "$src/data/processed/ar_predictions.h5" "$d/data/processed/"
  printf '%b\n' "$toml" > "$d/approach-rl.toml"
  ( cd "$d" && /usr/bin/time -f "$name $w train-policy p1 --seeds 5: %e s" "$here/.venv/bin/approach-rl" -q train-policy p1 --seeds 5 )
  "$here/.venv/bin/python" "$here/bench/p1_dither.py" "$d" --json "$d/dither.json" | cut -c1-330
  "$here/.venv/bin/python" -c "import csv,sys; r=list(csv.DictReader(open('$d/reports/policy/p1_curves.csv'))); s=[float(x['success_rate']) for x in r]; print('$name $w seed0 cumulative training success', round(sum(s)/len(s),4), 'updates', len(s))"
done
