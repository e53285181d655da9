#!/usr/bin/env bash
# Where the shell and the continuum strip part at h/W 0.02: beyond
# Föppl–von Kármán (docs/model.md, "Continuum reference").
#
#   scripts/fvk_limit.sh [INV_EPS ...]
#
# For each bendability 1/eps (default: the 14 h/W 0.02 pairs of
# sweeps/paper-converged.toml whose samples come out longitudinal), the onset
# of the h/W 0.02 ribbon on its automatic mesh (nodes = "auto",
# target_error 0.02, structured CST, shell bending), then of the h/W 0.0025
# ribbon at the same 1/eps on the same mesh: the same thin-plate problem
# (T and eta^2 = alpha_c T 64 times smaller), the same discretisation. Each
# against its strip (`ribbon onset`): the onset and the critical wavelength.
# Prints a markdown table; about 9 minutes on one core (the last pair has
# 69 439 nodes).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked --quiet
ribbon=target/release/ribbon

if [ $# -eq 0 ]; then
  set -- 2.0 2.2997725554425 2.644476903375 3.04084770295 3.496629046275 \
    4.0207257586 4.623377376275 5.316358201725 6.1132073436 7.029493237275 \
    8.0831178129 9.29466625425 10.687809181775 12.289765117025
fi

field() { # JSON KEY[.KEY...]
  python3 -c 'import json,sys
v = json.loads(sys.stdin.readline())
for k in sys.argv[1].split("."): v = v[k]
print(v)' "$2" <<<"$1"
}

onset() { # H T NODES -> "mesh_alpha_c strip_alpha_c resolved_nodes strip_phase mesh_lambda strip_lambda"
  local mesh strip sizing=()
  [ "$3" = auto ] && sizing=(--target-error 0.02)
  mesh=$($ribbon simulate --h-over-w "$1" --tension "$2" --mesh structured \
    --stretch cst --bend shell --nodes "$3" "${sizing[@]}" \
    --observe onset --json)
  strip=$($ribbon onset --h-over-w "$1" --tension "$2" --json | head -n 1)
  echo "$(field "$mesh" alpha_c) $(field "$strip" alpha_c) \
$(field "$mesh" params.nodes) \
$(field "$strip" phase) $(field "$mesh" lambda_over_l_onset) $(field "$strip" lambda_over_l)"
}

echo "| 1/eps | nodes | eta^2 at h/W 0.02 | alpha_c, shell / strip at h/W 0.02 | at h/W 0.0025 | shell's shift | strip's shift | lambda_c, shell / strip at h/W 0.02 | at h/W 0.0025 |"
echo "|---|---|---|---|---|---|---|---|---|"
for ie in "$@"; do
  t_thick=$(python3 -c "print($ie * 0.02**2)")
  t_thin=$(python3 -c "print($ie * 0.0025**2)")
  read -r m_thick s_thick nodes phase ml_thick sl_thick < <(onset 0.02 "$t_thick" auto)
  read -r m_thin s_thin _ _ ml_thin sl_thin < <(onset 0.0025 "$t_thin" "$nodes")
  python3 - "$ie" "$nodes" "$t_thick" "$m_thick" "$s_thick" "$m_thin" "$s_thin" "$phase" \
    "$ml_thick" "$sl_thick" "$ml_thin" "$sl_thin" <<'EOF'
import sys
ie, nodes, t, m1, s1, m0, s0, phase, ml1, sl1, ml0, sl0 = sys.argv[1:]
ie, t, m1, s1, m0, s0, ml1, sl1, ml0, sl0 = map(float, (ie, t, m1, s1, m0, s0, ml1, sl1, ml0, sl0))
pct = lambda x: f"{100 * x:+.2f} %"
# The strip's onset is of its lowest mode, whichever phase that is; a
# transverse one has no wavelength along the ribbon to compare with.
longitudinal = phase == "longitudinal"
note = "" if longitudinal else f" (strip: {phase})"
lam = pct(ml1 / sl1 - 1) if longitudinal else "-"
print(f"| {ie:.2f} | {nodes} | {m1 * t:.3f} | {pct(m1 / s1 - 1)}{note} | {pct(m0 / s0 - 1)} "
      f"| {pct(m1 / m0 - 1)} | {pct(s1 / s0 - 1)} | {lam} | {pct(ml0 / sl0 - 1)} |")
EOF
done
