#!/usr/bin/env bash
# The whole test suite: builds on first use; runs the lock-free hand-over, log-ring and device
# driver tests (their I/O threads against the protocol peers) in a ThreadSanitizer build
# (build-tsan/, those targets only), then every CTest test of the Release tree.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"

# Configured every time (a few seconds): a target added since the last run must exist.
cmake -S "$root" -B "$root/build-tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVFIX_SANITIZE=thread >/dev/null
cmake --build "$root/build-tsan" -j2 --target test_snapshot_channel test_log_ring test_devices
echo "== ThreadSanitizer: hand-over, log ring and device drivers"
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/constraints/test_snapshot_channel" --gtest_brief=1
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/teleop/test_log_ring" --gtest_brief=1
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/drivers/test_devices" --gtest_brief=1

echo "== Release tree: all tests"
cd "$root/build"
ctest --output-on-failure -j2
