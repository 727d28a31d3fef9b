#!/usr/bin/env bash
# End-to-end benchmark: lanetrack against ffmpeg on the same clip, in the same run, alternating.
#   scripts/bench.sh [INPUT] [RUNS]     one clip (defaults: ../shared/data/udacity/project_video.mp4, 3)
#   scripts/bench.sh --all [RUNS]       every figure of docs/benchmarks.md's table: 720p (the
#                                       project video), 1080p at 25 and 60 fps and 2160p (4K), the
#                                       larger clips made from the project video with the ffmpeg
#                                       CLI into $BENCH_DIR (default: ${TMPDIR:-/tmp}/lanetrack-bench),
#                                       a keyframe every $GOP_S seconds (default 1)
#   ONLY="720p25 2160p25" scripts/bench.sh --all [RUNS]    only those clips of --all
#   UNDISTORTED=0 ...                   leave out the `--view undistorted` runs
#   LONG=1 ...                          --all's larger clips dashcam-file long (60/30/20 s)
# Prints, per clip, the median wall time, median CPU time (user + sys; far less disturbed than
# wall time when the machine is shared) and peak RSS (GNU time) of each command, and the ratios
#   transcode: lanetrack run --no-audio   vs  ffmpeg -c:v libx264 -preset veryfast -crf 20 -an
#   decode:    lanetrack run --no-video   vs  ffmpeg -f null -
# (as speed ratios: >1 means lanetrack is faster; memory as lanetrack / ffmpeg), the decode ratio
# also against ffmpeg given as many frame threads as lanetrack's decoder takes without video
# (like for like), lanetrack's `--view undistorted` against the default view, and lanetrack's
# per-stage ms/frame. Ends with one summary table over all clips, and the load average. The
# automatic bird's-eye view's cost: the same run with the view it estimated saved (--save-warp)
# and given back (--config), against the run that estimates it, with the estimate's seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
ALL=0
if [ "${1:-}" = "--all" ]; then ALL=1; shift; RUNS=${1:-3}; else IN=${1:-../shared/data/udacity/project_video.mp4}; RUNS=${2:-3}; fi
PROJECT=../shared/data/udacity/project_video.mp4
BIN=${BIN:-./target/release/lanetrack}
[ -x "$BIN" ] || cargo build --release --locked
[ -x /usr/bin/time ] || { echo "bench: needs GNU time (apt-get install time)" >&2; exit 1; }
CAMERA=()
[ -f assets/udacity_camera.toml ] && CAMERA=(--camera assets/udacity_camera.toml)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

# The larger clips, made once: scaled (bicubic) and, for 60 fps, frames repeated by the fps
# filter, encoded as a dashcam would (H.264, a keyframe every GOP_S seconds, default 1: the
# clips in ../shared/data have one every 0.5-0.6 s; GOP_S=10 gives x264's default of 250
# frames, one keyframe in these clips, the automatic view's worst case). Short, so one round
# stays minutes long at 4K on a shared 2-core machine; peak memory is reached within the first
# second (x264's look-ahead).
BENCH_DIR=${BENCH_DIR:-${TMPDIR:-/tmp}/lanetrack-bench}
GOP_S=${GOP_S:-1}
make_clip() { # name seconds filter fps
  local out="$BENCH_DIR/$1-gop${GOP_S}s.mp4"
  if [ ! -s "$out" ]; then
    mkdir -p "$BENCH_DIR"
    echo "bench: making $out" >&2
    ffmpeg -nostdin -y -v error -i "$PROJECT" -t "$2" -vf "$3" -c:v libx264 -preset veryfast -crf 18 \
      -g "$(( $4 * GOP_S ))" -keyint_min "$(( $4 * GOP_S ))" -sc_threshold 0 -an "$out.tmp.mp4"
    mv "$out.tmp.mp4" "$out"
  fi
  echo "$out"
}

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
# "n/a" for a command left out (UNDISTORTED=0 records it as 0).
div() { if [ "$(echo "$2 == 0" | bc -l)" = 1 ]; then echo n/a; else echo "scale=3; $1 / $2" | bc -l; fi; }
ratio() { div "$(echo "${TIMES[$1]}" | median)" "$(echo "${TIMES[$2]}" | median)"; }
cpu_ratio() { div "$(echo "${CPU[$1]}" | median)" "$(echo "${CPU[$2]}" | median)"; }
rss_mb() { echo "scale=1; $(echo "${RSS[$1]}" | maxof) / 1024" | bc -l; }
rss_ratio() { echo "scale=3; $(echo "${RSS[$1]}" | maxof) / $(echo "${RSS[$2]}" | maxof)" | bc -l; }

