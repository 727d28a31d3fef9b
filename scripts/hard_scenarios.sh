#!/usr/bin/env bash
# The hard synthetic scenarios of the tracking and lane-finding issues (noise, blur, night,
# double-yellow, curvy): 150 frames each at 30 fps, seed 1, scored with `lanetrack eval` and
# counted from the report (frames shown `tracking`, frames with a departure warning).
#   scripts/hard_scenarios.sh [OUTDIR] [FRAMES]   (default: a temporary directory, 150)
# Prints a Markdown table; docs/accuracy.md keeps the latest one.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/scored.sh
BIN=./target/release/lanetrack
[ -x "$BIN" ] || cargo build --release --locked
OUT=${1:-$(mktemp -d)}
FRAMES=${2:-150}
mkdir -p "$OUT"
echo "| scenario | frames | detected | shown tracking | tracking/acquiring/coasting/lost | departure warned | TuSimple acc | FP | FN | lane IoU | offset RMS (m) |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for sc in noise blur night double-yellow curvy; do
  scored "$OUT/$sc" "$sc" "$FRAMES" 1
  python3 - "$sc" "$OUT/$sc.eval.json" "$OUT/$sc.jsonl" <<'PY'
import json, sys
from collections import Counter
sc, e = sys.argv[1], json.load(open(sys.argv[2]))
L = [json.loads(l) for l in open(sys.argv[3])]
n = len(L)
c = Counter(l["status"] for l in L)
warned = sum(1 for l in L if l.get("departure"))
f = lambda v, d=3: "n/a" if v is None else f"{v:.{d}f}"
t, p = e["tusimple"], e["pixel"]
# With no truth points (noise, blur) TuSimple accuracy is 1 by definition: FP is what counts.
acc = f(t["accuracy"]) if t["counts"]["truth_points"] else "n/a (no truth points)"
print(f"| {sc} | {n} | {f(e['detection_rate'])} | {c['tracking']/n:.3f} | {c['tracking']}/{c['acquiring']}/{c['coasting']}/{c['lost']} | {warned} | {acc} | {f(t['fp'])} | {f(t['fn'])} | {f(p['iou'])} | {f(e['offset_rms_m'])} |")
PY
done
