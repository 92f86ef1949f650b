#!/usr/bin/env bash
# Issue 11 item 7: train P2 on a demo folder with a given [sim]/[policy.p2] TOML, time it,
# evaluate, summarise, keep the run's tables and curve under /tmp/p2res/NAME.
#   bench/p2_budget.sh PROJECT_DIR NAME 'TOML LINES'
set -euo pipefail
proj=$1; name=$2; toml=$3
here=$(cd "$(dirname "$0")/.." && pwd)
bin=$here/.venv/bin
printf '%b\n' "$toml" > "$proj/approach-rl.toml"
cd "$proj"
t0=$(date +%s.%N)
/usr/bin/time -f "%U %S" -o /tmp/p2res/cpu.txt "$bin/approach-rl" -q train-policy p2 --force
t1=$(date +%s.%N)
"$bin/approach-rl" -q evaluate
secs=$(python3 -c "print(round($t1 - $t0, 1))")
cpu=$(awk '{print $1 + $2}' /tmp/p2res/cpu.txt)
echo "$name: train-policy p2 wall $secs s, CPU (user+sys) $cpu s"
"$bin/python" "$here/bench/p2_summary.py" "$proj" "$name" "$secs" --cpu "$cpu" --out /tmp/p2res/results.jsonl
mkdir -p /tmp/p2res/$name
cp reports/tables/headline.json reports/tables/table4.json reports/policy/p2_curves.csv reports/policy/p2_test.json approach-rl.toml /tmp/p2res/$name/
