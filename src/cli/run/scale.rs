//! `lanetrack run`'s scale-out flags: which share of a batch this task runs (`--shard`,
//! `--inputs-from`), what it may skip (`--skip-existing`), and inputs and outputs in object
//! storage. The batch runner (`cli::batch`) asks this module what to list, which files to keep,
//! and runs each file through [`Scale::run_job`], which downloads, skips and uploads around the
//! ordinary per-file run.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;

use super::args::RunArgs;
use super::plan::Job;
use crate::cli::usage;
use lanetrack::batch::{expand_inputs, is_video_name, FileEntry, Inputs, ShardInfo};
use lanetrack::manifest::ManifestError;
use lanetrack::remote::{is_url, Created, RemoteError, S3Url, Store};
use lanetrack::shard::{self, Shard, ShardArg, ShardSource};
use lanetrack::RunSummary;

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

/// The scale-out side of one batch, checked before anything runs.
pub(crate) struct Scale {
    pub shard: Shard,
    source: Option<ShardSource>,
    skip_existing: bool,
    /// Whether inputs are keyed by manifest position (else by name).
    by_position: bool,
    store: Option<Store>,
    /// `-o s3://…`: every output goes there; the local output directory is scratch.
    remote_out: Option<S3Url>,
    /// Downloads and outputs on their way up, removed when the batch ends.
    scratch: Option<Scratch>,
}

/// What one file's turn came to.
pub(crate) enum Turn {
    /// Boxed: a run summary is large beside the skip reason.
    Ran(Box<anyhow::Result<RunSummary>>),
    /// Not run, and why.
    Skipped(String),
}

fn url_arg(s: &str) -> anyhow::Result<Option<S3Url>> {
    match S3Url::parse(s) {
        None => Ok(None),
        Some(Ok(u)) => Ok(Some(u)),
        Some(Err(e)) => usage!("{e}"),
    }
}

impl Scale {
    /// # Errors
    /// A usage error for flags that do not fit together or a shard that cannot be resolved;
    /// a runtime error when the object store cannot be set up.
    pub fn new(args: &RunArgs) -> anyhow::Result<Scale> {
        let s = &args.scale;
        let (shard, source) =
            match shard::resolve(s.shard, s.shard_count, |k| std::env::var(k).ok()) {
                Ok(r) => r,
                Err(e) => usage!("{e}"),
            };
        if s.inputs_from.is_some() && !args.inputs.is_empty() {
            usage!("--inputs-from takes the place of INPUT arguments; give one or the other");
        }
        let out = args
            .output
            .as_ref()
            .map(|p| p.to_string_lossy().into_owned());
        let remote_out = match out.as_deref() {
            Some(o) => url_arg(o)?,
            None => None,
        };
        if remote_out.is_some() {
            for (flag, set) in [
                ("--report", args.report.is_some()),
                ("--summary", args.summary.is_some()),
                ("--plot", args.plot.is_some()),
            ] {
                if set {
                    usage!(
                        "{flag}: with an s3:// output, every output goes under its prefix \
                         (NAME.jsonl, NAME.summary.json); leave {flag} out"
                    );
                }
            }
        }
        let mut urls: Vec<String> = args
            .inputs
            .iter()
            .map(|p| p.to_string_lossy().into_owned())
            .filter(|p| is_url(p))
            .collect();
        urls.extend(s.inputs_from.iter().filter(|m| is_url(m)).cloned());
        urls.extend(out.iter().filter(|o| is_url(o)).cloned());
        for u in &urls {
            url_arg(u)?;
        }
        let store = match urls.first().map(|first| Store::from_env(first)) {
            None => None,
            Some(Ok(s)) => Some(s),
            // A build without object storage fails the same way every time: not worth a retry.
            Some(Err(e @ RemoteError::NotBuilt { .. })) => usage!("{e}"),
            Some(Err(e)) => return Err(e.into()),
        };
        let scratch = if store.is_some() {
            Some(Scratch::new()?)
        } else {
            None
        };
        Ok(Scale {
            shard,
            source,
            skip_existing: s.skip_existing,
            by_position: s.inputs_from.is_some(),
            store,
            remote_out,
            scratch,
        })
    }

