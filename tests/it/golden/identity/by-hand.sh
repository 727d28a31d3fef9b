#!/usr/bin/env bash
# The identity cases of tests/it/identity.rs by hand, with any lanetrack binary, for checking the
# fixtures independently of the test's own code (see README.md beside this file).
#   by-hand.sh BINARY OUTDIR [sample|project|all]
# Writes OUTDIR/<case>.{jsonl,csv,summary.json,mp4,framemd5} and prints, in `sha256sum` format,
# the hashes hashes.txt holds: reports as written, frame lists without their '#' header lines.
set -euo pipefail
bin=$(realpath "$1")
out=$2
which=${3:-all}
repo=$(realpath "$(dirname "$0")/../../../..")
data="$repo/../shared/data/udacity/project_video.mp4"
mkdir -p "$out"
cd "$out"
export LANETRACK_FIXED_FPS=25
# Lossless video (--crf 0 on every run that writes one): the frames are the drawn ones.
run() { "$bin" run --threads 2 -q "$@"; }
frames() { ffmpeg -v error -nostdin -i "$1.mp4" -map 0:v -f framemd5 - | grep -v '^#' >"$1.framemd5"; }
if [ "$which" != project ]; then
  run -o sample.mp4 --crf 0 --report sample.jsonl --summary sample.summary.json
  frames sample
  run --detector hough -o sample-hough.mp4 --crf 0 --report sample-hough.jsonl --summary sample-hough.summary.json
  frames sample-hough
  run --no-video --report sample-csv.csv --summary sample-csv.summary.json
  sha256sum sample.jsonl sample.framemd5 sample-hough.jsonl sample-hough.framemd5 sample-csv.csv
fi
if [ "$which" != sample ]; then
  run "$data" --camera "$repo/assets/udacity_camera.toml" -o project-camera.mp4 --crf 0 \
    --report project-camera.jsonl --summary project-camera.summary.json
  frames project-camera
  run "$data" -o project-nocamera.mp4 --crf 0 --report project-nocamera.jsonl --summary project-nocamera.summary.json
  frames project-nocamera
  sha256sum project-camera.jsonl project-camera.framemd5 project-nocamera.jsonl project-nocamera.framemd5
fi
