//! `lanetrack synth`: flags for the synthetic-video generator, and the loop that feeds its
//! frames to the encoder while writing the truth file.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use lanetrack::frame::Yuv420;
use lanetrack::lane::LaneConfig;
use lanetrack::output::PendingFile;
use lanetrack::synth::view::Projector;
use lanetrack::synth::{Generator, Mount, Scenario, SynthConfig, TruthRecord};
use lanetrack::video::{EncodeSettings, VideoInfo, VideoWriter};

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack synth -o sharp.mp4 --scenario sharp --frames 300\n  \
    lanetrack run sharp.mp4 --report sharp.jsonl && lanetrack eval --report sharp.jsonl --truth sharp.truth.jsonl"
)]
pub struct SynthArgs {
    /// Output video.
    #[arg(short, long, required_unless_present_any = ["tusimple", "culane", "chessboards"])]
    pub output: Option<PathBuf>,
    /// Instead of a video, write the frames as PNG stills with a TuSimple label file
    /// (`DIR/label_data.json`, one object per still: raw_file, h_samples, lanes) and the camera
    /// and config to score them with (`lanetrack eval --tusimple`). Use a small --frames.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "chessboards", "culane"])]
    pub tusimple: Option<PathBuf>,
    /// Instead of a video, write the frames as JPEG stills in CULane's layout
    /// (`DIR/driver_synth/SCENARIO/00000.jpg`, its ego lines beside it as `00000.lines.txt`, the
    /// list as `DIR/list/test.txt`) with the camera and config (`lanetrack eval --culane`).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "chessboards"])]
    pub culane: Option<PathBuf>,
    /// Instead of a video, render chessboard views (9x6 inner corners, 25 mm squares) in seeded
    /// poses through the camera as `DIR/board_NN.png`, for `lanetrack calibrate`.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "tusimple", "culane"])]
    pub chessboards: Option<PathBuf>,
    /// Number of chessboard views (with --chessboards).
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u32).range(3..=100))]
    pub count: u32,
    /// straight, gentle, sharp, shadows, worn, dropout, lane-change, noise (no road), blur (no
    /// visible marking), night, double-yellow (two-way road) or curvy (60-200 m bends).
    /// docs/SYNTH_EVAL.md describes each.
    #[arg(long, default_value = "straight", value_parser = clap::value_parser!(ScenarioArg))]
    pub scenario: ScenarioArg,
    #[arg(long, default_value_t = 300)]
    pub frames: u32,
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Seed of everything random (texture, drift, shadows, dash phase).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Truth file (JSON lines). Default: the output path with `.truth.jsonl`.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Camera height above the road (m).
    #[arg(long, default_value_t = Mount::default().height_m)]
    pub camera_height: f64,
    /// Camera pitch (rad, positive = down).
    #[arg(long, default_value_t = Mount::default().pitch_rad, allow_hyphen_values = true)]
    pub camera_pitch: f64,
    /// Camera yaw (rad, positive = turned right of the direction of travel).
    #[arg(long, default_value_t = Mount::default().yaw_rad, allow_hyphen_values = true)]
    pub camera_yaw: f64,
    /// Camera model to render through (any format `--camera` reads). Default: the Udacity camera.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Leave out the bonnet at the bottom of the picture.
    #[arg(long)]
    pub no_hood: bool,
}

/// A scenario name as clap parses it (wrapping the library's `FromStr`).
#[derive(Clone, Copy, Debug)]
pub struct ScenarioArg(pub Scenario);

impl std::str::FromStr for ScenarioArg {
    type Err = lanetrack::synth::SynthError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.parse().map(ScenarioArg)
    }
}

