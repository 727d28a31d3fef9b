//! The workspace's shape, checked from its source: in each crate the module graph built from
//! `crate::…` paths points one way (no import cycle between top-level modules), and no source
//! file of any crate is over 600 lines unless its top comment says why.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 600;

/// Each crate's source folder: the lane core, the video crate, and the root package (the
/// binary and the cluster plumbing).
fn crate_sources() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    vec![
        root.join("crates/lanetrack-core/src"),
        root.join("crates/lanetrack-video/src"),
        root.join("src"),
    ]
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source without its `#[cfg(test)]` tail and without `//` comments: test code may reach
/// anywhere, and prose may name any module.
fn production_code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Top-level module → the top-level modules its production code names as `crate::NAME`.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        // The binary's modules and the crate root are not part of the library's layering.
        if matches!(top.as_str(), "main" | "cli" | "lib") || rel.ends_with("tests.rs") {
            continue;
        }
        let code = production_code(&std::fs::read_to_string(&f).unwrap());
        let deps = graph.entry(top.clone()).or_default();
        for (i, _) in code.match_indices("crate::") {
            let name: String = code[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
                .collect();
            if !name.is_empty() && name != top {
                deps.insert(name);
            }
        }
    }
    graph
}

/// A cycle through `node`, if the graph has one reachable from it.
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut cycle = path[i..].to_vec();
            cycle.push(n.to_string());
            return Some(cycle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for d in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(d, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

#[test]
fn module_dependencies_point_one_way() {
    let [core, video, root] = <[PathBuf; 3]>::try_from(crate_sources()).unwrap();
    let core = module_graph(&core);
    assert!(core.len() > 10, "too few modules found: {core:?}");
    assert!(
        core["detector"].contains("lane"),
        "the graph misses known edges"
    );
    let video = module_graph(&video);
    assert!(
        video["api"].contains("pipeline"),
        "the graph misses known edges: {video:?}"
    );
    for graph in [core, video, module_graph(&root)] {
        if let Some(cycle) = find_cycle(&graph) {
            panic!("import cycle: {}", cycle.join(" -> "));
        }
    }
}

#[test]
fn the_cycle_finder_finds_a_cycle() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    assert_eq!(find_cycle(&g), None);
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(
        find_cycle(&g),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
}

#[test]
fn long_files_say_why() {
    let mut files = Vec::new();
    for src in crate_sources() {
        rust_files(&src, &mut files);
    }
    assert!(
        files.len() > 100,
        "too few source files found: {}",
        files.len()
    );
    let mut unexplained = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let lines = text.lines().count();
        // The reason sits in the file's top comment: its leading `//!` lines.
        let header: String = text
            .lines()
            .take_while(|l| l.starts_with("//!") || l.is_empty())
            .collect::<Vec<_>>()
            .join(" ");
        let says_why = header
            .to_lowercase()
            .contains(&format!("over {MAX_LINES} lines"));
        if lines > MAX_LINES && !says_why {
            unexplained.push(format!("{} ({lines} lines)", f.display()));
        }
    }
    assert!(
        unexplained.is_empty(),
        "files over {MAX_LINES} lines whose top comment does not say why (\"over {MAX_LINES} \
         lines: ...\"): {unexplained:?}"
    );
}

const MAX_FN_LINES: usize = 120;
const MAX_PARAMS: usize = 7;

/// One function of production code: where it starts, its name, its length in lines (signature
/// to closing brace) and its parameters other than `self`.
#[derive(Debug)]
struct FnShape {
    line: usize,
    name: String,
    lines: usize,
    params: usize,
    /// The comment lines right above it (doc or plain), lowercased.
    comment: String,
}

/// A line with its `//` comment, string literals and char literals blanked, for counting
/// braces.
fn braces_of(line: &str) -> (usize, usize) {
    let mut open = 0;
    let mut close = 0;
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        match (in_str, c) {
            (true, '\\') => {
                chars.next();
            }
            (true, '"') => in_str = false,
            (true, _) => {}
            (false, '"') => in_str = true,
            (false, '/') if chars.peek() == Some(&'/') => break,
            // A char literal ('{', '\'', '\u{7b}'); a lifetime ('a) has no closing quote soon.
            (false, '\'') => {
                let rest: String = chars.clone().take(12).collect();
                if let Some(end) = rest[1..].find('\'').map(|e| e + 1) {
                    if end <= 10 && !rest[..end].contains(' ') {
                        for _ in 0..=end {
                            chars.next();
                        }
                    }
                }
            }
            (false, '{') => open += 1,
            (false, '}') => close += 1,
            _ => {}
        }
    }
    (open, close)
}

