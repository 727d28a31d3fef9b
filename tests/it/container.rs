//! The Dockerfile's runtime stage installs every shared library the built binary links against,
//! and no build tools. No docker daemon is needed: the Dockerfile is read as text, `ldd` lists
//! what the binary (this build's) loads, `dpkg -S` names the Debian package of each library, and
//! the runtime packages' dependencies are followed in this machine's dpkg database (Debian 12,
//! as the image is).

use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::Path;
use std::process::Command;

/// The packages named by `apt-get install` in the Dockerfile's last stage, and that stage's
/// `FROM` image.
fn runtime_stage(dockerfile: &str) -> (String, Vec<String>) {
    // Join continued lines, so one RUN is one line.
    let joined = dockerfile.replace("\\\n", " ");
    let stages: Vec<&str> = joined.split("\nFROM ").collect();
    let last = stages.last().expect("a FROM line");
    let from = last
        .lines()
        .next()
        .unwrap_or("")
        .trim_start_matches("FROM ")
        .split_whitespace()
        .next()
        .unwrap_or("")
        .to_string();
    let mut packages = Vec::new();
    for line in last.lines().filter(|l| l.trim_start().starts_with("RUN ")) {
        for cmd in line.split("&&") {
            let words: Vec<&str> = cmd.split_whitespace().collect();
            if let Some(i) = words.iter().position(|w| *w == "install") {
                if words[..i].contains(&"apt-get") {
                    packages.extend(
                        words[i + 1..]
                            .iter()
                            .filter(|w| !w.starts_with('-'))
                            .map(|w| w.to_string()),
                    );
                }
            }
        }
    }
    (from, packages)
}

/// Installed packages: name → (priority, the names its Depends/Pre-Depends may be satisfied by,
/// alternatives included), and virtual name → packages providing it.
struct Dpkg {
    priority: HashMap<String, String>,
    deps: HashMap<String, Vec<String>>,
    provided_by: HashMap<String, Vec<String>>,
}

fn dpkg_database() -> Dpkg {
    let out = Command::new("dpkg-query")
        .args([
            "-W",
            "-f=${db:Status-Abbrev}\t${Package}\t${Priority}\t${Provides}\t${Pre-Depends}, ${Depends}\n",
        ])
        .output()
        .expect("dpkg-query");
    let text = String::from_utf8_lossy(&out.stdout);
    let names = |field: &str| -> Vec<String> {
        field
            .split([',', '|'])
            .filter_map(|d| d.split_whitespace().next())
            .map(|d| d.split(':').next().unwrap_or(d).to_string())
            .filter(|d| !d.is_empty())
            .collect()
    };
    let mut db = Dpkg {
        priority: HashMap::new(),
        deps: HashMap::new(),
        provided_by: HashMap::new(),
    };
    for line in text.lines() {
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() < 5 || !f[0].starts_with("ii") {
            continue;
        }
        let name = f[1].to_string();
        db.priority.insert(name.clone(), f[2].to_string());
        for v in names(f[3]) {
            db.provided_by.entry(v).or_default().push(name.clone());
        }
        db.deps.insert(name, names(f[4]));
    }
    db
}

/// Everything installed along with `roots`: their dependencies, followed through virtual
/// packages, as far as this machine has them.
fn closure(db: &Dpkg, roots: impl IntoIterator<Item = String>) -> HashSet<String> {
    let mut seen = HashSet::new();
    let mut todo: Vec<String> = roots.into_iter().collect();
    while let Some(p) = todo.pop() {
        let real: Vec<String> = if db.deps.contains_key(&p) {
            vec![p]
        } else {
            db.provided_by.get(&p).cloned().unwrap_or_default()
        };
        for r in real {
            if seen.insert(r.clone()) {
                todo.extend(db.deps[&r].iter().cloned());
            }
        }
    }
    seen
}

