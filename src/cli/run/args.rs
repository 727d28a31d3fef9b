//! `lanetrack run`'s flags as clap parses them: the low layer, which only parses. Everything
//! that checks or combines them is [`super::plan`]'s.

use std::path::PathBuf;

use clap::Args;
use lanetrack::hough::DetectorKind;
use lanetrack::shard::ShardArg;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack run                      # the bundled sample clip\n  \
    lanetrack run drive.mp4 -o drive.lanes.mp4 --report drive.jsonl\n  \
    lanetrack run drive.mp4 --report drive.csv --plot drive.png --summary drive.json\n  \
    lanetrack run drive.mp4 --no-video --summary speed.json   # throughput only\n  \
    camera-feed | lanetrack run - --no-video --report - | jq .offset_m   # live, line by line\n  \
    lanetrack run clips/ -o out/ --camera camera.toml          # batch: every video in clips/\n  \
    lanetrack run a.mp4 b.mov -o out/ --report 'reports/{name}.jsonl' --jobs 2\n  \
    lanetrack run --inputs-from s3://b/list.txt -o s3://b/out/ --shard auto --skip-existing"
)]
pub struct RunArgs {
    /// Input videos or directories of videos (any format FFmpeg reads). Default: the bundled
    /// sample clip.
    #[arg(value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output video. Default: <input-stem>.lanes.mp4 in the current directory. In a batch: the
    /// output directory (created if missing; default: the current directory).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write one record per frame to this file: JSON Lines (.jsonl) or CSV (.csv); `-`: JSON
    /// Lines to standard output, each line as soon as its frame is done. In a batch: a
    /// directory, or a path with {name} in it (default: OUTDIR/{name}.jsonl).
    #[arg(long, value_name = "FRAMES.jsonl|.csv|-")]
    pub report: Option<PathBuf>,
    /// Plot offset, radius and confidence over time, lost stretches shaded (.png or .svg). In a
    /// batch: a directory (one NAME.png each), or a path with {name} in it.
    #[arg(long, value_name = "PLOT.png|.svg")]
    pub plot: Option<PathBuf>,
    /// Write the run summary (frames, fps, per-stage times, lane statistics) as JSON to this
    /// file. In a batch: a
    /// directory, or a path with {name} in it (default: OUTDIR/{name}.summary.json).
    #[arg(long, value_name = "SUMMARY.json")]
    pub summary: Option<PathBuf>,
    /// Batch only: the overall summary (each file's status, frames, fps, error; totals).
    /// Default: OUTDIR/batch.json.
    #[arg(long, value_name = "FILE")]
    pub batch_summary: Option<PathBuf>,
    /// Batch only: files processed at the same time; --threads is shared among them.
    /// Default: one per two cores.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Compute every number (report, summary) but write no video: skips encoding and the
    /// picture-only work (lens correction of the whole frame, drawing).
    #[arg(long)]
    pub no_video: bool,
    /// End the input when no data has come for this many seconds (connecting to a stream, or
    /// a live stream whose sender stopped): an error (exit 1), the frames received finished and
    /// kept. Default: wait as long as it takes (Ctrl-C still stops the run at once, keeping
    /// what was received).
    #[arg(long, value_name = "SECS")]
    pub timeout: Option<f64>,
    /// Hand frames on at the input's own frame rate (by their timestamps), so a file plays as a
    /// camera would send it; as for a live stream, a frame that finds the pipeline still busy
    /// is dropped before the lane work (its report line says `"dropped": true`).
    #[arg(long)]
    pub realtime: bool,
    /// A live stream URL (udp, rtsp, rtmp, srt…) whose connection drops (its end, read errors,
    /// or --timeout without data) is opened again and read on, up to 5 tries each waiting at
    /// most --timeout; the gaps are in the summary (`live.reconnects`).
    #[arg(long)]
    pub reconnect: bool,
    /// Write the MP4 fragmented, at its path from the start: a run killed outright (or a power
    /// cut) leaves a file that plays up to its last finished fragment (one a second). The
    /// default for a live input (standard input, a FIFO, a stream URL).
    #[arg(long)]
    pub fragmented: bool,
    /// Drop the audio streams instead of copying them.
    #[arg(long)]
    pub no_audio: bool,
    /// Process video stream N (its index in the file, as ffprobe counts). Default: FFmpeg's
    /// best video stream (av_find_best_stream: the default track, a moving video before a
    /// still), else the one with the most pixels.
    #[arg(long, value_name = "N")]
    pub stream: Option<usize>,
    /// x264 preset.
    #[arg(long, default_value = "veryfast", value_name = "P")]
    pub preset: String,
    /// x264 constant rate factor (0 = lossless, 51 = worst).
    #[arg(long, default_value_t = 20.0, value_name = "N")]
    pub crf: f32,
    /// Cores to use: N workers for the per-frame work, at most N stages computing at once, and
    /// FFmpeg's automatic thread counts for N cores in the decoder and libx264 (in a batch:
    /// shared among the files running at once). Default: all cores, unbounded.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Camera calibration (lanetrack TOML, OpenCV YAML/XML or ROS camera_info): frames are
    /// undistorted and distances measured with it. Default: none, except for the bundled sample,
    /// which uses the bundled Udacity calibration.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Lane-finding and tracking settings (TOML; see docs/config.md). Default: built-in values.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Lane detector: `birdseye` (bird's-eye view, curves, radius) or `hough` (Canny + Hough
    /// straight lines and a turn hint; faster). Default: `[hough] detector` of --config, else
    /// birdseye.
    #[arg(long, value_name = "birdseye|hough")]
    pub detector: Option<DetectorKind>,
    /// Bird's-eye view: `auto` estimates it from the video (frames spread over the file,
    /// before the first frame is processed), `config` uses the config's `[warp]` (or the
    /// built-in one) as it is. Default: the config's `[warp] src` when it has one, else auto.
    #[arg(long, value_name = "auto|config")]
    pub warp: Option<lanetrack::WarpMode>,
    /// Horizontal field of view assumed for the estimated view when no --camera is given,
    /// degrees (the view's length comes from it where no dashed line shows). Default 60.
    #[arg(long, value_name = "DEG")]
    pub fov: Option<f64>,
    /// Write the view the run used as a config file later runs can take with --config (the
    /// rest of --config, or the built-in settings, kept; the first view when the camera moved
    /// during the file).
    #[arg(long, value_name = "FILE.toml")]
    pub save_warp: Option<PathBuf>,
    /// Picture the video shows: `original` (the footage as recorded, the lane drawn through the
    /// lens model) or `undistorted` (the lens distortion removed from every frame). The same
    /// picture without a --camera. Default: original.
    #[arg(long, value_name = "original|undistorted")]
    pub view: Option<lanetrack::OutputView>,
    /// Add thumbnails of the binary mask and the bird's-eye view with search windows and fits.
    #[arg(long)]
    pub debug_view: bool,
    /// No progress bars and no final report lines (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
    #[command(flatten)]
    pub scale: ScaleArgs,
}