DEC_THREADS=$(( 2 * $(nproc) + 2 )); [ "$DEC_THREADS" -gt 16 ] && DEC_THREADS=16
[ "$(nproc)" -lt 2 ] && DEC_THREADS=1
SUMMARY=()

bench_clip() { # label input
  local label=$1 in=$2
  if [ -n "${ONLY:-}" ] && [[ " $ONLY " != *" ${label%%,*} "* ]]; then return; fi
  TIMES=(); RSS=(); CPU=(); EST=""
  echo "bench: $label: $in, $RUNS alternating runs, $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ), load $(cut -d' ' -f1-3 /proc/loadavg)"
  for _ in $(seq "$RUNS"); do
    measure ffmpeg_transcode ffmpeg -nostdin -y -v error -i "$in" -c:v libx264 -preset veryfast -crf 20 -an "$TMP/ff.mp4"
    measure lanetrack_run "$BIN" run "$in" "${CAMERA[@]}" -o "$TMP/lt.mp4" --no-audio --quiet --summary "$TMP/run.json" --save-warp "$TMP/warp.toml"
    EST="${EST:-} $(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['warp'].get('estimate_s') or 0)" "$TMP/run.json")"
    # The same run with the view it estimated given back: no estimate before the first frame.
    measure lanetrack_run_saved "$BIN" run "$in" "${CAMERA[@]}" --config "$TMP/warp.toml" -o "$TMP/lt.mp4" --no-audio --quiet
    measure ffmpeg_decode ffmpeg -nostdin -v error -i "$in" -f null -
    measure lanetrack_no_video "$BIN" run "$in" "${CAMERA[@]}" --no-video --quiet --summary "$TMP/novideo.json"
    # Not one of the four: ffmpeg given as many frame threads as lanetrack's decoder takes
    # without video (src/api.rs), so the decode ratio can also be read like for like.
    measure ffmpeg_decode_threads ffmpeg -nostdin -v error -threads "$DEC_THREADS" -i "$in" -f null -
    # The other view: the full-frame lens correction the default view skips.
    [ "${UNDISTORTED:-1}" = 1 ] && measure lanetrack_undistorted "$BIN" run "$in" "${CAMERA[@]}" --view undistorted -o "$TMP/ltu.mp4" --no-audio --quiet
  done
  printf '%-22s %10s %12s %12s\n' command median_s median_cpu_s peak_rss_MB
  [ "${UNDISTORTED:-1}" = 1 ] || { TIMES[lanetrack_undistorted]=0; CPU[lanetrack_undistorted]=0; RSS[lanetrack_undistorted]=0; }
  for n in ffmpeg_transcode lanetrack_run lanetrack_run_saved ffmpeg_decode lanetrack_no_video ffmpeg_decode_threads lanetrack_undistorted; do
    printf '%-22s %10s %12s %12.1f\n' "$n" "$(echo "${TIMES[$n]}" | median)" "$(echo "${CPU[$n]}" | median)" "$(rss_mb "$n")"
  done
  echo "speed ratio lanetrack run / ffmpeg transcode (2/1): $(ratio ffmpeg_transcode lanetrack_run) (CPU time: $(cpu_ratio ffmpeg_transcode lanetrack_run)); peak RSS ratio $(rss_ratio lanetrack_run ffmpeg_transcode)"
  echo "speed ratio lanetrack --no-video / ffmpeg decode (4/3): $(ratio ffmpeg_decode lanetrack_no_video) (CPU time: $(cpu_ratio ffmpeg_decode lanetrack_no_video))"
  echo "  the same against ffmpeg -threads $DEC_THREADS (lanetrack's decoder threads without video): $(ratio ffmpeg_decode_threads lanetrack_no_video)"
  echo "speed ratio --view undistorted / ffmpeg transcode: $(ratio ffmpeg_transcode lanetrack_undistorted) (CPU time: $(cpu_ratio ffmpeg_transcode lanetrack_undistorted))"
  est=$(echo "$EST" | median); run=$(echo "${TIMES[lanetrack_run]}" | median)
  echo "automatic view: estimate median ${est} s = $(echo "scale=2; 100 * $est / $run" | bc -l) % of lanetrack run; speed ratio run estimating it / run with the saved view: $(ratio lanetrack_run_saved lanetrack_run) (1 = free) (CPU time: $(cpu_ratio lanetrack_run_saved lanetrack_run))"
  for f in run novideo; do
    echo "per-stage ms/frame ($f, last run):"
    # (No backslashes inside the f-strings: Python before 3.12 refuses them.)
    python3 -c "import json,sys; s=json.load(open(sys.argv[1])); [print('  %-10s %8.2f' % (k, v['ms_per_frame'])) for k,v in s['stages'].items()]; print('  fps        %8.1f' % s['fps'])" "$TMP/$f.json"
  done
  SUMMARY+=("$(printf '| %s | %s | %s | %s | %s | %s | %s / %s | %s | %s | %s / %s |' "$label" \
    "$(ratio ffmpeg_transcode lanetrack_run)" "$(cpu_ratio ffmpeg_transcode lanetrack_run)" \
    "$(ratio ffmpeg_transcode lanetrack_run_saved)" "$(echo "scale=1; 100 * $est / $run" | bc -l) %" \
    "$(ratio ffmpeg_decode lanetrack_no_video)" "$(rss_mb lanetrack_run)" "$(rss_mb ffmpeg_transcode)" \
    "$(rss_mb lanetrack_no_video)" "$(ratio ffmpeg_transcode lanetrack_undistorted)" "$(rss_mb lanetrack_undistorted)" "$(rss_mb ffmpeg_transcode)")")
}

