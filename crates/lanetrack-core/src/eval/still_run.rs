//! The still detector on one labelled picture, in the view its set gives it: what the TuSimple
//! and CULane scorers both run, so the two benchmarks measure the same detector.
//!
//! The views of the set's groups are estimated once, up front ([`SetViews`]); each worker then
//! holds a [`StillRunner`] of its own (lane finders per view and size, bird's-eye buffers), so
//! pictures can be measured on several threads with nothing shared but the views.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::error::EvalError;
use super::still_view::{
    group_view, load_still, picture_view, Lenses, StillsSetup, ViewMode, ViewNote,
};
use crate::lane::config::WarpConfig;
use crate::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder};

/// A set's pictures by group, in the order given: (group, its pictures).
pub type Groups = Vec<(String, Vec<PathBuf>)>;

/// The view of each group whose pictures gave one together (with `ViewMode::Set`).
#[derive(Clone, Debug, Default)]
pub struct SetViews {
    views: HashMap<String, (WarpConfig, (usize, usize))>,
    /// How each group's view was found (empty in the other modes).
    pub notes: Vec<ViewNote>,
}

impl SetViews {
    /// Estimate a view per group (nothing unless `setup.view` is `Set`).
    ///
    /// # Errors
    /// A sampled picture that cannot be decoded, or a camera that does not fit it.
    pub fn estimate(setup: &StillsSetup, groups: &Groups) -> Result<Self, EvalError> {
        let mut out = SetViews::default();
        if setup.view != ViewMode::Set {
            return Ok(out);
        }
        let mut lenses = Lenses::default();
        for (group, pictures) in groups {
            let (view, note) = group_view(setup, group, pictures, &mut lenses)?;
            if let Some(v) = view {
                out.views.insert(group.clone(), v);
            }
            out.notes.push(note);
        }
        Ok(out)
    }
}

/// What the detector found on one picture.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    pub width: usize,
    pub height: usize,
    /// The detector's checks passed (only then are `lines` given).
    pub detected: bool,
    /// Why not, when not (a picture with no view: why there is none).
    pub rejection: Option<String>,
    /// `[left, right]`, x at each of the rows asked for (negative where absent); empty when
    /// not detected.
    pub lines: Vec<Vec<f64>>,
}

/// Which lane finder a picture is measured with: the configured view or a group's, per size.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum FinderKey {
    Config(usize, usize),
    Group(String),
}

/// One worker's detector over a set's pictures.
pub struct StillRunner<'a> {
    setup: &'a StillsSetup,
    views: &'a SetViews,
    finders: HashMap<FinderKey, LaneFinder>,
    lenses: Lenses,
    buffers: BirdsEyeBuffers,
}

impl<'a> StillRunner<'a> {
    pub fn new(setup: &'a StillsSetup, views: &'a SetViews) -> Self {
        StillRunner {
            setup,
            views,
            finders: HashMap::new(),
            lenses: Lenses::default(),
            buffers: BirdsEyeBuffers::default(),
        }
    }

    /// Decode the picture at `path` (of `group`) and measure it, its lines read at the rows
    /// `rows` gives for its size.
    ///
    /// # Errors
    /// [`EvalError::Image`] for a picture missing or undecodable, [`EvalError::Lane`] when the
    /// configuration does not fit it, [`EvalError::Camera`] when the camera does not.
    pub fn detect(
        &mut self,
        group: &str,
        path: &Path,
        rows: impl FnOnce(usize, usize) -> Vec<u32>,
    ) -> Result<Detection, EvalError> {
        let frame = load_still(path)?;
        let (w, h) = (frame.width, frame.height);
        let lane_err = |source| EvalError::Lane {
            path: path.to_path_buf(),
            source,
        };
        let key = match self.setup.view {
            ViewMode::Config => Some(FinderKey::Config(w, h)),
            ViewMode::Set => match self.views.views.get(group) {
                Some((_, size)) if *size == (w, h) => Some(FinderKey::Group(group.to_string())),
                // No view for the group (or not at this size): the picture's own.
                _ => None,
            },
            ViewMode::PerPicture => None,
        };
        let own;
        let finder = match key {
            Some(key) => {
                if !self.finders.contains_key(&key) {
                    let config = match &key {
                        FinderKey::Config(..) => self.setup.lane.clone(),
                        FinderKey::Group(g) => self.with_warp(&self.views.views[g].0),
                    };
                    let f = LaneFinder::new(&config, w, h, self.setup.camera.as_ref())
                        .map_err(lane_err)?;
                    self.finders.insert(key.clone(), f);
                }
                &self.finders[&key]
            }
            None => {
                let (und, focal) =
                    self.lenses
                        .undistorted(self.setup.camera.as_ref(), frame.clone(), path)?;
                match picture_view(self.setup, &und, focal) {
                    Ok(warp) => {
                        let config = self.with_warp(&warp);
                        own = LaneFinder::new(&config, w, h, self.setup.camera.as_ref())
                            .map_err(lane_err)?;
                        &own
                    }
                    Err(why) => {
                        return Ok(Detection {
                            width: w,
                            height: h,
                            detected: false,
                            rejection: Some(format!("no view: {why}")),
                            lines: Vec::new(),
                        })
                    }
                }
            }
        };
        finder.prepare(&frame, &mut self.buffers);
        let meas = finder.measure(&self.buffers, None);
        let lines = if meas.detected {
            let rows = rows(w, h);
            [&meas.fit.left, &meas.fit.right]
                .map(|fit| finder.line_points(&self.buffers, fit, &rows))
                .to_vec()
        } else {
            Vec::new()
        };
        Ok(Detection {
            width: w,
            height: h,
            detected: meas.detected,
            rejection: meas.reason.map(|r| r.to_string()),
            lines,
        })
    }

    /// The configured lane settings with `warp` as the view.
    fn with_warp(&self, warp: &WarpConfig) -> LaneConfig {
        LaneConfig {
            warp: warp.clone(),
            ..self.setup.lane.clone()
        }
    }
}

/// Called once per picture measured (from any worker thread): a progress bar's tick.
pub type Tick<'t> = &'t (dyn Fn() + Sync);

/// `f(runner, i)` for every `i` in `0..n`, on up to `setup.threads` workers with a runner each,
/// results in index order. On an error the workers stop taking pictures, and the error of the
/// lowest index is returned (the one a sequential run would have met first).
///
/// # Errors
/// The first error `f` returns.
pub fn for_each_picture<T: Send>(
    setup: &StillsSetup,
    views: &SetViews,
    n: usize,
    tick: Option<Tick<'_>>,
    f: impl Fn(&mut StillRunner<'_>, usize) -> Result<T, EvalError> + Sync,
) -> Result<Vec<T>, EvalError> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<T, EvalError>>>> =
        Mutex::new((0..n).map(|_| None).collect());
    let workers = setup.threads.clamp(1, n.max(1));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let mut runner = StillRunner::new(setup, views);
                while !failed.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let r = f(&mut runner, i);
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    if let Some(t) = tick {
                        t();
                    }
                    // A poisoned lock means another worker panicked; its panic is re-raised
                    // when the scope joins it, so this result no longer matters.
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                }
            });
        }
    });
    let all = results.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut out = Vec::with_capacity(n);
    for r in all {
        match r {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            // Untaken: only after an error, and every index below an untaken one was taken
            // (they are handed out in order), so the loop has met that error first.
            None => continue,
        }
    }
    Ok(out)
}
