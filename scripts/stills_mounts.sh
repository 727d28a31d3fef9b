#!/usr/bin/env bash
# The still-picture benchmarks with no set-up, on synthetic mounts and lenses nobody tuned for:
# for each mount of the automatic-view grid (scripts/autowarp_mounts.sh `full`: 1920x1080,
# 960x540, 1280x720 x focal 800/1200/1600 px x height 1.1/1.8 m x pitch -0.08/0 rad x yaw
# -0.03/+0.03 rad, 72 mounts) `lanetrack synth` writes a TuSimple set (FRAMES stills of
# `gentle`, one every 1/FPS s) and a CULane set of the same pictures, and `lanetrack eval`
# scores both with no --camera and no --config (the set's view estimated from its pictures).
#   scripts/stills_mounts.sh [OUTDIR] [FRAMES] [FPS] [GRID]
# GRID `full` (default) or `quick` (the three mounts tests/it/benchmarks.rs checks).
# Prints a Markdown table per mount and the worst of each column (docs/accuracy.md keeps them).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-./target/release/lanetrack}
[ -x "$BIN" ] || cargo build --release --locked
OUT=${1:-$(mktemp -d)}
FRAMES=${2:-20}
FPS=${3:-10}
GRID=${4:-full}
THREADS=${THREADS:-2}
mkdir -p "$OUT"

echo "| mount (gentle, $FRAMES stills at $FPS fps, no flags) | view of the set | TuSimple accuracy | FP | FN | CULane F1 |"
echo "|---|---|---|---|---|---|"

# mount SIZE F H PITCH YAW: render the stills, score them with no flags.
mount() {
  local size=$1 f=$2 h=$3 p=$4 y=$5
  local w=${size%x*} ht=${size#*x}
  local name="s_${size}_f${f}_h${h}_p${p}_y${y}"
  cat >"$OUT/$name.cam.toml" <<CAM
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
CAM
  local flags=(--scenario gentle --frames "$FRAMES" --fps "$FPS" --seed 1 --camera "$OUT/$name.cam.toml"
    --camera-height "$h" --camera-pitch "$p" --camera-yaw "$y")
  [ -f "$OUT/$name/label_data.json" ] || "$BIN" synth --tusimple "$OUT/$name" "${flags[@]}" 2>/dev/null
  "$BIN" eval --tusimple "$OUT/$name/label_data.json" --images "$OUT/$name" --threads "$THREADS" -q \
    --json "$OUT/$name.tusimple.json" >/dev/null
  local culane="n/a"
  if "$BIN" synth --help | grep -q -- --culane; then
    [ -f "$OUT/$name.culane/list/test.txt" ] || "$BIN" synth --culane "$OUT/$name.culane" "${flags[@]}" 2>/dev/null
    "$BIN" eval --culane "$OUT/$name.culane/list/test.txt" --images "$OUT/$name.culane" --threads "$THREADS" -q \
      --json "$OUT/$name.culane.json" >/dev/null
    culane=$(python3 -c "import json,sys; print(f\"{json.load(open(sys.argv[1]))['culane']['f1']:.3f}\")" "$OUT/$name.culane.json")
  fi
  python3 - "$size, f $f, $h m, pitch $p, yaw $y" "$OUT/$name.tusimple.json" "$culane" <<'PY'
import json, sys
label, e, culane = sys.argv[1], json.load(open(sys.argv[2])), sys.argv[3]
t = e["tusimple"]
v = (e.get("views") or [{}])[0]
vp = v.get("vanishing_point")
view = f"({vp[0]:.0f}, {vp[1]:.0f}), {v['view_length_m']:.1f} m" if vp else f"none: {v.get('error')}"
print(f"| {label} | {view} | {t['accuracy']:.3f} | {t['fp']:.3f} | {t['fn']:.3f} | {culane} |")
PY
}

if [ "$GRID" = quick ]; then
  mount 960x540 800 1.1 0 -0.03
  mount 1280x720 1200 1.8 0 0.03
  mount 1920x1080 1600 1.1 0 0.03
else
  for size in 1920x1080 960x540 1280x720; do
    for f in 800 1200 1600; do for h in 1.1 1.8; do for p in -0.08 0; do for y in -0.03 0.03; do
      mount "$size" "$f" "$h" "$p" "$y"
    done; done; done; done
  done
fi | tee "$OUT/table.md"
python3 - "$OUT/table.md" <<'PY'
import sys
rows = [l.split("|")[1:-1] for l in open(sys.argv[1]) if l.startswith("| ") and "mount" not in l]
acc = [float(r[2]) for r in rows]; fp = [float(r[3]) for r in rows]
f1 = [float(r[5]) for r in rows if r[5].strip() != "n/a"]
print(f"\nmounts {len(rows)}: accuracy >= 0.95 on {sum(a >= 0.95 for a in acc)}, lowest {min(acc):.3f}; "
      f"FP <= 0.05 on {sum(f <= 0.05 for f in fp)}, highest {max(fp):.3f}"
      + (f"; CULane F1 >= 0.95 on {sum(f >= 0.95 for f in f1)}, lowest {min(f1):.3f}" if f1 else ""))
PY
