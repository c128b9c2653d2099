# Shared by the scaling scenarios (auto-vs-fixed.sh, validate-scaling.sh):
# sourced after store, path, frames, size and build are set.
#   fly_run DIR RANKS ARGS...   one complete flight of `path` into DIR under
#                               mpirun (log in DIR.log); a failure ends the script
# With CLUSTER set, the flights run on scenarios/cluster-1gbit.sh (one
# namespace a rank on an emulated 1 Gbit switch; needs root), which passes
# LP_NUM_THREADS on when it is set (0: each rank rasterises on its own
# thread, a one-core node).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fly_run() {
  local dir=$1 n=$2
  shift 2
  local launch=(mpirun --oversubscribe --bind-to none -n "$n")
  [ -n "${CLUSTER:-}" ] && launch=(scenarios/cluster-1gbit.sh "$n" --)
  "${launch[@]}" "$build/tools/parterra-render" "$store" --path "$path" \
    --frames "$frames" --size "$size" --threshold 1 --complete --every 0 -o "$dir" "$@" >"$dir.log" 2>&1 ||
    { echo "$(basename "$0"): $dir failed (see $dir.log)" >&2; exit 1; }
}
