#!/usr/bin/env bash
# The everyday-road clips' figures of docs/accuracy.md: the shared clips of ordinary driving
# (../shared/data/roads; footage rights unknown, so never in the repository) run with no flags,
# counted from each report. No ground truth: "shown" is a lane drawn (tracking or coasting),
# "crosswalk" a frame rejected because a crosswalk crosses the lane.
#   scripts/road_clips.sh [OUTDIR] [BIN]   (default: a temporary directory, target/release/lanetrack)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-$(mktemp -d)}
BIN=${2:-./target/release/lanetrack}
ROADS=../shared/data/roads
[ -d "$ROADS" ] || { echo "road_clips.sh: $ROADS is not here; nothing to measure" >&2; exit 1; }
[ -x "$BIN" ] || cargo build --release --locked
mkdir -p "$OUT"
echo "| clip | frames | detected | shown | shown at confidence ≥ 0.5 | crosswalk |"
echo "|---|---|---|---|---|---|"
for f in "$ROADS"/*.mp4; do
  n=$(basename "$f" .mp4)
  "$BIN" run "$f" --no-video --quiet --report "$OUT/$n.jsonl" 2>"$OUT/$n.log" || true
  python3 - "$n" "$OUT/$n.jsonl" <<'PY'
import json, sys
n, path = sys.argv[1:]
r = [json.loads(l) for l in open(path)]
shown = [x for x in r if x["status"] in ("tracking", "coasting")]
sure = [x for x in shown if x["confidence"] >= 0.5]
cw = [x for x in r if "crosswalk" in (x.get("rejection") or "")]
k = max(len(r), 1)
print(f"| {n} | {len(r)} | {sum(1 for x in r if x['detected']) / k:.3f} | {len(shown) / k:.3f} "
      f"| {len(sure) / k:.3f} | {len(cw)} |")
PY
done
