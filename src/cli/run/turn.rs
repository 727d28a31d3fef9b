//! One file's turn in a batch: skipped when an earlier run finished it (`--skip-existing`),
//! else its input downloaded when it is a URL, the ordinary per-file run on local paths, and
//! the outputs uploaded when `-o` is an `s3://` prefix, the summary last and create-only. The
//! checks were made when the plan was ([`super::scale`]); this only runs it.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::markers::{marker_says, names_by_marker, Identity, Marker};
use super::plan::Job;
use super::scale::{url_arg, Scale};
use lanetrack::batch::FileEntry;
use lanetrack::remote::{Created, ObjectId, S3Url};
use lanetrack::RunSummary;

/// What one file's turn came to.
pub(crate) enum Turn {
    /// Boxed: a run summary is large beside the skip reason.
    Ran(Box<anyhow::Result<RunSummary>>),
    /// Not run, and why.
    Skipped(String),
}

impl Scale {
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
        let (local_input, _download, object) = match url_arg(&input_str)? {
            None => (job.input.clone(), None, None),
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
                let object = self.store()?.download(&u, &local)?;
                (local, Some(guard), Some(object))
            }
        };
        let local_job = Job {
            input: local_input,
            output: job.output.clone(),
            report: job.report.clone(),
            plot: job.plot.clone(),
            summary: job.summary.clone(),
            threads: job.threads,
            cpu_limit: job.cpu_limit,
        };
        let done = match run(&local_job) {
            Ok(d) => d,
            Err(e) => return Ok(Turn::Ran(Box::new(Err(e)))),
        };
        // The marker must name the input, not its scratch copy, wherever it stays.
        if let Some(m) = marker.filter(|m| m.exists()) {
            if object.is_some() || self.remote_out.is_some() {
                self.rewrite_summary(m, job, &input_str, object.as_ref())?;
            }
        }
        if self.remote_out.is_none() {
            return Ok(Turn::Ran(Box::new(Ok(done))));
        }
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
    /// copies it was made from; an `s3://` input is recorded as the object downloaded
    /// (`input_object`), the scratch copy's `input_file` dropped.
    fn rewrite_summary(
        &self,
        path: &Path,
        job: &Job,
        input: &str,
        object: Option<&ObjectId>,
    ) -> anyhow::Result<()> {
        let text = std::fs::read(path).with_context(|| format!("read {}", path.display()))?;
        let mut v: serde_json::Value = serde_json::from_slice(&text)
            .with_context(|| format!("{}: summary is not JSON", path.display()))?;
        v["input"] = serde_json::Value::String(input.to_string());
        if let Some(object) = object {
            v["input_file"] = serde_json::Value::Null;
            v["input_object"] = serde_json::to_value(object)?;
        }
        if let Some(url) = job.output.as_deref().and_then(|o| self.remote_for(o)) {
            v["output"] = serde_json::Value::String(url.to_string());
        }
        super::job::write_json(path, &v)?;
        Ok(())
    }

    /// What `input` is now: a local file's path, size and time; an `s3://` object's key, size
    /// and ETag (one look-up).
    ///
    /// # Errors
    /// Object storage does not answer.
    pub(super) fn identity(&self, input: &Path) -> anyhow::Result<Identity> {
        let s = input.to_string_lossy();
        let Some(url) = url_arg(&s)? else {
            return Ok(Identity::of_path(input));
        };
        Ok(match self.store()?.head(&url)? {
            Some(id) => Identity::Object(id),
            None => Identity::Named(s.into_owned()),
        })
    }

    /// The marker whose local path is `marker` (its object under an `s3://` output), its bytes
    /// (`None`: there is none), and where it is, for messages. A local marker that cannot be
    /// read counts as none, as before a first run.
    ///
    /// # Errors
    /// Object storage does not answer.
    fn read_marker(&self, marker: &Path) -> anyhow::Result<(Option<Vec<u8>>, String)> {
        Ok(match self.remote_for(marker) {
            Some(url) => (self.store()?.get_if_exists(&url)?, url.to_string()),
            None => (std::fs::read(marker).ok(), marker.display().to_string()),
        })
    }

    /// `Some(why)` when `marker` shows an earlier run finished this very input: a summary (at
    /// the output prefix or here) whose `input_file` or `input_object` is this input as it is
    /// now, not marked `interrupted` (a stopped run writes one for the frames it did, which
    /// must not count as done).
    ///
    /// # Errors
    /// Object storage does not answer, or the marker is another input's: its name was free
    /// when the batch was planned, and another run has finished a different file under it
    /// since; this file's outputs would replace that one's.
    fn done_before(&self, marker: &Path, input: &Path) -> anyhow::Result<Option<String>> {
        let (text, place) = self.read_marker(marker)?;
        if text.is_none() {
            return Ok(None);
        }
        match marker_says(text.as_deref(), &self.identity(input)?) {
            Marker::Ours { finished: true } => Ok(Some(format!("{place} exists"))),
            Marker::Other => anyhow::bail!(
                "{place} is now the completion marker of another input (finished since this \
                 batch began); not replacing its outputs: run again to give {} a name of its own",
                input.display()
            ),
            Marker::Ours { finished: false } | Marker::Absent => Ok(None),
        }
    }

    /// The batch's output names adjusted by the markers already there (see
    /// [`names_by_marker`]): `marker` gives a name's marker path on this machine, whose
    /// object is looked for under an `s3://` output. The prefix is listed once, so a name
    /// without a marker costs no request.
    ///
    /// # Errors
    /// Object storage does not answer.
    pub fn names_by_marker(
        &self,
        inputs: &[PathBuf],
        names: Vec<String>,
        marker: impl Fn(&str) -> PathBuf,
    ) -> anyhow::Result<Vec<String>> {
        let listed: Option<std::collections::HashSet<String>> = match &self.remote_out {
            Some(prefix) => Some(
                self.store()?
                    .list(prefix)?
                    .into_iter()
                    .map(|u| u.key)
                    .collect(),
            ),
            None => None,
        };
        let read = |name: &str| -> anyhow::Result<Option<Vec<u8>>> {
            let path = marker(name);
            match (&listed, self.remote_for(&path)) {
                (Some(keys), Some(url)) if !keys.contains(&url.key) => Ok(None),
                _ => Ok(self.read_marker(&path)?.0),
            }
        };
        names_by_marker(inputs, names, read, |i| self.identity(&inputs[i]))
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
