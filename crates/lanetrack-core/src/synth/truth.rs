//! Ground truth per frame: the vehicle's true offset, the lane's true radius, and the two ego
//! lines as pixel positions at fixed rows in the TuSimple layout.

use serde::{Deserialize, Serialize};

use super::road::Marking;
use super::scenario::{VehicleState, World};
use super::view::{hood_top, Projector};
use crate::report::h_samples;

/// Value of a TuSimple lane point where the line is not visible.
pub const NO_POINT: f64 = -2.0;

/// What was true in one frame. Written one JSON object per line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthRecord {
    pub frame: u64,
    pub pts_s: f64,
    /// Signed radius of the ego lane's centre line at the vehicle (m): positive when the road
    /// bends right. `null` on a straight (curvature exactly 0).
    pub radius_m: Option<f64>,
    /// Signed curvature of the ego lane's centre line (1/m); 0 on a straight.
    pub curvature_per_m: f64,
    /// Lateral position of the camera relative to the ego lane's centre (m, positive = right).
    pub offset_m: f64,
    /// Heading of the vehicle relative to the road (rad, positive = pointing right).
    pub heading_rad: f64,
    pub lane_width_m: f64,
    /// Index of the ego lane counted from the left-most lane of the layout (0 = next to the
    /// yellow line on the one-way road; on the two-way road 0 is the oncoming lane).
    pub lane_index: u32,
    /// Whether any point of either ego line is visible (never in `noise` and `blur`).
    pub markings_visible: bool,
    pub image_width: u32,
    pub image_height: u32,
    pub h_samples: Vec<u32>,
    /// `[left line, right line]`, one x per `h_samples` row, [`NO_POINT`] where not visible.
    pub lanes: Vec<Vec<f64>>,
}

/// How far ahead the truth traces lines; beyond ~100 m they are above the first sample row.
const TRACE_M: f64 = 250.0;

/// Pixel x of a marking at each sample row, [`NO_POINT`] where it is unpainted (dropout), not
/// to be seen (`World::marking_lit`: unlit at night, hidden by noise or blur), outside the
/// image, or behind the bonnet. Dash gaps count as visible: the boundary is there.
pub fn trace_line(
    world: &World,
    veh: &VehicleState,
    marking: &Marking,
    proj: &Projector,
    rows: &[u32],
    size: (u32, u32),
    hood: bool,
) -> Vec<f64> {
    let (w, h) = (size.0 as usize, size.1 as usize);
    let mut out = vec![NO_POINT; rows.len()];
    let mut found = vec![false; rows.len()];
    let project = |s: f64| {
        let (e, n) = world.centre.world(s, marking.d);
        let (x, z) = veh.pose.local(e, n);
        proj.ground_to_pixel(x, z)
    };
    let mut s0 = veh.s;
    let mut p0 = project(s0);
    while s0 < veh.s + TRACE_M {
        // Fine steps close by, where a metre spans many rows; coarser far away.
        let s1 = s0 + 0.1 + 0.01 * (s0 - veh.s);
        let p1 = project(s1);
        if let (Some((u0, v0)), Some((u1, v1))) = (p0, p1) {
            for (i, &row) in rows.iter().enumerate() {
                let r = row as f64;
                // The nearest crossing wins: further ones are the far side of a hill we do not
                // have, or the polynomial folding back at the image edge.
                if found[i] || !(v1 <= r && r <= v0) || v0 == v1 {
                    continue;
                }
                found[i] = true;
                let t = (v0 - r) / (v0 - v1);
                let u = u0 + (u1 - u0) * t;
                let s = s0 + (s1 - s0) * t;
                let inside = u >= 0.0 && u <= (w - 1) as f64;
                let hidden = hood && r >= hood_top(u, w, h);
                if inside && !hidden && marking.present(s) && world.marking_lit(veh, marking, s) {
                    // Hundredths of a pixel: far below any detector's error, and it keeps the
                    // truth file small and readable.
                    out[i] = (u * 100.0).round() / 100.0;
                }
            }
        }
        s0 = s1;
        p0 = p1;
    }
    out
}

/// The truth for the vehicle state `veh` at frame `frame`.
pub fn truth_record(
    world: &World,
    veh: &VehicleState,
    proj: &Projector,
    frame: u64,
    pts_s: f64,
    size: (u32, u32),
    hood: bool,
) -> TruthRecord {
    let layout = &world.layout;
    let lane = layout.lane_at(veh.d);
    let (left, right) = (&layout.markings[lane], &layout.markings[lane + 1]);
    let centre = layout.lane_centre(lane);
    // A curve offset by d to the right of a line with curvature k has curvature k / (1 - k d).
    let k = world.centre.profile().kappa(veh.s);
    let kappa = k / (1.0 - k * centre);
    let rows = h_samples(size.1);
    let lanes: Vec<Vec<f64>> = [left, right]
        .iter()
        .map(|m| trace_line(world, veh, m, proj, &rows, size, hood))
        .collect();
    TruthRecord {
        frame,
        pts_s,
        radius_m: (kappa != 0.0).then(|| 1.0 / kappa),
        curvature_per_m: kappa,
        offset_m: veh.d - centre,
        heading_rad: veh.heading_rad,
        lane_width_m: right.d - left.d,
        lane_index: lane as u32,
        markings_visible: lanes.iter().flatten().any(|&x| x >= 0.0),
        image_width: size.0,
        image_height: size.1,
        h_samples: rows,
        lanes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h_samples_span_below_horizon_to_bottom() {
        let rows = h_samples(720);
        assert_eq!(rows.first(), Some(&450));
        assert_eq!(rows.last(), Some(&710));
        assert!(rows.windows(2).all(|w| w[1] - w[0] == 10));
        assert_eq!(h_samples(180), vec![120, 130, 140, 150, 160, 170]);
    }
}
