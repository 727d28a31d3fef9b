#!/usr/bin/env bash
# Is the tracker's confidence calibrated? Every synthetic scenario for several seeds, each run
# with its own camera and config and scored with `lanetrack eval`; the frames of all runs are
# binned by the confidence they were shown with, and each bin says what share was right as a
# whole (every labelled line matched, nothing else drawn; see src/eval/reliability.rs).
#   scripts/reliability.sh [OUTDIR] [FRAMES] [SEEDS]   (default: a temporary directory, 150, 3)
# Prints a Markdown table; docs/accuracy.md keeps the latest one.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/scored.sh
BIN=./target/release/lanetrack
[ -x "$BIN" ] || cargo build --release --locked
OUT=${1:-$(mktemp -d)}
FRAMES=${2:-150}
SEEDS=${3:-3}
mkdir -p "$OUT"
SCENARIOS=(straight gentle sharp shadows worn dropout lane-change noise blur night double-yellow curvy)
for sc in "${SCENARIOS[@]}"; do
  for seed in $(seq 1 "$SEEDS"); do
    scored "$OUT/$sc-$seed" "$sc" "$FRAMES" "$seed"
  done
done
python3 - "$OUT" "${SCENARIOS[@]}" <<'PY'
import glob, json, os, sys
out, scenarios = sys.argv[1], sys.argv[2:]
total = {}
per = {}
for path in sorted(glob.glob(os.path.join(out, "*.eval.json"))):
    sc = os.path.basename(path).rsplit("-", 1)[0]
    for b in json.load(open(path))["reliability"]:
        key = (b["from"], b["to"])
        for d in (total, per.setdefault(sc, {})):
            n, k = d.get(key, (0, 0))
            d[key] = (n + b["frames"], k + b["correct"])
def share(n, k):
    return "–" if n == 0 else f"{k / n:.3f}"
keys = sorted(total)
print("| confidence | frames | right | share right |")
print("|---|---|---|---|")
for key in keys:
    n, k = total[key]
    last = key == keys[-1]
    print(f"| {key[0]:.2f}–{key[1]:.2f}{']' if last else ')'} | {n} | {k} | {share(n, k)} |")
conf = [(n, k) for (lo, _), (n, k) in total.items() if lo >= 0.9]
n, k = sum(c[0] for c in conf), sum(c[1] for c in conf)
print(f"\nShown with confidence ≥ 0.9: {k} of {n} right ({share(n, k)}).\n")
print("| scenario | frames ≥ 0.9 | right | share |")
print("|---|---|---|---|")
for sc in scenarios:
    d = per.get(sc, {})
    c = [(n, k) for (lo, _), (n, k) in d.items() if lo >= 0.9]
    n, k = sum(x[0] for x in c), sum(x[1] for x in c)
    print(f"| {sc} | {n} | {k} | {share(n, k)} |")
PY
