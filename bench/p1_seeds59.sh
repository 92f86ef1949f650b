#!/usr/bin/env bash
# seeds 5-9 for a variant: bench/p1_seeds59.sh NAME 'EXTRA TOML LINES'
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/bench/p1_variant.sh" "$1-s5" "[policy.p1]\nseed = 5\n$2"
