#!/usr/bin/env bash
# The whole test suite: builds on first use; runs the wait-free hand-over stress test in a
# ThreadSanitizer build (build-tsan/, that target only), then every CTest test of the Release tree.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"

if [ ! -f "$root/build-tsan/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$root/build-tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVFIX_SANITIZE=thread >/dev/null
fi
cmake --build "$root/build-tsan" -j2 --target test_snapshot_channel
echo "== ThreadSanitizer: hand-over stress test"
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/constraints/test_snapshot_channel" --gtest_brief=1

echo "== Release tree: all tests"
cd "$root/build"
ctest --output-on-failure -j2
