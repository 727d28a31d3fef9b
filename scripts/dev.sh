#!/usr/bin/env bash
# One entry point for people and CI: installs what is missing, then runs, tests or benchmarks.
#   scripts/dev.sh setup   install Debian packages (FFmpeg libraries, clang, pkg-config) if missing
#   scripts/dev.sh run     setup, build, process the bundled sample clip, print the output's path
#   scripts/dev.sh test    setup, check formatting and lints (rustfmt, clippy), check that the lane
#                          core builds and tests without FFmpeg, run the whole test suite of
#                          every crate (with --features s3), then the scale-out integration test
#                          (scripts/it-scale.sh: Slurm and S3 on loopback)
#   scripts/dev.sh setup-scale  install what scripts/it-scale.sh needs if missing: Debian's
#                          slurm-wlm and munge, moto's S3 server in a venv kept between runs
#   scripts/dev.sh bench   setup, build, end-to-end benchmark against ffmpeg (scripts/bench.sh)
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian/Ubuntu packages the build and the tests need: FFmpeg's libraries and headers for
# ffmpeg-next, libclang for its bindgen, pkg-config to find them, the ffmpeg CLI for tests.
PACKAGES=(ffmpeg libavcodec-dev libavformat-dev libavutil-dev libswscale-dev libclang-dev clang pkg-config)

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

setup() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}" >&2
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
  if ! command -v cargo >/dev/null 2>&1; then
    [ -f "$HOME/.cargo/env" ] && . "$HOME/.cargo/env"
  fi
  if ! command -v cargo >/dev/null 2>&1; then
    echo "setup: no Rust toolchain found; installing rustup from Debian's packages" >&2
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq rustup >/dev/null
    rustup default stable
  fi
}

# rustfmt and clippy for `test`: rustup's components, added when the toolchain lacks them.
lint_tools() {
  local c
  for c in rustfmt clippy; do
    if ! cargo "${c/rustfmt/fmt}" --version >/dev/null 2>&1; then
      if command -v rustup >/dev/null 2>&1; then
        echo "setup: adding the $c component" >&2
        rustup component add "$c"
      else
        echo "setup: cargo has no $c and there is no rustup to add it; install $c" >&2
        exit 1
      fi
    fi
  done
}

# The scale-out test's packages: single-node Slurm (its daemons authenticate through munge).
# moto's S3 server comes from PyPI into a venv (Debian has no moto); Debian's own python3 needs
# python3-venv for that, a Python built elsewhere (pyenv) has it already.
SCALE_PACKAGES=(slurm-wlm munge)
# Pinned: the version whose conditional puts (If-None-Match) it-scale.sh was written against;
# the script still checks them itself before relying on them.
MOTO_SPEC='moto[server]==5.2.7'
# Kept between runs (pip takes about a minute to install it); one venv per pinned version.
SCALE_VENV="${LANETRACK_SCALE_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/lanetrack/moto-5.2.7}"

setup_scale() {
  local missing=()
  for p in "${SCALE_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  python3 -c 'import ensurepip' >/dev/null 2>&1 || missing+=(python3-venv)
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup-scale: installing ${missing[*]}" >&2
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
  if [ ! -x "$SCALE_VENV/bin/moto_server" ]; then
    echo "setup-scale: installing $MOTO_SPEC into $SCALE_VENV" >&2
    rm -rf "$SCALE_VENV"
    python3 -m venv "$SCALE_VENV"
    "$SCALE_VENV/bin/pip" install -q --disable-pip-version-check "$MOTO_SPEC"
  fi
}

case "${1:-}" in
  setup) setup ;;
  run)
    setup
    cargo build --release --locked
    mkdir -p out
    ./target/release/lanetrack run -o out/sample.lanes.mp4 --report out/sample.jsonl --summary out/sample.summary.json
    echo "annotated video: $(pwd)/out/sample.lanes.mp4"
    ;;
  setup-scale)
    setup
    setup_scale
    ;;
  scale-venv) echo "$SCALE_VENV" ;;
  test)
    setup
    lint_tools
    # Formatting and lints first: they take seconds to fail, the suite takes minutes.
    cargo fmt --all -- --check
    # Release and with the s3 feature, as the suite below: the dependencies' build scripts
    # (bindgen over FFmpeg's headers) then run once for both.
    cargo clippy --release --workspace --all-targets --locked --features lanetrack/s3 -- -D warnings
    # The API docs build with no broken links (a module moved leaves its links behind).
    RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --locked --features lanetrack/s3
    # The lane core needs no FFmpeg: nothing in its dependency tree names it, and it builds and
    # passes its tests with FFmpeg's pkg-config files out of sight (a dependency that links
    # FFmpeg would fail to find it there).
    if cargo tree --locked -p lanetrack-core -e normal,build,dev | grep -i ffmpeg; then
      echo "test: lanetrack-core depends on FFmpeg (above)" >&2
      exit 1
    fi
    PKG_CONFIG_LIBDIR=/nonexistent PKG_CONFIG_PATH= cargo test --release --locked -p lanetrack-core
    # Release mode: the tests push real video through the pipeline, which is slow unoptimised.
    # Object storage is a cargo feature: the default build is checked (and its "built without
    # s3" error tested) on the library alone, the whole suite runs with the feature.
    cargo test --release --locked -p lanetrack --lib remote::
    cargo test --release --locked --workspace --exclude lanetrack-core --features lanetrack/s3
    bash scripts/it-scale.sh
    ;;
  bench)
    setup
    # GNU time measures peak memory, bc does the ratios.
    for p in time bc; do
      dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
        as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$p" >/dev/null
    done
    cargo build --release --locked
    scripts/bench.sh "${@:2}"
    ;;
  *)
    echo "usage: scripts/dev.sh setup|setup-scale|run|test|bench" >&2
    exit 2
    ;;
esac
