//! Inputs and outputs in object storage: `s3://bucket/key` URLs and, with the `s3` feature, the
//! object store that batches read and write.
//!
//! The pipeline reads and writes local files only; a batch with URLs downloads each input to
//! scratch, processes it, then uploads its outputs ([`Store`]). The per-file summary, the
//! completion marker of `--skip-existing`, is uploaded last and create-only
//! ([`Store::create_only`], an S3 conditional put with `If-None-Match: *`): of two tasks that
//! finish the same file, one claims it and the other is told it was already there.
//!
//! URL parsing is always built, so that an `s3://` argument to a build without the `s3` feature
//! fails with a message saying so. The [`Store`] itself needs the feature; without it, opening
//! one is that same error.

use std::fmt;
use std::path::{Path, PathBuf};

/// Something that went wrong with object storage.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    #[error("{url}: not an s3:// URL with a bucket ({why})")]
    BadUrl { url: String, why: &'static str },
    #[error(
        "{url}: this lanetrack was built without object storage; rebuild with \
         `cargo build --release --features s3`"
    )]
    NotBuilt { url: String },
    #[error("s3://{bucket}: cannot configure the store from the AWS_* environment: {source}")]
    Config {
        bucket: String,
        #[source]
        source: BoxError,
    },
    #[error("{url}: cannot {action}: {source}")]
    Request {
        url: String,
        action: &'static str,
        #[source]
        source: BoxError,
    },
    #[error("{}: {action}: {source}", path.display())]
    Local {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot start the object-storage runtime: {0}")]
    Runtime(#[source] std::io::Error),
}

/// The source of a request error (object_store's own error type, when built with `s3`).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// `s3://bucket/key`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct S3Url {
    pub bucket: String,
    /// The object's key, without a leading `/`; empty for the bucket itself.
    pub key: String,
}

impl S3Url {
    /// `None` when `s` is not an `s3://` URL at all (a local path).
    ///
    /// # Errors
    /// An `s3://` URL without a bucket, or with characters a bucket name cannot hold.
    pub fn parse(s: &str) -> Option<Result<S3Url, RemoteError>> {
        let rest = s.strip_prefix("s3://")?;
        let (bucket, key) = rest.split_once('/').unwrap_or((rest, ""));
        let bad = |why| RemoteError::BadUrl {
            url: s.to_string(),
            why,
        };
        if bucket.is_empty() {
            return Some(Err(bad("no bucket name")));
        }
        if !(3..=63).contains(&bucket.len()) {
            return Some(Err(bad("a bucket name has 3 to 63 characters")));
        }
        // S3's own rule: lower-case letters, digits, dots and hyphens.
        if !bucket
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'.' || b == b'-')
        {
            return Some(Err(bad("a bucket name holds only a-z, 0-9, '.' and '-'")));
        }
        if key.split('/').any(|seg| seg == "..") {
            return Some(Err(bad("'..' in the key")));
        }
        Some(Ok(S3Url {
            bucket: bucket.to_string(),
            key: key.to_string(),
        }))
    }

    /// The object `name` under this URL taken as a prefix (a `/` added between when missing).
    pub fn join(&self, name: &str) -> S3Url {
        let key = if self.key.is_empty() || self.key.ends_with('/') {
            format!("{}{name}", self.key)
        } else {
            format!("{}/{name}", self.key)
        };
        S3Url {
            bucket: self.bucket.clone(),
            key,
        }
    }

    /// The last segment of the key.
    pub fn file_name(&self) -> &str {
        self.key.rsplit('/').next().unwrap_or(&self.key)
    }
}

impl fmt::Display for S3Url {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "s3://{}/{}", self.bucket, self.key)
    }
}

/// Whether a command-line input is a URL rather than a local path.
pub fn is_url(s: &str) -> bool {
    s.starts_with("s3://")
}

