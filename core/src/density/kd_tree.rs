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

/// Most points in a leaf; a split leaves at least a quarter of its points on each side.
const LEAF_SIZE: usize = 64;

/// A node and the bounding box of the points under it (their own coordinates, so the
/// box is as tight as the points: on a scanned surface it is a thin slab).
#[derive(Debug, Clone, Copy)]
struct Node {
    low: [f64; 3],
    high: [f64; 3],
    /// The node's points are `start..end` in tree order.
    start: u32,
    end: u32,
    /// The right child; 0 for a leaf. The left child is the next node.
    right: u32,
}

impl Node {
    fn is_leaf(&self) -> bool {
        self.right == 0
    }

    fn range(&self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// How far `x` lies outside `[low, high]` (0 inside), in floating point: every
/// coordinate `p` in the interval gives `|x - p| ≥` this, as computed (subtraction
/// rounds monotonically in both arguments).
#[inline]
fn gap(x: f64, low: f64, high: f64) -> f64 {
    // Branch-free (the branches of the three cases mispredict): inside the interval
    // both differences are ≤ 0; outside, the one on the far side is negative.
    (low - x).max(x - high).max(0.0)
}

/// A lower bound of [`squared_distance`] from `query` to any point in `node`'s box,
/// summed in the same order, so it never exceeds a distance as computed there.
#[inline]
fn point_box_bound(query: &[f64; 3], node: &Node) -> f64 {
    let g0 = gap(query[0], node.low[0], node.high[0]);
    let g1 = gap(query[1], node.low[1], node.high[1]);
    let g2 = gap(query[2], node.low[2], node.high[2]);
    g0 * g0 + g1 * g1 + g2 * g2
}

/// A lower bound of [`squared_distance`] between any point in box `a` and any point in
/// box `b`, exact in the same sense as [`point_box_bound`].
#[inline]
fn box_box_bound(a: &Node, b: &Node) -> f64 {
    let gaps: [f64; 3] =
        std::array::from_fn(|k| (b.low[k] - a.high[k]).max(a.low[k] - b.high[k]).max(0.0));
    gaps[0] * gaps[0] + gaps[1] * gaps[1] + gaps[2] * gaps[2]
}

/// A kd-tree over points in 3D, split near the median of the widest axis, with buckets of
/// up to 64 points at the leaves and the bounding box of its points at every node.
/// Points must be finite.
///
/// Pruning is exact in floating point: a subtree is skipped only when a lower bound of
/// the squared distance to its box (per-axis gaps, squared and summed in the order of
/// the point distance) is at least the best found; every point in the box is at least
/// that far in the same arithmetic (rounding is monotonic), so the minimum found is the
/// minimum a brute-force scan computes.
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
    /// Coordinates in tree order, one array per axis (leaf scans read them in a row).
    coords: [Vec<f64>; 3],
    /// Original index of each point in tree order.
    indices: Vec<u32>,
    /// Tree position of each original index.
    slots: Vec<u32>,
    nodes: Vec<Node>,
}

impl KdTree {
    /// Builds the tree (O(n log n)). At most `u32::MAX` points.
    ///
    /// The splits are chosen on `f32` copies of the points (16-byte records: half the
    /// memory the partitions move at every level); a split only steers the search. The
    /// coordinates kept and every box are the `f64` points' own.
    pub fn new(points: &[[f64; 3]]) -> Self {
        let mut order: Vec<BuildPoint> = points
            .iter()
            .enumerate()
            .map(|(i, p)| BuildPoint {
                position: p.map(|c| c as f32),
                index: i as u32,
            })
            .collect();
        let mut nodes = Vec::with_capacity(4 * points.len() / LEAF_SIZE + 1);
        if !order.is_empty() {
            build(&mut order, 0, &mut nodes);
        }
        let indices: Vec<u32> = order.iter().map(|p| p.index).collect();
        drop(order);
        let mut coords: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(points.len()));
        let mut slots = vec![0_u32; indices.len()];
        for (slot, &index) in indices.iter().enumerate() {
            let p = &points[index as usize];
            for (axis, c) in coords.iter_mut().enumerate() {
                c.push(p[axis]);
            }
            slots[index as usize] = slot as u32;
        }
        // A leaf's box from its points; a split's, the union of its children's (which
        // follow it in the node order).
        for node in (0..nodes.len()).rev() {
            let n = nodes[node];
            let (low, high) = if n.is_leaf() {
                bounding_box(&coords, n.range())
            } else {
                let (l, r) = (nodes[node + 1], nodes[n.right as usize]);
                (
                    std::array::from_fn(|k| l.low[k].min(r.low[k])),
                    std::array::from_fn(|k| l.high[k].max(r.high[k])),
                )
            };
            nodes[node].low = low;
            nodes[node].high = high;
        }
        Self {
            coords,
            indices,
            slots,
            nodes,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Whether the tree is empty.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    fn point(&self, slot: usize) -> [f64; 3] {
        [
            self.coords[0][slot],
            self.coords[1][slot],
            self.coords[2][slot],
        ]
    }

    /// The nearest point to point `index` other than itself: `(index, squared
    /// distance)`; `None` with fewer than two points or an index out of range.
    pub fn nearest_other(&self, index: usize) -> Option<(usize, f64)> {
        let slot = *self.slots.get(index)? as usize;
        if self.len() < 2 {
            return None;
        }
        let mut best = (usize::MAX, f64::INFINITY);
        self.search(0, &self.point(slot), slot, &mut best);
        (best.0 != usize::MAX).then(|| (self.indices[best.0] as usize, best.1))
    }

    /// Searches the subtree `node`, nearer child first, skipping a child whose
    /// [`point_box_bound`] is at least the best so far.
    fn search(&self, node: usize, query: &[f64; 3], skip: usize, best: &mut (usize, f64)) {
        let n = &self.nodes[node];
        if n.is_leaf() {
            for slot in n.range() {
                let d2 = squared_distance(query, &self.point(slot));
                if d2 < best.1 && slot != skip {
                    *best = (slot, d2);
                }
            }
            return;
        }
        let (left, right) = (node + 1, n.right as usize);
        let left_bound = point_box_bound(query, &self.nodes[left]);
        let right_bound = point_box_bound(query, &self.nodes[right]);
        let (near, near_bound, far, far_bound) = if left_bound <= right_bound {
            (left, left_bound, right, right_bound)
        } else {
            (right, right_bound, left, left_bound)
        };
        if near_bound < best.1 {
            self.search(near, query, skip, best);
        }
        if far_bound < best.1 {
            self.search(far, query, skip, best);
        }
    }

    /// Squared distance from every point to its nearest other point, indexed as the
    /// input; `+∞` for a lone point.
    ///
    /// A dual-tree traversal: pairs of nodes (query, reference), from (root, root). A
    /// pair is skipped when the reference's box is no nearer to the query's box
    /// (`box_box_bound`) than `bound`, the largest best distance so far among the
    /// query's points; the larger node of a pair is split, the reference's nearer child
    /// first, so the bounds tighten before the far pairs are reached. At a pair of
    /// leaves each query point scans the reference (within one leaf, each pair once)
    /// unless its own bound (`point_box_bound`) rules it out.
    pub fn nearest_other_squared_distances(&self) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; self.len()];
        if self.len() < 2 {
            return out;
        }
        let mut search = DualSearch {
            tree: self,
            best: vec![f64::INFINITY; self.len()],
            bound: vec![f64::INFINITY; self.nodes.len()],
        };
        search.visit(0, 0);
        for (slot, best) in search.best.iter().enumerate() {
            out[self.indices[slot] as usize] = *best;
        }
        out
    }
}

