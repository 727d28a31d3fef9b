//! `--skip-existing`: a file's summary is the marker that it was finished, and the marker says
//! which input it was of: the summary's `input_file` for a local file (canonical path, size and
//! modification time), its `input_object` for an `s3://` one (key, size, ETag). A marker of
//! another input with the same name (dashcams call every card's first clip `FILE0001.MP4`) is
//! not this input's: the input is processed, under a name whose outputs belong to nobody else,
//! and a finished input is found under whichever name it got. The markers may be local files or
//! objects under an `s3://` prefix: this module sees only their bytes, through the lookups its
//! callers give it ([`super::turn`]).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use lanetrack::remote::ObjectId;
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

/// What an input is, to tell its markers from another input's of the same name.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Identity {
    /// A local file as it is now.
    File(InputFile),
    /// An `s3://` object as it is now.
    Object(ObjectId),
    /// Neither could be found (a missing file, an object not there): the input as named, which
    /// fails in its turn, but must not take another file's name meanwhile.
    Named(String),
}

impl Identity {
    /// A local input's identity (`Named` when it is not a regular file of this machine).
    pub(crate) fn of_path(input: &Path) -> Identity {
        InputFile::of(input)
            .map(Identity::File)
            .unwrap_or_else(|| Identity::Named(input.to_string_lossy().into_owned()))
    }
}

/// What the marker `text` (`None`: no marker there) says about the input `input`.
pub(crate) fn marker_says(text: Option<&[u8]>, input: &Identity) -> Marker {
    let Some(text) = text else {
        return Marker::Absent;
    };
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(text) else {
        return Marker::Absent;
    };
    let finished = v["interrupted"] == serde_json::Value::Bool(false);
    let named = v["input"].as_str();
    let ours = match input {
        Identity::File(now) => match serde_json::from_value::<InputFile>(v["input_file"].clone()) {
            Ok(recorded) => *now == recorded,
            // A summary without `input_file` (an older lanetrack): the input as it was named,
            // which must still be this file.
            Err(_) => named.is_some_and(|n| same_path(Path::new(n), Path::new(&now.path))),
        },
        Identity::Object(now) => {
            match serde_json::from_value::<ObjectId>(v["input_object"].clone()) {
                Ok(recorded) => now.same_object(&recorded),
                // An older lanetrack recorded only the URL: the same key, whatever is there now.
                Err(_) => named == Some(now.url.as_str()),
            }
        }
        Identity::Named(now) => named.is_some_and(|n| same_path(Path::new(n), Path::new(now))),
    };
    if !ours {
        return Marker::Other;
    }
    Marker::Ours { finished }
}