/// An object itself, not only its name: what a completion marker records of an `s3://` input
/// (the summary's `input_object`), so that a new object under an old key or file name is told
/// from the one that was finished. The ETag changes with the content (and with every upload of
/// it); the size and time are kept beside it for stores whose ETag says less.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ObjectId {
    /// `s3://bucket/key`.
    pub url: String,
    pub bytes: u64,
    /// The store's ETag, quotes included, as it sent it; `None` where it sent none.
    pub e_tag: Option<String>,
    /// The last modification, RFC 3339.
    pub last_modified: String,
}

impl ObjectId {
    /// Whether `self` and `other` are the same object: the same key and size, and the same ETag
    /// (or, where either has none, the same modification time).
    pub fn same_object(&self, other: &ObjectId) -> bool {
        let same_version = match (&self.e_tag, &other.e_tag) {
            (Some(a), Some(b)) => a == b,
            _ => self.last_modified == other.last_modified,
        };
        self.url == other.url && self.bytes == other.bytes && same_version
    }
}

/// What a create-only upload found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Created {
    /// This call created the object.
    Created,
    /// The object was already there (another task got there first); nothing was written.
    AlreadyExists,
}

#[cfg(feature = "s3")]
pub use with_s3::Store;

#[cfg(not(feature = "s3"))]
pub use without_s3::Store;

#[cfg(not(feature = "s3"))]
mod without_s3 {
    use super::*;

    /// Object storage is not built in: every call says so, naming the URL.
    pub struct Store(());

    impl Store {
        /// # Errors
        /// Always [`RemoteError::NotBuilt`]: this build has no object storage.
        pub fn from_env(first_url: &str) -> Result<Store, RemoteError> {
            Err(RemoteError::NotBuilt {
                url: first_url.to_string(),
            })
        }

        pub fn get_bytes(&self, _: &S3Url) -> Result<Vec<u8>, RemoteError> {
            unreachable_store()
        }
        pub fn get_if_exists(&self, _: &S3Url) -> Result<Option<Vec<u8>>, RemoteError> {
            unreachable_store()
        }
        pub fn head(&self, _: &S3Url) -> Result<Option<ObjectId>, RemoteError> {
            unreachable_store()
        }
        pub fn download(&self, _: &S3Url, _: &Path) -> Result<ObjectId, RemoteError> {
            unreachable_store()
        }
        pub fn upload(&self, _: &Path, _: &S3Url) -> Result<(), RemoteError> {
            unreachable_store()
        }
        pub fn create_only(&self, _: &Path, _: &S3Url) -> Result<Created, RemoteError> {
            unreachable_store()
        }
        pub fn exists(&self, _: &S3Url) -> Result<bool, RemoteError> {
            unreachable_store()
        }
        pub fn list(&self, _: &S3Url) -> Result<Vec<S3Url>, RemoteError> {
            unreachable_store()
        }
    }

    // A `Store` cannot be made without the feature, so no method can be reached.
    fn unreachable_store<T>() -> Result<T, RemoteError> {
        Err(RemoteError::NotBuilt {
            url: "s3://".into(),
        })
    }
}

#[cfg(feature = "s3")]
mod with_s3 {
    use super::*;
    use std::collections::HashMap;
    use std::io::{Read, Write};
    use std::sync::{Arc, Mutex};

    use futures_util::StreamExt;
    use object_store::aws::AmazonS3Builder;
    use object_store::path::Path as ObjectPath;
    use object_store::{ObjectStore, ObjectStoreExt, PutMode, PutOptions, PutPayload};
    use tokio::io::AsyncWriteExt;

    /// Uploads are read from disk in pieces this big: object_store's buffered writer turns a
    /// file larger than its buffer into a multipart upload, so memory stays flat for long videos.
    const UPLOAD_CHUNK: usize = 1 << 20;