/// The state of [`KdTree::nearest_other_squared_distances`]: each point's best squared
/// distance so far (tree order) and each node's bound.
struct DualSearch<'a> {
    tree: &'a KdTree,
    best: Vec<f64>,
    /// Per node: at least every best distance among its points.
    bound: Vec<f64>,
}

impl DualSearch<'_> {
    fn visit(&mut self, query: usize, reference: usize) {
        let nodes = &self.tree.nodes;
        let (q, r) = (&nodes[query], &nodes[reference]);
        if box_box_bound(q, r) >= self.bound[query] {
            return;
        }
        match (q.is_leaf(), r.is_leaf()) {
            (true, true) => self.scan(query, reference),
            (false, _) if r.is_leaf() || q.range().len() >= r.range().len() => {
                let (left, right) = (query + 1, q.right as usize);
                self.visit(left, reference);
                self.visit(right, reference);
                self.bound[query] = self.bound[left].max(self.bound[right]);
            }
            _ => {
                let (left, right) = (reference + 1, r.right as usize);
                let left_bound = box_box_bound(q, &nodes[left]);
                let right_bound = box_box_bound(q, &nodes[right]);
                if left_bound <= right_bound {
                    self.visit(query, left);
                    self.visit(query, right);
                } else {
                    self.visit(query, right);
                    self.visit(query, left);
                }
            }
        }
    }

    /// A pair of leaves: the query's points against the reference's.
    fn scan(&mut self, query: usize, reference: usize) {
        let tree = self.tree;
        let [xs, ys, zs] = &tree.coords;
        let q = &tree.nodes[query];
        let range = q.range();
        if query == reference {
            // Within the leaf: each pair once (the distance is symmetric to the bit).
            let best = &mut self.best[range.clone()];
            for (a, slot) in range.clone().enumerate() {
                let rest = slot + 1..range.end;
                let (mine, others) = best[a..].split_at_mut(1);
                let nearest = min_squared_distance_updating(
                    &tree.point(slot),
                    &xs[rest.clone()],
                    &ys[rest.clone()],
                    &zs[rest],
                    others,
                );
                mine[0] = mine[0].min(nearest);
            }
        } else {
            let r = &tree.nodes[reference];
            let other = r.range();
            for slot in range.clone() {
                let point = tree.point(slot);
                let best = self.best[slot];
                if point_box_bound(&point, r) >= best {
                    continue;
                }
                self.best[slot] = best.min(min_squared_distance(
                    &point,
                    &xs[other.clone()],
                    &ys[other.clone()],
                    &zs[other.clone()],
                ));
            }
        }
        self.bound[query] = self.best[range].iter().copied().fold(0.0, f64::max);
    }
}

