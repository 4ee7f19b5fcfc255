//! The bounded input history a controller keeps for its predictors.

/// The latest `capacity` inputs, oldest first, always readable as one slice: a ring buffer
/// unrolled into twice its capacity, so that the window never wraps. When the storage's end is
/// reached the newest `capacity - 1` entries move to the front (by swaps, so a push never
/// allocates once the storage is filled, and costs O(1) amortised).
#[derive(Debug, Clone)]
pub(crate) struct History<I> {
    buf: Vec<I>,
    start: usize,
    len: usize,
    capacity: usize,
}

impl<I: Clone> History<I> {
    pub(crate) fn new() -> Self {
        Self {
            buf: Vec::new(),
            start: 0,
            len: 0,
            capacity: 0,
        }
    }

    /// Forgets the inputs (keeping the storage).
    pub(crate) fn clear(&mut self) {
        self.start = 0;
        self.len = 0;
    }

    /// Appends `w`, keeping the latest `capacity` inputs (at least 1). A new capacity resizes
    /// the storage (an allocation) and keeps what fits.
    pub(crate) fn push(&mut self, w: &I, capacity: usize) {
        let capacity = capacity.max(1);
        if capacity != self.capacity {
            let keep = self.len.min(capacity.saturating_sub(1));
            let mut kept: Vec<I> = self.window()[self.len - keep..].to_vec();
            kept.resize(2 * capacity - keep, w.clone());
            self.buf = kept;
            self.start = 0;
            self.len = keep;
            self.capacity = capacity;
        }
        if self.start + self.len == self.buf.len() {
            // The window sits at the end of the storage: move its newest capacity - 1 entries
            // to the front (the ranges are disjoint since the storage holds 2 * capacity).
            let keep = self.len.min(self.capacity - 1);
            let from = self.start + self.len - keep;
            for i in 0..keep {
                self.buf.swap(i, from + i);
            }
            self.start = 0;
            self.len = keep;
        }
        if let Some(slot) = self.buf.get_mut(self.start + self.len) {
            slot.clone_from(w);
        }
        self.len += 1;
        if self.len > self.capacity {
            self.start += 1;
            self.len -= 1;
        }
    }

    /// The inputs, oldest first.
    pub(crate) fn window(&self) -> &[I] {
        self.buf
            .get(self.start..self.start + self.len)
            .unwrap_or(&[])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_latest_inputs_in_order() {
        for capacity in 1..5 {
            let mut h = History::new();
            for k in 0..20u32 {
                h.push(&k, capacity);
                let expected: Vec<u32> = (k.saturating_sub(capacity as u32 - 1)..=k).collect();
                assert_eq!(h.window(), &expected[..], "capacity {capacity}, push {k}");
            }
            h.clear();
            assert!(h.window().is_empty());
            h.push(&7, capacity);
            assert_eq!(h.window(), &[7]);
        }
    }

    #[test]
    fn a_new_capacity_keeps_what_fits() {
        let mut h = History::new();
        for k in 0..5u32 {
            h.push(&k, 4);
        }
        h.push(&5, 2);
        assert_eq!(h.window(), &[4, 5]);
        h.push(&6, 5);
        assert_eq!(h.window(), &[4, 5, 6]);
    }
}