    /// Object storage configured from the environment as the AWS tools read it: `AWS_ENDPOINT`
    /// (or `AWS_ENDPOINT_URL`), `AWS_ACCESS_KEY_ID`, `AWS_SECRET_ACCESS_KEY`,
    /// `AWS_SESSION_TOKEN`, `AWS_REGION` (or `AWS_DEFAULT_REGION`), `AWS_ALLOW_HTTP=true` for a
    /// plain-HTTP endpoint such as a local test server. Its calls block: they are made from the
    /// batch's job threads, each waiting on its own request.
    pub struct Store {
        rt: tokio::runtime::Runtime,
        buckets: Mutex<HashMap<String, Arc<dyn ObjectStore>>>,
    }

    fn request(
        url: &S3Url,
        action: &'static str,
    ) -> impl FnOnce(object_store::Error) -> RemoteError {
        let url = url.to_string();
        move |e| RemoteError::Request {
            url,
            action,
            source: Box::new(e),
        }
    }

    impl Store {
        /// # Errors
        /// The runtime cannot start (no threads left).
        pub fn from_env(_first_url: &str) -> Result<Store, RemoteError> {
            // reqwest is built without a bundled TLS provider (see Cargo.toml); install ring's.
            // An error only means one is installed already. rustls deprecates ring's provider
            // because it has no post-quantum key exchange; it is kept for its much lighter
            // build (Cargo.toml), and moving to aws-lc-rs is a change of features, not code.
            #[allow(deprecated)]
            let provider = rustls::crypto::ring::default_provider();
            let _ = provider.install_default();
            // Two threads drive the I/O for every job thread at once; the work is waiting.
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .thread_name("s3-io")
                .enable_all()
                .build()
                .map_err(RemoteError::Runtime)?;
            Ok(Store {
                rt,
                buckets: Mutex::new(HashMap::new()),
            })
        }

        fn bucket(&self, url: &S3Url) -> Result<Arc<dyn ObjectStore>, RemoteError> {
            let mut map = self.buckets.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(b) = map.get(&url.bucket) {
                return Ok(Arc::clone(b));
            }
            let mut builder = AmazonS3Builder::from_env().with_bucket_name(&url.bucket);
            // The AWS CLI's newer name for the endpoint, so one environment serves both.
            if let Ok(e) = std::env::var("AWS_ENDPOINT_URL") {
                if std::env::var_os("AWS_ENDPOINT").is_none() {
                    builder = builder.with_endpoint(e);
                }
            }
            let store = builder.build().map_err(|e| RemoteError::Config {
                bucket: url.bucket.clone(),
                source: Box::new(e),
            })?;
            let store: Arc<dyn ObjectStore> = Arc::new(store);
            map.insert(url.bucket.clone(), Arc::clone(&store));
            Ok(store)
        }

        fn key(url: &S3Url) -> ObjectPath {
            ObjectPath::from(url.key.as_str())
        }

        /// A whole (small) object, such as a manifest.
        ///
        /// # Errors
        /// The request fails or the object does not exist.
        pub fn get_bytes(&self, url: &S3Url) -> Result<Vec<u8>, RemoteError> {
            let store = self.bucket(url)?;
            self.rt.block_on(async {
                let got = store
                    .get(&Self::key(url))
                    .await
                    .map_err(request(url, "read"))?;
                let bytes = got.bytes().await.map_err(request(url, "read"))?;
                Ok(bytes.to_vec())
            })
        }

        /// A whole (small) object, or `None` when nothing is at `url` (a completion marker
        /// looked for).
        ///
        /// # Errors
        /// The request fails for another reason than the object's absence.
        pub fn get_if_exists(&self, url: &S3Url) -> Result<Option<Vec<u8>>, RemoteError> {
            let store = self.bucket(url)?;
            self.rt.block_on(async {
                let got = match store.get(&Self::key(url)).await {
                    Ok(g) => g,
                    Err(object_store::Error::NotFound { .. }) => return Ok(None),
                    Err(e) => return Err(request(url, "read")(e)),
                };
                let bytes = got.bytes().await.map_err(request(url, "read"))?;
                Ok(Some(bytes.to_vec()))
            })
        }

