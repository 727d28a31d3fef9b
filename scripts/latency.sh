#!/usr/bin/env bash
# Live latency benchmark: a 720p25 file played as a camera would send it (--realtime), numbers
# only, the report on standard output, as a program reading departures live would run it.
#   scripts/latency.sh [SECONDS] [INPUT]
# SECONDS (default 60) of INPUT (default ../shared/data/udacity/project_video.mp4, else the
# bundled sample; looped with the ffmpeg CLI, without re-encoding, to make the length) into
# ${BENCH_DIR:-${TMPDIR:-/tmp}/lanetrack-bench}. Prints the summary's latency from a frame's
# arrival to its report line (median, p99, max), the frames dropped, the peak RSS (GNU time)
# and the resident memory sampled every 5 s (first, middle and last sample: flat means no
# growth with the length), and the load average.
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
IN=${2:-../shared/data/udacity/project_video.mp4}
[ -f "$IN" ] || IN=assets/sample.mp4
BIN=${BIN:-./target/release/lanetrack}
[ -x "$BIN" ] || cargo build --release --locked
[ -x /usr/bin/time ] || { echo "latency: needs GNU time (apt-get install time)" >&2; exit 1; }
DIR=${BENCH_DIR:-${TMPDIR:-/tmp}/lanetrack-bench}
mkdir -p "$DIR"
CLIP="$DIR/latency-$(basename "${IN%.*}")-${SECS}s.mp4"
if [ ! -f "$CLIP" ]; then
  ffmpeg -v error -nostdin -stream_loop -1 -i "$IN" -t "$SECS" -an -c copy "$CLIP"
fi
SUMMARY="$DIR/latency.summary.json"
RSS_LOG="$DIR/latency.rss"
: > "$RSS_LOG"
/usr/bin/time -o "$DIR/latency.time" -f '%M %e' \
  "$BIN" run "$CLIP" --realtime --no-video --report - --summary "$SUMMARY" --quiet > /dev/null &
TIME_PID=$!
# The run itself is GNU time's child: sample its resident memory while it goes.
sleep 1
RUN_PID=$(pgrep -P "$TIME_PID" | head -1 || true)
while kill -0 "$TIME_PID" 2> /dev/null; do
  if [ -n "$RUN_PID" ] && [ -r "/proc/$RUN_PID/status" ]; then
    awk '/^VmRSS:/ { print $2 }' "/proc/$RUN_PID/status" >> "$RSS_LOG" || true
  fi
  sleep 5
done
wait "$TIME_PID"
read -r PEAK_KB WALL < "$DIR/latency.time"
python3 - "$SUMMARY" "$PEAK_KB" "$WALL" "$RSS_LOG" "$CLIP" << 'PY'
import json, sys
s = json.load(open(sys.argv[1]))
peak_kb, wall, clip = int(sys.argv[2]), float(sys.argv[3]), sys.argv[5]
rss = [int(l) for l in open(sys.argv[4]) if l.strip()]
lat, live = s["latency"], s.get("live") or {}
print(f"input: {clip} ({s['width']}x{s['height']}, {s['frames'] + live.get('dropped', 0)} frames)")
print(f"latency arrival -> report line: median {lat['median_ms']:.1f} ms, "
      f"p99 {lat['p99_ms']:.1f} ms, max {lat['max_ms']:.1f} ms over {lat['frames']} frames")
print(f"dropped: {live.get('dropped', 0)}; wall {wall:.1f} s; peak RSS {peak_kb / 1024:.1f} MB")
if rss:
    mid = rss[len(rss) // 2]
    print(f"RSS every 5 s: first {rss[0] / 1024:.1f} MB, middle {mid / 1024:.1f} MB, "
          f"last {rss[-1] / 1024:.1f} MB ({len(rss)} samples)")
PY
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
