#!/usr/bin/env bash
# Accuracy table: every synthetic scenario (300 frames) and the real clips, scored with
# `lanetrack eval` (synthetic) or summarised from the report (real clips, no ground truth).
#   scripts/accuracy.sh [OUTDIR]     (default: a temporary directory)
# Prints a Markdown table; docs/accuracy.md keeps the latest one.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/scored.sh
BIN=./target/release/lanetrack
[ -x "$BIN" ] || cargo build --release --locked
OUT=${1:-$(mktemp -d)}
mkdir -p "$OUT"
echo "| scenario | detection | offset RMS (m) | offset p95 (m) | curvature RMS (1/m) | radius rel. err (median, \|r\|<2 km) | TuSimple acc | FP | FN | lane IoU | F1 |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for sc in straight gentle sharp shadows worn dropout lane-change; do
  scored "$OUT/$sc" "$sc" 300 1
  python3 - "$sc" "$OUT/$sc.eval.json" <<'PY'
import json, sys
sc, e = sys.argv[1], json.load(open(sys.argv[2]))
f = lambda v, d=3: "n/a" if v is None else f"{v:.{d}f}"
t, p = e["tusimple"], e["pixel"]
print(f"| {sc} | {f(e['detection_rate'])} | {f(e['offset_rms_m'])} | {f(e['offset_p95_m'])} | {f(e['curvature_rms_per_m'], 5)} | {f(e['radius_rel_err_median'])} | {f(t['accuracy'])} | {f(t['fp'])} | {f(t['fn'])} | {f(p['iou'])} | {f(p['f1'])} |")
PY
done
# The straight-lane detector on the straight scenario (clip and truth from the loop above).
"$BIN" run "$OUT/straight.mp4" --camera "$OUT/straight.camera.toml" --config "$OUT/straight.config.toml" \
  --detector hough --no-video --quiet --report "$OUT/straight.hough.jsonl"
"$BIN" eval --report "$OUT/straight.hough.jsonl" --truth "$OUT/straight.truth.jsonl" --json "$OUT/straight.hough.eval.json" >/dev/null
python3 - "straight (hough)" "$OUT/straight.hough.eval.json" <<'PY'
import json, sys
sc, e = sys.argv[1], json.load(open(sys.argv[2]))
f = lambda v, d=3: "n/a" if v is None else f"{v:.{d}f}"
t, p = e["tusimple"], e["pixel"]
print(f"| {sc} | {f(e['detection_rate'])} | {f(e['offset_rms_m'])} | {f(e['offset_p95_m'])} | {f(e['curvature_rms_per_m'], 5)} | {f(e['radius_rel_err_median'])} | {f(t['accuracy'])} | {f(t['fp'])} | {f(t['fn'])} | {f(p['iou'])} | {f(p['f1'])} |")
PY
echo
echo "| real clip | frames | detected (own measurement) | tracking/acquiring/coasting/lost | offset range (m) | median frame-to-frame offset change (m) |"
echo "|---|---|---|---|---|---|"
for clip in ../shared/data/udacity/project_video.mp4 ../shared/data/udacity/challenge_video_first6s.mp4 assets/sample.mp4; do
  [ -f "$clip" ] || { echo "| $(basename "$clip") | skipped: not found | | | | |"; continue; }
  name=$(basename "$clip" .mp4)
  config=()
  if [ "$name" = challenge_video_first6s ]; then
    # Mounted differently from the project video: calibrate its warp on its own frame at 2 s.
    ffmpeg -nostdin -v error -y -ss 2 -i "$clip" -frames:v 1 "$OUT/$name.png"
    "$BIN" calibrate-warp "$OUT/$name.png" --camera assets/udacity_camera.toml -o "$OUT/$name.warp.toml" 2>/dev/null
    config=(--config "$OUT/$name.warp.toml")
  fi
  "$BIN" run "$clip" --camera assets/udacity_camera.toml "${config[@]}" --no-video --quiet --report "$OUT/$name.jsonl"
  python3 - "$name" "$OUT/$name.jsonl" <<'PY'
import json, sys, statistics
from collections import Counter
name, L = sys.argv[1], [json.loads(l) for l in open(sys.argv[2])]
n = len(L); det = sum(l["detected"] for l in L)
c = Counter(l["status"] for l in L)
offs = [l["offset_m"] for l in L if l["offset_m"] is not None]
d = [abs(a["offset_m"] - b["offset_m"]) for a, b in zip(L, L[1:]) if a["offset_m"] is not None and b["offset_m"] is not None]
rng = f"{min(offs):+.2f} .. {max(offs):+.2f}" if offs else "n/a"
med = f"{statistics.median(d):.4f}" if d else "n/a"
print(f"| {name} | {n} | {det/n:.3f} | {c['tracking']}/{c['acquiring']}/{c['coasting']}/{c['lost']} | {rng} | {med} |")
PY
done
