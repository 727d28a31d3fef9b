#!/usr/bin/env bash
# Output identity between two builds: runs each binary on every clip it can find (the bundled
# sample, and ../shared/data's clips when present) with no flags, and compares the per-frame
# reports byte for byte, the summaries with their timing fields removed, and the annotated
# videos frame by frame (decoded-frame MD5s, so container metadata such as the encoder's
# version string does not count).
#   scripts/identity.sh record BIN DIR    run BIN, keep its outputs in DIR
# BIN must be built with the test hooks (`cargo build --release --features test-hooks`), which
# read LANETRACK_FIXED_FPS; without them the drawn throughput figure differs between runs.
#   scripts/identity.sh compare DIR_A DIR_B
# Used for restructuring commits, which must not change a single output.
set -euo pipefail
cd "$(dirname "$0")/.."

clips() {
  echo "sample assets/sample.mp4"
  local d=../shared/data
  for f in udacity/project_video.mp4 udacity/challenge_video_first6s.mp4 \
    udacity/harder_challenge_video_first9.6s.mp4 lanelines-p1/solidWhiteRight.mp4 \
    roads/countryroad_first7s.mp4 roads/rainy_first16s.mp4 roads/seattlestreet_first17s.mp4 \
    roads/rural_india_first4s.mp4; do
    [ -f "$d/$f" ] && echo "$(basename "$f" .mp4) $d/$f"
  done
  return 0
}

record() {
  local bin=$1 out=$2
  mkdir -p "$out"
  clips | while read -r name path; do
    # The overlay's throughput figure is the one measured thing drawn on the video.
    LANETRACK_FIXED_FPS=25 "$bin" run --threads 2 "$path" -o "$out/$name.mp4" --report "$out/$name.jsonl" \
      --summary "$out/$name.summary.json" </dev/null >/dev/null 2>"$out/$name.stderr" || echo "$name: exit $?" >>"$out/exits"
    # Everything that is measured, not computed, differs between any two runs (and so does the
    # output's path).
    python3 - "$out/$name.summary.json" >"$out/$name.summary.untimed.json" <<'PY'
import json, sys
TIMED = ("fps", "seconds", "wall", "elapsed", "cpu", "rss", "ms", "latency", "time", "version",
         "busy", "output", "estimate_s")
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not any(t in k.lower() for t in TIMED)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
print(json.dumps(strip(json.load(open(sys.argv[1]))), indent=1, sort_keys=True))
PY
    ffmpeg -nostdin -v error -i "$out/$name.mp4" -map 0:v -f framemd5 - | grep -v '^#' >"$out/$name.framemd5"
    echo "recorded $name"
  done
}

compare() {
  local a=$1 b=$2 bad=0 n=0
  for f in "$a"/*.jsonl "$a"/*.summary.untimed.json "$a"/*.framemd5; do
    n=$((n + 1))
    if cmp -s "$f" "$b/$(basename "$f")"; then
      echo "same      $(basename "$f")"
    else
      echo "DIFFERENT $(basename "$f")"
      bad=1
    fi
  done
  echo "$n files compared"
  return $bad
}

case "${1:-}" in
  record) record "$2" "$3" ;;
  compare) compare "$2" "$3" ;;
  *) sed -n '2,9p' "$0"; exit 2 ;;
esac