/// The same file by canonical path, or the same spelling where either cannot be resolved.
fn same_path(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// The look-ups [`names_by_marker`] makes, each once: a name's marker (its bytes, `None` when
/// there is none) and an input's identity, both fallible (object storage may not answer).
struct Lookups<M, I> {
    marker: M,
    identity: I,
    texts: HashMap<String, Option<Vec<u8>>>,
    ids: HashMap<usize, Identity>,
}

impl<M, I> Lookups<M, I>
where
    M: Fn(&str) -> anyhow::Result<Option<Vec<u8>>>,
    I: Fn(usize) -> anyhow::Result<Identity>,
{
    fn text(&mut self, name: &str) -> anyhow::Result<Option<&[u8]>> {
        if !self.texts.contains_key(name) {
            let t = (self.marker)(name)?;
            self.texts.insert(name.to_string(), t);
        }
        Ok(self.texts.get(name).and_then(|t| t.as_deref()))
    }

    fn exists(&mut self, name: &str) -> anyhow::Result<bool> {
        Ok(self.text(name)?.is_some())
    }

    /// What `name`'s marker says of input `i`; the input's identity is looked up only when
    /// there is a marker to compare it with.
    fn says(&mut self, name: &str, i: usize) -> anyhow::Result<Marker> {
        if !self.exists(name)? {
            return Ok(Marker::Absent);
        }
        if !self.ids.contains_key(&i) {
            let id = (self.identity)(i)?;
            self.ids.insert(i, id);
        }
        let text = self.texts.get(name).and_then(|t| t.as_deref());
        Ok(self
            .ids
            .get(&i)
            .map_or(Marker::Absent, |id| marker_says(text, id)))
    }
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
/// input takes a name whose marker is another input's. `marker` reads a name's marker (`None`:
/// none there), `identity` says what input `i` is; each is asked once per name or input, and an
/// identity only where a marker is there to compare it with.
///
/// # Errors
/// A look-up fails (object storage did not answer).
pub(crate) fn names_by_marker(
    inputs: &[PathBuf],
    names: Vec<String>,
    marker: impl Fn(&str) -> anyhow::Result<Option<Vec<u8>>>,
    identity: impl Fn(usize) -> anyhow::Result<Identity>,
) -> anyhow::Result<Vec<String>> {
    let mut look = Lookups {
        marker,
        identity,
        texts: HashMap::new(),
        ids: HashMap::new(),
    };
    let stems: Vec<String> = inputs.iter().map(|p| stem_of(p)).collect();
    let mut chosen: Vec<Option<String>> = vec![None; inputs.len()];
    let mut taken = HashSet::new();
    // First every finished input finds its own marker, under whichever name it got.
    for i in 0..inputs.len() {
        let same_stem = stems.iter().filter(|s| **s == stems[i]).count();
        for k in 1..=MAX_SUFFIX {
            let name = candidate(&stems[i], k);
            if !look.exists(&name)? && k > same_stem {
                break;
            }
            if !taken.contains(&name) && look.says(&name, i)? == (Marker::Ours { finished: true }) {
                taken.insert(name.clone());
                chosen[i] = Some(name);
                break;
            }
        }
    }
    // Then the others take their usual name, or the next one that is nobody else's.
    let plain: HashSet<&String> = stems.iter().collect();
    for i in 0..inputs.len() {
        if chosen[i].is_some() {
            continue;
        }
        let mut free = |name: &str, taken: &HashSet<String>| -> anyhow::Result<bool> {
            Ok(!taken.contains(name) && look.says(name, i)? != Marker::Other)
        };
        let mut name = names[i].clone();
        if !free(&names[i], &taken)? {
            for k in 2..=MAX_SUFFIX {
                let n = candidate(&stems[i], k);
                if !plain.contains(&n) && free(&n, &taken)? {
                    name = n;
                    break;
                }
            }
        }
        taken.insert(name.clone());
        chosen[i] = Some(name);
    }
    Ok(chosen
        .into_iter()
        .zip(names)
        .map(|(c, n)| c.unwrap_or(n))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    fn object(url: &str, e_tag: &str) -> ObjectId {
        ObjectId {
            url: url.into(),
            bytes: 1000,
            e_tag: Some(format!("\"{e_tag}\"")),
            last_modified: "2026-12-01T10:00:00+00:00".into(),
        }
    }

    /// A finished summary of `id`, as `turn` uploads it.
    fn marker_of(id: &ObjectId) -> Vec<u8> {
        serde_json::to_vec(&serde_json::json!({
            "input": id.url, "input_file": null, "input_object": id, "interrupted": false,
        }))
        .unwrap()
    }

    /// `names_by_marker` over `s3://` inputs whose objects are `now`, with `markers` (name,
    /// marker bytes) under the output prefix.
    fn names(now: &[ObjectId], markers: &[(&str, Vec<u8>)]) -> Vec<String> {
        let inputs: Vec<PathBuf> = now.iter().map(|o| PathBuf::from(&o.url)).collect();
        let unique = lanetrack::batch::unique_names(&inputs);
        let read = |n: &str| {
            Ok(markers
                .iter()
                .find(|(m, _)| *m == n)
                .map(|(_, t)| t.clone()))
        };
        names_by_marker(&inputs, unique, read, |i| {
            Ok(Identity::Object(now[i].clone()))
        })
        .unwrap()
    }

    #[test]
    fn a_new_object_under_a_finished_ones_file_name_was_skipped() {
        let day1 = object("s3://cams/day1/FILE0001.MP4", "aaa");
        let day2 = object("s3://cams/day2/FILE0001.MP4", "bbb");
        let markers = [("FILE0001", marker_of(&day1))];
        // day2 comes first, so it would be FILE0001 by position: the marker says whose that is.
        assert_eq!(
            names(&[day2.clone(), day1.clone()], &markers),
            ["FILE0001-2", "FILE0001"]
        );
        let id = Identity::Object(day2);
        assert_eq!(
            marker_says(Some(&markers[0].1), &id),
            Marker::Other,
            "another key's marker"
        );
        let id = Identity::Object(day1);
        assert_eq!(
            marker_says(Some(&markers[0].1), &id),
            Marker::Ours { finished: true }
        );
    }

    #[test]
    fn an_object_replaced_under_the_same_key_was_skipped() {
        let old = object("s3://cams/in/c2.mp4", "aaa");
        let new = object("s3://cams/in/c2.mp4", "ccc");
        let markers = [("c2", marker_of(&old))];
        assert_eq!(names(std::slice::from_ref(&new), &markers), ["c2-2"]);
        assert_eq!(
            marker_says(Some(&markers[0].1), &Identity::Object(new.clone())),
            Marker::Other
        );
        // Once done, the new one is found under the name it got.
        let markers = [("c2", marker_of(&old)), ("c2-2", marker_of(&new))];
        assert_eq!(names(&[new], &markers), ["c2-2"]);
    }

    #[test]
    fn the_same_object_is_known_by_etag_or_by_time_where_there_is_none() {
        let a = object("s3://cams/in/c.mp4", "aaa");
        let mut b = a.clone();
        b.last_modified = "2026-12-02T10:00:00+00:00".into();
        assert!(a.same_object(&b), "one ETag: one content");
        b.e_tag = None;
        assert!(!a.same_object(&b), "no ETag: the time decides");
        b.last_modified = a.last_modified.clone();
        assert!(a.same_object(&b));
        b.bytes += 1;
        assert!(!a.same_object(&b));
        let mut c = a.clone();
        c.url = "s3://cams/in2/c.mp4".into();
        assert!(!a.same_object(&c));
    }

    #[test]
    fn an_older_marker_without_input_object_counts_by_its_url() {
        let old = serde_json::to_vec(&serde_json::json!({
            "input": "s3://cams/in/c.mp4", "interrupted": false,
        }))
        .unwrap();
        let same = Identity::Object(object("s3://cams/in/c.mp4", "aaa"));
        let other = Identity::Object(object("s3://cams/in2/c.mp4", "aaa"));
        assert_eq!(
            marker_says(Some(&old), &same),
            Marker::Ours { finished: true }
        );
        assert_eq!(marker_says(Some(&old), &other), Marker::Other);
        assert_eq!(marker_says(None, &same), Marker::Absent);
    }

    #[test]
    fn an_input_is_looked_up_only_where_a_marker_is_there() {
        let inputs = [PathBuf::from("s3://cams/in/a.mp4")];
        let asked = Cell::new(0);
        let got = names_by_marker(
            &inputs,
            vec!["a".into()],
            |_| Ok(None),
            |_| {
                asked.set(asked.get() + 1);
                Ok(Identity::Named("s3://cams/in/a.mp4".into()))
            },
        )
        .unwrap();
        assert_eq!((got, asked.get()), (vec!["a".to_string()], 0));
        let failing = names_by_marker(
            &inputs,
            vec!["a".into()],
            |_| anyhow::bail!("store down"),
            |_| Ok(Identity::Named(String::new())),
        );
        assert!(failing.is_err(), "a store that does not answer is an error");
    }
}
