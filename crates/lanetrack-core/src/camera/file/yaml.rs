//! The YAML subset OpenCV's FileStorage and ROS's camera_info writer produce.

use super::node::Node;
use crate::camera::error::CameraError;
use std::path::Path;

pub(super) fn parse(path: &Path, text: &str) -> Result<Node, CameraError> {
    let syntax = |line: usize, problem: String| CameraError::Syntax {
        path: path.to_path_buf(),
        line,
        problem,
    };
    // (line number, indent, content) of meaningful lines, with comments removed.
    let mut lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let no = i + 1;
        let l = strip_comment(raw);
        let trimmed = l.trim();
        if trimmed.is_empty() || trimmed.starts_with('%') || trimmed == "---" || trimmed == "..." {
            continue;
        }
        if l.contains('\t') {
            return Err(syntax(
                no,
                "tab characters are not allowed in YAML indentation".into(),
            ));
        }
        let indent = l.len() - l.trim_start().len();
        lines.push((no, indent, trimmed.to_string()));
    }
    let mut pos = 0;
    let root = parse_map(&lines, &mut pos, 0, &syntax)?;
    if pos < lines.len() {
        return Err(syntax(lines[pos].0, "unexpected indentation".into()));
    }
    Ok(root)
}

type Lines = [(usize, usize, String)];

fn parse_map(
    lines: &Lines,
    pos: &mut usize,
    indent: usize,
    syntax: &dyn Fn(usize, String) -> CameraError,
) -> Result<Node, CameraError> {
    let mut entries = Vec::new();
    while *pos < lines.len() {
        let (no, ind, ref content) = lines[*pos];
        if ind < indent {
            break;
        }
        if ind > indent {
            return Err(syntax(no, "unexpected indentation".into()));
        }
        let Some((key, rest)) = content.split_once(':') else {
            return Err(syntax(
                no,
                format!("expected `key: value`, found `{content}`"),
            ));
        };
        let key = key.trim().trim_matches('"').to_string();
        let mut rest = rest.trim().to_string();
        *pos += 1;
        // A local tag such as OpenCV's `!!opencv-matrix` only says what the mapping is.
        if rest.starts_with("!!") {
            rest = rest
                .split_once(char::is_whitespace)
                .map(|(_, r)| r.trim().to_string())
                .unwrap_or_default();
        }
        let value = if rest.is_empty() {
            match lines.get(*pos) {
                Some(&(_, child, _)) if child > indent => parse_map(lines, pos, child, syntax)?,
                _ => Node::Scalar(String::new()),
            }
        } else if rest.starts_with('[') {
            // Flow sequences (OpenCV wraps long `data:` lists over several lines).
            let mut flow = rest;
            while !flow.contains(']') {
                let Some((_, _, next)) = lines.get(*pos) else {
                    return Err(syntax(no, format!("unterminated `[` in `{key}`")));
                };
                flow.push(' ');
                flow.push_str(next);
                *pos += 1;
            }
            let inner = flow.trim_start_matches('[');
            let (inner, after) = inner.split_once(']').unwrap_or((inner, ""));
            if !after.trim().is_empty() {
                return Err(syntax(no, format!("text after `]` in `{key}`")));
            }
            Node::Seq(
                inner
                    .split(',')
                    .map(|s| s.trim().to_string())
                    .filter(|s| !s.is_empty())
                    .collect(),
            )
        } else if rest.starts_with('{') {
            // ROS sometimes writes `{rows: 1, cols: 5, data: [...]}` on one line.
            return Err(syntax(
                no,
                format!("flow mappings are not supported in `{key}`"),
            ));
        } else {
            Node::Scalar(rest.trim_matches('"').trim_matches('\'').to_string())
        };
        entries.push((key, value));
    }
    Ok(Node::Map(entries))
}

fn strip_comment(line: &str) -> &str {
    // `#` starts a comment at line start or after whitespace (values here hold no `#`).
    let bytes = line.as_bytes();
    for i in 0..bytes.len() {
        if bytes[i] == b'#' && (i == 0 || bytes[i - 1].is_ascii_whitespace()) {
            return &line[..i];
        }
    }
    line
}
