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

/// One value for each side of the lane, indexed by [`Side`]: per-side data kept together
/// rather than as paired `left_*`/`right_*` fields (the report flattens it where it is written).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
pub struct PerSide<T> {
    pub left: T,
    pub right: T,
}

impl<T> PerSide<T> {
    pub const fn new(left: T, right: T) -> Self {
        PerSide { left, right }
    }

    /// The same value for both sides.
    pub fn both(v: T) -> Self
    where
        T: Clone,
    {
        PerSide {
            left: v.clone(),
            right: v,
        }
    }

    /// The value of each side from `f` of that side.
    pub fn from_fn(mut f: impl FnMut(Side) -> T) -> Self {
        PerSide {
            left: f(Side::Left),
            right: f(Side::Right),
        }
    }

    /// Both values through `f`.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> PerSide<U> {
        PerSide {
            left: f(self.left),
            right: f(self.right),
        }
    }

    /// Both values by reference.
    pub fn as_ref(&self) -> PerSide<&T> {
        PerSide {
            left: &self.left,
            right: &self.right,
        }
    }

    /// Left then right, with their sides.
    pub fn iter(&self) -> impl Iterator<Item = (Side, &T)> {
        [(Side::Left, &self.left), (Side::Right, &self.right)].into_iter()
    }
}

impl<T> std::ops::Index<Side> for PerSide<T> {
    type Output = T;
    fn index(&self, side: Side) -> &T {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

impl<T> std::ops::IndexMut<Side> for PerSide<T> {
    fn index_mut(&mut self, side: Side) -> &mut T {
        match side {
            Side::Left => &mut self.left,
            Side::Right => &mut self.right,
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

    #[test]
    fn per_side_values_are_indexed_by_their_side() {
        let mut p = PerSide::from_fn(|s| s.sign());
        assert_eq!((p[Side::Left], p[Side::Right]), (-1.0, 1.0));
        p[Side::Right] = 2.0;
        assert_eq!(p.map(|v| v * 2.0), PerSide::new(-2.0, 4.0));
        let sides: Vec<_> = p.iter().map(|(s, &v)| (s, v)).collect();
        assert_eq!(sides, [(Side::Left, -1.0), (Side::Right, 2.0)]);
    }
}
