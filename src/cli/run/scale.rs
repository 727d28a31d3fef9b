//! `lanetrack run`'s scale-out plan: which share of a batch this task runs (`--shard`,
//! `--inputs-from`), what it may skip (`--skip-existing`), and inputs and outputs in object
//! storage, checked with the rest of the plan before anything runs. The flags are parsed in
//! [`super::args`]; running one file of such a batch (download, skip, upload around the
//! ordinary per-file run) is [`super::turn`]'s.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::args::RunArgs;
use crate::cli::usage;
use lanetrack::batch::{expand_inputs, is_video_name, Inputs, ShardInfo};
use lanetrack::manifest::ManifestError;
use lanetrack::remote::{is_url, RemoteError, S3Url, Store};
use lanetrack::shard::{self, Shard, ShardSource};

/// The scale-out side of one batch, checked before anything runs.
pub(crate) struct Scale {
    pub shard: Shard,
    source: Option<ShardSource>,
    pub(super) skip_existing: bool,
    /// Whether inputs are keyed by manifest position (else by name).
    by_position: bool,
    pub(super) store: Option<Store>,
    /// `-o s3://…`: every output goes there; the local output directory is scratch.
    pub(super) remote_out: Option<S3Url>,
    /// Downloads and outputs on their way up, removed when the batch ends.
    pub(super) scratch: Option<Scratch>,
}

pub(super) fn url_arg(s: &str) -> anyhow::Result<Option<S3Url>> {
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
    pub(super) fn store(&self) -> anyhow::Result<&Store> {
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
}

/// A private directory under `$TMPDIR` for downloads and outputs on their way to object
/// storage, removed with everything in it when the batch ends.
pub(super) struct Scratch {
    root: PathBuf,
    pub(super) inputs: PathBuf,
    pub(super) out: PathBuf,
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
