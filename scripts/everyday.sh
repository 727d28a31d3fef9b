#!/usr/bin/env bash
# The everyday-roads figures of docs/accuracy.md: `synth` scenarios rendered through the default
# camera and through an untuned one (1024x576, f 700 px, principal point (500, 300), k1 -0.05,
# 1.55 m up, pitched 0.06 rad down, turned 0.025 rad right), two seeds each, run with no flags
# (the automatic view), scored against their truth. "Confidently wrong": frames shown tracking at
# confidence >= 0.5 whose offset or lane width is more than 0.5 m from the truth.
#   scripts/everyday.sh [OUTDIR] [BIN]   (default: a temporary directory, target/release/lanetrack)
# Prints a Markdown table; docs/accuracy.md keeps the latest one.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-$(mktemp -d)}
BIN=${2:-./target/release/lanetrack}
[ -x "$BIN" ] || cargo build --release --locked
mkdir -p "$OUT"
cat >"$OUT/untuned.toml" <<'TOML'
version = 1
fx = 700.0
fy = 700.0
cx = 500.0
cy = 300.0
k1 = -0.05
k2 = 0.0
p1 = 0.0
p2 = 0.0
k3 = 0.0
image_width = 1024
image_height = 576
TOML

echo "| scenario | camera | seed | detected | TuSimple acc | width RMS (m) | confidently wrong |"
echo "|---|---|---|---|---|---|---|"
for sc in double-yellow curvy; do
  for cam in default untuned; do
    for seed in 7 8; do
      n="$OUT/$sc-$cam-$seed"
      mount=()
      [ "$cam" = untuned ] && mount=(--camera "$OUT/untuned.toml" --camera-height 1.55
        --camera-pitch 0.06 --camera-yaw 0.025)
      "$BIN" synth "${mount[@]}" --scenario "$sc" --seed "$seed" --frames 184 -o "$n.mp4" >/dev/null 2>&1
      "$BIN" run "$n.mp4" --no-video --quiet --report "$n.jsonl"
      "$BIN" eval --report "$n.jsonl" --truth "$n.truth.jsonl" --json "$n.eval.json" >/dev/null
      python3 - "$sc" "$cam" "$seed" "$n" <<'PY'
import json, sys
sc, cam, seed, n = sys.argv[1:]
e = json.load(open(n + ".eval.json"))
report = [json.loads(l) for l in open(n + ".jsonl")]
truth = [json.loads(l) for l in open(n + ".truth.jsonl")]
def off(r, t, k):
    return r.get(k) is None or abs(r[k] - t[k]) > 0.5
wrong = sum(1 for r, t in zip(report, truth)
            if r.get("status") == "tracking" and (r.get("confidence") or 0) >= 0.5
            and (off(r, t, "offset_m") or off(r, t, "lane_width_m")))
print(f"| {sc} | {cam} | {seed} | {e['detection_rate']:.3f} | {e['tusimple']['accuracy']:.3f} "
      f"| {e['lane_width_rms_m']:.3f} | {wrong} |")
PY
    done
  done
done
