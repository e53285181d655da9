#!/usr/bin/env bash
# Does the dashboard slow a campaign? Runs the same campaign on fresh
# databases, alternately without and with `ribbon serve` polled every second
# the way an open browser tab polls it (/api/campaigns, /api/status,
# /api/jobs?state=running and failed, /api/results and /api/figures of the
# campaign, the index page), and prints the wall times side by side with
# their medians and the relative difference. Beside the campaign's wall time
# (which the last jobs' scheduling makes noisy by several per cent) it prints
# the sum of the samples' own wall times (`results.wall_s`), which a slower
# writer or a CPU-hungry server would raise just as well, and the CPU seconds
# the server and its poller spent. Needs an otherwise idle machine.
#
#   scripts/serve-overhead.sh [SWEEP] [ROUNDS]    (default sweeps/demo.toml, 2 rounds)
#
# RIBBON names the binary (default target/release/ribbon, built if missing);
# WORKERS is passed to `ribbon run --workers` (default: all cores).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
sweep="$(cd "$(dirname "${1:-$root/sweeps/demo.toml}")" && pwd)/$(basename "${1:-sweeps/demo.toml}")"
rounds="${2:-2}"
ribbon="${RIBBON:-$root/target/release/ribbon}"
[ -x "$ribbon" ] || (cd "$root" && cargo build --release --quiet --bin ribbon)
workers=()
[ -n "${WORKERS:-}" ] && workers=(--workers "$WORKERS")
work="$(mktemp -d)"
serve_pid=""
trap '[ -n "$serve_pid" ] && kill "$serve_pid" 2>/dev/null; rm -rf "$work"' EXIT

# Wall seconds of one campaign on a fresh database; with "serve", polled.
one_run() {
    local mode="$1" db="$work/$1-$2.sqlite" start end poller="" cpu="0 0"
    "$ribbon" enqueue "$sweep" --db "$db" >/dev/null
    local campaign
    campaign="$("$ribbon" sql --db "$db" --format csv "SELECT name FROM campaigns LIMIT 1" | tail -n 1 | tr -d '\r')"
    if [ "$mode" = serve ]; then
        "$ribbon" serve --db "$db" --bind 127.0.0.1:0 >"$work/serve.log" 2>&1 &
        serve_pid=$!
        local addr=""
        for _ in $(seq 1 300); do
            addr="$(sed -n 's|^serving http://\([^/]*\)/.*|\1|p' "$work/serve.log")"
            [ -n "$addr" ] && break
            sleep 0.1
        done
        if [ -z "$addr" ]; then
            echo "ribbon serve did not start within 30 s:" >&2
            cat "$work/serve.log" >&2
            exit 1
        fi
        # One curl a round, fetching every URL over one kept-alive
        # connection, as a browser tab does (seven curls a second cost more
        # CPU than the server they measure).
        local urls=()
        for path in / /api/campaigns "/api/status?campaign=$campaign" /api/jobs?state=running \
            "/api/jobs?state=failed&limit=50" "/api/results?campaign=$campaign" \
            "/api/figures?campaign=$campaign"; do
            urls+=(-o /dev/null "http://$addr$path")
        done
        (
            while :; do
                curl -fsS "${urls[@]}" || true
                sleep 1
            done
        ) &
        poller=$!
    fi
    start=$(date +%s.%N)
    "$ribbon" run "$sweep" --db "$db" "${workers[@]}" >/dev/null 2>&1 || true
    end=$(date +%s.%N)
    if [ -n "$poller" ]; then
        cpu="$(cpu_seconds "$serve_pid") $(cpu_seconds "$poller")"
        kill "$poller" 2>/dev/null || true
        wait "$poller" 2>/dev/null || true
        kill "$serve_pid" 2>/dev/null || true
        wait "$serve_pid" 2>/dev/null || true
        serve_pid=""
    fi
    local samples
    samples="$("$ribbon" sql --db "$db" --format csv "SELECT sum(wall_s) FROM results" | tail -n 1 | tr -d '\r')"
    awk -v a="$start" -v b="$end" -v s="$samples" -v c="$cpu" 'BEGIN { printf "%.2f %.2f %s\n", b - a, s, c }'
}

# CPU seconds (user + system) of one process and its reaped children (for
# the poller, its finished curls), from /proc/PID/stat.
cpu_seconds() {
    local tick
    tick="$(getconf CLK_TCK)"
    # Fields 14-17 (utime, stime, cutime, cstime), counted after the ") "
    # that ends the command name.
    awk -v t="$tick" '{ n = split($0, f, ") "); split(f[n], g, " ");
        s += g[12] + g[13] + g[14] + g[15] } END { printf "%.2f", s / t }' \
        "/proc/$1/stat"
}

median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

echo "campaign $sweep, $rounds rounds, alternating (plain first, then served)"
printf '%-6s %12s %12s %16s %16s %14s %14s\n' round "plain [s]" "served [s]" \
    "plain sum [s]" "served sum [s]" "server CPU [s]" "poller CPU [s]"
plain=()
served=()
plain_sum=()
served_sum=()
for r in $(seq 1 "$rounds"); do
    out="$(one_run plain "$r")"
    read -r p ps _ <<<"$out"
    out="$(one_run serve "$r")"
    read -r s ss c pc <<<"$out"
    plain+=("$p")
    served+=("$s")
    plain_sum+=("$ps")
    served_sum+=("$ss")
    printf '%-6s %12.1f %12.1f %16.1f %16.1f %14.2f %14.2f\n' "$r" "$p" "$s" "$ps" "$ss" "$c" "$pc"
done
mp="$(printf '%s\n' "${plain[@]}" | median)"
ms="$(printf '%s\n' "${served[@]}" | median)"
mps="$(printf '%s\n' "${plain_sum[@]}" | median)"
mss="$(printf '%s\n' "${served_sum[@]}" | median)"
printf '%-6s %12.1f %12.1f %16.1f %16.1f\n' median "$mp" "$ms" "$mps" "$mss"
awk -v p="$mp" -v s="$ms" -v ps="$mps" -v ss="$mss" 'BEGIN {
    printf "served / plain - 1 = %+.1f %% (campaign wall), %+.1f %% (sum of sample walls)\n",
        100 * (s / p - 1), 100 * (ss / ps - 1) }'