impl SynthArgs {
    /// The validated generator configuration (Udacity camera until camera files are read).
    ///
    /// # Errors
    /// A value out of range, named with its range.
    pub fn config(&self) -> anyhow::Result<SynthConfig> {
        let mut cfg = SynthConfig::new(self.scenario.0);
        cfg.frames = self.frames;
        cfg.fps = self.fps;
        cfg.seed = self.seed;
        cfg.mount = Mount {
            height_m: self.camera_height,
            pitch_rad: self.camera_pitch,
            yaw_rad: self.camera_yaw,
        };
        cfg.hood = !self.no_hood;
        if let Some(p) = &self.camera {
            cfg.camera = lanetrack::camera::CameraModel::load(p)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// The output video (the stills modes have none).
    fn video(&self) -> PathBuf {
        self.output.clone().unwrap_or_default()
    }

    /// Where the camera model the video was rendered through goes (for `run --camera`).
    pub fn camera_path(&self) -> PathBuf {
        match self.tusimple.as_ref().or(self.culane.as_ref()) {
            Some(dir) => dir.join("camera.toml"),
            None => self.video().with_extension("camera.toml"),
        }
    }

    /// Where the matching lanetrack config (bird's-eye warp for this camera) goes.
    pub fn config_path(&self) -> PathBuf {
        match self.tusimple.as_ref().or(self.culane.as_ref()) {
            Some(dir) => dir.join("config.toml"),
            None => self.video().with_extension("config.toml"),
        }
    }

    pub fn truth_path(&self) -> PathBuf {
        self.truth
            .clone()
            .unwrap_or_else(|| self.video().with_extension("truth.jsonl"))
    }
}

/// Generate the video: every frame goes to `sink` in order (the caller encodes it) and its
/// truth line to the truth file.
///
/// # Errors
/// Bad flags, the sink's first error, or a failure to write the truth file.
pub fn run_with_sink(
    args: &SynthArgs,
    mut sink: impl FnMut(&Yuv420, &TruthRecord) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let generator = Generator::new(args.config()?)?;
    let path = args.truth_path();
    // Written beside the target and renamed at the end, like every output: a failed run leaves
    // no truth file that looks complete.
    let (pending, mut out) = PendingFile::create_writer(&path)?;
    generator.run(|frame, truth| {
        sink(frame, truth)?;
        serde_json::to_writer(&mut out, truth)?;
        out.write_all(b"\n")
            .with_context(|| format!("write truth file {}", path.display()))
    })?;
    // Flush explicitly: a BufWriter dropped with an error would lose the tail silently.
    out.flush()
        .with_context(|| format!("write truth file {}", path.display()))?;
    drop(out);
    pending.commit()?;
    Ok(())
}

/// `lanetrack synth`: render the scenario and encode it with libx264 (veryfast, crf 18: the
/// video is test input, so it should carry little compression damage).
///
/// # Errors
/// Bad flags, an unwritable output, or an encoder failure; nothing is left at the targets.
pub fn run(args: SynthArgs) -> anyhow::Result<std::process::ExitCode> {
    if let Some(dir) = &args.tusimple {
        return run_tusimple(&args, dir);
    }

    if let Some(dir) = &args.chessboards {
        return run_chessboards(&args, dir);
    }
    let cfg = args.config()?;
    let (w, h) = (
        cfg.camera.image_width as usize,
        cfg.camera.image_height as usize,
    );
    let info = VideoInfo::generated(w, h, cfg.fps, cfg.color);
    let pending = PendingFile::new(&args.video())?;
    let settings = EncodeSettings {
        preset: "veryfast".into(),
        crf: 18.0,
        copy_audio: false,
        threads: 0,
        fragmented: false,
    };
    let mut writer = VideoWriter::create(
        pending.temp_path(),
        pending.target(),
        &info,
        None,
        &settings,
    )?;
    run_with_sink(&args, |frame, truth| {
        writer.write_frame(frame, truth.frame as i64)?;
        Ok(())
    })?;
    let frames = writer.finish()?;
    write_config_and_camera(&args, &cfg)?;
    let out = pending.commit()?;
    eprintln!(
        "lanetrack: {frames} frames of {} -> {} (truth: {}, config: {}, camera: {})",
        cfg.scenario,
        out.display(),
        args.truth_path().display(),
        args.config_path().display(),
        args.camera_path().display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}

/// Write the lanetrack config a user would get from calibrating the warp on this camera (the
/// exact ground rectangle, so accuracy figures measure the detector, not a guessed warp) and the
/// camera model the pictures were rendered through.
pub(super) fn write_config_and_camera(args: &SynthArgs, cfg: &SynthConfig) -> anyhow::Result<()> {
    let mut lane = LaneConfig::default();
    let projector = Projector::new(&cfg.camera, &cfg.mount);
    lane.warp.src = projector
        .warp_source(lane.warp.lane_width_m, lane.warp.view_length_m)
        .context("the camera does not see the road ahead (check --camera-pitch)")?;
    let (pending_cfg, mut w) = PendingFile::create_writer(&args.config_path())?;
    let text = toml::to_string(&lane).context("serialise config")?;
    w.write_all(format!("# Written by lanetrack synth for its camera mount.\n{text}").as_bytes())
        .and_then(|()| w.flush())
        .with_context(|| format!("write {}", args.config_path().display()))?;
    drop(w);
    pending_cfg.commit()?;
    lanetrack::camera::CameraFile::from_model(cfg.camera).save(&args.camera_path())?;
    Ok(())
}

/// Name of the label file `--tusimple DIR` writes.
pub const TUSIMPLE_LABELS: &str = "label_data.json";

/// `lanetrack synth --tusimple DIR`: every frame as a PNG still, its ego lines as a TuSimple
/// label line. The label file is written last and atomically: it only exists once every
/// picture it names does.
fn run_tusimple(args: &SynthArgs, dir: &std::path::Path) -> anyhow::Result<std::process::ExitCode> {
    let cfg = args.config()?;
    let scenario = cfg.scenario.to_string();
    let clips = dir.join("clips").join(&scenario);
    std::fs::create_dir_all(&clips).with_context(|| format!("create {}", clips.display()))?;
    let generator = Generator::new(cfg.clone())?;
    let labels_path = dir.join(TUSIMPLE_LABELS);
    let (pending, mut out) = PendingFile::create_writer(&labels_path)?;
    generator.run(|frame, truth| -> anyhow::Result<()> {
        let raw_file = format!("clips/{scenario}/{:05}.png", truth.frame);
        let path = dir.join(&raw_file);
        let pending_png = PendingFile::new(&path)?;
        lanetrack::lane::still::rgb_from_yuv420(frame)
            .save_with_format(pending_png.temp_path(), image::ImageFormat::Png)
            .with_context(|| format!("write {}", path.display()))?;
        pending_png.commit()?;
        let label = lanetrack::eval::stills::TusimpleLabel {
            raw_file,
            h_samples: truth.h_samples.clone(),
            lanes: truth.lanes.clone(),
        };
        serde_json::to_writer(&mut out, &label)?;
        out.write_all(b"\n")
            .with_context(|| format!("write {}", labels_path.display()))
    })?;
    out.flush()
        .with_context(|| format!("write {}", labels_path.display()))?;
    drop(out);
    write_config_and_camera(args, &cfg)?;
    pending.commit()?;
    eprintln!(
        "lanetrack: {} stills of {scenario} -> {} (labels: {})",
        cfg.frames,
        clips.display(),
        labels_path.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}

/// `lanetrack synth --chessboards DIR`: seeded chessboard views through `--camera`, and that
/// camera as `DIR/truth.camera.toml` to compare a calibration with.
fn run_chessboards(
    args: &SynthArgs,
    dir: &std::path::Path,
) -> anyhow::Result<std::process::ExitCode> {
    let cfg = args.config()?;
    let board = lanetrack::calib::BoardSpec::new(9, 6, 25.0)?;
    let poses = lanetrack::synth::chessboards::chessboard_poses(
        &cfg.camera,
        &board,
        args.count as usize,
        args.seed,
    )
    .context("the camera cannot see a whole 9x6 board in any tried pose")?;
    std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
    for (i, pose) in poses.iter().enumerate() {
        let img = lanetrack::calib::render_chessboard_view(
            &cfg.camera,
            pose,
            &board,
            lanetrack::synth::chessboards::SUPERSAMPLE,
        );
        let path = dir.join(format!("board_{i:02}.png"));
        let pending = PendingFile::new(&path)?;
        img.save_with_format(pending.temp_path(), image::ImageFormat::Png)
            .with_context(|| format!("write {}", path.display()))?;
        pending.commit()?;
    }
    lanetrack::camera::CameraFile::from_model(cfg.camera).save(&dir.join("truth.camera.toml"))?;
    eprintln!(
        "lanetrack: {} chessboard views (9x6 inner corners, 25 mm) -> {}",
        poses.len(),
        dir.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: SynthArgs,
    }

    #[test]
    fn truth_file_has_one_line_per_frame() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("v.mp4");
        let cli = Cli::parse_from([
            "synth",
            "-o",
            out.to_str().unwrap(),
            "--scenario",
            "sharp",
            "--frames",
            "3",
            "--camera-pitch",
            "-0.03",
        ]);
        let mut frames = 0;
        run_with_sink(&cli.args, |f, _| {
            assert_eq!((f.width, f.height), (1280, 720));
            frames += 1;
            Ok(())
        })
        .unwrap();
        assert_eq!(frames, 3);
        let text = std::fs::read_to_string(dir.path().join("v.truth.jsonl")).unwrap();
        let recs: Vec<TruthRecord> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(recs.iter().map(|r| r.frame).collect::<Vec<_>>(), [0, 1, 2]);
    }

    #[test]
    fn every_new_scenario_is_accepted_and_writes_its_truth() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["noise", "blur", "night", "double-yellow", "curvy"] {
            let out = dir.path().join(format!("{name}.mp4"));
            let cli = Cli::try_parse_from([
                "synth",
                "-o",
                out.to_str().unwrap(),
                "--scenario",
                name,
                "--frames",
                "2",
            ])
            .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(cli.args.scenario.0.name(), name);
            let mut frames = 0;
            run_with_sink(&cli.args, |_, _| {
                frames += 1;
                Ok(())
            })
            .unwrap();
            assert_eq!(frames, 2, "{name}");
            let text =
                std::fs::read_to_string(dir.path().join(format!("{name}.truth.jsonl"))).unwrap();
            let recs: Vec<TruthRecord> = text
                .lines()
                .map(|l| serde_json::from_str(l).unwrap())
                .collect();
            assert_eq!(recs.len(), 2);
            // Noise and blur show no marking; the others a lane.
            let visible = !matches!(name, "noise" | "blur");
            assert!(recs.iter().all(|r| r.markings_visible == visible), "{name}");
        }
    }

    #[test]
    fn bad_values_are_refused_with_their_range() {
        let cli = Cli::try_parse_from(["synth", "-o", "x.mp4", "--scenario", "loop"]);
        assert!(cli.is_err());
        let cli = Cli::parse_from(["synth", "-o", "x.mp4", "--fps", "1000"]);
        let e = cli.args.config().unwrap_err().to_string();
        assert!(e.contains("1000") && e.contains("1..=240"), "{e}");
    }
}