    /// Made in `new` whenever any URL was given, so callers holding a URL always find it.
    fn store(&self) -> anyhow::Result<&Store> {
        self.store
            .as_ref()
            .context("internal error: a URL was met that was not checked when the batch began")
    }

    /// The inputs of the whole batch, before sharding: the manifest's lines, or the INPUT
    /// arguments (a directory or an `s3://` prefix means the videos in it).
    ///
    /// # Errors
    /// The manifest or a listing cannot be read.
    pub fn list_inputs(&self, args: &RunArgs) -> anyhow::Result<Inputs> {
        if let Some(m) = &args.scale.inputs_from {
            let lines = match url_arg(m)? {
                Some(u) => {
                    let bytes = self.store()?.get_bytes(&u)?;
                    lanetrack::manifest::parse(&bytes, m)
                }
                None => lanetrack::manifest::read(Path::new(m)),
            };
            // A manifest that could not be read may be there next time (retry); one that names
            // nothing, or is not text, will not (a usage error).
            let lines = match lines {
                Ok(l) => l,
                Err(e @ ManifestError::Read { .. }) => return Err(e.into()),
                Err(e) => usage!("--inputs-from: {e}"),
            };
            let local_manifest = (!is_url(m)).then(|| Path::new(m));
            let mut out = Inputs::default();
            let mut seen = std::collections::HashSet::new();
            for l in lines {
                let p = match local_manifest {
                    Some(manifest) => lanetrack::manifest::resolve(manifest, &l),
                    None => PathBuf::from(&l),
                };
                // `one.mp4`, `./one.mp4` and `../d/one.mp4` are one file: the same canonical
                // path (a missing file keeps its spelling, and fails once, in its turn).
                let key = std::fs::canonicalize(&p).unwrap_or_else(|_| p.clone());
                // A line met again keeps its first position; the position of every other line
                // stays its own, so one duplicate does not move the others between shards.
                if seen.insert(key) {
                    out.files.push(p);
                } else {
                    out.duplicates.push(p);
                }
            }
            return Ok(out);
        }
        let mut out = Inputs::default();
        let mut local = Vec::new();
        for p in &args.inputs {
            let s = p.to_string_lossy();
            let Some(u) = url_arg(&s)? else {
                local.push(p.clone());
                continue;
            };
            if is_video_name(Path::new(u.file_name())) {
                out.files.push(p.clone());
                continue;
            }
            // Anything else is a prefix: the videos under it (all depths: keys have no folders).
            let found: Vec<S3Url> = self
                .store()?
                .list(&u)?
                .into_iter()
                .filter(|k| is_video_name(Path::new(k.file_name())))
                .collect();
            if found.is_empty() {
                out.empty_dirs.push(p.clone());
            }
            out.files
                .extend(found.iter().map(|k| PathBuf::from(k.to_string())));
        }
        if !local.is_empty() {
            let l = expand_inputs(&local)?;
            out.files.extend(l.files);
            out.empty_dirs.extend(l.empty_dirs);
            out.duplicates.extend(l.duplicates);
        }
        Ok(out)
    }

    /// Whether `--skip-existing` looks at markers on this machine (not under an `s3://`
    /// output prefix), which say which input they are of.
    pub fn skips_by_local_marker(&self) -> bool {
        self.skip_existing && self.remote_out.is_none()
    }

    /// Positions (into `inputs`) of the files this shard runs.
    pub fn select(&self, inputs: &[PathBuf]) -> Vec<usize> {
        let keys: Vec<String> = inputs
            .iter()
            .map(|p| p.to_string_lossy().into_owned())
            .collect();
        shard::select(&keys, self.shard, self.by_position)
    }

