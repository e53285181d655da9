#!/usr/bin/env bash
# Regenerate docs/results/: the published campaign (sweeps/paper.toml, random
# mesh with springs) against the same ribbons and tensions on a converged
# discretisation (sweeps/paper-converged.toml), through
# `ribbon report --compare`.
#
#   scripts/reproduce.sh                      run both campaigns into results/
#                                             (resumable: run it again after a
#                                             crash), then write docs/results/
#   scripts/reproduce.sh PUBLISHED CONVERGED  reuse two databases (each PATH or
#                                             PATH:CAMPAIGN; the campaigns
#                                             default to paper, paper-converged)
#
# The same databases give the same docs/results/, byte for byte: the
# bootstrap is seeded, and the files hold no timings and no paths.
# Both campaigns take about 35 minutes on 2 cores (SWEEPS.md).
set -euo pipefail
cd "$(dirname "$0")/.."

side() { # DB-or-DB:CAMPAIGN DEFAULT-CAMPAIGN
  case "$1" in
    *.sqlite:* | *.db:*) echo "$1" ;;
    *) echo "$1:$2" ;;
  esac
}

case $# in
  0)
    cargo build --release --locked
    mkdir -p results
    published=results/paper.sqlite
    converged=results/paper-converged.sqlite
    target/release/ribbon run sweeps/paper.toml --db "$published"
    target/release/ribbon run sweeps/paper-converged.toml --db "$converged"
    ;;
  2)
    cargo build --release --locked
    published=$1
    converged=$2
    ;;
  *)
    echo "usage: scripts/reproduce.sh [PUBLISHED.sqlite[:CAMPAIGN] CONVERGED.sqlite[:CAMPAIGN]]" >&2
    exit 2
    ;;
esac

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
target/release/ribbon report \
  --compare "$(side "$published" paper)" "$(side "$converged" paper-converged)" \
  --lower-bound 20 --out "$work" > "$work/stdout.txt"

out=docs/results
rm -rf "$out"
mkdir -p "$out"
{
  echo "<!-- Written by scripts/reproduce.sh; do not edit by hand. -->"
  echo
  cat "$work/compare.md"
  echo
  echo "## Files"
  echo
  echo "- \`compare.json\`: every number above, and every matched sample."
  echo "- \`compare_vs_continuum.png\`: each sample against the continuum strip."
  for d in "$work"/*/; do
    name=$(basename "$d")
    echo "- \`$name/\`: that campaign's \`fits.json\` and figures (\`ribbon report\`)."
  done
} > "$out/README.md"
cp "$work/compare.json" "$work/compare_vs_continuum.png" "$out/"
for d in "$work"/*/; do
  name=$(basename "$d")
  mkdir -p "$out/$name"
  cp "$d/fits.json" "$d"/*.png "$out/$name/"
done
echo "wrote $out/ ($(find "$out" -type f | wc -l) files)"