        /// What the object at `url` is now (key, size, ETag, time), or `None` when there is
        /// none.
        ///
        /// # Errors
        /// The request fails for another reason than the object's absence.
        pub fn head(&self, url: &S3Url) -> Result<Option<ObjectId>, RemoteError> {
            let store = self.bucket(url)?;
            self.rt.block_on(async {
                match store.head(&Self::key(url)).await {
                    Ok(meta) => Ok(Some(object_id(url, &meta))),
                    Err(object_store::Error::NotFound { .. }) => Ok(None),
                    Err(e) => Err(request(url, "look up")(e)),
                }
            })
        }

        /// Stream an object into a local file (created or truncated); returns what was
        /// downloaded (the object as the download found it).
        ///
        /// # Errors
        /// The request fails, or the file cannot be written.
        pub fn download(&self, url: &S3Url, path: &Path) -> Result<ObjectId, RemoteError> {
            let store = self.bucket(url)?;
            let local = |action| {
                let path = path.to_path_buf();
                move |source| RemoteError::Local {
                    path,
                    action,
                    source,
                }
            };
            let mut file = std::fs::File::create(path).map_err(local("cannot create"))?;
            self.rt.block_on(async {
                let got = store
                    .get(&Self::key(url))
                    .await
                    .map_err(request(url, "download"))?;
                // The identity of the very version whose bytes come next, not a later look-up.
                let id = object_id(url, &got.meta);
                let mut stream = got.into_stream();
                while let Some(chunk) = stream.next().await {
                    let chunk = chunk.map_err(request(url, "download"))?;
                    file.write_all(&chunk).map_err(local("cannot write"))?;
                }
                file.flush().map_err(local("cannot write"))?;
                Ok(id)
            })
        }

        /// Upload a local file, replacing any object at `url`.
        ///
        /// # Errors
        /// The file cannot be read, or the request fails.
        pub fn upload(&self, path: &Path, url: &S3Url) -> Result<(), RemoteError> {
            let store = self.bucket(url)?;
            let mut file = std::fs::File::open(path).map_err(|source| RemoteError::Local {
                path: path.to_path_buf(),
                action: "cannot read",
                source,
            })?;
            self.rt.block_on(async {
                let mut w = object_store::buffered::BufWriter::new(store, Self::key(url));
                let mut buf = vec![0u8; UPLOAD_CHUNK];
                loop {
                    let n = match file.read(&mut buf) {
                        Ok(0) => break,
                        Ok(n) => n,
                        Err(source) => {
                            // Best effort: a half-sent multipart upload is dropped, not kept.
                            let _ = w.abort().await;
                            return Err(RemoteError::Local {
                                path: path.to_path_buf(),
                                action: "cannot read",
                                source,
                            });
                        }
                    };
                    w.write_all(&buf[..n])
                        .await
                        .map_err(|e| io_request(url, "upload", e))?;
                }
                w.shutdown()
                    .await
                    .map_err(|e| io_request(url, "upload", e))?;
                Ok(())
            })
        }

        /// Upload a small local file only if nothing is at `url` yet (S3 `If-None-Match: *`).
        ///
        /// # Errors
        /// The file cannot be read, or the request fails for another reason than the object
        /// being there.
        pub fn create_only(&self, path: &Path, url: &S3Url) -> Result<Created, RemoteError> {
            let store = self.bucket(url)?;
            let bytes = std::fs::read(path).map_err(|source| RemoteError::Local {
                path: path.to_path_buf(),
                action: "cannot read",
                source,
            })?;
            let opts = PutOptions {
                mode: PutMode::Create,
                ..PutOptions::default()
            };
            self.rt.block_on(async {
                match store
                    .put_opts(&Self::key(url), PutPayload::from(bytes), opts)
                    .await
                {
                    Ok(_) => Ok(Created::Created),
                    Err(object_store::Error::AlreadyExists { .. }) => Ok(Created::AlreadyExists),
                    Err(e) => Err(request(url, "create")(e)),
                }
            })
        }