if [ "$ALL" = 1 ]; then
  bench_clip "720p25, 50 s" "$PROJECT"
  # LONG=1: the larger clips as long as a dashcam's files (a minute at 1080p, 20 s at 4K), so
  # the view's estimate, a cost per file, weighs as it does there; the short ones (default)
  # keep a round of --all within minutes.
  if [ "${LONG:-0}" = 1 ]; then L1=60 L2=30 L3=20; else L1=10 L2=5 L3=4; fi
  bench_clip "1080p25, $L1 s" "$(make_clip "1080p25-${L1}s" "$L1" scale=1920:1080:flags=bicubic 25)"
  bench_clip "1080p60, $L2 s" "$(make_clip "1080p60-${L2}s" "$L2" scale=1920:1080:flags=bicubic,fps=60 60)"
  bench_clip "2160p25, $L3 s" "$(make_clip "2160p25-${L3}s" "$L3" scale=3840:2160:flags=bicubic 25)"
else
  bench_clip "$(basename "$IN")" "$IN"
fi
echo
echo "| clip | run / transcode, speed | CPU | the same with the view given (--config) | the view's estimate, share of the run | --no-video / decode, speed | peak RSS run / transcode (MB) | --no-video peak RSS (MB) | undistorted view / transcode, speed | its peak RSS / transcode (MB) |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
printf '%s\n' "${SUMMARY[@]}"
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