/// The least [`squared_distance`] from `query` to the points `(xs[i], ys[i], zs[i])`
/// (`+∞` for none): the same arithmetic per point, and the minimum does not depend on
/// the order, so it is kept in four lanes (one chain of minima would bound the loop by
/// its latency; four independent ones vectorise) and the lanes' minimum taken last.
#[inline]
fn min_squared_distance(query: &[f64; 3], xs: &[f64], ys: &[f64], zs: &[f64]) -> f64 {
    let mut lanes = [f64::INFINITY; LANES];
    let (x4, y4, z4) = (
        xs.chunks_exact(LANES),
        ys.chunks_exact(LANES),
        zs.chunks_exact(LANES),
    );
    let tail = (x4.remainder(), y4.remainder(), z4.remainder());
    for ((x, y), z) in x4.zip(y4).zip(z4) {
        for k in 0..LANES {
            let d2 = squared_distance(query, &[x[k], y[k], z[k]]);
            // Selects, not branches (they mispredict); no NaN among finite points.
            lanes[k] = if d2 < lanes[k] { d2 } else { lanes[k] };
        }
    }
    for ((x, y), z) in tail.0.iter().zip(tail.1).zip(tail.2) {
        let d2 = squared_distance(query, &[*x, *y, *z]);
        lanes[0] = if d2 < lanes[0] { d2 } else { lanes[0] };
    }
    lanes.into_iter().fold(f64::INFINITY, f64::min)
}

/// As [`min_squared_distance`], and lowers `best[i]` to the distance to point `i` where
/// that is less (each pair of a leaf computed once serves both its points).
#[inline]
fn min_squared_distance_updating(
    query: &[f64; 3],
    xs: &[f64],
    ys: &[f64],
    zs: &[f64],
    best: &mut [f64],
) -> f64 {
    let mut lanes = [f64::INFINITY; LANES];
    let (x4, y4, z4, b4) = (
        xs.chunks_exact(LANES),
        ys.chunks_exact(LANES),
        zs.chunks_exact(LANES),
        best.chunks_exact_mut(LANES),
    );
    let tail = (x4.remainder(), y4.remainder(), z4.remainder());
    let mut tail_start = 0;
    for (((x, y), z), b) in x4.zip(y4).zip(z4).zip(b4) {
        for k in 0..LANES {
            let d2 = squared_distance(query, &[x[k], y[k], z[k]]);
            lanes[k] = if d2 < lanes[k] { d2 } else { lanes[k] };
            b[k] = if d2 < b[k] { d2 } else { b[k] };
        }
        tail_start += LANES;
    }
    let best_tail = &mut best[tail_start..];
    for (((x, y), z), b) in tail.0.iter().zip(tail.1).zip(tail.2).zip(best_tail) {
        let d2 = squared_distance(query, &[*x, *y, *z]);
        lanes[0] = if d2 < lanes[0] { d2 } else { lanes[0] };
        *b = if d2 < *b { d2 } else { *b };
    }
    lanes.into_iter().fold(f64::INFINITY, f64::min)
}

/// Independent minima kept by the distance scans.
const LANES: usize = 4;

/// A point as the build sees it: `f32` coordinates and its index in the input.
#[derive(Debug, Clone, Copy)]
struct BuildPoint {
    position: [f32; 3],
    index: u32,
}

/// The bounding box of the points at `range` (tree order).
fn bounding_box(coords: &[Vec<f64>; 3], range: std::ops::Range<usize>) -> ([f64; 3], [f64; 3]) {
    let mut low = [f64::INFINITY; 3];
    let mut high = [f64::NEG_INFINITY; 3];
    for (k, c) in coords.iter().enumerate() {
        for &x in &c[range.clone()] {
            low[k] = if x < low[k] { x } else { low[k] };
            high[k] = if x > high[k] { x } else { high[k] };
        }
    }
    (low, high)
}

