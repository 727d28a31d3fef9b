# Sourced by the accuracy scripts. `scored BASE SCENARIO FRAMES SEED [RUN ARGS...]`: a synthetic
# clip of SCENARIO rendered to BASE.mp4 (with BASE.camera.toml, BASE.config.toml and
# BASE.truth.jsonl beside it), run through "$BIN" with its own camera and config into the report
# BASE.jsonl, and scored against its truth into BASE.eval.json. RUN ARGS go to `lanetrack run`.
scored() {
  local base=$1 scenario=$2 frames=$3 seed=$4
  shift 4
  "$BIN" synth -o "$base.mp4" --scenario "$scenario" --frames "$frames" --seed "$seed" 2>/dev/null
  "$BIN" run "$base.mp4" --camera "$base.camera.toml" --config "$base.config.toml" \
    --no-video --quiet --report "$base.jsonl" "$@"
  "$BIN" eval --report "$base.jsonl" --truth "$base.truth.jsonl" --json "$base.eval.json" >/dev/null
}
