//! The bad-light table of docs/accuracy.md: for each case prefix given, Udacity's eight stills
//! `DIR/<case>_<still>.jpg` (made by `scripts/bad_light.sh`) through the lane finder with
//! Udacity's camera and `CONFIG`, each drawn line compared with the paint of the original still
//! `DIR/orig_<still>.jpg` (`eval::paint`, rows 500..=685): the largest error in px per still,
//! ND when not detected.
//!
//!   cargo run --release --example bad_light -- DIR CONFIG.toml CASE...

use std::path::Path;

use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::eval::paint::{check_rows, UDACITY_STILLS};
use lanetrack::lane::still::{rgb_from_yuv420, yuv420_from_rgb};
use lanetrack::lane::warp::undistort_remap;
use lanetrack::lane::{BirdsEyeBuffers, LaneFinder};

const FULL: ColorInfo = ColorInfo {
    matrix: Matrix::Bt601,
    full_range: true,
};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dir, config, cases @ ..] = args.as_slice() else {
        anyhow::bail!("usage: bad_light DIR CONFIG.toml CASE...");
    };
    let dir = Path::new(dir);
    let cfg = lanetrack::config::Config::load(Path::new(config))?;
    let camera = lanetrack::synth::udacity_camera();
    let finder = LaneFinder::new(&cfg.lane, 1280, 720, Some(&camera))?;
    let undistort = undistort_remap(Some(&camera), 1280, 720)?;
    let load = |name: String| -> anyhow::Result<_> {
        let p = dir.join(name);
        let img = image::open(&p).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        Ok(yuv420_from_rgb(&img.to_rgb8(), FULL))
    };
    let mut buffers = BirdsEyeBuffers::default();
    for case in cases {
        let mut row = format!("| {case} |");
        for still in UDACITY_STILLS {
            let frame = load(format!("{case}_{still}.jpg"))?;
            finder.prepare(&frame, &mut buffers);
            let m = finder.measure(&buffers, None);
            if !m.detected {
                row += " ND";
                continue;
            }
            let original = load(format!("orig_{still}.jpg"))?;
            let mut und = original.clone();
            undistort.apply(&original, &mut und);
            let rgb = rgb_from_yuv420(&und);
            let worst = check_rows(
                &finder,
                [&m.fit.left, &m.fit.right],
                &rgb,
                (500..=685).step_by(5),
            )
            .into_iter()
            .map(|c| c.error())
            .fold(0.0f64, f64::max);
            row += &format!(" {worst:.1}");
        }
        println!("{row} |");
    }
    Ok(())
}
