#!/usr/bin/env bash
# Runs every fuzz target of fuzz/ (docs/RELIABILITY.md, "Fuzzing") for a number of inputs and
# prints, per target, the inputs run, the seconds and the crashes, then the total.
#
#   scripts/fuzz.sh [INPUTS_PER_TARGET] [--cmin]
#
# INPUTS_PER_TARGET (default 10000) applies to every target; RUNS_<target>=N overrides it for
# one (for example RUNS_decode=4000000), and TARGETS="decode state" runs a subset. --cmin
# minimises each corpus afterwards (cargo fuzz cmin), as before a commit.
#
# Needs nightly features on the stable toolchain, hence RUSTC_BOOTSTRAP=1, and cargo-fuzz
# (installed here when missing: cargo install cargo-fuzz --locked). Builds without a sanitizer
# (--sanitizer none): the code is safe Rust (unsafe is forbidden; navchain-simd only calls its
# safe AVX2 kernels after detecting the CPU's features), so AddressSanitizer finds
# nothing more and would only slow every input. One fuzz process at a time: the machine has 2 cores.
# A crash is kept in fuzz/artifacts/<target>/ and the script exits 1.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
export RUSTC_BOOTSTRAP=1

runs_default=10000
cmin=0
for arg in "$@"; do
    case "$arg" in
        --cmin) cmin=1 ;;
        *[!0-9]*) echo "usage: scripts/fuzz.sh [INPUTS_PER_TARGET] [--cmin]" >&2; exit 2 ;;
        *) runs_default="$arg" ;;
    esac
done

all_targets="decode state engine store config_files world scenario robot_api"
targets="${TARGETS:-$all_targets}"

if ! command -v cargo-fuzz >/dev/null 2>&1; then
    echo "== installing cargo-fuzz"
    cargo install cargo-fuzz --locked
fi

echo "== building the fuzz targets (release, no sanitizer)"
cargo fuzz build -O --sanitizer none

# A missing corpus is seeded from the real encoders and the repository's files.
for target in $targets; do
    if [ -z "$(ls -A "corpus/$target" 2>/dev/null)" ]; then
        echo "== seeding corpus/"
        NAVCHAIN_FUZZ_SEED_DIR="$PWD/corpus" cargo test --release --no-default-features \
            --test seed_corpus -q
        break
    fi
done

target_dir="${CARGO_TARGET_DIR:-target}"
bin_dir="$target_dir/x86_64-unknown-linux-gnu/release"
# Store files are tens of kB; every other input stays small.
max_len() {
    case "$1" in
        store) echo 131072 ;;
        *) echo 8192 ;;
    esac
}

log_dir="$target_dir/fuzz-logs"
mkdir -p "$log_dir"
total_inputs=0
total_seconds=0
total_crashes=0
printf '%-14s %12s %10s %8s\n' target inputs seconds crashes
for target in $targets; do
    var="RUNS_$target"
    runs="${!var:-$runs_default}"
    mkdir -p "corpus/$target" "artifacts/$target"
    crashes_before=$(find "artifacts/$target" -type f | wc -l)
    start=$(date +%s.%N)
    status=0
    "$bin_dir/$target" "corpus/$target" -runs="$runs" -max_len="$(max_len "$target")" \
        -timeout=30 -rss_limit_mb=4096 -print_final_stats=1 \
        -artifact_prefix="artifacts/$target/" >"$log_dir/$target.log" 2>&1 || status=$?
    end=$(date +%s.%N)
    seconds=$(awk "BEGIN { print $end - $start }")
    inputs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log_dir/$target.log" | tail -1)
    inputs="${inputs:-0}"
    crashes=$(( $(find "artifacts/$target" -type f | wc -l) - crashes_before ))
    if [ "$status" -ne 0 ] && [ "$crashes" -eq 0 ]; then
        crashes=1
    fi
    printf '%-14s %12d %10.1f %8d\n' "$target" "$inputs" "$seconds" "$crashes"
    total_inputs=$((total_inputs + inputs))
    total_seconds=$(awk "BEGIN { print $total_seconds + $seconds }")
    total_crashes=$((total_crashes + crashes))
    if [ "$crashes" -ne 0 ]; then
        echo "   $target crashed: see $log_dir/$target.log and artifacts/$target/" >&2
    fi
done
printf '%-14s %12d %10.1f %8d\n' total "$total_inputs" "$total_seconds" "$total_crashes"

if [ "$cmin" -eq 1 ]; then
    for target in $targets; do
        echo "== minimising corpus/$target"
        cargo fuzz cmin -O --sanitizer none "$target" "corpus/$target" -- \
            -max_len="$(max_len "$target")" >"$log_dir/$target.cmin.log" 2>&1
    done
fi
[ "$total_crashes" -eq 0 ]
