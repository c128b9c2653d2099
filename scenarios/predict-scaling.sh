#!/usr/bin/env bash
# The scaling model past this machine (doc/scaling.md): from a one-rank
# trace, the predicted frames per second of 1-256 nodes for every mode,
# hybrid group size and compositor, at 1 Gbit and at 10 Gbit: the tables
# (Markdown), the cells (CSV) and a plot of fps against nodes per
# configuration, drawing only and with compositing.
#   usage: scenarios/predict-scaling.sh TRACE [OUT]
#          TRACE: the output folder of a one-rank run with --record-set, e.g.
#            mpirun -n 1 parterra-render STORE --mode sort-last --record-set --complete --every 0 -o TRACE
#          (RANKS="1,2,...,256", BUILD=build)
set -euo pipefail
cd "$(dirname "$0")/.."
trace=${1:?usage: predict-scaling.sh TRACE [OUT]}
out=${2:-out/predict-scaling}
ranks=${RANKS:-1,2,3,4,5,6,8,10,16,32,64,128,256}
predict=${BUILD:-build}/tools/parterra-predict
mkdir -p "$out"
for link in 1Gbit 10Gbit; do
  # 1 Gbit as the thesis measured it (115 MB/s); 10 Gbit ten times that.
  rate=$([ "$link" = 1Gbit ] && echo 115MB/s || echo 1150MB/s)
  "$predict" "$trace" --ranks "$ranks" --link-bandwidth "$rate" --csv "$out/$link.csv" >"$out/$link.md"
  echo "== $link ($rate): $out/$link.md"
  cat "$out/$link.md"
done
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  scenarios/plot-scaling.py "$out/1Gbit.csv" "$out/10Gbit.csv" "$out/scaling.png"
  echo "plot: $out/scaling.png"
else
  echo "predict-scaling: python3-matplotlib missing: no plot (the tables and CSV are written)" >&2
fi
