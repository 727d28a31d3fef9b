//! The XML OpenCV's FileStorage writes: `<opencv_storage>` holding elements whose content
//! is text or child elements. Parsed by `roxmltree` (well-formedness, entities, comments,
//! CDATA); attributes (`type_id`) are skipped. Syntax errors give roxmltree's message, which
//! names the tags at fault, and its line.

use super::node::Node;
use crate::camera::error::CameraError;
use std::path::Path;

pub(super) fn parse(path: &Path, text: &str) -> Result<Node, CameraError> {
    let syntax = |line: u32, problem: String| CameraError::Syntax {
        path: path.to_path_buf(),
        line: line as usize,
        problem,
    };
    // A byte-order mark before the declaration is common in files saved on Windows.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc = roxmltree::Document::parse(text).map_err(|e| syntax(e.pos().row, e.to_string()))?;
    let root = doc.root_element();
    let name = root.tag_name().name();
    if name != "opencv_storage" {
        let line = doc.text_pos_at(root.range().start).row;
        return Err(syntax(
            line,
            format!("root element is <{name}>, expected <opencv_storage>"),
        ));
    }
    Ok(node_of(root))
}

/// An element with child elements is a map of them (in order, text between them ignored);
/// any other is the scalar of its text, pieces joined by a space (so a comment inside a
/// matrix's numbers does not glue two of them together).
fn node_of(e: roxmltree::Node<'_, '_>) -> Node {
    let children: Vec<(String, Node)> = e
        .children()
        .filter(roxmltree::Node::is_element)
        .map(|c| (c.tag_name().name().to_string(), node_of(c)))
        .collect();
    if !children.is_empty() {
        return Node::Map(children);
    }
    let text: Vec<&str> = e.children().filter_map(|c| c.text()).collect();
    Node::Scalar(text.join(" ").trim().to_string())
}