/// Builds the subtree over `points` (which sit at `offset` in tree order); returns its
/// node index. The boxes are left empty for [`KdTree::new`] to fill from the `f64`
/// points.
///
/// The split is on the widest axis of an even sample of ~64 points (a pass over every
/// point at every level cost as much as the median selection), near the median
/// ([`split`]). The choice of split affects only the speed, never the result.
fn build(points: &mut [BuildPoint], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let node = nodes.len() as u32;
    nodes.push(Node {
        low: [f64::INFINITY; 3],
        high: [f64::NEG_INFINITY; 3],
        start: offset as u32,
        end: (offset + points.len()) as u32,
        right: 0,
    });
    if points.len() <= LEAF_SIZE {
        return node;
    }
    let stride = (points.len() / 64).max(1);
    let mut sample_low = [f32::INFINITY; 3];
    let mut sample_high = [f32::NEG_INFINITY; 3];
    for p in points.iter().step_by(stride) {
        for k in 0..3 {
            sample_low[k] = sample_low[k].min(p.position[k]);
            sample_high[k] = sample_high[k].max(p.position[k]);
        }
    }
    let mut axis = 0;
    for k in 1..3 {
        if sample_high[k] - sample_low[k] > sample_high[axis] - sample_low[axis] {
            axis = k;
        }
    }
    let mid = split(points, axis, stride);
    let (left_points, right_points) = points.split_at_mut(mid);
    build(left_points, offset, nodes);
    let right = build(right_points, offset + mid, nodes);
    nodes[node as usize].right = right;
    node
}

/// Splits `points` in two along `axis` near its median and returns the size of the
/// lower part: one partition pass about the median of the even sample (every
/// `stride`-th point) when that leaves each part at least a quarter of the points, else
/// (ties, skewed samples) the exact median by selection. A selection costs several
/// passes; the sampled pivot's one pass is most of the build's saving.
fn split(points: &mut [BuildPoint], axis: usize, stride: usize) -> usize {
    let n = points.len();
    let mut sample = [0.0_f32; 128];
    let mut taken = 0;
    for p in points.iter().step_by(stride).take(sample.len()) {
        sample[taken] = p.position[axis];
        taken += 1;
    }
    let sample = &mut sample[..taken];
    let middle = taken / 2;
    let (_, &mut pivot, _) = sample.select_nth_unstable_by(middle, f32::total_cmp);
    // Lomuto's partition without branches (they would mispredict half the time):
    // every point is swapped to the front, and the front advances past it if it is
    // below the pivot.
    let mut low = 0;
    for i in 0..n {
        let below = points[i].position[axis] < pivot;
        points.swap(low, i);
        low += usize::from(below);
    }
    if low >= n / 4 && n - low >= n / 4 {
        return low;
    }
    let mid = n / 2;
    points.select_nth_unstable_by(mid, |a, b| a.position[axis].total_cmp(&b.position[axis]));
    mid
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
        let all = tree.nearest_other_squared_distances();
        assert_eq!(all[moved], 0.75 * 0.75);
        assert_eq!(all[moved + 100], 0.75 * 0.75);
        assert_eq!(all[0], 1.0);
    }

    #[test]
    fn points_that_one_f32_holds_are_still_told_apart() {
        // 200 points 1e-12 m apart along x (one f32 value) on a coarse grid in y: the
        // build splits them as ties; the distances are the f64 points' own.
        let points: Vec<[f64; 3]> = (0..2_000)
            .map(|i| [1.0 + f64::from(i % 200) * 1e-12, f64::from(i / 200), 0.0])
            .collect();
        let tree = KdTree::new(&points);
        for (i, d2) in tree.nearest_other_squared_distances().iter().enumerate() {
            let brute = points
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| squared_distance(&points[i], q))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(*d2, brute, "point {i}");
        }
    }

    #[test]
    fn degenerate_inputs() {
        assert!(KdTree::new(&[]).nearest_other(0).is_none());
        assert!(KdTree::new(&[[1.0, 2.0, 3.0]]).nearest_other(0).is_none());
        assert_eq!(
            KdTree::new(&[[1.0, 2.0, 3.0]]).nearest_other_squared_distances(),
            vec![f64::INFINITY]
        );
        let same = vec![[1.0, 1.0, 1.0]; 40];
        let tree = KdTree::new(&same);
        assert!(
            tree.nearest_other_squared_distances()
                .iter()
                .all(|d| *d == 0.0)
        );
    }
}
