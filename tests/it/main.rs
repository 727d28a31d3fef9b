//! The integration tests: one binary with a module per area, as ripgrep does, so the library and
//! FFmpeg are linked once instead of once per file. `cargo test --release --test it MODULE::`
//! runs one area (`it` is this binary; the module path is the former file name).

mod common;

mod audio_timeline;
mod autowarp;
mod batch;
mod benchmarks;
mod calibrate;
mod calibrate_warp;
mod carried;
mod carried_chapters;
mod city;
mod cli_docs;
mod cli_frame;
mod container;
mod dashcam;
mod decode;
mod eval_cli;
mod far;
mod fifo;
mod fuzz_parsers;
mod fuzz_video;
mod golden_frame;
mod honest;
mod hough;
mod identity;
mod lane_images;
mod lanes;
mod library;
mod live;
mod live_realtime;
mod long_run;
mod never_lose;
mod open_timeout;
mod reestimate;
mod reliability;
mod reports;
mod run;
mod scale;
mod structure;
mod synth;
mod synth_stills;
