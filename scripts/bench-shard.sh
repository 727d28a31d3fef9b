#!/usr/bin/env bash
# What sharding costs per file: a 100-file manifest of 1-frame clips, run whole (--inputs-from),
# as one shard of one (--shard 0/1: the shard is resolved and every input keyed, then all kept),
# and split in four shards run one after the other (--shard I/4), against the same 100 files
# given as a directory (no manifest, no shard). Runs alternate, ROUNDS times each; the medians of
# wall time and of CPU time (user + sys, GNU time: less disturbed by other load on a shared
# machine) and their differences per file against the directory run are printed.
#
#   scripts/bench-shard.sh [ROUNDS]     (default 5; needs target/release/lanetrack and ffmpeg)
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-5}
BIN=target/release/lanetrack
[ -x "$BIN" ] || { echo "bench-shard: build first: cargo build --release" >&2; exit 2; }
[ -x /usr/bin/time ] || { echo "bench-shard: needs GNU time (apt-get install time)" >&2; exit 2; }
WORK=$(mktemp -d "${TMPDIR:-/tmp}/lanetrack-bench-shard.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$WORK/clips"
ffmpeg -v error -i assets/sample.mp4 -frames:v 1 -an -c:v libx264 -preset ultrafast "$WORK/clips/f000.mp4"
for i in $(seq 1 99); do cp "$WORK/clips/f000.mp4" "$WORK/clips/f$(printf %03d "$i").mp4"; done
ls "$WORK"/clips/*.mp4 >"$WORK/manifest.txt"
COMMON=(--quiet --no-video --jobs 1 --threads 1)

variant() { # variant NAME: one run of that variant into a fresh output directory
  local out="$WORK/out-$1"
  rm -rf "$out"
  case $1 in
    dir) "$BIN" run "$WORK/clips" -o "$out" "${COMMON[@]}" ;;
    manifest) "$BIN" run --inputs-from "$WORK/manifest.txt" -o "$out" "${COMMON[@]}" ;;
    shard1) "$BIN" run --inputs-from "$WORK/manifest.txt" -o "$out" --shard 0/1 "${COMMON[@]}" ;;
    shard4) for s in 0 1 2 3; do
        "$BIN" run --inputs-from "$WORK/manifest.txt" -o "$out" --shard "$s/4" "${COMMON[@]}"
      done ;;
  esac
}

VARIANTS=(dir manifest shard1 shard4)
declare -A WALL CPU
export -f variant
export WORK BIN
for ((r = 1; r <= ROUNDS; r++)); do
  for v in "${VARIANTS[@]}"; do
    # GNU time counts the CPU time of every process the variant starts.
    /usr/bin/time -f "%e %U %S" -o "$WORK/time" bash -c "COMMON=(${COMMON[*]}); variant $v"
    read -r e u s <"$WORK/time"
    WALL[$v]+="$(echo "$e * 1000 / 1" | bc) "
    CPU[$v]+="$(echo "($u + $s) * 1000 / 1" | bc) "
    n=$(ls "$WORK/out-$v"/*.summary.json | wc -l)
    [ "$n" -eq 100 ] || { echo "bench-shard: $v wrote $n summaries, not 100" >&2; exit 1; }
  done
done
median() { tr ' ' '\n' | grep . | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
wall0=$(echo "${WALL[dir]}" | median)
cpu0=$(echo "${CPU[dir]}" | median)
printf '%-9s %9s %9s %12s %12s   %s\n' variant "wall ms" "CPU ms" "wall/file" "CPU/file" \
  "all runs: wall ms | CPU ms"
for v in "${VARIANTS[@]}"; do
  w=$(echo "${WALL[$v]}" | median)
  c=$(echo "${CPU[$v]}" | median)
  printf '%-9s %9d %9d %+12.2f %+12.2f   %s| %s\n' "$v" "$w" "$c" \
    "$(echo "($w - $wall0) / 100" | bc -l)" "$(echo "($c - $cpu0) / 100" | bc -l)" \
    "${WALL[$v]}" "${CPU[$v]}"
done
echo "(wall/file, CPU/file: the median's difference from the dir run, per file, in ms)"
