//! A static 3D kd-tree for nearest-other-point queries.

/// Squared distance `dx² + dy² + dz²`, in this order: the kd-tree and the brute force
/// share it so their results are identical to the bit.
#[inline]
pub(crate) fn squared_distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

const LEAF_SIZE: usize = 20;

#[derive(Debug, Clone, Copy)]
enum Node {
    Leaf {
        start: u32,
        end: u32,
    },
    Split {
        axis: u8,
        value: f64,
        left: u32,
        right: u32,
    },
}

/// A kd-tree over points in 3D, split at the median of the widest axis, with buckets of
/// up to 20 points at the leaves. Points must be finite.
///
/// Pruning is exact in floating point: a subtree is skipped only when the squared
/// distance to its cell (per-axis offsets to the splitting planes, squared and summed
/// in the order of the point distance) is at least the best found; every point in the
/// cell is at least that far in the same arithmetic (rounding is monotonic), so the
/// minimum found is the minimum a brute-force scan computes.
///
/// ```
/// use scantwin_core::density::KdTree;
/// let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]];
/// let tree = KdTree::new(&points);
/// assert_eq!(tree.nearest_other(0), Some((1, 1.0)));
/// assert_eq!(tree.nearest_other(2), Some((0, 9.0)));
/// ```
#[derive(Debug, Clone)]
pub struct KdTree {
    /// Points in tree order.
    points: Vec<[f64; 3]>,
    /// Original index of each point in tree order.
    indices: Vec<u32>,
    /// Tree position of each original index.
    slots: Vec<u32>,
    nodes: Vec<Node>,
}

impl KdTree {
    /// Builds the tree (O(n log n)). At most `u32::MAX` points.
    pub fn new(points: &[[f64; 3]]) -> Self {
        let mut order: Vec<([f64; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (*p, i as u32))
            .collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF_SIZE + 1);
        if !order.is_empty() {
            build(&mut order, 0, &mut nodes);
        }
        let mut slots = vec![0_u32; order.len()];
        for (slot, (_, index)) in order.iter().enumerate() {
            slots[*index as usize] = slot as u32;
        }
        Self {
            points: order.iter().map(|(p, _)| *p).collect(),
            indices: order.iter().map(|(_, i)| *i).collect(),
            slots,
            nodes,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the tree is empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest point to point `index` other than itself: `(index, squared
    /// distance)`; `None` with fewer than two points or an index out of range.
    pub fn nearest_other(&self, index: usize) -> Option<(usize, f64)> {
        let slot = *self.slots.get(index)? as usize;
        self.nearest_other_slot(slot)
            .map(|(i, d2)| (self.indices[i] as usize, d2))
    }

    /// Squared distance from every point to its nearest other point, indexed as the
    /// input (queries run in tree order for locality).
    pub fn nearest_other_squared_distances(&self) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; self.points.len()];
        if self.points.len() < 2 {
            return out;
        }
        for slot in 0..self.points.len() {
            if let Some((_, d2)) = self.nearest_other_slot(slot) {
                out[self.indices[slot] as usize] = d2;
            }
        }
        out
    }

    fn nearest_other_slot(&self, slot: usize) -> Option<(usize, f64)> {
        if self.points.len() < 2 {
            return None;
        }
        let mut best = (usize::MAX, f64::INFINITY);
        self.search(0, &self.points[slot], slot, [0.0; 3], &mut best);
        (best.0 != usize::MAX).then_some(best)
    }

    /// Searches the subtree `node`, whose cell lies at least `offset` (per axis) from
    /// the query. The bound `offset·offset` is summed in the order of
    /// [`squared_distance`], so it never exceeds the squared distance of a point in the
    /// cell as computed there: pruning is exact.
    fn search(
        &self,
        node: usize,
        query: &[f64; 3],
        skip: usize,
        offset: [f64; 3],
        best: &mut (usize, f64),
    ) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                for slot in start as usize..end as usize {
                    let d2 = squared_distance(query, &self.points[slot]);
                    if d2 < best.1 && slot != skip {
                        *best = (slot, d2);
                    }
                }
            }
            Node::Split {
                axis,
                value,
                left,
                right,
            } => {
                let axis = axis as usize;
                let diff = query[axis] - value;
                let (near, far) = if diff < 0.0 {
                    (left, right)
                } else {
                    (right, left)
                };
                self.search(near as usize, query, skip, offset, best);
                let mut far_offset = offset;
                far_offset[axis] = diff;
                let bound = far_offset[0] * far_offset[0]
                    + far_offset[1] * far_offset[1]
                    + far_offset[2] * far_offset[2];
                if bound < best.1 {
                    self.search(far as usize, query, skip, far_offset, best);
                }
            }
        }
    }
}

/// Builds the subtree over `points` (which sit at `offset` in tree order); returns its
/// node index.
fn build(points: &mut [([f64; 3], u32)], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let node = nodes.len() as u32;
    if points.len() <= LEAF_SIZE {
        nodes.push(Node::Leaf {
            start: offset as u32,
            end: (offset + points.len()) as u32,
        });
        return node;
    }
    let mut low = [f64::INFINITY; 3];
    let mut high = [f64::NEG_INFINITY; 3];
    for (p, _) in points.iter() {
        for k in 0..3 {
            low[k] = low[k].min(p[k]);
            high[k] = high[k].max(p[k]);
        }
    }
    let mut axis = 0;
    for k in 1..3 {
        if high[k] - low[k] > high[axis] - low[axis] {
            axis = k;
        }
    }
    let mid = points.len() / 2;
    points.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let value = points[mid].0[axis];
    nodes.push(Node::Leaf { start: 0, end: 0 });
    let (left_points, right_points) = points.split_at_mut(mid);
    let left = build(left_points, offset, nodes);
    let right = build(right_points, offset + mid, nodes);
    nodes[node as usize] = Node::Split {
        axis: axis as u8,
        value,
        left,
        right,
    };
    node
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_nearest_other_point_on_a_grid() {
        // A 10×10×10 grid with spacing 1, one point nudged toward its +x neighbour.
        let mut points = Vec::new();
        for x in 0..10 {
            for y in 0..10 {
                for z in 0..10 {
                    points.push([f64::from(x), f64::from(y), f64::from(z)]);
                }
            }
        }
        let moved = 5 * 100 + 5 * 10 + 5;
        points[moved][0] += 0.25;
        let tree = KdTree::new(&points);
        let (neighbour, d2) = tree.nearest_other(moved).unwrap();
        assert_eq!(points[neighbour], [6.0, 5.0, 5.0]);
        assert_eq!(d2, 0.75 * 0.75);
        assert_eq!(tree.nearest_other(0).unwrap().1, 1.0);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(KdTree::new(&[]).nearest_other(0).is_none());
        assert!(KdTree::new(&[[1.0, 2.0, 3.0]]).nearest_other(0).is_none());
        let same = vec![[1.0, 1.0, 1.0]; 40];
        let tree = KdTree::new(&same);
        assert!(
            tree.nearest_other_squared_distances()
                .iter()
                .all(|d| *d == 0.0)
        );
    }
}
