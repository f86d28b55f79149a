#!/usr/bin/env bash
# Runs fuzz targets one after another for SECONDS each (nice 19, 2 GiB RSS, 10 s per input) and
# prints one line per target: executions, executions/s, libFuzzer's final corpus (units/size after
# its reduction) and the corpus folder (files/bytes, every unit ever added), result.
# Usage: tests/fuzz/run_campaign.sh BUILD_DIR SECONDS [TARGET...]   (targets default to all)
# FUZZ_TIMEOUT=S (default 10) is the seconds one input may take before it counts as a hang: raise
# it on a loaded machine, where a niced process can stall for longer than 10 s between inputs.
# Corpora persist in BUILD_DIR/tests/fuzz/campaign/<target> (seeded from the generated seeds), so a
# second campaign continues from the first; findings land in BUILD_DIR/tests/fuzz/artifacts.
set -uo pipefail
build=$(cd "$1" && pwd); seconds=$2; shift 2
here=$(cd "$(dirname "$0")" && pwd)
fuzz="$build/tests/fuzz"
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in "$fuzz"/fuzz_*; do [ -x "$f" ] && targets+=("$(basename "$f" | sed 's/^fuzz_//')"); done
fi
[ -d "$fuzz/seeds" ] || { echo "no seeds: run ctest -R fuzz.seeds in $build first" >&2; exit 2; }
mkdir -p "$fuzz/artifacts" "$fuzz/campaign"
status=0
for t in "${targets[@]}"; do
  corpus="$fuzz/campaign/$t"
  mkdir -p "$corpus"
  log="$fuzz/campaign/$t.log"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=suppressions="$here/../lsan.supp":print_suppressions=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    nice -n 19 "$fuzz/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout="${FUZZ_TIMEOUT:-10}" -print_final_stats=1 \
    -artifact_prefix="$fuzz/artifacts/$t-" "$corpus" "$fuzz/seeds/$t" >"$log" 2>&1
  rc=$?
  runs=$(awk '/stat::number_of_executed_units:/ {print $2}' "$log")
  rate=$(awk '/stat::average_exec_per_sec:/ {print $2}' "$log")
  corp=$(grep -o 'DONE .*corp: [0-9]*/[0-9a-zA-Z]*' "$log" | grep -o 'corp: .*' | tail -1)
  files=$(find "$corpus" -type f | wc -l)
  bytes=$(du -sb "$corpus" | awk '{print $1}')
  result=$([ $rc -eq 0 ] && echo "clean" || echo "FINDING (exit $rc, see $log)")
  [ $rc -eq 0 ] || status=1
  printf '%-18s %6ss  runs %10s  exec/s %6s  libFuzzer %-16s  folder %5s files %9s bytes  %s\n' "$t" "$seconds" "${runs:-?}" \
    "${rate:-?}" "${corp:-?}" "$files" "$bytes" "$result"
done
exit $status
