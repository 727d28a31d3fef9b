//! Splitting a batch among the tasks of a cluster job: which inputs belong to task I of N
//! (`--shard`), from the scheduler's variables.
//!
//! lanetrack runs no scheduler of its own. A Slurm array, a Kubernetes Indexed Job, an AWS Batch
//! array job (or HTCondor and Argo, which pass the index on the command line) starts N copies of
//! the same command; each copy works out its own index and count ([`resolve`]) and keeps only its
//! share of the inputs ([`Shard::owns`]).
//!
//! The share must not depend on when or where a task runs, nor on what a live listing returns at
//! that moment, so it is a pure function of one input:
//! - in a frozen manifest (`--inputs-from`), its position: line `p` (0-based, counting only the
//!   lines that name an input) belongs to shard `p mod N`, which deals the files out like cards;
//! - otherwise, its file name (the last path or URL segment, so `/mnt/a/clip.mp4` and
//!   `s3://b/a/clip.mp4` agree across mount points): shard [`name_hash`]`(name) mod N`.
//!
//! Either way every input has exactly one shard: the shards are disjoint and cover the inputs,
//! whatever order the tasks run in.

use std::fmt;
use std::str::FromStr;

/// The largest shard count accepted: far more tasks than any array job runs, small enough that
/// `index/count` arithmetic never overflows.
pub const MAX_SHARDS: u32 = 1_000_000;

/// A bad `--shard` value or scheduler variable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("invalid --shard {0:?} (expected I/N, such as 0/4, or auto)")]
    Syntax(String),
    #[error("invalid shard count {0} (expected 1 to {MAX_SHARDS})")]
    Count(u64),
    #[error("invalid shard index {index} for {count} shards (expected 0 to {})", count - 1)]
    Index { index: u64, count: u32 },
    #[error("{name}={value:?} is not a whole number")]
    NotANumber { name: &'static str, value: String },
    #[error(
        "--shard auto: no scheduler variable set (looked for SLURM_ARRAY_TASK_ID, \
         JOB_COMPLETION_INDEX, AWS_BATCH_JOB_ARRAY_INDEX); give --shard I/N instead"
    )]
    NoScheduler,
    #[error(
        "--shard auto: variables of more than one scheduler are set ({0} and {1}); give --shard \
         I/N instead"
    )]
    Ambiguous(&'static str, &'static str),
    #[error("--shard auto: {index_var} is set but {count_hint}: add --shard-count N")]
    MissingCount {
        index_var: &'static str,
        count_hint: &'static str,
    },
    #[error("--shard-count {given} disagrees with {var}={found}")]
    CountMismatch {
        given: u32,
        var: &'static str,
        found: u32,
    },
    #[error(
        "SLURM_ARRAY_TASK_ID={id} is not MIN + k*STEP for SLURM_ARRAY_TASK_MIN={min}, \
         SLURM_ARRAY_TASK_STEP={step}; for an array given as a list, use --shard \
         $SLURM_ARRAY_TASK_ID/N"
    )]
    SlurmOffGrid { id: u64, min: u64, step: u64 },
    #[error("--shard-count is for --shard auto (--shard I/N already gives the count)")]
    CountWithExplicit,
}

