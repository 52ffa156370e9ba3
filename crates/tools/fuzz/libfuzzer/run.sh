#!/usr/bin/env bash
# A coverage-guided campaign on pia's four fuzz targets: cargo-fuzz (libFuzzer, with
# AddressSanitizer, so the C codecs and SQLite that the recording reader calls are
# checked too) on the nightly toolchain. Outside CI: CI runs the stable driver's smoke
# test (`cargo test -p pia-fuzz`).
#
#   crates/tools/fuzz/libfuzzer/run.sh [SECONDS_PER_TARGET] [TARGET ...]     (default: 60 s each, all four)
#
# New inputs libFuzzer finds go to target/libfuzzer/corpus/<target>/ (the committed
# corpus, crates/tools/fuzz/corpus/<target>/, is read, never written); a crash is written to
# crates/tools/fuzz/crashes/<target>/ (ignored by git): copy it to crates/tools/fuzz/regressions/<target>/, where
# `cargo test -p pia-fuzz` replays it for ever, and fix it.
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(cdr mcap window step)
rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
mkdir -p target/libfuzzer
for t in "${targets[@]}"; do
  mkdir -p "target/libfuzzer/corpus/$t" "crates/tools/fuzz/crashes/$t"
  echo "== $t: ${secs} s"
  cargo +nightly fuzz run --fuzz-dir crates/tools/fuzz/libfuzzer --target-dir target/libfuzzer "$t" \
    "target/libfuzzer/corpus/$t" "crates/tools/fuzz/corpus/$t" -- \
    -max_total_time="$secs" -artifact_prefix="crates/tools/fuzz/crashes/$t/" -print_final_stats=1 \
    >"target/libfuzzer/$t.log" 2>&1 || { echo "$t: crashed, see target/libfuzzer/$t.log and crates/tools/fuzz/crashes/$t/"; exit 1; }
  grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' "target/libfuzzer/$t.log" || true
  grep -E '^#[0-9]+ +DONE' "target/libfuzzer/$t.log" | tail -1 || true
done
