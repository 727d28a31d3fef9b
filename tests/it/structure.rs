//! The workspace's shape, checked from its source: in each crate the module graph built from
//! `crate::…` paths points one way (no import cycle between top-level modules), and so does the
//! graph of files inside them (no loop of files inside a folder either); no source file of any
//! crate is over 600 lines unless its top comment says why.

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

/// A file's module path in its crate, one segment per module: `remap/grid.rs` is
/// `["remap", "grid"]`, `remap/mod.rs` is `["remap"]`, a crate root (`lib.rs`, `main.rs`) is empty.
fn module_of(rel: &Path) -> Vec<String> {
    let mut segments: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if segments.len() == 1 && matches!(segments[0].as_str(), "lib" | "main") {
        segments.clear();
    } else if segments.last().is_some_and(|s| s == "mod") {
        segments.pop();
    }
    segments
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// The paths a `use` tree or an expression path at `code[*at..]` names, each as its segments,
/// groups expanded (`a::{b::C, d as e}` names `a::b::C` and `a::d`); `*at` ends past it.
fn path_tree(code: &[u8], at: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
    let mut path = prefix.to_vec();
    loop {
        if code.get(*at) == Some(&b'{') {
            *at += 1;
            while *at < code.len() && code[*at] != b'}' {
                if code[*at].is_ascii_whitespace() || code[*at] == b',' {
                    *at += 1;
                    continue;
                }
                let before = *at;
                path_tree(code, at, &path, out);
                // Anything a group can hold that is not a path (an attribute): step over it.
                if *at == before {
                    *at += 1;
                }
            }
            *at += 1;
            return;
        }
        let start = *at;
        while *at < code.len() && is_ident(code[*at]) {
            *at += 1;
        }
        if *at == start {
            // `*`, or a path's generic arguments (`size_of::<T>`): the path ends here.
            break;
        }
        path.push(String::from_utf8_lossy(&code[start..*at]).into_owned());
        if code[*at..].starts_with(b"::") {
            *at += 2;
        } else {
            break;
        }
    }
    // `use a::b as c`: the alias names nothing new.
    let rest = &code[*at..];
    let trimmed = rest.len() - rest.trim_ascii_start().len();
    if rest[trimmed..].starts_with(b"as ") {
        *at += trimmed + 3;
        while *at < code.len() && (code[*at] == b' ' || is_ident(code[*at])) {
            *at += 1;
        }
    }
    out.push(path);
}

/// Where each line of `code` is inside inline modules (`mod with_s3 { … }`), as their names:
/// a `super::` inside one is relative to it, not to its file.
fn inline_modules(code: &str) -> Vec<Vec<String>> {
    let mut open: Vec<(String, isize)> = Vec::new();
    let mut depth = 0isize;
    let mut lines = Vec::new();
    for line in code.lines() {
        let t = line.trim_start();
        let t = t.strip_prefix("pub ").unwrap_or(t);
        let t = match t.strip_prefix("pub(") {
            Some(rest) => rest.split_once(") ").map_or(t, |(_, r)| r),
            None => t,
        };
        if let Some(rest) = t.strip_prefix("mod ") {
            let name: String = rest
                .bytes()
                .take_while(|&b| is_ident(b))
                .map(char::from)
                .collect();
            if rest[name.len()..].trim_start().starts_with('{') {
                open.push((name, depth));
            }
        }
        lines.push(open.iter().map(|(name, _)| name.clone()).collect());
        let (o, c) = braces_of(line);
        depth += o as isize - c as isize;
        while open.last().is_some_and(|&(_, d)| d >= depth) {
            open.pop();
        }
    }
    lines
}

/// The files that the production code of file `module` names: every path that starts with
/// `crate::`, `super::`, `self::` or one of its child modules, resolved to the longest prefix
/// that is a file of `modules`. A path to an item a module re-exports counts as a use of that
/// module's file, as the compiler sees it: only a path that names the leaf bypasses it.
fn file_edges(
    code: &str,
    module: &[String],
    modules: &BTreeSet<Vec<String>>,
) -> BTreeSet<Vec<String>> {
    let inline = inline_modules(code);
    let line_starts: Vec<usize> = std::iter::once(0)
        .chain(code.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let bytes = code.as_bytes();
    let mut edges = BTreeSet::new();
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        // Comments and string and char literals name no module; a lifetime (`'a`) is stepped
        // over as a quote.
        if bytes[i..].starts_with(b"//") {
            i += bytes[i..]
                .iter()
                .position(|&c| c == b'\n')
                .unwrap_or(bytes.len() - i);
            continue;
        }
        if bytes[i..].starts_with(b"/*") {
            i += bytes[i..]
                .windows(2)
                .position(|w| w == b"*/")
                .map_or(bytes.len() - i, |e| e + 2);
            continue;
        }
        if b == b'"' {
            i += 1;
            while i < bytes.len() && bytes[i] != b'"' {
                i += if bytes[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            continue;
        }
        if b == b'\'' {
            i += match (bytes.get(i + 1), bytes.get(i + 2)) {
                (Some(b'\\'), _) => {
                    2 + bytes[i + 2..].iter().position(|&c| c == b'\'').unwrap_or(0) + 1
                }
                (Some(_), Some(b'\'')) => 3,
                _ => 1,
            };
            continue;
        }
        let starts_path = is_ident(b)
            && !b.is_ascii_digit()
            && (i == 0 || !(is_ident(bytes[i - 1]) || matches!(bytes[i - 1], b':' | b'.')));
        if !starts_path {
            i += 1;
            continue;
        }
        let line = line_starts.partition_point(|&s| s <= i) - 1;
        let mut here = module.to_vec();
        here.extend(inline[line].iter().cloned());
        let mut paths = Vec::new();
        let mut end = i;
        path_tree(bytes, &mut end, &[], &mut paths);
        for path in paths.iter().filter(|p| p.len() > 1) {
            let mut at = match path[0].as_str() {
                "crate" => Vec::new(),
                "super" | "self" => here.clone(),
                child if modules.contains(&[here.as_slice(), &[child.to_string()]].concat()) => {
                    here.clone()
                }
                _ => continue,
            };
            for segment in &path[usize::from(path[0] == "crate")..] {
                match segment.as_str() {
                    "super" => {
                        at.pop();
                    }
                    "self" => {}
                    name => at.push(name.to_string()),
                }
            }
            let target = (1..=at.len())
                .rev()
                .map(|n| at[..n].to_vec())
                .find(|m| modules.contains(m));
            if let Some(target) = target.filter(|t| t.as_slice() != module) {
                edges.insert(target);
            }
        }
        i = end.max(i + 1);
    }
    edges
}

/// File → the files of its crate that its production code uses, each named by its module path
/// (`remap/grid`). The crate roots (`lib.rs`, `main.rs`) are left out: they only declare and
/// re-export, every `crate::` path starts at them, and `module_graph` checks the top level.
/// Files named `tests.rs` or `…_tests.rs` are test code, which may reach anywhere.
fn file_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.retain(|f| {
        let name = f.file_name().unwrap().to_string_lossy();
        name != "tests.rs" && !name.ends_with("_tests.rs")
    });
    let modules: BTreeMap<Vec<String>, PathBuf> = files
        .into_iter()
        .map(|f| (module_of(f.strip_prefix(src).unwrap()), f))
        .filter(|(m, _)| !m.is_empty())
        .collect();
    let names: BTreeSet<Vec<String>> = modules.keys().cloned().collect();
    modules
        .iter()
        .map(|(module, f)| {
            // Comments are skipped by the scanner, which, unlike `production_code`, knows a
            // `//` inside a string (`"s3://…"`) from one that starts a comment.
            let text = std::fs::read_to_string(f).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("");
            let edges = file_edges(code, module, &names);
            (
                module.join("/"),
                edges.iter().map(|e| e.join("/")).collect(),
            )
        })
        .collect()
}

/// The graph's loops: each set of two or more files that all reach one another, sorted.
fn file_loops(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    let reach = |from: &String| {
        let mut seen = BTreeSet::new();
        let mut todo: Vec<&String> = graph[from].iter().collect();
        while let Some(n) = todo.pop() {
            if seen.insert(n.clone()) {
                todo.extend(graph.get(n).into_iter().flatten());
            }
        }
        seen
    };
    let reaches: BTreeMap<&String, BTreeSet<String>> =
        graph.keys().map(|n| (n, reach(n))).collect();
    let mut loops: Vec<Vec<String>> = Vec::new();
    for (n, reached) in &reaches {
        let members: Vec<String> = reached
            .iter()
            .filter(|m| reaches.get(m).is_some_and(|r| r.contains(*n)))
            .cloned()
            .collect();
        if members.len() > 1 && !loops.contains(&members) {
            loops.push(members);
        }
    }
    loops
}

#[test]
fn file_imports_point_one_way() {
    let sources = crate_sources();
    let graphs: Vec<(String, BTreeMap<String, BTreeSet<String>>)> = sources
        .iter()
        .map(|src| (src.display().to_string(), file_graph(src)))
        .collect();
    let known = [
        (0, "remap", "remap/grid"),
        (0, "overlay/lane", "overlay/polygon"),
        (1, "video/decode/read", "video/decode/reader"),
        (2, "cli/run/plan", "cli/run/args"),
    ];
    for (crate_index, from, to) in known {
        let graph = &graphs[crate_index].1;
        assert!(
            graph.get(from).is_some_and(|d| d.contains(to)),
            "the file graph misses {from} -> {to}: {graph:?}"
        );
    }
    let mut loops = Vec::new();
    for (name, graph) in &graphs {
        for files in file_loops(graph) {
            loops.push(format!("{name}: {}", files.join(", ")));
        }
    }
    assert!(
        loops.is_empty(),
        "files that import one another (move what they share into a leaf module they all \
         import):\n{}",
        loops.join("\n")
    );
}

#[test]
fn the_file_graph_reads_paths_right() {
    let modules: BTreeSet<Vec<String>> = ["a", "a/b", "a/c", "a/c/d", "e", "f"]
        .iter()
        .map(|m| m.split('/').map(String::from).collect())
        .collect();
    let here: Vec<String> = vec!["a".into(), "c".into()];
    // `inner`'s `super` is `a/c` itself: no edge to `a`.
    let code = "use super::{b::X as Z};\n\
                use crate::e::{self, W};\n\
                fn g() { let _ = ('\"', d::Q::new()); }\n\
                // crate::f::Gone in a comment\n\
                const URL: &str = \"s3://crate::f::Gone\";\n\
                mod inner {\n    use super::Y;\n}\n";
    let edges: BTreeSet<String> = file_edges(code, &here, &modules)
        .iter()
        .map(|e| e.join("/"))
        .collect();
    let want: BTreeSet<String> = ["a/b", "a/c/d", "e"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(edges, want);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (from, to) in [("x", "y"), ("y", "z"), ("z", "x"), ("z", "w"), ("w", "v")] {
        g.entry(from.into()).or_default().insert(to.into());
        g.entry(to.into()).or_default();
    }
    assert_eq!(
        file_loops(&g),
        vec![vec!["x".to_string(), "y".into(), "z".into()]]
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