    /// Where the batch's outputs are written on this machine: `-o` (default `.`), or a scratch
    /// directory when `-o` is an `s3://` prefix.
    pub fn local_outdir(&self, args: &RunArgs) -> PathBuf {
        match (&self.scratch, &self.remote_out) {
            (Some(s), Some(_)) => s.out.clone(),
            _ => args.output.clone().unwrap_or_else(|| PathBuf::from(".")),
        }
    }

    /// The default batch summary's file name: `batch.json`, or `batch-I-of-N.json` for a shard.
    pub fn batch_summary_name(&self, sharded: bool) -> String {
        if sharded {
            format!("batch-{}.json", self.shard.label())
        } else {
            "batch.json".into()
        }
    }

    pub fn shard_info(&self, batch_files: usize) -> Option<ShardInfo> {
        self.source.map(|source| ShardInfo {
            index: self.shard.index,
            count: self.shard.count,
            source,
            batch_files,
            assigned_by: if self.by_position { "position" } else { "name" },
        })
    }

    /// Where `local` (an output in the scratch directory) goes under the `s3://` prefix.
    fn remote_for(&self, local: &Path) -> Option<S3Url> {
        let prefix = self.remote_out.as_ref()?;
        let name = local.file_name()?.to_string_lossy();
        Some(prefix.join(&name))
    }

    /// One file's turn: skipped when its marker exists (with `--skip-existing`), else its input
    /// downloaded when it is a URL, `run` on a job with local paths, and the outputs uploaded
    /// when `-o` is a URL, the summary last and create-only.
    pub fn run_job(&self, job: &Job, run: impl FnOnce(&Job) -> anyhow::Result<RunSummary>) -> Turn {
        match self.try_run_job(job, run) {
            Ok(t) => t,
            Err(e) => Turn::Ran(Box::new(Err(e))),
        }
    }

    fn try_run_job(
        &self,
        job: &Job,
        run: impl FnOnce(&Job) -> anyhow::Result<RunSummary>,
    ) -> anyhow::Result<Turn> {
        let marker = job.summary.as_deref();
        if self.skip_existing {
            if let Some(m) = marker {
                if let Some(why) = self.done_before(m, &job.input)? {
                    return Ok(Turn::Skipped(why));
                }
            }
        }
        let input_str = job.input.to_string_lossy().into_owned();
        let (local_input, _download) = match url_arg(&input_str)? {
            None => (job.input.clone(), None),
            Some(u) => {
                let scratch = self
                    .scratch
                    .as_ref()
                    .context("internal error: no scratch directory for a URL input")?;
                // The summary's own name keeps downloads of equal file names apart.
                let stem = marker
                    .and_then(|m| m.file_name())
                    .map(|n| n.to_string_lossy().replace(".summary.json", ""))
                    .unwrap_or_else(|| "input".into());
                let local = scratch.inputs.join(format!("{stem}-{}", u.file_name()));
                let guard = Removed(local.clone());
                self.store()?.download(&u, &local)?;
                (local, Some(guard))
            }
        };
        let local_job = Job {
            input: local_input,
            output: job.output.clone(),
            report: job.report.clone(),
            plot: job.plot.clone(),
            summary: job.summary.clone(),
            camera: job.camera.clone(),
            threads: job.threads,
            cpu_limit: job.cpu_limit,
        };
        let result = run(&local_job);
        let Some(_) = &self.remote_out else {
            return Ok(Turn::Ran(Box::new(result)));
        };
        let done = match result {
            Ok(d) => d,
            Err(e) => return Ok(Turn::Ran(Box::new(Err(e)))),
        };
        // Everything this file wrote to scratch goes once the turn is over.
        let _cleanup: Vec<Removed> = [&job.output, &job.report, &job.plot, &job.summary]
            .into_iter()
            .flatten()
            .map(|p| Removed(p.clone()))
            .collect();
        if done.interrupted() {
            // A partial file is not done: nothing goes up, so the next run redoes it.
            return Ok(Turn::Ran(Box::new(Ok(done))));
        }
        for p in [&job.output, &job.report, &job.plot].into_iter().flatten() {
            if let Some(url) = self.remote_for(p) {
                if p.exists() {
                    self.store()?.upload(p, &url)?;
                }
            }
        }
        if let Some(m) = marker {
            self.rewrite_summary(m, job, &input_str)?;
            if let Some(url) = self.remote_for(m) {
                if self.store()?.create_only(m, &url)? == Created::AlreadyExists {
                    return Ok(Turn::Skipped(format!(
                        "another task finished it first ({url} was there when this one was done)"
                    )));
                }
            }
        }
        Ok(Turn::Ran(Box::new(Ok(done))))
    }

