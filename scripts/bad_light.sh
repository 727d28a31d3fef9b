#!/usr/bin/env bash
# The bad-light table of docs/accuracy.md: Udacity's eight stills darkened and shaded
# with the ffmpeg CLI, then examples/bad_light.rs on each case with the default config and with
# every light-adaptation step off.
#   scripts/bad_light.sh [OUTDIR]   (default: a temporary directory)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-$(mktemp -d)}
mkdir -p "$OUT"
shade() { # ffmpeg geq multiplying every channel by $2 where the expression $1 holds
  echo "geq=r='r(X,Y)*if($1,$2,1)':g='g(X,Y)*if($1,$2,1)':b='b(X,Y)*if($1,$2,1)'"
}
night="lutrgb=r='pow(val/255,1.8)*127':g='pow(val/255,1.8)*127':b='pow(val/255,1.8)*127'"
for f in straight_lines1 straight_lines2 test1 test2 test3 test4 test5 test6; do
  src=assets/test_images/$f.jpg
  cp "$src" "$OUT/orig_$f.jpg"
  ffmpeg -loglevel error -y -i "$src" -vf "lutrgb=r=val*0.3:g=val*0.3:b=val*0.3" -q:v 2 "$OUT/dusk_$f.jpg"
  ffmpeg -loglevel error -y -i "$src" -vf "$night" -q:v 2 "$OUT/night_$f.jpg"
  ffmpeg -loglevel error -y -i "$src" -vf "$(shade 'lt(X,W/2)' 0.35)" -q:v 2 "$OUT/half_$f.jpg"
  ffmpeg -loglevel error -y -i "$src" -vf "$(shade 'between(Y,560,640)' 0.35)" -q:v 2 "$OUT/band_$f.jpg"
  ffmpeg -loglevel error -y -i "$src" -vf "$(shade 'lt(mod(X+Y,160),80)' 0.4)" -q:v 2 "$OUT/stripes_$f.jpg"
done
: > "$OUT/default.toml"
printf '[masks]\ngamma = "off"\ndehaze = "off"\nclahe = "off"\npercentile_thresholds = "off"\n' > "$OUT/off.toml"
cargo build --release --locked --example bad_light
for cfg in default off; do
  echo "light adaptation: $cfg"
  echo "| case | straight_lines1 straight_lines2 test1 test2 test3 test4 test5 test6 (largest error, px) |"
  echo "|---|---|"
  ./target/release/examples/bad_light "$OUT" "$OUT/$cfg.toml" orig dusk night half band stripes
  echo
done
