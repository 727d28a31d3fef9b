//! Render frames of a synthetic scenario to PNG for eyeballing, and time the renderer.
//!
//! `cargo run --release --example synth_preview -- SCENARIO FRAME [OUT.png [THREADS]]`

use std::time::Instant;

use lanetrack::color::Yuv;
use lanetrack::frame::Yuv420;
use lanetrack::synth::{Generator, Scenario, SynthConfig};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let scenario: Scenario = args.get(1).map_or("straight", |s| s).parse()?;
    let frame: u32 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let out = args
        .get(3)
        .cloned()
        .unwrap_or_else(|| format!("{scenario}-{frame}.png"));
    let t0 = Instant::now();
    let mut cfg = SynthConfig::new(scenario);
    if let Some(t) = args.get(4) {
        cfg.threads = t.parse()?;
    }
    let gen = Generator::new(cfg)?;
    println!("setup {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
    let mut img = Yuv420::new(1, 1, gen.config().color);
    let t1 = Instant::now();
    let reps: u32 = std::env::var("REPS").map_or(Ok(10), |s| s.parse())?;
    for i in 0..reps {
        gen.render(frame + i, &mut img);
    }
    println!(
        "render {:.1} ms/frame",
        t1.elapsed().as_secs_f64() * 1e3 / reps.max(1) as f64
    );
    gen.render(frame, &mut img);
    let truth = gen.truth(frame);
    println!("{}", serde_json::to_string(&truth)?);
    let (w, h) = (img.width, img.height);
    let mut rgb = image::RgbImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let ci = (y / 2) * img.chroma_width() + x / 2;
            let c = img.color.rgb_from_yuv(Yuv {
                y: img.y[y * w + x],
                u: img.u[ci],
                v: img.v[ci],
            });
            rgb.put_pixel(x as u32, y as u32, image::Rgb([c.0, c.1, c.2]));
        }
    }
    // Truth points as small red crosses, to check them against the paint by eye.
    for lane in &truth.lanes {
        for (&x, &row) in lane.iter().zip(&truth.h_samples) {
            if x >= 0.0 {
                for k in -3i32..=3 {
                    let px = (x.round() as i32 + k).clamp(0, w as i32 - 1) as u32;
                    rgb.put_pixel(px, row, image::Rgb([255, 0, 0]));
                }
            }
        }
    }
    rgb.save(&out)?;
    println!("wrote {out}");
    Ok(())
}
