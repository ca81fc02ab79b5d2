#!/usr/bin/env bash
# The live session's dry run in real time for MINUTES (default 30): resident memory, dropped log
# rows, overruns, the loop body's p99 and p99.9 and the wake-up lateness over the whole run.
# Usage: ./scripts/soak.sh [MINUTES]   (README's test command runs 2 minutes of it)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
minutes=${1:-30}
"$root/scripts/build.sh" --target test_live_soak fake_dhd >/dev/null
VFIX_SOAK_MINUTES=$minutes "$root/build/tests/test_live_soak"
