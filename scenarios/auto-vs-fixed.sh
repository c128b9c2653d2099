#!/usr/bin/env bash
# mode = "auto" against every fixed configuration (doc/scaling.md): the same
# flight at 2-6 ranks with --mode auto, sort-first, sort-last with each
# compositor and hybrid at each group count that divides; per run the
# median virtual frame time (frames 1..), and auto's over the best fixed one.
#   usage: scenarios/auto-vs-fixed.sh STORE [WORK]
#          (PATHS="turn", FRAMES=20, SIZE=1280x1024, RANKS="2 3 4 5 6", BUILD=build)
set -euo pipefail
cd "$(dirname "$0")/.."
store=${1:?usage: auto-vs-fixed.sh STORE [WORK]}
work=${2:-out/auto-vs-fixed}
paths=${PATHS:-turn}
frames=${FRAMES:-20}
size=${SIZE:-1280x1024}
ranks=${RANKS:-2 3 4 5 6}
build=${BUILD:-build}
. scenarios/lib-fly.sh
mkdir -p "$work"
median() { # DIR: rank 0's median virtual frame time over frames 1..
  /usr/bin/python3 - "$1/stats.jsonl" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
print(f"{statistics.median(r['virtual_frame_ms'] for r in rows if r['rank'] == 0 and r['frame'] > 0):.1f}")
PY
}
fly() { # NAME RANKS ARGS...: the flight's median
  local name=$1
  shift
  fly_run "$work/$path/$name" "$@"
  median "$work/$path/$name"
}
echo "| path | ranks | auto (ms) | auto's choices | best fixed (ms) | best fixed | auto / best |"
echo "|---|---|---|---|---|---|---|"
for path in $paths; do
  mkdir -p "$work/$path"
  for n in $ranks; do
    auto=$(fly "auto-$n" "$n" --mode auto)
    choices=$(/usr/bin/python3 -c "
import json,sys
seen=[]
for l in open('$work/$path/auto-$n/stats.jsonl'):
    r=json.loads(l)
    if r['rank']==0 and 'auto_choice' in r and (not seen or seen[-1]!=r['auto_choice']): seen.append(r['auto_choice'])
print(' -> '.join(seen) or 'none')")
    best=""
    bestName=""
    consider() { # NAME MS
      if [ -z "$best" ] || awk -v a="$2" -v b="$best" 'BEGIN{exit !(a<b)}'; then best=$2; bestName=$1; fi
    }
    consider "sort-first" "$(fly "sort-first-$n" "$n" --mode sort-first)"
    for c in serial direct-send binary-swap radix-k; do
      consider "sort-last $c" "$(fly "sort-last-$c-$n" "$n" --mode sort-last --compositor "$c")"
    done
    for g in $(seq 2 $((n - 1))); do
      if [ $((n % g)) -eq 0 ]; then
        for c in direct-send binary-swap; do
          consider "hybrid $g groups $c" "$(fly "hybrid-$g-$c-$n" "$n" --mode hybrid --groups "$g" --compositor "$c")"
        done
      fi
    done
    ratio=$(awk -v a="$auto" -v b="$best" 'BEGIN{printf "%.3f", a/b}')
    echo "| $path | $n | $auto | $choices | $best | $bestName | $ratio |"
  done
done