/// The Debian package that ships each library `ldd` lists for `binary`.
fn linked_packages(binary: &Path) -> BTreeSet<String> {
    let out = Command::new("ldd").arg(binary).output().expect("ldd");
    assert!(out.status.success(), "ldd {}", binary.display());
    let libs: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| {
            // "libavcodec.so.59 => /lib/x86_64-linux-gnu/libavcodec.so.59 (0x...)", or the
            // loader itself as a bare path.
            let path = l
                .split("=>")
                .nth(1)
                .unwrap_or(l)
                .split_whitespace()
                .next()?;
            path.starts_with('/').then(|| path.to_string())
        })
        .collect();
    assert!(!libs.is_empty(), "ldd listed nothing");
    // Debian 12 merged /lib into /usr/lib, but dpkg records whichever path the package
    // shipped: ask for the path, its target, and both spellings of each, all in one dpkg call
    // (one call per library takes minutes on a loaded machine).
    let candidates: Vec<Vec<String>> = libs
        .iter()
        .map(|lib| {
            let real = std::fs::canonicalize(lib)
                .map(|p| p.display().to_string())
                .unwrap_or(lib.clone());
            let mut c = vec![lib.clone(), real.clone()];
            for p in [lib, &real] {
                match p.strip_prefix("/usr") {
                    Some(rest) => c.push(rest.to_string()),
                    None => c.push(format!("/usr{p}")),
                }
            }
            c
        })
        .collect();
    let all: BTreeSet<&String> = candidates.iter().flatten().collect();
    let out = Command::new("dpkg")
        .arg("-S")
        .args(all)
        .output()
        .expect("dpkg -S");
    // "libavcodec59:amd64: /lib/x86_64-linux-gnu/libavcodec.so.59" (paths not found go to
    // stderr).
    let mut owner: HashMap<String, String> = HashMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        if let Some((pkgs, path)) = line.split_once(": ") {
            let pkg = pkgs.split(',').next().unwrap_or(pkgs).trim();
            let pkg = pkg.split(':').next().unwrap_or(pkg);
            owner.insert(path.trim().to_string(), pkg.to_string());
        }
    }
    let mut packages = BTreeSet::new();
    for (lib, c) in libs.iter().zip(&candidates) {
        let pkg = c
            .iter()
            .find_map(|p| owner.get(p))
            .unwrap_or_else(|| panic!("{lib}: no Debian package ships it"));
        packages.insert(pkg.clone());
    }
    packages
}

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn dockerfile_runtime_stage_covers_what_the_binary_links() {
    if !(have("ldd") && have("dpkg") && have("dpkg-query")) {
        eprintln!("SKIPPED dockerfile_runtime_stage_covers_what_the_binary_links: no ldd/dpkg");
        return;
    }
    let dockerfile = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Dockerfile"))
        .expect("Dockerfile");
    let (from, runtime) = runtime_stage(&dockerfile);
    assert!(
        from.starts_with("debian:12") || from.starts_with("debian:bookworm"),
        "the runtime stage is Debian 12: {from}"
    );
    assert!(
        !runtime.is_empty(),
        "no apt-get install in the runtime stage"
    );
    for p in &runtime {
        let tool = p.ends_with("-dev")
            || [
                "gcc",
                "g++",
                "clang",
                "cargo",
                "rustc",
                "build-essential",
                "make",
                "pkg-config",
            ]
            .contains(&p.as_str());
        assert!(!tool, "build tool {p} in the runtime stage");
    }

    let db = dpkg_database();
    // What every Debian image holds before anything is installed: the `required` packages,
    // and apt (which the Dockerfile runs).
    let base = db
        .priority
        .iter()
        .filter(|(_, pr)| pr.as_str() == "required")
        .map(|(n, _)| n.clone())
        .chain(std::iter::once("apt".to_string()));
    let installed = closure(&db, base.chain(runtime.iter().cloned()));
    let binary = assert_cmd::cargo::cargo_bin("lanetrack");
    let linked = linked_packages(&binary);
    // The direct FFmpeg libraries must be named, not just arrive by chance.
    for lib in ["libavcodec", "libavformat", "libavutil", "libswscale"] {
        assert!(
            runtime.iter().any(|p| p.starts_with(lib)),
            "{lib} not in the runtime list {runtime:?}"
        );
    }
    let missing: Vec<&String> = linked.iter().filter(|p| !installed.contains(*p)).collect();
    assert!(
        missing.is_empty(),
        "the binary links libraries of {missing:?}, which the runtime stage ({runtime:?}) does \
         not install"
    );
    // Each runtime package is one this machine has: the names are real Debian 12 packages.
    for p in &runtime {
        assert!(
            db.deps.contains_key(p),
            "{p} is not an installed Debian package here"
        );
    }
}

#[test]
fn runtime_stage_parser_reads_the_last_stage_only() {
    let text = "FROM rust AS b\nRUN apt-get install -y gcc libfoo-dev\nFROM debian:12-slim\n\
                RUN apt-get update \\\n && apt-get install -y --no-install-recommends \\\n  \
                liba1 libb2 \\\n && rm -rf /x\n";
    let (from, pkgs) = runtime_stage(text);
    assert_eq!(from, "debian:12-slim");
    assert_eq!(pkgs, ["liba1", "libb2"]);
}
