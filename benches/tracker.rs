//! One tracker step (predict, per-line gating, EKF update, state machine, output) on a synthetic
//! highway drive. The tracker runs once per frame on the pipeline's ordered stage, so this should
//! stay in the microseconds.

use criterion::{criterion_group, criterion_main, Criterion};
use lanetrack::track::{BirdsEyeScale, LaneObservation, Tracker, TrackerConfig};
use lanetrack_core::track::sim::{generate, Scenario};
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let scale = BirdsEyeScale::UDACITY;
    let frames = generate(
        &Scenario {
            single_line_loss: 0.0,
            ..Scenario::default()
        },
        &scale,
    );
    let mut group = c.benchmark_group("tracker");

    // Both lines present and accepted: the common case, a 6-row update.
    let mut tracker = Tracker::new(TrackerConfig::default(), scale).expect("default config");
    for f in &frames[..100] {
        tracker.step(f.pts_s, &f.obs);
    }
    let mut i = 100;
    let mut pts = frames[99].pts_s;
    group.bench_function("step_both_lines", |b| {
        b.iter(|| {
            // Keep time moving forward so every step predicts; cycle through real observations.
            pts += 0.04;
            let f = &frames[100 + i % (frames.len() - 100)];
            i += 1;
            black_box(tracker.step(pts, black_box(&f.obs)))
        })
    });

    // No lines: predict only (coasting), the cheapest path; reset before the coast times out.
    let mut coaster = Tracker::new(TrackerConfig::default(), scale).expect("default config");
    let mut pts = 0.0;
    group.bench_function("step_predict_only", |b| {
        b.iter(|| {
            pts += 0.04;
            let obs = if coaster.wants_full_search() {
                frames[0].obs
            } else {
                LaneObservation::default()
            };
            black_box(coaster.step(pts, black_box(&obs)))
        })
    });
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
