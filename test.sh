#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors, checks formatting
# and lint, and runs every test (unit, real-data and CLI tests).
# Tests read the real DEMs from PARTERRA_DATA (default ../shared/data); with
# CI=true a missing data folder fails instead of skipping.
set -euo pipefail
cd "$(dirname "$0")"
. .ci/setup.sh
parterra_setup ci

export PARTERRA_DATA=${PARTERRA_DATA:-$(cd .. && pwd)/shared/data}
if [ "${CI:-}" = "true" ] && [ ! -d "$PARTERRA_DATA" ]; then
  echo "parterra: PARTERRA_DATA=$PARTERRA_DATA does not exist (CI needs the real DEMs)" >&2
  exit 1
fi

sources=$(git ls-files '*.cpp' '*.h' 2>/dev/null || find terrain data-tools tests -name '*.cpp' -o -name '*.h')
echo "== clang-format"
clang-format --dry-run --Werror $sources
echo "== clang-tidy"
# examples/ build against an installed parterra (.ci/package.sh), not in build/'s compile database.
echo $sources | tr ' ' '\n' | grep '\.cpp$' | grep -v '^examples/' | xargs -P 2 -n 4 clang-tidy -p build --quiet 2>/dev/null
echo "== tests"
ctest --preset ci -j2 "$@"