        /// Whether an object is at `url`.
        ///
        /// # Errors
        /// The request fails for another reason than the object's absence.
        pub fn exists(&self, url: &S3Url) -> Result<bool, RemoteError> {
            let store = self.bucket(url)?;
            self.rt.block_on(async {
                match store.head(&Self::key(url)).await {
                    Ok(_) => Ok(true),
                    Err(object_store::Error::NotFound { .. }) => Ok(false),
                    Err(e) => Err(request(url, "look up")(e)),
                }
            })
        }

        /// Every object under a prefix (the whole key as a directory: `s3://b/clips` lists
        /// `clips/…`), sorted by key.
        ///
        /// # Errors
        /// The request fails.
        pub fn list(&self, prefix: &S3Url) -> Result<Vec<S3Url>, RemoteError> {
            let store = self.bucket(prefix)?;
            let dir = prefix.key.trim_end_matches('/');
            let p = (!dir.is_empty()).then(|| ObjectPath::from(dir));
            self.rt.block_on(async {
                let mut out = Vec::new();
                let mut stream = store.list(p.as_ref());
                while let Some(meta) = stream.next().await {
                    let meta = meta.map_err(request(prefix, "list"))?;
                    out.push(S3Url {
                        bucket: prefix.bucket.clone(),
                        key: meta.location.to_string(),
                    });
                }
                out.sort_by(|a, b| a.key.cmp(&b.key));
                Ok(out)
            })
        }
    }

    fn object_id(url: &S3Url, meta: &object_store::ObjectMeta) -> ObjectId {
        ObjectId {
            url: url.to_string(),
            bytes: meta.size,
            e_tag: meta.e_tag.clone(),
            last_modified: meta.last_modified.to_rfc3339(),
        }
    }

    /// object_store's writer reports through `std::io::Error`; keep the URL and the cause.
    fn io_request(url: &S3Url, action: &'static str, e: std::io::Error) -> RemoteError {
        RemoteError::Request {
            url: url.to_string(),
            action,
            source: Box::new(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_parse_join_and_print() {
        assert!(S3Url::parse("clips/a.mp4").is_none());
        let u = S3Url::parse("s3://dash-cams/2026/12/a.mp4")
            .unwrap()
            .unwrap();
        assert_eq!(u.bucket, "dash-cams");
        assert_eq!(u.key, "2026/12/a.mp4");
        assert_eq!(u.file_name(), "a.mp4");
        assert_eq!(u.to_string(), "s3://dash-cams/2026/12/a.mp4");
        let out = S3Url::parse("s3://out/run1").unwrap().unwrap();
        assert_eq!(out.join("a.jsonl").to_string(), "s3://out/run1/a.jsonl");
        let out = S3Url::parse("s3://out/run1/").unwrap().unwrap();
        assert_eq!(out.join("a.jsonl").key, "run1/a.jsonl");
        let root = S3Url::parse("s3://out").unwrap().unwrap();
        assert_eq!(root.join("a.jsonl").key, "a.jsonl");
    }

    #[test]
    fn bad_urls_say_why() {
        for (url, why) in [
            ("s3://", "no bucket"),
            ("s3:///key", "no bucket"),
            ("s3://Bad_Bucket/k", "a-z"),
            ("s3://bkt/x/../y", "'..'"),
            ("s3://ab/k", "3 to 63"),
        ] {
            let e = S3Url::parse(url).unwrap().unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(url) && msg.contains(why), "{msg}");
        }
    }

    #[cfg(not(feature = "s3"))]
    #[test]
    fn without_the_feature_a_store_names_the_feature() {
        let e = Store::from_env("s3://b/k").err().unwrap();
        assert!(e.to_string().contains("--features s3"), "{e}");
    }
}
