#!/usr/bin/env bash
# Does the dashboard slow a campaign? Runs the same campaign on fresh
# databases, alternately without and with `ribbon serve` polled every second
# the way an open browser tab polls it (/api/campaigns, /api/status,
# /api/jobs?state=running and failed, /api/results and /api/figures of the
# campaign, the index page), and prints the wall times side by side with
# their medians and the relative difference. Needs an otherwise idle machine.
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
    local mode="$1" db="$work/$1-$2.sqlite" start end poller=""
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
        (
            while :; do
                for path in / /api/campaigns "/api/status?campaign=$campaign" /api/jobs?state=running \
                    "/api/jobs?state=failed&limit=50" "/api/results?campaign=$campaign" \
                    "/api/figures?campaign=$campaign"; do
                    curl -fsS -o /dev/null "http://$addr$path" || true
                done
                sleep 1
            done
        ) &
        poller=$!
    fi
    start=$(date +%s.%N)
    "$ribbon" run "$sweep" --db "$db" "${workers[@]}" >/dev/null 2>&1 || true
    end=$(date +%s.%N)
    if [ -n "$poller" ]; then
        kill "$poller" 2>/dev/null || true
        wait "$poller" 2>/dev/null || true
        kill "$serve_pid" 2>/dev/null || true
        wait "$serve_pid" 2>/dev/null || true
        serve_pid=""
    fi
    awk -v a="$start" -v b="$end" 'BEGIN { printf "%.2f\n", b - a }'
}

median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

echo "campaign $sweep, $rounds rounds, alternating (plain first, then served)"
printf '%-6s %12s %12s\n' round "plain [s]" "served [s]"
plain=()
served=()
for r in $(seq 1 "$rounds"); do
    p="$(one_run plain "$r")"
    s="$(one_run serve "$r")"
    plain+=("$p")
    served+=("$s")
    printf '%-6s %12.1f %12.1f\n' "$r" "$p" "$s"
done
mp="$(printf '%s\n' "${plain[@]}" | median)"
ms="$(printf '%s\n' "${served[@]}" | median)"
printf '%-6s %12.1f %12.1f\n' median "$mp" "$ms"
awk -v p="$mp" -v s="$ms" 'BEGIN { printf "served / plain - 1 = %+.1f %%\n", 100 * (s / p - 1) }'
