#!/usr/bin/env bash
# The SIGKILL campaign: a campaign of quick jobs (30 by default: fewer finish
# before 20 kills can land, now that a sample takes a second) killed with
# SIGKILL at random moments (20 kills by default) under the default
# --max-attempts, then run to the end. Every job must end done, none failed,
# and the results table must equal that of an uninterrupted run of the same
# sweep. It is the SIGKILL test of tests/runner.rs at full size (which also
# checks every stored step); the two databases are kept and compared here.
#
#   nice -n 19 scripts/kill_campaign.sh [KILLS] [JOBS]
set -euo pipefail
kills="${1:-20}"
jobs="${2:-30}"
root="$(cd "$(dirname "$0")/.." && pwd)"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT

cd "$root"
RIBBON_KILLS="$kills" RIBBON_KILL_JOBS="$jobs" RIBBON_KILL_DIR="$dir" \
    cargo test --release --locked --quiet --test runner \
    sigkill_at_random_moments_then_resume_equals_an_uninterrupted_run -- --nocapture 2>&1 |
    grep -v '^$'

ribbon="$root/target/release/ribbon"
results="SELECT job_id, inv_eps, alpha_c, alpha_c_amplitude, lambda_over_l, lambda_over_l_onset,
                r_wr_over_w, sigma_c_over_t, phase, nodes, solves FROM results ORDER BY job_id"
"$ribbon" sql --db "$dir/ref.sqlite" --format csv "$results" > "$dir/ref.csv"
"$ribbon" sql --db "$dir/crash.sqlite" --format csv "$results" > "$dir/crash.csv"
echo "killed campaign, jobs by state:"
"$ribbon" sql --db "$dir/crash.sqlite" "SELECT state, count(*) AS jobs FROM jobs GROUP BY state"
echo "its attempts by outcome:"
"$ribbon" sql --db "$dir/crash.sqlite" \
    "SELECT outcome, CASE WHEN error LIKE '%not counted%' THEN 'not counted' ELSE '' END AS spent,
            count(*) AS attempts FROM attempts GROUP BY 1, 2 ORDER BY 1, 2"
echo "lease expiries per job (before this fix the third one failed the job):"
"$ribbon" sql --db "$dir/crash.sqlite" \
    "SELECT n AS expiries, count(*) AS jobs FROM (SELECT j.id, count(a.job_id) AS n FROM jobs j
       LEFT JOIN attempts a ON a.job_id = j.id AND a.outcome = 'lease_expired' GROUP BY j.id)
      GROUP BY n ORDER BY n"
echo "its results:"
"$ribbon" sql --db "$dir/crash.sqlite" --precision 6 "$results"
if cmp -s "$dir/ref.csv" "$dir/crash.csv"; then
    echo "results table identical to the uninterrupted run ($(($(wc -l < "$dir/ref.csv") - 1)) jobs, every digit)"
else
    echo "results differ from the uninterrupted run:"
    diff "$dir/ref.csv" "$dir/crash.csv"
    exit 1
fi