    /// The summary names the input and output as the user knows them (URLs), not the scratch
    /// copies it was made from.
    fn rewrite_summary(&self, path: &Path, job: &Job, input: &str) -> anyhow::Result<()> {
        let text = std::fs::read(path).with_context(|| format!("read {}", path.display()))?;
        let mut v: serde_json::Value = serde_json::from_slice(&text)
            .with_context(|| format!("{}: summary is not JSON", path.display()))?;
        v["input"] = serde_json::Value::String(input.to_string());
        if let Some(url) = job.output.as_deref().and_then(|o| self.remote_for(o)) {
            v["output"] = serde_json::Value::String(url.to_string());
        }
        super::job::write_json(path, &v)?;
        Ok(())
    }

    /// `Some(why)` when `marker` shows an earlier run finished this file: a summary at the
    /// output prefix, or a local summary of this very file (its `input_file`: path, size and
    /// modification time) not marked `interrupted` (a stopped run writes one for the frames it
    /// did, which must not count as done).
    fn done_before(&self, marker: &Path, input: &Path) -> anyhow::Result<Option<String>> {
        if let Some(url) = self.remote_for(marker) {
            return Ok(self.store()?.exists(&url)?.then(|| format!("{url} exists")));
        }
        let ours = super::markers::marker_of(marker, input);
        let finished = ours == super::markers::Marker::Ours { finished: true };
        Ok(finished.then(|| format!("{} exists", marker.display())))
    }

    /// After the batch: an `s3://` output gets the batch summary too (replacing an earlier
    /// run's, which is what a rerun means).
    ///
    /// # Errors
    /// The upload fails.
    pub fn publish_batch_summary(&self, local: &Path) -> anyhow::Result<Option<String>> {
        let Some(url) = self.remote_for(local) else {
            return Ok(None);
        };
        // Only the default one, written to scratch; a --batch-summary path stays where it is.
        if !self
            .scratch
            .as_ref()
            .is_some_and(|s| local.starts_with(&s.out))
        {
            return Ok(None);
        }
        self.store()?.upload(local, &url)?;
        Ok(Some(url.to_string()))
    }

    /// The input and outputs of an entry as the user named them (URLs), not scratch paths.
    pub fn fix_entry(&self, entry: &mut FileEntry) {
        if self.remote_out.is_none() {
            return;
        }
        for f in [&mut entry.output, &mut entry.report, &mut entry.summary] {
            if let Some(p) = f.as_ref() {
                if let Some(url) = self.remote_for(Path::new(p)) {
                    *f = Some(url.to_string());
                }
            }
        }
    }
}

/// A file removed when dropped (best effort: it may never have been written).
struct Removed(PathBuf);

impl Drop for Removed {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// A private directory under `$TMPDIR` for downloads and outputs on their way to object
/// storage, removed with everything in it when the batch ends.
struct Scratch {
    root: PathBuf,
    inputs: PathBuf,
    out: PathBuf,
}

impl Scratch {
    fn new() -> anyhow::Result<Scratch> {
        let base = std::env::temp_dir();
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let root = base.join(format!("lanetrack-{}-{nanos}", std::process::id()));
        let inputs = root.join("in");
        let out = root.join("out");
        for d in [&inputs, &out] {
            std::fs::create_dir_all(d)
                .with_context(|| format!("{}: cannot create scratch directory", d.display()))?;
        }
        Ok(Scratch { root, inputs, out })
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}
