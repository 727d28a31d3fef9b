//! Left or right: the one `Side` of the lane that the tracker's line models, the lane finder's
//! checks, the straight-line detector's segments and the departure warning all mean.

use std::fmt;

use serde::{Deserialize, Serialize};

/// A boundary of the lane (a line), or the side of the vehicle something is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// The side as the report and the messages spell it: `left` or `right`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// −1 for left, +1 for right: the side of the centre line the boundary lies on.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_serde_and_signs_agree() {
        for (side, name, sign) in [(Side::Left, "left", -1.0), (Side::Right, "right", 1.0)] {
            assert_eq!(side.name(), name);
            assert_eq!(side.to_string(), name);
            assert_eq!(serde_json::to_string(&side).unwrap(), format!("\"{name}\""));
            assert_eq!(side.sign(), sign);
        }
    }
}
