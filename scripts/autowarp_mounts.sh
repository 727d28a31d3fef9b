#!/usr/bin/env bash
# The automatic bird's-eye view on synthetic mounts and lenses nobody tuned for:
# each clip is rendered by `lanetrack synth` through a distortion-free pinhole camera of the
# given size and focal length, mounted at the given height, pitch and yaw, and processed with no
# flags at all (no --camera, no --config: the view is estimated, the focal length assumed from
# the 60° default field of view), then scored by `lanetrack eval`.
#   scripts/autowarp_mounts.sh [OUTDIR] [FRAMES] [GRID]
# GRID `full` (default): 1920x1080, 960x540, 1280x720 x focal 800/1200/1600 px x height 1.1/1.8 m
# x pitch -0.08/0 rad x yaw -0.03/+0.03 rad (72 clips); `corners`: the eight extreme mounts at
# each size with focal 800 and 1600 alternating (24 clips); `quick`: the three mounts
# tests/it/autowarp.rs checks. Scenario `gentle` (a 600 m bend),
# seed 1. Then what no camera model costs: the default synthetic camera (Udacity intrinsics and
# lens distortion) with --camera and without, both with the automatic view, against the exact
# warp `synth` writes.
# Prints Markdown tables (docs/accuracy.md keeps the latest). With REUSE=1, a clip already in
# OUTDIR from an earlier run (same mount, with FRAMES frames of truth) is not rendered again:
# `synth` is deterministic and most of the time, so a new build is scored on the same clips.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=./target/release/lanetrack
[ -x "$BIN" ] || cargo build --release --locked
OUT=${1:-$(mktemp -d)}
FRAMES=${2:-150}
GRID=${3:-full}
mkdir -p "$OUT"

row() { # label eval.json summary.json
  python3 - "$@" <<'PY'
import json, sys
label, e, s = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
w = s.get("warp") or {}
f = lambda v, d=3: "n/a" if v is None else f"{v:.{d}f}"
width = None if e["lane_width_rms_m"] is None else e["lane_width_rms_m"] / 3.7
vp = w.get("vanishing_point")
vp = f"({vp[0]:.0f}, {vp[1]:.0f})" if vp else "none"
ok = (width is not None and width <= 0.05 and (e["offset_rms_m"] or 9) <= 0.10
      and (e["radius_rel_err_median"] if e["radius_rel_err_median"] is not None else 9) <= 0.15)
print(f"| {label} | {w.get('source')} | {vp} | {f(w.get('view_length_m'), 1)} m ({w.get('length_from')}) "
      f"| {f(e['detection_rate'])} | {f(width)} | {f(e['offset_rms_m'])} | {f(e['radius_rel_err_median'])} | {'yes' if ok else 'NO'} |")
PY
}

header() {
  echo "| $1 | view | vanishing point | view length | detection | lane width RMS / 3.7 m | offset RMS (m) | radius rel. err (median) | within 5 % / 10 cm / 15 % |"
  echo "|---|---|---|---|---|---|---|---|---|"
}

# clip SIZE F H PITCH YAW: render, run with no flags, score.
clip() {
  local size=$1 f=$2 h=$3 p=$4 y=$5
  local w=${size%x*} ht=${size#*x}
  local name="m_${size}_f${f}_h${h}_p${p}_y${y}"
  cat >"$OUT/$name.cam.toml" <<EOF
version = 1
fx = $f
fy = $f
cx = $(echo "$w / 2" | bc -l)
cy = $(echo "$ht / 2" | bc -l)
k1 = 0.0
k2 = 0.0
p1 = 0.0
p2 = 0.0
k3 = 0.0
image_width = $w
image_height = $ht
EOF
  if [ "${REUSE:-0}" = 1 ] && [ -f "$OUT/$name.mp4" ] \
    && [ "$(wc -l <"$OUT/$name.truth.jsonl" 2>/dev/null || echo 0)" -eq "$FRAMES" ]; then
    :
  else
    "$BIN" synth -o "$OUT/$name.mp4" --scenario gentle --frames "$FRAMES" --seed 1 --camera "$OUT/$name.cam.toml" \
      --camera-height "$h" --camera-pitch "$p" --camera-yaw "$y" 2>/dev/null
  fi
  "$BIN" run "$OUT/$name.mp4" --no-video --quiet --report "$OUT/$name.jsonl" --summary "$OUT/$name.summary.json"
  "$BIN" eval --report "$OUT/$name.jsonl" --truth "$OUT/$name.truth.jsonl" --json "$OUT/$name.eval.json" >/dev/null
  row "$size, f $f, $h m, pitch $p, yaw $y" "$OUT/$name.eval.json" "$OUT/$name.summary.json"
}

header "mount (gentle, $FRAMES frames, no flags)"
if [ "$GRID" = quick ]; then
  clip 1920x1080 1600 1.1 0 0.03
  clip 960x540 800 1.8 -0.08 -0.03
  clip 1280x720 1200 1.5 -0.04 0.02
else
for size in 1920x1080 960x540 1280x720; do
  if [ "$GRID" = corners ]; then
    i=0
    for h in 1.1 1.8; do for p in -0.08 0; do for y in -0.03 0.03; do
      f=$([ $((i % 2)) -eq 0 ] && echo 800 || echo 1600); i=$((i + 1))
      clip "$size" "$f" "$h" "$p" "$y"
    done; done; done
  else
    for f in 800 1200 1600; do for h in 1.1 1.8; do for p in -0.08 0; do for y in -0.03 0.03; do
      clip "$size" "$f" "$h" "$p" "$y"
    done; done; done; done
  fi
done
fi

echo
header "default synthetic camera (Udacity lens), gentle, $FRAMES frames"
"$BIN" synth -o "$OUT/lens.mp4" --scenario gentle --frames "$FRAMES" --seed 1 2>/dev/null
for mode in exact camera none; do
  case $mode in
    exact) flags=(--camera "$OUT/lens.camera.toml" --config "$OUT/lens.config.toml"); label="--camera and the exact warp (the baseline)";;
    camera) flags=(--camera "$OUT/lens.camera.toml"); label="--camera, automatic view";;
    none) flags=(); label="no flags: 60° assumed, no distortion";;
  esac
  "$BIN" run "$OUT/lens.mp4" "${flags[@]}" --no-video --quiet --report "$OUT/lens.$mode.jsonl" --summary "$OUT/lens.$mode.summary.json"
  "$BIN" eval --report "$OUT/lens.$mode.jsonl" --truth "$OUT/lens.truth.jsonl" --json "$OUT/lens.$mode.eval.json" >/dev/null
  row "$label" "$OUT/lens.$mode.eval.json" "$OUT/lens.$mode.summary.json"
done