// The scale-out flags, flattened into `RunArgs` (a plain comment: clap would take a doc comment
// for the command's about text). What they mean together is checked by `scale::Scale::new`.
#[derive(Args, Debug, Default)]
pub struct ScaleArgs {
    /// Run one share of the batch, for a task of a cluster job: I/N (task I of N, from 0;
    /// HTCondor's $(Process), Argo's {{item}}) or auto (from SLURM_ARRAY_TASK_ID/MIN/COUNT,
    /// JOB_COMPLETION_INDEX with --shard-count, or AWS_BATCH_JOB_ARRAY_INDEX/SIZE). Inputs are
    /// dealt out by manifest position (--inputs-from) or by a fixed hash of the file name; the
    /// shards are disjoint and cover the batch.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<ShardArg>,
    /// With --shard auto: the number of shards, where the scheduler does not say (a Kubernetes
    /// Indexed Job's completions; AWS Batch without AWS_BATCH_JOB_ARRAY_SIZE).
    #[arg(long, value_name = "N")]
    pub shard_count: Option<u32>,
    /// Take the inputs from this manifest: one path or s3:// URL a line (blank lines and #
    /// comments ignored); an s3:// URL of the manifest itself works too.
    #[arg(long, value_name = "FILE|URL")]
    pub inputs_from: Option<String>,
    /// Skip each input whose summary (written last, so it marks a finished file) is already at
    /// its place; skipped files are listed as `skipped` in the batch summary.
    #[arg(long)]
    pub skip_existing: bool,
}

impl ScaleArgs {
    /// Whether any of these flags asks for a batch.
    pub fn any(&self) -> bool {
        self.shard.is_some() || self.inputs_from.is_some() || self.skip_existing
    }
}