/// Task `index` of `count`: always `index < count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Shard {
    /// The whole batch as one shard.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// # Errors
    /// `count` is 0 or above [`MAX_SHARDS`], or `index >= count`.
    pub fn new(index: u64, count: u64) -> Result<Self, ShardError> {
        if count == 0 || count > u64::from(MAX_SHARDS) {
            return Err(ShardError::Count(count));
        }
        let count = count as u32;
        if index >= u64::from(count) {
            return Err(ShardError::Index { index, count });
        }
        Ok(Shard {
            index: index as u32,
            count,
        })
    }

    /// Which shard of `count` an input goes to, by the rule in the module doc.
    pub fn of(key: InputKey<'_>, count: u32) -> u32 {
        let count = count.max(1);
        match key {
            InputKey::Position(p) => (p % count as u64) as u32,
            InputKey::Name(name) => (name_hash(file_name(name)) % u64::from(count)) as u32,
        }
    }

    /// Whether this shard owns the input.
    pub fn owns(&self, key: InputKey<'_>) -> bool {
        Shard::of(key, self.count) == self.index
    }

    /// `I-of-N`, for file names (`batch-0-of-4.json`).
    pub fn label(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What decides an input's shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKey<'a> {
    /// Its position among a manifest's inputs (0-based).
    Position(u64),
    /// Its path or URL; only the last segment counts.
    Name(&'a str),
}

/// The last segment of a path or URL: what [`InputKey::Name`] hashes.
pub fn file_name(name: &str) -> &str {
    let trimmed = name.trim_end_matches('/');
    trimmed.rsplit('/').next().unwrap_or(trimmed)
}

/// The fixed hash behind name-based shards: 64-bit FNV-1a over the UTF-8 bytes, then the
/// SplitMix64 finaliser so that names differing only in their last characters still spread over
/// every shard under `mod N`. Fixed here, not `std`'s `DefaultHasher` (randomly seeded per
/// process and free to change between Rust releases): tasks built or run apart must agree.
pub fn name_hash(name: &str) -> u64 {
    splitmix64_finalise(fnv1a64(name.as_bytes()))
}

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// SplitMix64's output mix (Steele, Lea and Flood), a bijection on u64.
fn splitmix64_finalise(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The `--shard` flag: an explicit `I/N` or `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardArg {
    Explicit(Shard),
    Auto,
}

impl FromStr for ShardArg {
    type Err = ShardError;

    fn from_str(s: &str) -> Result<Self, ShardError> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("auto") {
            return Ok(ShardArg::Auto);
        }
        let syntax = || ShardError::Syntax(s.to_string());
        let (i, n) = t.split_once('/').ok_or_else(syntax)?;
        let i: u64 = i.trim().parse().map_err(|_| syntax())?;
        let n: u64 = n.trim().parse().map_err(|_| syntax())?;
        Ok(ShardArg::Explicit(Shard::new(i, n)?))
    }
}

/// Where a shard came from, recorded in the batch summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShardSource {
    /// `--shard I/N` (HTCondor's `$(Process)`, Argo's `{{item}}`, or by hand).
    Explicit,
    Slurm,
    Kubernetes,
    AwsBatch,
}

/// The shard a task runs: `--shard` (absent: the whole batch) resolved against the scheduler's
/// variables, which `var` looks up (`std::env::var` in the binary, a map in tests).
///
/// `--shard auto` reads, in this order of checks:
/// - Slurm: `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_COUNT` and
///   `SLURM_ARRAY_TASK_STEP` (1 if unset): index `(ID - MIN) / STEP` of `COUNT`;
/// - Kubernetes Indexed Job: `JOB_COMPLETION_INDEX`, with `--shard-count` (the Job's
///   `completions`), since the pod is not told the total;
/// - AWS Batch array job: `AWS_BATCH_JOB_ARRAY_INDEX` of `AWS_BATCH_JOB_ARRAY_SIZE`, or of
///   `--shard-count` when the size variable is not passed into the container.
///
/// `--shard-count`, given where the scheduler also states the count, must agree with it.
///
/// # Errors
/// No scheduler's variables (or two schedulers'), a variable that is not a number, a missing or
/// disagreeing count, an index outside the count.
pub fn resolve(
    arg: Option<ShardArg>,
    shard_count: Option<u32>,
    var: impl Fn(&str) -> Option<String>,
) -> Result<(Shard, Option<ShardSource>), ShardError> {
    match arg {
        None if shard_count.is_some() => Err(ShardError::CountWithExplicit),
        None => Ok((Shard::ALL, None)),
        Some(ShardArg::Explicit(_)) if shard_count.is_some() => Err(ShardError::CountWithExplicit),
        Some(ShardArg::Explicit(s)) => Ok((s, Some(ShardSource::Explicit))),
        Some(ShardArg::Auto) => {
            if let Some(n) = shard_count {
                // Checked here too, so a bad count is named as the flag's fault.
                Shard::new(0, u64::from(n))?;
            }
            let num = |name: &'static str| -> Result<Option<u64>, ShardError> {
                match var(name) {
                    None => Ok(None),
                    Some(v) if v.trim().is_empty() => Ok(None),
                    Some(v) => v
                        .trim()
                        .parse()
                        .map(Some)
                        .map_err(|_| ShardError::NotANumber { name, value: v }),
                }
            };
            let set: Vec<&'static str> = [
                "SLURM_ARRAY_TASK_ID",
                "JOB_COMPLETION_INDEX",
                "AWS_BATCH_JOB_ARRAY_INDEX",
            ]
            .into_iter()
            .filter(|n| var(n).is_some_and(|v| !v.trim().is_empty()))
            .collect();
            match set.as_slice() {
                [] => Err(ShardError::NoScheduler),
                [a, b, ..] => Err(ShardError::Ambiguous(a, b)),
                ["SLURM_ARRAY_TASK_ID"] => {
                    let id = num("SLURM_ARRAY_TASK_ID")?.unwrap_or(0);
                    let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
                    let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
                    let count = num("SLURM_ARRAY_TASK_COUNT")?;
                    let off_grid = ShardError::SlurmOffGrid { id, min, step };
                    let rel = id.checked_sub(min).ok_or(off_grid.clone())?;
                    if rel % step != 0 {
                        return Err(off_grid);
                    }
                    let count = agree(shard_count, "SLURM_ARRAY_TASK_COUNT", count).ok_or(
                        ShardError::MissingCount {
                            index_var: "SLURM_ARRAY_TASK_ID",
                            count_hint: "SLURM_ARRAY_TASK_COUNT is not",
                        },
                    )??;
                    Ok((Shard::new(rel / step, count)?, Some(ShardSource::Slurm)))
                }
                ["JOB_COMPLETION_INDEX"] => {
                    let index = num("JOB_COMPLETION_INDEX")?.unwrap_or(0);
                    let count = shard_count.ok_or(ShardError::MissingCount {
                        index_var: "JOB_COMPLETION_INDEX",
                        count_hint: "Kubernetes does not tell the pod the Job's completions",
                    })?;
                    Ok((
                        Shard::new(index, u64::from(count))?,
                        Some(ShardSource::Kubernetes),
                    ))
                }
                _ => {
                    let index = num("AWS_BATCH_JOB_ARRAY_INDEX")?.unwrap_or(0);
                    let size = num("AWS_BATCH_JOB_ARRAY_SIZE")?;
                    let count = agree(shard_count, "AWS_BATCH_JOB_ARRAY_SIZE", size).ok_or(
                        ShardError::MissingCount {
                            index_var: "AWS_BATCH_JOB_ARRAY_INDEX",
                            count_hint: "AWS_BATCH_JOB_ARRAY_SIZE is not",
                        },
                    )??;
                    Ok((Shard::new(index, count)?, Some(ShardSource::AwsBatch)))
                }
            }
        }
    }
}

/// The count from the flag and the scheduler's variable: `None` when neither has one, an error
/// when both do and differ.
fn agree(
    flag: Option<u32>,
    var: &'static str,
    found: Option<u64>,
) -> Option<Result<u64, ShardError>> {
    match (flag, found) {
        (None, None) => None,
        (Some(n), None) => Some(Ok(u64::from(n))),
        (None, Some(f)) => Some(Ok(f)),
        (Some(n), Some(f)) if u64::from(n) == f => Some(Ok(f)),
        (Some(n), Some(f)) => Some(Err(ShardError::CountMismatch {
            given: n,
            var,
            found: u32::try_from(f).unwrap_or(u32::MAX),
        })),
    }
}

/// Indices of the items this shard owns, in order. `by_position`: the items are a manifest's
/// inputs, keyed by their position; otherwise by their names.
pub fn select<S: AsRef<str>>(items: &[S], shard: Shard, by_position: bool) -> Vec<usize> {
    (0..items.len())
        .filter(|&i| {
            let key = if by_position {
                InputKey::Position(i as u64)
            } else {
                InputKey::Name(items[i].as_ref())
            };
            shard.owns(key)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, String)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        move |k| m.get(k).cloned()
    }

    fn vars(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let owned: Vec<(&str, String)> = pairs.iter().map(|(k, v)| (*k, v.to_string())).collect();
        env(&owned)
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        // From the FNV reference test suite (64-bit FNV-1a).
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn name_shards_are_pinned() {
        // The assignment is part of the interface (a rerun with a newer build must pick the same
        // files), so a change to the hash has to show up here. Values computed apart from this
        // code (a few lines of Python with the same constants).
        assert_eq!(name_hash("clip.mp4"), 0x86708a324e0ba74d);
        assert_eq!(name_hash("a.mp4"), 0xcd9c9650f1191d1f);
        let got: Vec<u32> = ["a.mp4", "b.mp4", "c.mp4", "drive-0001.mov"]
            .iter()
            .map(|n| Shard::of(InputKey::Name(n), 7))
            .collect();
        assert_eq!(got, [4, 1, 3, 4]);
        assert_eq!(
            Shard::of(InputKey::Name("/mnt/x/clip.mp4"), 5),
            Shard::of(InputKey::Name("s3://bucket/y/clip.mp4"), 5)
        );
    }

    #[test]
    fn parse_explicit_and_auto() {
        assert_eq!(
            "3/8".parse::<ShardArg>(),
            Ok(ShardArg::Explicit(Shard { index: 3, count: 8 }))
        );
        assert_eq!("AUTO".parse::<ShardArg>(), Ok(ShardArg::Auto));
        assert_eq!(
            "8/8".parse::<ShardArg>(),
            Err(ShardError::Index { index: 8, count: 8 })
        );
        assert_eq!("0/0".parse::<ShardArg>(), Err(ShardError::Count(0)));
        for bad in ["", "3", "a/b", "-1/4", "1/2/3", "1.5/4"] {
            assert_eq!(
                bad.parse::<ShardArg>(),
                Err(ShardError::Syntax(bad.into())),
                "{bad}"
            );
        }
    }

    #[test]
    fn auto_reads_each_scheduler() {
        let slurm = vars(&[
            ("SLURM_ARRAY_TASK_ID", "12"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            resolve(Some(ShardArg::Auto), None, slurm),
            Ok((Shard { index: 2, count: 4 }, Some(ShardSource::Slurm)))
        );
        let stepped = vars(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            resolve(Some(ShardArg::Auto), None, stepped).map(|r| r.0),
            Ok(Shard { index: 2, count: 4 })
        );
        let k8s = vars(&[("JOB_COMPLETION_INDEX", "5")]);
        assert_eq!(
            resolve(Some(ShardArg::Auto), Some(6), k8s),
            Ok((Shard { index: 5, count: 6 }, Some(ShardSource::Kubernetes)))
        );
        let aws = vars(&[
            ("AWS_BATCH_JOB_ARRAY_INDEX", "0"),
            ("AWS_BATCH_JOB_ARRAY_SIZE", "3"),
        ]);
        assert_eq!(
            resolve(Some(ShardArg::Auto), None, aws),
            Ok((Shard { index: 0, count: 3 }, Some(ShardSource::AwsBatch)))
        );
        let aws_no_size = vars(&[("AWS_BATCH_JOB_ARRAY_INDEX", "2")]);
        assert_eq!(
            resolve(Some(ShardArg::Auto), Some(3), aws_no_size).map(|r| r.0),
            Ok(Shard { index: 2, count: 3 })
        );
    }

    #[test]
    fn auto_refuses_what_cannot_be_a_shard() {
        let auto = Some(ShardArg::Auto);
        let e = vars;
        assert_eq!(resolve(auto, None, e(&[])), Err(ShardError::NoScheduler));
        assert!(matches!(
            resolve(auto, None, e(&[("JOB_COMPLETION_INDEX", "1")])),
            Err(ShardError::MissingCount { .. })
        ));
        assert!(matches!(
            resolve(auto, None, e(&[("AWS_BATCH_JOB_ARRAY_INDEX", "1")])),
            Err(ShardError::MissingCount { .. })
        ));
        assert_eq!(
            resolve(auto, Some(2), e(&[("JOB_COMPLETION_INDEX", "2")])),
            Err(ShardError::Index { index: 2, count: 2 })
        );
        assert!(matches!(
            resolve(
                auto,
                None,
                e(&[("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "0")])
            ),
            Err(ShardError::Ambiguous(..))
        ));
        assert!(matches!(
            resolve(auto, None, e(&[("JOB_COMPLETION_INDEX", "x")])),
            Err(ShardError::NotANumber { .. })
        ));
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ];
        assert_eq!(
            resolve(auto, Some(3), e(&slurm)),
            Err(ShardError::CountMismatch {
                given: 3,
                var: "SLURM_ARRAY_TASK_COUNT",
                found: 2
            })
        );
        assert_eq!(resolve(auto, Some(0), e(&slurm)), Err(ShardError::Count(0)));
        // A list array (--array=1,5): ID - MIN is no index into a count of 2.
        let listed = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ];
        assert_eq!(
            resolve(auto, None, e(&listed)),
            Err(ShardError::Index { index: 4, count: 2 })
        );
        let off = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(matches!(
            resolve(auto, None, e(&off)),
            Err(ShardError::SlurmOffGrid { .. })
        ));
        assert_eq!(
            resolve(Some(ShardArg::Explicit(Shard::ALL)), Some(1), e(&[])),
            Err(ShardError::CountWithExplicit)
        );
        assert_eq!(resolve(None, None, e(&[])), Ok((Shard::ALL, None)));
    }

    /// The shards that one scheduler's tasks resolve to, from the variables it sets in each.
    fn scheduler_shards(scheduler: u8, count: u32, base: u32, step: u32) -> Vec<Shard> {
        (0..count)
            .map(|k| {
                let (vars, flag): (Vec<(&str, String)>, Option<u32>) = match scheduler {
                    0 => (
                        vec![
                            ("SLURM_ARRAY_TASK_ID", (base + k * step).to_string()),
                            ("SLURM_ARRAY_TASK_MIN", base.to_string()),
                            (
                                "SLURM_ARRAY_TASK_MAX",
                                (base + (count - 1) * step).to_string(),
                            ),
                            ("SLURM_ARRAY_TASK_STEP", step.to_string()),
                            ("SLURM_ARRAY_TASK_COUNT", count.to_string()),
                        ],
                        None,
                    ),
                    1 => (vec![("JOB_COMPLETION_INDEX", k.to_string())], Some(count)),
                    2 => (
                        vec![
                            ("AWS_BATCH_JOB_ARRAY_INDEX", k.to_string()),
                            ("AWS_BATCH_JOB_ARRAY_SIZE", count.to_string()),
                        ],
                        None,
                    ),
                    _ => {
                        let arg = format!("{k}/{count}").parse().unwrap();
                        return resolve(Some(arg), None, env(&[])).unwrap().0;
                    }
                };
                resolve(Some(ShardArg::Auto), flag, env(&vars)).unwrap().0
            })
            .collect()
    }

    proptest! {
        /// For every scheduler, its tasks' shards split any input list into disjoint parts that
        /// cover it, by name and by manifest position alike, in whatever order they run.
        #[test]
        fn every_schedulers_shards_are_disjoint_and_cover(
            scheduler in 0u8..4,
            count in 1u32..40,
            base in 0u32..5,
            step in 1u32..4,
            names in proptest::collection::vec("[a-z0-9/_.-]{1,24}", 0..80),
            by_position in any::<bool>(),
            order_seed in any::<u64>(),
        ) {
            let mut shards = scheduler_shards(scheduler, count, base, step);
            // Tasks run in any order: shuffle them.
            let mut s = order_seed;
            for i in (1..shards.len()).rev() {
                s = splitmix64_finalise(s.wrapping_add(0x9e37_79b9_7f4a_7c15));
                shards.swap(i, (s % (i as u64 + 1)) as usize);
            }
            let mut owner = vec![0u32; names.len()];
            for sh in &shards {
                prop_assert_eq!(sh.count, count);
                for i in select(&names, *sh, by_position) {
                    owner[i] += 1;
                }
            }
            prop_assert!(owner.iter().all(|&n| n == 1), "owners per input: {:?}", owner);
            let mut indices: Vec<u32> = shards.iter().map(|s| s.index).collect();
            indices.sort_unstable();
            prop_assert_eq!(indices, (0..count).collect::<Vec<_>>());
        }

        /// An input's shard depends on it alone: adding other inputs never moves it.
        #[test]
        fn a_names_shard_ignores_the_other_inputs(
            name in "[a-z0-9._-]{1,24}",
            others in proptest::collection::vec("[a-z0-9._-]{1,24}", 0..20),
            count in 1u32..50,
        ) {
            let shard = Shard::of(InputKey::Name(&name), count);
            let mut all = others.clone();
            all.push(name.clone());
            let sh = Shard::new(u64::from(shard), u64::from(count)).unwrap();
            prop_assert!(select(&all, sh, false).contains(&(all.len() - 1)));
        }
    }

    #[test]
    fn names_spread_over_shards() {
        // 1000 numbered clips over 8 shards: none gets fewer than half or more than twice its
        // share (a hash that ignored the changing digits would put them all in one).
        let names: Vec<String> = (0..1000).map(|i| format!("drive-{i:04}.mp4")).collect();
        let mut per = [0usize; 8];
        for n in &names {
            per[Shard::of(InputKey::Name(n), 8) as usize] += 1;
        }
        assert!(per.iter().all(|&c| (62..=250).contains(&c)), "{per:?}");
    }
}
