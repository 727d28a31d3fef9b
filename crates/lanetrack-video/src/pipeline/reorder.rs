//! Put frames that fanned out over workers back into frame order.

use std::collections::BTreeMap;

/// Holds items that arrived early until every earlier index has been released.
///
/// Its size is bounded by the number of frames in flight, which the pipeline caps.
#[derive(Debug)]
pub(super) struct Reorder<T> {
    next: u64,
    waiting: BTreeMap<u64, T>,
}

impl<T> Reorder<T> {
    pub(super) fn new() -> Self {
        Reorder {
            next: 0,
            waiting: BTreeMap::new(),
        }
    }

    /// Accept item `index`; indices must be unique and start at 0.
    pub(super) fn push(&mut self, index: u64, item: T) {
        self.waiting.insert(index, item);
    }

    /// The next item in order, if it has arrived.
    pub(super) fn pop_ready(&mut self) -> Option<T> {
        let item = self.waiting.remove(&self.next)?;
        self.next += 1;
        Some(item)
    }

    /// Items still waiting for an earlier index (non-zero at the end means a frame went missing).
    pub(super) fn pending(&self) -> usize {
        self.waiting.len()
    }
}

impl<T> Default for Reorder<T> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn any_arrival_order_comes_out_sorted(perm in Just((0u64..50).collect::<Vec<_>>()).prop_shuffle()) {
            let mut r = Reorder::new();
            let mut out = Vec::new();
            for i in perm {
                r.push(i, i);
                while let Some(x) = r.pop_ready() {
                    out.push(x);
                }
            }
            prop_assert_eq!(out, (0..50).collect::<Vec<_>>());
            prop_assert_eq!(r.pending(), 0);
        }
    }
}
