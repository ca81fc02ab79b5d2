#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, AddressSanitizer + UndefinedBehaviorSanitizer, build-fuzz/)
# and runs each for SECONDS (default 30) on a copy of its seed corpus (fuzz/corpus/TARGET), then
# prints per target: executions, corpus size, coverage (libFuzzer's "cov" counter). Exits
# non-zero on any crash, leak or timeout; the input that caused it is kept in build-fuzz/findings/.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
# With VFIX_FUZZ_RUNS=N each target instead runs N inputs from a fixed seed on a fresh copy of
# its seed corpus: deterministic, so a test run's verdict does not depend on luck.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-30}
shift || true
"$root/scripts/install-deps.sh"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_fri_packets fuzz_rdt fuzz_robotiq_status fuzz_task_yaml fuzz_live_yaml
                                    fuzz_camera_info fuzz_opencv_calibration fuzz_parts_csv fuzz_dataset fuzz_mesh
                                    fuzz_bag)
build="$root/build-fuzz"
mkdir -p "$build"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Debug -DVFIX_FUZZ=ON -DVFIX_WERROR=OFF \
  >"$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
cmake --build "$build" -j2 --target "${targets[@]}" >"$build/build.log" 2>&1 || { tail -n 40 "$build/build.log"; exit 1; }
mkdir -p "$build/findings"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1" UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$root/scripts/lsan.supp"
printf '%-26s %12s %8s %8s  %s\n' target executions corpus cov result
failed=0
for t in "${targets[@]}"; do
  if [ -n "${VFIX_FUZZ_RUNS:-}" ]; then
    corpus="$build/corpus-fixed/$t"
    rm -rf "$corpus"
    budget=(-runs="$VFIX_FUZZ_RUNS" -seed=1)
  else
    corpus="$build/corpus/$t"
    budget=(-max_total_time="$seconds")
  fi
  mkdir -p "$corpus"
  [ -d "$root/fuzz/corpus/$t" ] && cp -n "$root/fuzz/corpus/$t"/* "$corpus"/ 2>/dev/null || true
  log="$build/findings/$t.log"
  set +e
  (cd "$build/findings" && "$build/fuzz/$t" "${budget[@]}" -timeout=10 -rss_limit_mb=2048 \
     -print_final_stats=1 -artifact_prefix="$build/findings/$t-" "$corpus" >"$log" 2>&1)
  status=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | grep -o '[0-9]*' || echo 0)
  files=$(find "$corpus" -type f | wc -l)
  result=ok
  if [ $status -ne 0 ]; then
    result="FAILED (exit $status, see $log)"
    failed=$((failed + 1))
  fi
  printf '%-26s %12s %8s %8s  %s\n' "$t" "${execs:-0}" "$files" "${cov:-0}" "$result"
done
if [ $failed -gt 0 ]; then
  echo "fuzz: $failed target(s) failed" >&2
  exit 1
fi
