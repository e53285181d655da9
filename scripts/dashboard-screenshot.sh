#!/usr/bin/env bash
# A screenshot of the dashboard during a running campaign, in headless
# Chromium (Debian's package: apt-get install -y chromium).
#
#   scripts/dashboard-screenshot.sh [OUT_DIR] [SWEEP]
#
# Runs SWEEP (default sweeps/demo.toml) on a fresh database in a scratch
# directory, waits until WAIT_DONE jobs (default 2) are done and another one
# is running, starts `ribbon serve` on a free loopback port, saves
# OUT_DIR/dashboard.png (the overview) and OUT_DIR/dashboard-campaign.png
# (the campaign's page: results and figures), each with the page's DOM after
# its script ran (dashboard.html, dashboard-campaign.html: what the browser
# drew from the API, for tests/dashboard_browser.rs to check), then stops the
# run (Ctrl-C: its jobs go back to the queue) and the server. RIBBON names
# the binary (default target/release/ribbon, built if missing). Prints what
# it saved.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="$(mkdir -p "${1:-.}" && cd "${1:-.}" && pwd)"
sweep="$(cd "$(dirname "${2:-$root/sweeps/demo.toml}")" && pwd)/$(basename "${2:-sweeps/demo.toml}")"
wait_done="${WAIT_DONE:-2}"
ribbon="${RIBBON:-$root/target/release/ribbon}"
chromium="$(command -v chromium || command -v chromium-browser || true)"
if [ -z "$chromium" ]; then
    echo "no chromium on PATH: apt-get install -y chromium" >&2
    exit 2
fi
[ -x "$ribbon" ] || (cd "$root" && cargo build --release --quiet --bin ribbon)

work="$(mktemp -d)"
run_pid=""
serve_pid=""
cleanup() {
    [ -n "$serve_pid" ] && kill "$serve_pid" 2>/dev/null || true
    if [ -n "$run_pid" ]; then
        kill -INT "$run_pid" 2>/dev/null || true
        wait "$run_pid" 2>/dev/null || true
    fi
    rm -rf "$work"
}
trap cleanup EXIT
db="$work/ribbon.sqlite"
sql() { "$ribbon" sql --db "$db" --format csv "$1" | tail -n +2 | tr -d '\r'; }

nice -n 19 "$ribbon" run "$sweep" --db "$db" >"$work/run.log" 2>&1 &
run_pid=$!
echo "running $sweep (waiting for $wait_done done jobs and one running) ..."
for _ in $(seq 1 3600); do
    if [ -f "$db" ]; then
        done_jobs="$(sql "SELECT count(*) FROM jobs WHERE state = 'done'" 2>/dev/null || echo 0)"
        stepping="$(sql "SELECT count(*) FROM jobs j WHERE state = 'running'
                           AND EXISTS (SELECT 1 FROM samples s WHERE s.job_id = j.id)" 2>/dev/null || echo 0)"
        if [ "${done_jobs:-0}" -ge "$wait_done" ] && [ "${stepping:-0}" -ge 1 ]; then
            break
        fi
    fi
    if ! kill -0 "$run_pid" 2>/dev/null; then
        echo "the run ended first:" >&2
        cat "$work/run.log" >&2
        exit 1
    fi
    sleep 1
done
campaign="$(sql "SELECT name FROM campaigns ORDER BY id LIMIT 1")"

"$ribbon" serve --db "$db" --bind 127.0.0.1:0 >"$work/serve.log" 2>&1 &
serve_pid=$!
for _ in $(seq 1 100); do
    grep -q '^serving http://' "$work/serve.log" && break
    sleep 0.1
done
addr="$(sed -n 's|^serving http://\([^/]*\)/.*|\1|p' "$work/serve.log")"
[ -n "$addr" ] || { cat "$work/serve.log" >&2; exit 1; }
# Draw the figures before the screenshot (the page would ask for them itself).
curl -fsS "http://$addr/api/figures?campaign=$campaign" >/dev/null

# Headless Chromium on one page: a screenshot, then the DOM once its script
# has run (10 s of virtual time: several polls of the API).
browse() {
    "$chromium" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --user-data-dir="$(mktemp -d -p "$work")" --hide-scrollbars \
        --window-size="$1" --virtual-time-budget=10000 "${@:3}" "$2" 2>"$work/chromium.log" \
        || { cat "$work/chromium.log" >&2; exit 1; }
}
shot() {
    browse "$1" "$3" --screenshot="$2.png"
    browse "$1" "$3" --dump-dom >"$2.html"
}
shot 1400,900 "$out/dashboard" "http://$addr/"
shot 1400,2400 "$out/dashboard-campaign" "http://$addr/campaign/$campaign"
echo "saved $out/dashboard.png and $out/dashboard-campaign.png, and their DOMs as .html (campaign $campaign at $addr, $done_jobs jobs done)"
"$ribbon" status --db "$db" --campaign "$campaign"
