#!/usr/bin/env bash
# The hard-roads figures of docs/accuracy.md: synthetic `sharp` stills found without the
# tracker, TuSimple accuracy of the `night`, `shadows` and `curvy` clips, and on the real clips
# (no set-up: the view estimated from the video) the share of frames detected by their own checks
# and, on the winding clip, the share of detected frames whose reported lane width is 3.0-4.0 m.
#   scripts/hard_roads.sh [OUTDIR] [BIN]   (default: a temporary directory, target/release/lanetrack)
# Prints Markdown tables; docs/accuracy.md keeps the latest ones.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/scored.sh
OUT=${1:-$(mktemp -d)}
BIN=${2:-./target/release/lanetrack}
[ -x "$BIN" ] || cargo build --release --locked
mkdir -p "$OUT"
DATA=../shared/data/udacity

echo "| synthetic | measure | value |"
echo "|---|---|---|"
"$BIN" synth --tusimple "$OUT/sharp-stills" --scenario sharp --frames 300 --seed 1 >/dev/null 2>&1
"$BIN" eval --tusimple "$OUT/sharp-stills/label_data.json" --images "$OUT/sharp-stills" \
  --camera "$OUT/sharp-stills/camera.toml" --config "$OUT/sharp-stills/config.toml" \
  --json "$OUT/sharp-stills.json" >/dev/null
python3 - "$OUT/sharp-stills.json" <<'PY'
import json, sys
e = json.load(open(sys.argv[1]))
print(f"| sharp stills (300, no tracker) | found (detection) / TuSimple acc | {e['detection_rate']:.3f} / {e['tusimple']['accuracy']:.3f} |")
PY
for sc in night shadows curvy; do
  scored "$OUT/$sc" "$sc" 150 1
  python3 - "$sc" "$OUT/$sc.eval.json" <<'PY'
import json, sys
sc, e = sys.argv[1], json.load(open(sys.argv[2]))
print(f"| {sc} clip (150 frames) | detection / TuSimple acc | {e['detection_rate']:.3f} / {e['tusimple']['accuracy']:.3f} |")
PY
done

echo
echo "| real clip (no set-up) | frames | detected (own checks) | detected frames with lane width 3.0-4.0 m | status tracking/acquiring/coasting/lost |"
echo "|---|---|---|---|---|"
for clip in project_video challenge_video_first6s harder_challenge_video_first9.6s; do
  f="$DATA/$clip.mp4"
  [ -f "$f" ] || { echo "| $clip | skipped: $f not found | | | |"; continue; }
  "$BIN" run "$f" --no-video --quiet --report "$OUT/$clip.jsonl"
  python3 - "$clip" "$OUT/$clip.jsonl" <<'PY'
import json, sys
from collections import Counter
name, L = sys.argv[1], [json.loads(l) for l in open(sys.argv[2])]
n = len(L)
det = [l for l in L if l["detected"]]
# The lane width the report gives (the tracked lane) on the frames whose own measurement passed.
w = [l["lane_width_m"] for l in det if l["lane_width_m"] is not None]
ok = sum(1 for x in w if 3.0 <= x <= 4.0)
c = Counter(l["status"] for l in L)
share = f"{ok / len(w):.3f}" if w else "n/a"
print(f"| {name} | {n} | {len(det) / n:.3f} | {share} | {c['tracking']}/{c['acquiring']}/{c['coasting']}/{c['lost']} |")
PY
done
