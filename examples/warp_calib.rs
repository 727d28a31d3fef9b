//! Development tool: print paint columns of undistorted straight_lines images per row, to pick
//! the warp source points.
use lanetrack::camera::CameraModel;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::lane::still::{rgb_from_yuv420, yuv420_from_rgb};
use lanetrack::lane::warp::undistort_remap;

/// The Udacity camera's published OpenCV calibration (the synthetic generator's default too).
static UDACITY: std::sync::LazyLock<CameraModel> =
    std::sync::LazyLock::new(lanetrack::synth::udacity_camera);

fn main() {
    let c = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };
    let r = undistort_remap(Some(&*UDACITY), 1280, 720).unwrap();
    for name in std::env::args().skip(1) {
        let f = yuv420_from_rgb(&image::open(&name).unwrap().to_rgb8(), c);
        let mut u = f.clone();
        r.apply(&f, &mut u);
        let img = rgb_from_yuv420(&u);
        img.save(format!(
            "/tmp/und_{}.png",
            std::path::Path::new(&name)
                .file_stem()
                .unwrap()
                .to_string_lossy()
        ))
        .unwrap();
        for v in (440..720).step_by(10) {
            let mut cols = vec![];
            let mut x = 0;
            while x < 1280 {
                let p = img.get_pixel(x, v);
                let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
                let paint = (r.min(g).min(b) >= 190) || (r >= 150 && g >= 120 && r - b >= 60);
                if paint {
                    let s = x;
                    while x < 1280 && {
                        let p = img.get_pixel(x, v);
                        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
                        (r.min(g).min(b) >= 190) || (r >= 150 && g >= 120 && r - b >= 60)
                    } {
                        x += 1;
                    }
                    cols.push(format!("{}-{}", s, x - 1));
                }
                x += 1;
            }
            println!("{name} v={v}: {}", cols.join(" "));
        }
    }
}
