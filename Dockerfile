# lanetrack as a container image for cluster jobs (docs/scale-out.md):
#   docker build -t lanetrack .
#   docker run --rm -v "$PWD:/data" -w /data lanetrack run clip.mp4 -o clip.lanes.mp4
#
# Two stages: the build has Rust, clang (for ffmpeg-next's bindgen) and FFmpeg's headers; the
# image that ships is Debian 12 with only the shared libraries the binary links against. The
# runtime list below is checked by tests/it/container.rs against what `ldd` reports for the built
# binary (each library mapped to its Debian package with `dpkg -S`), so it cannot drift.

# The official Rust image on Debian 12, so the binary is built against the same FFmpeg 5.1
# libraries that the runtime stage installs.
FROM rust:1-bookworm AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libavcodec-dev libavformat-dev libavutil-dev libswscale-dev libclang-dev clang pkg-config \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# With object storage (s3:// inputs, manifests and outputs): what a cluster task needs.
RUN cargo build --release --locked --features s3 --bin lanetrack

FROM debian:12-slim
# Runtime libraries only (no compiler, no headers). ca-certificates: TLS to S3 endpoints.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libavcodec59 libavformat59 libavutil57 libswscale6 ca-certificates \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/lanetrack /usr/local/bin/lanetrack
# Scratch for downloads and outputs on their way to object storage.
ENV TMPDIR=/tmp
ENTRYPOINT ["lanetrack"]
CMD ["--help"]
