#!/usr/bin/env bash
# Longer fuzzing run of the four targets (CSV reader, facility TOML, command-line values and
# argument vectors, CCSDS reader): proptest-driven byte mutators over the seed corpus in
# tests/data/fuzz/ (tests/integration/fuzz.rs, fuzz_ccsds.rs and the fuzz_args module of
# src/cli/args.rs). Writes the executions and findings to results/fuzz.md.
#   FUZZ_CASES        executions per in-memory target (default 1000000)
#   FUZZ_CASES_CCSDS  executions of the CCSDS target, which goes through files (default 100000)
set -uo pipefail
cd "$(dirname "$0")/.."
N="${FUZZ_CASES:-1000000}"
NC="${FUZZ_CASES_CCSDS:-100000}"
log=$(mktemp)
start=$(date -u +%Y-%m-%dT%H:%M:%SZ)
t0=$(date +%s)
status=0
echo "+ fuzz: $N executions per target, $NC for CCSDS" >&2
RAFFAELLO_FUZZ_CASES="$N" RAFFAELLO_FUZZ_CASES_CCSDS="$NC" \
  cargo test --release --test integration fuzz -- --nocapture --test-threads=2 >>"$log" 2>&1 || status=1
RAFFAELLO_FUZZ_CASES="$N" cargo test --release --bin raffaello fuzz_cli -- --nocapture >>"$log" 2>&1 || status=1
secs=$(( $(date +%s) - t0 ))
{
  echo "# Fuzzing"
  echo
  echo "Run of \`scripts/fuzz.sh\` started $start, $secs s on $(nproc) threads"
  echo "($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'))."
  echo "Requested: $N executions per in-memory target, $NC for the CCSDS target."
  echo
  echo "Targets: the mission CSV reader (then segmentation and the legs table), the facility"
  echo "TOML (then the derived geometry), the command-line values (grid, scale) and argument"
  echo "vectors (clap \`try_parse_from\`, then the value checks), and the CCSDS reader through"
  echo "\`mission::load\` on a manifest. Mutations: byte flips, inserts, deletions, chunk"
  echo "duplication, line swaps, truncation and boundary tokens (nan, inf, 1e308, 1e-300, lone CR...)."
  echo "A finding is a panic, an abort (the test binary dies), an execution over 5 s, or an"
  echo "accepted input with non-finite values or legs outside the mission."
  echo
  echo "| target | executions, outcome |"
  echo "|---|---|"
  grep -E '^fuzz [a-z-]+: ' "$log" | sed -E 's/^fuzz ([a-z-]+): (.*)$/| \1 | \2 |/'
  echo
  if [ "$status" = 0 ]; then
    echo "Findings: none (zero panics, aborts and hangs)."
  else
    echo "Findings:"
    echo
    echo '```'
    grep -E 'finding|panicked|FAILED|error:' "$log" | head -40
    echo '```'
  fi
} > results/fuzz.md
cat results/fuzz.md
rm -f "$log"
exit "$status"
