//! The tree both file parsers produce: a leaf of its own, so that the parsers (`xml`, `yaml`)
//! build it without importing the module root that reads a camera from it.

/// The common shape of OpenCV and ROS files after parsing.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Node {
    /// A scalar, or the text of an XML element (whitespace-separated numbers for a matrix).
    Scalar(String),
    Seq(Vec<String>),
    Map(Vec<(String, Node)>),
}

impl Node {
    pub(super) fn get(&self, key: &str) -> Option<&Node> {
        match self {
            Node::Map(entries) => entries.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
}
