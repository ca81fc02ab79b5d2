#!/usr/bin/env bash
# The whole test suite, building on first use (installing the dependencies):
#  1. the format check (clang-format, the repository's .clang-format);
#  2. the thread hand-off primitives, the log ring and the device drivers (their I/O threads
#     against the protocol peers) under ThreadSanitizer (build-tsan/, those targets only);
#  3. every `unit`-labelled test under AddressSanitizer + UndefinedBehaviorSanitizer, asserts on
#     (no NDEBUG: Eigen's and vfix's own asserts run) (build-asan/);
#  4. every libFuzzer target for a few seconds: 20000 inputs from a fixed seed each (build-fuzz/,
#     clang; VFIX_FUZZ_RUNS);
#  5. every CTest test of the Release tree (build/): `unit` and `e2e`.
# A developer runs the fast ones alone with: ctest --test-dir build -L unit
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# Each stage's heading says how long the run has taken so far (CI stops at 90 minutes).
stage() { echo "== $1 (at $((SECONDS / 60)) min $((SECONDS % 60)) s)"; }
trap 'echo "== test.sh: $((SECONDS / 60)) min $((SECONDS % 60)) s in all"' EXIT
"$root/scripts/build.sh"

stage "Format (clang-format)"
"$root/scripts/format.sh" --check

unit_targets=(test_core test_constraints test_perception test_pipeline test_cameras test_devices test_teleop test_log_ring
              test_sim_devices test_sim)

# Configured every time (a few seconds): a target added since the last run must exist.
cmake -S "$root" -B "$root/build-tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVFIX_SANITIZE=thread -DVFIX_WERROR=OFF >/dev/null
cmake --build "$root/build-tsan" -j2 --target test_core test_log_ring test_devices
stage "ThreadSanitizer: hand-off primitives, log ring and device drivers"
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/core/test_core" --gtest_brief=1
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/teleop/test_log_ring" --gtest_brief=1
TSAN_OPTIONS="halt_on_error=1" "$root/build-tsan/drivers/test_devices" --gtest_brief=1

# Eigen turns its malloc-is-aligned assumption off under AddressSanitizer and then frees with an
# offset that Debian's PCL (built without it) does not know: keep the assumption, as PCL has it.
cmake -S "$root" -B "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DEIGEN_MALLOC_ALREADY_ALIGNED=1" \
  -DVFIX_SANITIZE=address,undefined -DVFIX_WERROR=OFF >/dev/null
# The ROS parts' unit tests (bags read and written) where they are built.
grep -q '^VFIX_BUILT_WITH_ROS:INTERNAL=ON' "$root/build-asan/CMakeCache.txt" && unit_targets+=(test_ros)
cmake --build "$root/build-asan" -j2 --target "${unit_targets[@]}"
stage "AddressSanitizer + UndefinedBehaviorSanitizer: unit tests"
# OpenCV's VideoCapture loads its backends at run time and unloads them at exit, and what they
# leak then has no module to name in a suppression: that one test runs without leak checks.
(cd "$root/build-asan" &&
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" LSAN_OPTIONS="suppressions=$root/scripts/lsan.supp" &&
  ASAN_OPTIONS="detect_leaks=1:halt_on_error=1" ctest -L unit -E '^VideoCaptureStereo' -j2 --output-on-failure &&
  ASAN_OPTIONS="detect_leaks=0:halt_on_error=1" ctest -L unit -R '^VideoCaptureStereo' --output-on-failure)

stage "Fuzzing: every parser and decoder for a few seconds (scripts/fuzz.sh; docs/fuzzing.md)"
VFIX_FUZZ_RUNS="${VFIX_FUZZ_RUNS:-20000}" "$root/scripts/fuzz.sh"

stage "Release tree: all tests"
cd "$root/build"
ctest --output-on-failure -j2
