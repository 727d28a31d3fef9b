//! `--skip-existing` on local outputs: a file's summary is the marker that it was finished, and
//! the marker says which file it was of (the summary's `input_file`: canonical path, size and
//! modification time). A marker of another file with the same name (dashcams call every card's
//! first clip `FILE0001.MP4`) is not this file's: the file is processed, under a name whose
//! outputs belong to nobody else, and a finished file is found under whichever name it got.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use lanetrack::report::InputFile;

/// Names tried for one stem: `clip`, `clip-2`, `clip-3`… up to this many.
const MAX_SUFFIX: usize = 1000;

/// Whose a marker is.
#[derive(Debug, PartialEq)]
pub(crate) enum Marker {
    /// No marker there (or not one of ours).
    Absent,
    /// A marker of this input: `finished` unless the run was interrupted.
    Ours { finished: bool },
    /// A marker of another input.
    Other,
}

/// What the marker at `marker` says about `input`.
pub(crate) fn marker_of(marker: &Path, input: &Path) -> Marker {
    let Ok(text) = std::fs::read(marker) else {
        return Marker::Absent;
    };
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&text) else {
        return Marker::Absent;
    };
    let finished = v["interrupted"] == serde_json::Value::Bool(false);
    // A URL (downloaded to a scratch copy for the run) is known by its marker's name alone.
    let Some(now) = InputFile::of(input) else {
        return Marker::Ours { finished };
    };
    let ours = match serde_json::from_value::<InputFile>(v["input_file"].clone()) {
        Ok(recorded) => now == recorded,
        // A summary without `input_file` (standard input, a URL, an older lanetrack): the
        // input as it was named, which a local file must still be.
        Err(_) => v["input"].as_str().is_some_and(|named| {
            let named = Path::new(named);
            match (std::fs::canonicalize(named), std::fs::canonicalize(input)) {
                (Ok(a), Ok(b)) => a == b,
                _ => named == input,
            }
        }),
    };
    if !ours {
        return Marker::Other;
    }
    Marker::Ours { finished }
}

fn candidate(stem: &str, k: usize) -> String {
    if k == 1 {
        stem.to_string()
    } else {
        format!("{stem}-{k}")
    }
}

fn stem_of(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "input".into())
}

/// The batch's names (`names`, from [`lanetrack::batch::unique_names`]) changed where earlier
/// markers say otherwise: an input finished before keeps the name its marker is under, and no
/// input takes a name whose marker is another file's. `marker` gives a name's marker path.
pub(crate) fn names_by_marker(
    inputs: &[PathBuf],
    names: Vec<String>,
    marker: impl Fn(&str) -> PathBuf,
) -> Vec<String> {
    let stems: Vec<String> = inputs.iter().map(|p| stem_of(p)).collect();
    let mut chosen: Vec<Option<String>> = vec![None; inputs.len()];
    let mut taken = HashSet::new();
    // First every finished input finds its own marker, under whichever name it got.
    for (i, input) in inputs.iter().enumerate() {
        let same_stem = stems.iter().filter(|s| **s == stems[i]).count();
        for k in 1..=MAX_SUFFIX {
            let name = candidate(&stems[i], k);
            let m = marker(&name);
            if !m.exists() && k > same_stem {
                break;
            }
            if !taken.contains(&name) && marker_of(&m, input) == (Marker::Ours { finished: true }) {
                taken.insert(name.clone());
                chosen[i] = Some(name);
                break;
            }
        }
    }
    // Then the others take their usual name, or the next one that is nobody else's.
    let plain: HashSet<&String> = stems.iter().collect();
    for (i, input) in inputs.iter().enumerate() {
        if chosen[i].is_some() {
            continue;
        }
        let free = |name: &str, taken: &HashSet<String>| {
            !taken.contains(name) && marker_of(&marker(name), input) != Marker::Other
        };
        let name = if free(&names[i], &taken) {
            names[i].clone()
        } else {
            (2..=MAX_SUFFIX)
                .map(|k| candidate(&stems[i], k))
                .find(|n| !plain.contains(n) && free(n, &taken))
                .unwrap_or_else(|| names[i].clone())
        };
        taken.insert(name.clone());
        chosen[i] = Some(name);
    }
    chosen
        .into_iter()
        .zip(names)
        .map(|(c, n)| c.unwrap_or(n))
        .collect()
}
