#!/usr/bin/env bash
# End-to-end benchmark: lanetrack against ffmpeg on the same clip, in the same run, alternating.
#   scripts/bench.sh [INPUT] [RUNS]     (defaults: ../shared/data/udacity/project_video.mp4, 3)
# Prints the median wall time and peak RSS of each command, the ratios
#   transcode: lanetrack run --no-audio   vs  ffmpeg -c:v libx264 -preset veryfast -crf 20 -an
#   decode:    lanetrack run --no-video   vs  ffmpeg -f null -
# (as speed ratios: >1 means lanetrack is faster), the decode ratio also against ffmpeg given as
# many frame threads as lanetrack's decoder takes without video (like for like), the same ratios
# of CPU time (user + sys; far less disturbed than wall time when the machine is shared), and
# lanetrack's per-stage ms/frame, and what the automatic bird's-eye view costs: the same run with
# the view it estimated saved (--save-warp on the first run) and given back (--config), against
# the run that estimates it, with the estimate's own seconds from the summary.
set -euo pipefail
cd "$(dirname "$0")/.."
IN=${1:-../shared/data/udacity/project_video.mp4}
RUNS=${2:-3}
BIN=./target/release/lanetrack
[ -x "$BIN" ] || cargo build --release --locked
[ -x /usr/bin/time ] || { echo "bench: needs GNU time (apt-get install time)" >&2; exit 1; }
CAMERA=()
[ -f assets/udacity_camera.toml ] && CAMERA=(--camera assets/udacity_camera.toml)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

declare -A TIMES RSS CPU
measure() { # name cmd...
  local name=$1; shift
  /usr/bin/time -f "%e %M %U %S" -o "$TMP/t" "$@" >/dev/null 2>"$TMP/err" || { cat "$TMP/err" >&2; exit 1; }
  read -r t m u s <"$TMP/t"
  TIMES[$name]="${TIMES[$name]:-} $t"
  CPU[$name]="${CPU[$name]:-} $(echo "$u + $s" | bc -l)"
  RSS[$name]="${RSS[$name]:-} $m"
}
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
maxof() { tr ' ' '\n' | grep -v '^$' | sort -g | tail -1; }

DEC_THREADS=$(( 2 * $(nproc) + 2 )); [ "$DEC_THREADS" -gt 16 ] && DEC_THREADS=16
[ "$(nproc)" -lt 2 ] && DEC_THREADS=1
echo "bench: $IN, $RUNS alternating runs, $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ)"
for i in $(seq "$RUNS"); do
  measure ffmpeg_transcode ffmpeg -nostdin -y -v error -i "$IN" -c:v libx264 -preset veryfast -crf 20 -an "$TMP/ff.mp4"
  measure lanetrack_run "$BIN" run "$IN" "${CAMERA[@]}" -o "$TMP/lt.mp4" --no-audio --quiet --summary "$TMP/run.json" --save-warp "$TMP/warp.toml"
  EST="${EST:-} $(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['warp'].get('estimate_s') or 0)" "$TMP/run.json")"
  # The same run with the view it estimated given back: no estimate before the first frame.
  measure lanetrack_run_saved "$BIN" run "$IN" "${CAMERA[@]}" --config "$TMP/warp.toml" -o "$TMP/lt.mp4" --no-audio --quiet
  measure ffmpeg_decode ffmpeg -nostdin -v error -i "$IN" -f null -
  measure lanetrack_no_video "$BIN" run "$IN" "${CAMERA[@]}" --no-video --quiet --summary "$TMP/novideo.json"
  # Not one of the four: ffmpeg given as many frame threads as lanetrack's decoder takes without
  # video (src/api.rs), so the decode ratio can also be read like for like.
  measure ffmpeg_decode_threads ffmpeg -nostdin -v error -threads "$DEC_THREADS" -i "$IN" -f null -
done

printf '%-20s %10s %12s %12s\n' command median_s median_cpu_s peak_rss_MB
for n in ffmpeg_transcode lanetrack_run lanetrack_run_saved ffmpeg_decode lanetrack_no_video ffmpeg_decode_threads; do
  printf '%-20s %10s %12s %12.1f\n' "$n" "$(echo "${TIMES[$n]}" | median)" "$(echo "${CPU[$n]}" | median)" "$(echo "$(echo "${RSS[$n]}" | maxof) / 1024" | bc -l)"
done
ratio() { echo "scale=3; $(echo "${TIMES[$1]}" | median) / $(echo "${TIMES[$2]}" | median)" | bc -l; }
cpu_ratio() { echo "scale=3; $(echo "${CPU[$1]}" | median) / $(echo "${CPU[$2]}" | median)" | bc -l; }
echo "speed ratio lanetrack run / ffmpeg transcode (2/1): $(ratio ffmpeg_transcode lanetrack_run) (CPU time: $(cpu_ratio ffmpeg_transcode lanetrack_run))"
echo "speed ratio lanetrack --no-video / ffmpeg decode (4/3): $(ratio ffmpeg_decode lanetrack_no_video) (CPU time: $(cpu_ratio ffmpeg_decode lanetrack_no_video))"
echo "  the same against ffmpeg -threads $DEC_THREADS (lanetrack's decoder threads without video): $(ratio ffmpeg_decode_threads lanetrack_no_video)"
est=$(echo "$EST" | median); run=$(echo "${TIMES[lanetrack_run]}" | median)
echo "automatic view: estimate median ${est} s = $(echo "scale=2; 100 * $est / $run" | bc -l) % of lanetrack run; speed ratio run estimating it / run with the saved view: $(ratio lanetrack_run_saved lanetrack_run) (1 = free) (CPU time: $(cpu_ratio lanetrack_run_saved lanetrack_run))"
for f in run novideo; do
  echo "per-stage ms/frame ($f, last run):"
  python3 -c "import json,sys; s=json.load(open(sys.argv[1])); [print(f'  {k:10s} {v[\"ms_per_frame\"]:8.2f}') for k,v in s['stages'].items()]; print(f'  fps        {s[\"fps\"]:8.1f}')" "$TMP/$f.json" 2>/dev/null || grep -o '"[a-z-]*": {[^}]*ms_per_frame[^,]*' "$TMP/$f.json"
done
