#!/usr/bin/env bash
# Queue/store benchmark: enqueue, status, claim+complete, sample rows per
# second (examples/bench_queue.rs), then `ribbon status` and `ribbon sql`
# wall time on the same database. Prints figures; asserts nothing.
#
#   scripts/bench_queue.sh [JOBS]        (default 100000)
set -euo pipefail
jobs="${1:-100000}"
root="$(cd "$(dirname "$0")/.." && pwd)"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
db="$dir/bench.sqlite"

cd "$root"
cargo build --release --quiet --bin ribbon --example bench_queue
"$root/target/release/examples/bench_queue" "$db" "$jobs"

time_it() {
    local start end
    start=$(date +%s.%N)
    "$@" > /dev/null
    end=$(date +%s.%N)
    awk -v s="$start" -v e="$end" 'BEGIN { printf "%.1f ms\n", (e - s) * 1000 }'
}
for i in 1 2 3; do
    printf 'ribbon status (run %s): ' "$i"
    time_it "$root/target/release/ribbon" status --db "$db"
done
printf 'ribbon status --json: '
time_it "$root/target/release/ribbon" status --db "$db" --json
printf 'ribbon sql (count by state): '
time_it "$root/target/release/ribbon" sql --db "$db" "SELECT state, count(*) FROM jobs GROUP BY state"
