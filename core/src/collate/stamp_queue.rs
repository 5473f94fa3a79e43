//! [`StampQueue`]: items taken out in stamp order, cheap when they arrive in order.

use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, VecDeque};

/// Items ordered by `(stamp_ns, seq)`, smallest first, for a reorder window.
///
/// Most items of a recording arrive in stamp order (wheels and IMU always; a scan is
/// stored when its revolution ends, after its stamp). Those go to the back of a queue,
/// in order, at no cost; only an item older than the queue's newest goes to a heap.
/// The smallest of the queue's front and the heap's top leaves first, so the order out
/// is exactly the order of `(stamp_ns, seq)`, as one heap of everything would give, and
/// items of equal stamps leave in `seq` order.
///
/// ```
/// use scantwin_core::collate::StampQueue;
/// let mut queue = StampQueue::new();
/// for (seq, stamp_ns) in [5, 3, 7, 7, 6].into_iter().enumerate() {
///     queue.push(stamp_ns, seq as u64, seq);
/// }
/// let out: Vec<(i64, usize)> = std::iter::from_fn(|| queue.pop()).collect();
/// assert_eq!(out, vec![(3, 1), (5, 0), (6, 4), (7, 2), (7, 3)]);
/// ```
#[derive(Debug, Clone)]
pub struct StampQueue<T> {
    in_order: VecDeque<Entry<T>>,
    out_of_order: BinaryHeap<Reverse<Entry<T>>>,
}

#[derive(Debug, Clone)]
struct Entry<T> {
    stamp_ns: i64,
    seq: u64,
    item: T,
}

impl<T> Entry<T> {
    fn key(&self) -> (i64, u64) {
        (self.stamp_ns, self.seq)
    }
}

impl<T> PartialEq for Entry<T> {
    fn eq(&self, other: &Self) -> bool {
        self.key() == other.key()
    }
}

impl<T> Eq for Entry<T> {}

impl<T> PartialOrd for Entry<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<T> Ord for Entry<T> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key().cmp(&other.key())
    }
}

impl<T> Default for StampQueue<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> StampQueue<T> {
    /// An empty queue.
    pub fn new() -> Self {
        Self {
            in_order: VecDeque::new(),
            out_of_order: BinaryHeap::new(),
        }
    }

    /// Adds `item` with its stamp and a sequence number that breaks ties (callers give
    /// increasing ones: arrival order).
    pub fn push(&mut self, stamp_ns: i64, seq: u64, item: T) {
        let entry = Entry {
            stamp_ns,
            seq,
            item,
        };
        if self
            .in_order
            .back()
            .is_none_or(|newest| newest.key() <= entry.key())
        {
            self.in_order.push_back(entry);
        } else {
            self.out_of_order.push(Reverse(entry));
        }
    }

    /// The smallest stamp held.
    pub fn peek_stamp_ns(&self) -> Option<i64> {
        match (self.in_order.front(), self.out_of_order.peek()) {
            (Some(a), Some(Reverse(b))) => Some(a.stamp_ns.min(b.stamp_ns)),
            (Some(a), None) => Some(a.stamp_ns),
            (None, Some(Reverse(b))) => Some(b.stamp_ns),
            (None, None) => None,
        }
    }

    /// Takes the item of the smallest `(stamp_ns, seq)`, with its stamp.
    pub fn pop(&mut self) -> Option<(i64, T)> {
        let from_heap = match (self.in_order.front(), self.out_of_order.peek()) {
            (Some(a), Some(Reverse(b))) => b.key() < a.key(),
            (Some(_), None) => false,
            (None, Some(_)) => true,
            (None, None) => return None,
        };
        let entry = if from_heap {
            self.out_of_order.pop().map(|Reverse(e)| e)
        } else {
            self.in_order.pop_front()
        }?;
        Some((entry.stamp_ns, entry.item))
    }

    /// Items held.
    pub fn len(&self) -> usize {
        self.in_order.len() + self.out_of_order.len()
    }

    /// Whether no item is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_the_order_of_one_heap_of_everything() {
        // Seeded stamps, mostly increasing with jumps back and many ties.
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let mut queue = StampQueue::new();
        let mut reference = BinaryHeap::new();
        let mut stamp = 0_i64;
        let mut popped = 0;
        for seq in 0..20_000_u64 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            stamp += (x % 5) as i64;
            let stamp_ns = if x.is_multiple_of(7) {
                stamp - (x % 40) as i64
            } else {
                stamp
            };
            queue.push(stamp_ns, seq, seq);
            reference.push(Reverse((stamp_ns, seq)));
            if x.is_multiple_of(3) {
                let Reverse((s, q)) = reference.pop().unwrap();
                assert_eq!(queue.peek_stamp_ns(), Some(s));
                assert_eq!(queue.pop(), Some((s, q)));
                popped += 1;
            }
        }
        assert!(popped > 1000);
        assert_eq!(queue.len(), reference.len());
        while let Some(Reverse((s, q))) = reference.pop() {
            assert_eq!(queue.pop(), Some((s, q)));
        }
        assert!(queue.is_empty());
        assert_eq!(queue.pop(), None);
    }
}