/// The functions of `text`'s production code (before its `#[cfg(test)]` tail).
fn functions(text: &str) -> Vec<FnShape> {
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let Some(at) = t.find("fn ") else { continue };
        let head = &t[..at];
        let is_fn = head
            .split_whitespace()
            .all(|w| w.starts_with("pub") || matches!(w, "const" | "unsafe" | "async"));
        if !is_fn || t.starts_with("//") {
            continue;
        }
        let name: String = t[at + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // The signature runs to the line that opens the body (or ends a declaration).
        let Some(sig_end) = (i..lines.len()).find(|&j| {
            let code = lines[j].split("//").next().unwrap_or("").trim_end();
            code.ends_with('{') || code.ends_with(';') || code.ends_with('}')
        }) else {
            continue;
        };
        let signature = lines[i..=sig_end].join("\n");
        if signature.trim_end().ends_with(';') {
            continue;
        }
        let params = parameters(&signature);
        let mut depth = 0isize;
        let mut end = sig_end;
        for (j, l) in lines.iter().enumerate().skip(sig_end) {
            let (o, c) = braces_of(l);
            depth += o as isize - c as isize;
            end = j;
            if depth <= 0 {
                break;
            }
        }
        let comment: String = lines[..i]
            .iter()
            .rev()
            .map(|l| l.trim())
            .take_while(|l| l.starts_with("//") || l.starts_with("#["))
            .collect::<Vec<_>>()
            .join(" ")
            .to_lowercase();
        out.push(FnShape {
            line: i + 1,
            name,
            lines: end - i + 1,
            params,
            comment,
        });
    }
    out
}

/// The parameters of a signature other than `self`: its top-level commas inside the
/// parentheses after the function's name.
fn parameters(signature: &str) -> usize {
    // After the name: `pub(crate)` has parentheses too.
    let name_at = signature.find("fn ").unwrap_or(0);
    let Some(open) = signature[name_at..].find('(').map(|o| o + name_at) else {
        return 0;
    };
    let mut depth = 0;
    let mut params = vec![String::new()];
    for c in signature[open..].chars() {
        match c {
            '(' | '<' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            '>' if !params.last().unwrap().ends_with('-') => depth -= 1,
            _ => {}
        }
        if depth == 0 {
            break;
        }
        if c == ',' && depth == 1 {
            params.push(String::new());
        } else if depth >= 1 && !(depth == 1 && c == '(') {
            params.last_mut().unwrap().push(c);
        }
    }
    params
        .iter()
        .filter(|p| !p.trim().is_empty())
        .filter(|p| !p.split(':').next().unwrap_or("").contains("self"))
        .filter(|p| p.contains(':'))
        .count()
}

#[test]
fn the_function_shapes_are_read_right() {
    let text = "fn short(a: u8, b: Vec<(u8, u8)>) -> u8 {\n    let c = '{';\n    a\n}\n\
                // Over 7 parameters: a test.\n\
                pub(crate) fn many(&self, a: u8, b: u8, c: u8, d: u8, e: u8, f: u8, g: u8, h: u8) {\n}\n";
    let f = functions(text);
    assert_eq!(f.len(), 2, "{f:?}");
    assert_eq!(
        (f[0].name.as_str(), f[0].lines, f[0].params),
        ("short", 4, 2)
    );
    assert_eq!(
        (f[1].name.as_str(), f[1].lines, f[1].params),
        ("many", 2, 8)
    );
    assert!(f[1].comment.contains("over 7 parameters:"));
}

#[test]
fn long_functions_and_long_parameter_lists_say_why() {
    let mut files = Vec::new();
    for src in crate_sources() {
        rust_files(&src, &mut files);
    }
    let mut unexplained = Vec::new();
    for f in files.iter().filter(|f| !f.ends_with("tests.rs")) {
        for shape in functions(&std::fs::read_to_string(f).unwrap()) {
            let long = shape.lines > MAX_FN_LINES
                && !shape
                    .comment
                    .contains(&format!("over {MAX_FN_LINES} lines:"));
            let wide = shape.params > MAX_PARAMS
                && !shape
                    .comment
                    .contains(&format!("over {MAX_PARAMS} parameters:"));
            if long || wide {
                unexplained.push(format!(
                    "{}:{} {} ({} lines, {} parameters)",
                    f.display(),
                    shape.line,
                    shape.name,
                    shape.lines,
                    shape.params
                ));
            }
        }
    }
    assert!(
        unexplained.is_empty(),
        "functions over {MAX_FN_LINES} lines or {MAX_PARAMS} parameters whose comment does not \
         say why (\"Over {MAX_FN_LINES} lines: ...\" or \"Over {MAX_PARAMS} parameters: ...\"):\n{}",
        unexplained.join("\n")
    );
}
