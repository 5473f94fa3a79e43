//! A static triangle mesh's bounding-volume hierarchy, built once and tuned for the
//! lidar's closest-hit ray casts.
//!
//! parry's `TriMesh` BVH is general (dynamic, one triangle a leaf, searched best first
//! through a heap); a lidar casts millions of rays against a mesh that never moves, so
//! [`MeshBvh`] trades generality for speed:
//!
//! - a binned surface-area-heuristic build into a binary tree, leaves of at most
//!   [`MAX_LEAF`] triangles, collapsed into a 4-wide tree (half the levels, so half the
//!   dependent memory loads of a ray's descent);
//! - nodes in one flat `Vec`, 128 bytes each, cache-line aligned: the four children's
//!   `f32` boxes laid out by axis and side, so that one box test of all four compiles
//!   to a few SIMD instructions;
//! - depth-first traversal, nearest child first: the children a ray enters are sorted
//!   by entry distance, the farther ones kept on a stack (one per thread, reused) with
//!   that distance so that they are skipped when a nearer hit has been found since; the box test
//!   picks each slab's near and far planes by the sign of the ray's direction and
//!   multiplies by a precomputed inverse direction;
//! - leaves of up to four triangles stored side by side (by coordinate, then by
//!   triangle), tested together in SIMD; the build counts a leaf's cost by groups of
//!   four (Embree's blocked heuristic), so leaves are mostly full.
//!
//! The triangle test is parry's (`local_ray_intersection_with_triangle`, two-sided,
//! edges included) performed in the same `f32` operations in the same order, so a ray
//! gets the distance parry gives for the same triangle, bit for bit. Boxes are padded
//! by a few `f32` ulps of their coordinates and the slab test's exit distance is
//! widened by the bound on its rounding (Ize, "Robust BVH Ray Traversal", 2013), so
//! rounding never culls a triangle the triangle test would hit. (parry's `TriMesh`
//! search does miss some such hits: the tests find rays, at edges and along axes, for
//! which its cast returns nothing or a farther triangle.)

use std::cell::RefCell;

use parry3d::math::Vector;
use parry3d::shape::TriMesh;

/// The most triangles a leaf holds: one SIMD group.
const MAX_LEAF: usize = 4;

/// Bins per axis of the SAH build.
const BINS: usize = 16;

/// The deepest the binary tree gets. Below this the build splits by the surface area
/// heuristic; a range that could not otherwise fit is split at its median, which
/// halves it.
const MAX_DEPTH: usize = 48;

thread_local! {
    /// The traversal's stack of children left for later with their entry distances,
    /// kept per thread: a cast then neither allocates nor initialises one (zeroing a
    /// fixed array cost more than the search of a small mesh).
    static PENDING: RefCell<Vec<(u32, f32)>> = const { RefCell::new(Vec::new()) };
}

/// The most triangles a mesh may have: a child reference's top bit marks a leaf.
pub(crate) const MAX_TRIANGLES: usize = 1 << 31;

/// The bit of a child reference that marks a leaf (the rest is the leaf's index).
const LEAF: u32 = 1 << 31;

/// Widens a slab test's exit distance by the bound on its rounding: 1 + 2γ₃ with
/// γ₃ = 3ε/(1 − 3ε), ε = 2⁻²⁴ (Ize 2013).
const EXIT_WIDENING: f32 = 1.0 + 2.0 * (3.0 * 5.960_464_5e-8 / (1.0 - 3.0 * 5.960_464_5e-8));

/// A node of the 4-wide tree: its children's boxes, `planes[axis][side][child]`
/// (side 0 the low plane), and references. A reference is a node's index, or for a
/// leaf [`LEAF`] with the leaf's index. An unused child has an empty box (low +∞,
/// high −∞), which every ray misses.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node {
    planes: [[[f32; 4]; 2]; 3],
    children: [u32; 4],
}

/// A node of the binary tree the build makes first: its box, and either its children
/// (`count == 0`: nodes `first` and `first + 1`) or its triangles (`count > 0`).
#[derive(Debug, Clone, Copy)]
struct BinaryNode {
    bounds: Aabb,
    first: u32,
    count: u32,
}

/// Up to four triangles: vertex `a` and edges `ab`, `ac` of each, `a[axis][lane]`. An
/// unused lane has zero edges, which no ray hits.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
struct Leaf {
    a: [[f32; 4]; 3],
    ab: [[f32; 4]; 3],
    ac: [[f32; 4]; 3],
}

/// The BVH of one static triangle mesh.
#[derive(Debug, Clone)]
pub(crate) struct MeshBvh {
    /// The 4-wide tree, root first.
    nodes: Vec<Node>,
    /// The leaves, in the order the tree reaches them.
    leaves: Vec<Leaf>,
    /// The mesh's index of each leaf's triangles (`u32::MAX` in unused lanes).
    ids: Vec<[u32; 4]>,
    /// Where each of the mesh's triangles is: leaf × 4 + lane.
    slots: Vec<u32>,
}

/// A ray prepared for the box tests.
struct BoxRay {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    /// Per axis, the side of the near plane: 1 (high) where the direction is negative.
    near: [usize; 3],
}

impl MeshBvh {
    /// The BVH of `mesh`'s triangles; `None` beyond [`MAX_TRIANGLES`].
    pub(crate) fn new(mesh: &TriMesh) -> Option<Self> {
        if mesh.indices().len() >= MAX_TRIANGLES {
            return None;
        }
        let vertices = mesh.vertices();
        let corners = |[a, b, c]: [u32; 3]| {
            [
                vertices[a as usize],
                vertices[b as usize],
                vertices[c as usize],
            ]
        };
        let items: Vec<Item> = mesh
            .indices()
            .iter()
            .map(|&triangle| {
                let p = corners(triangle).map(|v| v.to_array());
                let lo = [0, 1, 2].map(|k| p[0][k].min(p[1][k]).min(p[2][k]));
                let hi = [0, 1, 2].map(|k| p[0][k].max(p[1][k]).max(p[2][k]));
                Item {
                    bounds: Aabb { lo, hi },
                    centroid: [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])),
                }
            })
            .collect();
        let mut order: Vec<u32> = (0..items.len() as u32).collect();
        let mut binary = Vec::with_capacity(2 * items.len().max(1));
        binary.push(BinaryNode {
            bounds: Aabb::EMPTY,
            first: 0,
            count: 0,
        });
        let mut nodes = Vec::new();
        let mut leaves = Vec::new();
        let mut ids = Vec::new();
        let mut slots = vec![0; items.len()];
        if !items.is_empty() {
            let mut builder = Builder {
                items: &items,
                order: &mut order,
                nodes: &mut binary,
            };
            builder.build(0, 0, items.len(), 0);
            let mut make_leaf = |first: u32, count: u32| {
                let index = leaves.len() as u32;
                let mut leaf = Leaf {
                    a: [[0.0; 4]; 3],
                    ab: [[0.0; 4]; 3],
                    ac: [[0.0; 4]; 3],
                };
                let mut lane_ids = [u32::MAX; 4];
                for lane in 0..count as usize {
                    let id = order[first as usize + lane];
                    let [a, b, c] = corners(mesh.indices()[id as usize]);
                    let (ab, ac) = (b - a, c - a);
                    for k in 0..3 {
                        leaf.a[k][lane] = a[k];
                        leaf.ab[k][lane] = ab[k];
                        leaf.ac[k][lane] = ac[k];
                    }
                    lane_ids[lane] = id;
                    slots[id as usize] = 4 * index + lane as u32;
                }
                leaves.push(leaf);
                ids.push(lane_ids);
                LEAF | index
            };
            collapse(&binary, 0, &mut nodes, &mut make_leaf);
        }
        Some(Self {
            nodes,
            leaves,
            ids,
            slots,
        })
    }

    /// The time of impact of the ray from `origin` along `dir` on the mesh's triangle
    /// `id` alone, if it is hit at or before `reach`.
    pub(crate) fn cast_triangle(
        &self,
        id: u32,
        origin: Vector,
        dir: Vector,
        reach: f32,
    ) -> Option<f32> {
        let slot = *self.slots.get(id as usize)? as usize;
        let (hits, toi) = self.leaves[slot / 4].intersect(origin, dir);
        (hits[slot % 4] && toi[slot % 4] <= reach).then_some(toi[slot % 4])
    }

    /// The mesh's triangle `id`'s normal, scaled by twice its area (parry's
    /// `Triangle::scaled_normal`).
    pub(crate) fn scaled_normal(&self, id: u32) -> Option<Vector> {
        let slot = *self.slots.get(id as usize)? as usize;
        Some(self.leaves[slot / 4].scaled_normal(slot % 4))
    }

    /// The nearest triangle the ray from `origin` along `dir` hits strictly before
    /// `reach`: its index in the mesh, the time of impact and its scaled normal.
    #[inline(always)]
    pub(crate) fn cast(
        &self,
        origin: Vector,
        dir: Vector,
        reach: f32,
    ) -> Option<(u32, f32, Vector)> {
        if self.nodes.is_empty() {
            return None;
        }
        let ray = BoxRay {
            origin: origin.to_array(),
            inv_dir: dir.to_array().map(|d| 1.0 / d),
            near: dir.to_array().map(|d| usize::from(d.is_sign_negative())),
        };
        PENDING.with_borrow_mut(|pending| {
            pending.clear();
            self.traverse(origin, dir, &ray, reach, pending)
        })
    }

    /// [`MeshBvh::cast`]'s depth-first search from the root, `pending` its stack of
    /// children left for later (empty on entry).
    #[inline(always)]
    fn traverse(
        &self,
        origin: Vector,
        dir: Vector,
        ray: &BoxRay,
        reach: f32,
        pending: &mut Vec<(u32, f32)>,
    ) -> Option<(u32, f32, Vector)> {
        let mut best = reach;
        let mut hit = None;
        let mut next = 0_u32;
        loop {
            if next & LEAF == 0 {
                let node = &self.nodes[next as usize];
                let (entries, mask) = entries(node, ray, best);
                if mask != 0 && mask & (mask - 1) == 0 {
                    // One child entered (the common case): no sorting.
                    next = node.children[mask.trailing_zeros() as usize];
                    continue;
                }
                if mask != 0 {
                    // The entered children, nearest first.
                    let mut entered = [(0_u32, 0.0_f32); 4];
                    let mut count = 0;
                    let mut lanes = mask;
                    while lanes != 0 {
                        let lane = lanes.trailing_zeros() as usize;
                        lanes &= lanes - 1;
                        let t = entries[lane];
                        let mut at = count;
                        while at > 0 && entered[at - 1].1 > t {
                            entered[at] = entered[at - 1];
                            at -= 1;
                        }
                        entered[at] = (node.children[lane], t);
                        count += 1;
                    }
                    for &later in entered[1..count].iter().rev() {
                        pending.push(later);
                    }
                    next = entered[0].0;
                    continue;
                }
            } else {
                let index = (next & !LEAF) as usize;
                let (hits, toi) = self.leaves[index].intersect(origin, dir);
                for lane in 0..4 {
                    if hits[lane] && toi[lane] < best {
                        best = toi[lane];
                        hit = Some((index, lane));
                    }
                }
            }
            // The nearest pending child still nearer than the best hit.
            loop {
                let Some((reference, t)) = pending.pop() else {
                    return hit.map(|(index, lane)| {
                        (
                            self.ids[index][lane],
                            best,
                            self.leaves[index].scaled_normal(lane),
                        )
                    });
                };
                if t < best {
                    next = reference;
                    break;
                }
            }
        }
    }
}

/// Appends the 4-wide node of binary node `index`'s subtree (and its descendants) to
/// `out`, its leaves made by `leaf(first, count)` (which returns their reference); its
/// index. The node's children are its binary grandchildren, the inner child of largest
/// area opened first while there are fewer than four.
fn collapse(
    binary: &[BinaryNode],
    index: usize,
    out: &mut Vec<Node>,
    leaf: &mut impl FnMut(u32, u32) -> u32,
) -> u32 {
    let slot = out.len();
    out.push(Node {
        planes: [[[f32::INFINITY; 4], [f32::NEG_INFINITY; 4]]; 3],
        children: [0; 4],
    });
    let root = &binary[index];
    let mut kids = if root.count > 0 {
        vec![index]
    } else {
        vec![root.first as usize, root.first as usize + 1]
    };
    while kids.len() < 4 {
        let open = kids
            .iter()
            .enumerate()
            .filter(|(_, k)| binary[**k].count == 0)
            .max_by(|a, b| {
                let area = |k: usize| binary[k].bounds.half_area();
                area(*a.1).total_cmp(&area(*b.1))
            })
            .map(|(lane, _)| lane);
        let Some(lane) = open else { break };
        let first = binary[kids[lane]].first as usize;
        kids[lane] = first;
        kids.push(first + 1);
    }
    for (lane, &kid) in kids.iter().enumerate() {
        let child = &binary[kid];
        let bounds = padded(&child.bounds);
        for k in 0..3 {
            out[slot].planes[k][0][lane] = bounds.lo[k];
            out[slot].planes[k][1][lane] = bounds.hi[k];
        }
        out[slot].children[lane] = if child.count > 0 {
            leaf(child.first, child.count)
        } else {
            collapse(binary, kid, out, leaf)
        };
    }
    slot as u32
}

impl Leaf {
    /// Triangle `lane`'s normal scaled by twice its area, `ab × ac` (parry's
    /// `Triangle::scaled_normal`).
    fn scaled_normal(&self, lane: usize) -> Vector {
        let edge = |e: &[[f32; 4]; 3]| Vector::new(e[0][lane], e[1][lane], e[2][lane]);
        edge(&self.ab).cross(edge(&self.ac))
    }

    /// parry's two-sided ray–triangle test (`local_ray_intersection_with_triangle`,
    /// edges included) on each of the four triangles, in the same `f32` operations in
    /// the same order (glam's dot and cross products written out), its early returns
    /// folded into one condition so that the lanes run in SIMD: whether the ray hits
    /// each, and the time of impact where it does.
    #[inline(always)]
    fn intersect(&self, origin: Vector, dir: Vector) -> ([bool; 4], [f32; 4]) {
        let (o, r) = (origin.to_array(), dir.to_array());
        let mut hits = [false; 4];
        let mut tois = [0.0; 4];
        for l in 0..4 {
            let ab = [self.ab[0][l], self.ab[1][l], self.ab[2][l]];
            let ac = [self.ac[0][l], self.ac[1][l], self.ac[2][l]];
            // n = ab × ac
            let n = [
                ab[1] * ac[2] - ac[1] * ab[2],
                ab[2] * ac[0] - ac[2] * ab[0],
                ab[0] * ac[1] - ac[0] * ab[1],
            ];
            let d = (n[0] * r[0]) + (n[1] * r[1]) + (n[2] * r[2]);
            let ap = [
                o[0] - self.a[0][l],
                o[1] - self.a[1][l],
                o[2] - self.a[2][l],
            ];
            let t = (ap[0] * n[0]) + (ap[1] * n[1]) + (ap[2] * n[2]);
            // Not parallel, and the origin on the side the ray leaves (or on the plane).
            let away = ((t < 0.0) & (d < 0.0)) | ((t > 0.0) & (d > 0.0));
            let facing = (d != 0.0) & !away;
            let behind = t < 0.0;
            let d = d.abs();
            // e = −(dir × ap)
            let e = [
                -(r[1] * ap[2] - ap[1] * r[2]),
                -(r[2] * ap[0] - ap[2] * r[0]),
                -(r[0] * ap[1] - ap[0] * r[1]),
            ];
            let ac_e = (ac[0] * e[0]) + (ac[1] * e[1]) + (ac[2] * e[2]);
            let ab_e = (ab[0] * e[0]) + (ab[1] * e[1]) + (ab[2] * e[2]);
            let (v, w) = if behind { (-ac_e, ab_e) } else { (ac_e, -ab_e) };
            let outside = (v < 0.0) | (v > d) | (w < 0.0) | (v + w > d);
            let invd = 1.0 / d;
            hits[l] = facing & !outside;
            tois[l] = if behind { -t * invd } else { t * invd };
        }
        (hits, tois)
    }
}

/// Where the ray enters each of `node`'s four children's boxes, and a mask of those
/// it enters at or before `best` (bit `i` for child `i`). Each slab's near and far
/// planes are picked by the direction's sign; a NaN slab distance (an origin on a
/// slab plane of an axis the ray is parallel to) leaves that slab unconstrained.
#[inline(always)]
fn entries(node: &Node, ray: &BoxRay, best: f32) -> ([f32; 4], u32) {
    let mut near = [0.0_f32; 4];
    let mut far = [best; 4];
    for k in 0..3 {
        let (lo, hi) = (
            &node.planes[k][ray.near[k]],
            &node.planes[k][1 - ray.near[k]],
        );
        for lane in 0..4 {
            let tn = (lo[lane] - ray.origin[k]) * ray.inv_dir[k];
            let tf = (hi[lane] - ray.origin[k]) * ray.inv_dir[k];
            near[lane] = if tn > near[lane] { tn } else { near[lane] };
            far[lane] = if tf < far[lane] { tf } else { far[lane] };
        }
    }
    let mut mask = 0;
    for lane in 0..4 {
        mask |= u32::from(near[lane] <= far[lane] * EXIT_WIDENING) << lane;
    }
    (near, mask)
}

/// `bounds` grown by a few ulps of its largest coordinate, so that a hit the triangle
/// test accepts by rounding just outside a triangle's box is still inside.
fn padded(bounds: &Aabb) -> Aabb {
    let scale = (0..3)
        .map(|k| bounds.lo[k].abs().max(bounds.hi[k].abs()))
        .fold(1.0_f32, f32::max);
    let margin = 4.0 * f32::EPSILON * scale;
    Aabb {
        lo: bounds.lo.map(|v| v - margin),
        hi: bounds.hi.map(|v| v + margin),
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Aabb {
    const EMPTY: Self = Self {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    fn grow(&mut self, other: &Self) {
        for k in 0..3 {
            self.lo[k] = self.lo[k].min(other.lo[k]);
            self.hi[k] = self.hi[k].max(other.hi[k]);
        }
    }

    fn grow_point(&mut self, p: &[f32; 3]) {
        for k in 0..3 {
            self.lo[k] = self.lo[k].min(p[k]);
            self.hi[k] = self.hi[k].max(p[k]);
        }
    }

    /// Half the surface area (what the heuristic compares); 0 when empty.
    fn half_area(&self) -> f32 {
        let e = [0, 1, 2].map(|k| (self.hi[k] - self.lo[k]).max(0.0));
        e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
    }
}

/// A triangle as the build sees it.
struct Item {
    bounds: Aabb,
    centroid: [f32; 3],
}

/// The recursive binned SAH build over `order`'s ranges.
struct Builder<'a> {
    items: &'a [Item],
    order: &'a mut [u32],
    nodes: &'a mut Vec<BinaryNode>,
}

/// A split: the axis, the bins left of it, its cost.
struct Split {
    axis: usize,
    bins_left: usize,
    cost: f32,
}

impl Builder<'_> {
    /// Makes node `index` the subtree of `order[start..end]` at `depth`.
    fn build(&mut self, index: usize, start: usize, end: usize, depth: usize) {
        let mut bounds = Aabb::EMPTY;
        let mut centroids = Aabb::EMPTY;
        for &i in &self.order[start..end] {
            let item = &self.items[i as usize];
            bounds.grow(&item.bounds);
            centroids.grow_point(&item.centroid);
        }
        let count = end - start;
        let leaf = |nodes: &mut Vec<BinaryNode>| {
            nodes[index] = BinaryNode {
                bounds,
                first: start as u32,
                count: count as u32,
            };
        };
        if count <= MAX_LEAF {
            // A leaf is one SIMD test whatever its count: cheaper than any split.
            leaf(self.nodes);
            return;
        }
        // Room for the median splits that keep the tree within MAX_DEPTH.
        let median_only =
            depth + (usize::BITS - (count - 1).leading_zeros()) as usize + 1 >= MAX_DEPTH;
        let split = if median_only {
            None
        } else {
            self.best_split(start, end, &centroids)
        };
        let mid = split
            .and_then(|s| self.partition(start, end, &centroids, &s))
            .unwrap_or(start + count / 2);
        let left = self.nodes.len();
        let placeholder = self.nodes[index];
        self.nodes.push(placeholder);
        self.nodes.push(placeholder);
        self.nodes[index] = BinaryNode {
            bounds,
            first: left as u32,
            count: 0,
        };
        self.build(left, start, mid, depth + 1);
        self.build(left + 1, mid, end, depth + 1);
    }

    /// The cheapest binned split of `order[start..end]`: the sum over both sides of
    /// half area × triangles. `None` when every centroid is in one place.
    fn best_split(&self, start: usize, end: usize, centroids: &Aabb) -> Option<Split> {
        let mut best: Option<Split> = None;
        for axis in 0..3 {
            let (lo, hi) = (centroids.lo[axis], centroids.hi[axis]);
            if hi <= lo {
                continue;
            }
            let mut bins = [(Aabb::EMPTY, 0_usize); BINS];
            for &i in &self.order[start..end] {
                let item = &self.items[i as usize];
                let b = bin(item.centroid[axis], lo, hi);
                bins[b].0.grow(&item.bounds);
                bins[b].1 += 1;
            }
            // Right-to-left sweep: the cost of everything right of each plane.
            let mut right_cost = [0.0_f32; BINS];
            let (mut area, mut count) = (Aabb::EMPTY, 0);
            for b in (1..BINS).rev() {
                area.grow(&bins[b].0);
                count += bins[b].1;
                right_cost[b] = area.half_area() * groups(count);
            }
            let (mut area, mut count) = (Aabb::EMPTY, 0);
            for b in 1..BINS {
                area.grow(&bins[b - 1].0);
                count += bins[b - 1].1;
                if count == 0 || count == end - start {
                    continue;
                }
                let cost = area.half_area() * groups(count) + right_cost[b];
                if best.as_ref().is_none_or(|s| cost < s.cost) {
                    best = Some(Split {
                        axis,
                        bins_left: b,
                        cost,
                    });
                }
            }
        }
        best
    }

    /// Reorders `order[start..end]` so that the triangles left of `split` come first;
    /// where the right part begins, `None` if a side is empty.
    fn partition(
        &mut self,
        start: usize,
        end: usize,
        centroids: &Aabb,
        split: &Split,
    ) -> Option<usize> {
        let (lo, hi) = (centroids.lo[split.axis], centroids.hi[split.axis]);
        let (mut i, mut j) = (start, end);
        while i < j {
            let item = &self.items[self.order[i] as usize];
            if bin(item.centroid[split.axis], lo, hi) < split.bins_left {
                i += 1;
            } else {
                j -= 1;
                self.order.swap(i, j);
            }
        }
        (i > start && i < end).then_some(i)
    }
}

/// The SIMD groups of four that `count` triangles fill: a side's cost in the heuristic.
fn groups(count: usize) -> f32 {
    count.div_ceil(MAX_LEAF) as f32
}

/// The bin of a centroid coordinate `c` in `[lo, hi]`.
fn bin(c: f32, lo: f32, hi: f32) -> usize {
    let b = ((c - lo) / (hi - lo) * BINS as f32) as usize;
    b.min(BINS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::query::{Ray, RayCast};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use scantwin_scenes::{Shape, Solid};

    /// Distances agree within this fraction of the larger of 1 m and the distance.
    /// Both casts run parry's triangle test in the same `f32` operations, so the
    /// same triangle gives the same distance bit for bit; a different triangle at a
    /// tie (a ray through a shared edge or vertex) is hit at the same point, its
    /// distance then differing by the test's rounding: a few ulps of the 10 m reach
    /// (1 ulp ≈ 1e-6 m), far below this bound.
    const TOLERANCE: f32 = 1e-4;

    fn trimesh(solid: &Solid) -> TriMesh {
        let Shape::TriMesh {
            vertices_m,
            triangles,
        } = &solid.shape
        else {
            panic!("{} is not a mesh", solid.name);
        };
        let vertices = vertices_m
            .iter()
            .map(|v| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32))
            .collect();
        TriMesh::new(vertices, triangles.clone()).unwrap()
    }

    /// The benchmark's sphere (about 20 000 triangles) inside a closed 10 × 6 × 3 m
    /// room of 12 triangles, as `bench rays --mesh` casts against.
    fn sphere_in_room() -> TriMesh {
        let (_, sphere) = crate::bench::sphere_room(20_000);
        let Shape::TriMesh {
            mut vertices_m,
            mut triangles,
        } = sphere.shape
        else {
            unreachable!()
        };
        let base = vertices_m.len() as u32;
        for corner in 0..8 {
            let pick = |bit: u32, lo: f64, hi: f64| if corner & bit == 0 { lo } else { hi };
            vertices_m.push([pick(1, -5.0, 5.0), pick(2, -3.0, 3.0), pick(4, 0.0, 3.0)]);
        }
        // Two triangles per face of the box, corners indexed by their xyz bits.
        for [a, b, c, d] in [
            [0, 2, 6, 4],
            [1, 5, 7, 3],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 1, 3, 2],
            [4, 6, 7, 5],
        ] {
            triangles.push([base + a, base + b, base + c]);
            triangles.push([base + a, base + c, base + d]);
        }
        trimesh(&Solid {
            name: "sphere in a room".into(),
            shape: Shape::TriMesh {
                vertices_m,
                triangles,
            },
            reflectivity: 0.5,
        })
    }

    /// The stairwell scene's octagonal column, placed.
    fn column() -> TriMesh {
        let scene = scantwin_scenes::builtin("stairwell").unwrap().unwrap();
        let solids = scene.solids();
        let column = solids
            .iter()
            .find(|s| matches!(s.shape, Shape::TriMesh { .. }))
            .unwrap();
        trimesh(column)
    }

    /// Overlapping triangles of every size and orientation in a 4 m cube.
    fn soup(rng: &mut ChaCha8Rng) -> TriMesh {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for t in 0..3000_u32 {
            let centre = Vector::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            let size = if t % 10 == 0 { 1.5 } else { 0.1 };
            for _ in 0..3 {
                vertices.push(centre + random_unit(rng) * size * rng.random::<f32>());
            }
            triangles.push([3 * t, 3 * t + 1, 3 * t + 2]);
        }
        TriMesh::new(vertices, triangles).unwrap()
    }

    fn random_unit(rng: &mut ChaCha8Rng) -> Vector {
        loop {
            let v = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let n = v.length();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    /// Rays of every kind against `mesh`: from random points of its box (inside a
    /// closed mesh too) in random directions; at triangles' edges and vertices
    /// (grazing, through shared edges); from points on triangles; along the axes
    /// from a vertex's coordinates (slab planes through the origin).
    fn rays(mesh: &TriMesh, rng: &mut ChaCha8Rng, count: usize) -> Vec<Ray> {
        let aabb = mesh.local_aabb();
        let (lo, hi) = (
            aabb.mins - Vector::splat(0.5),
            aabb.maxs + Vector::splat(0.5),
        );
        let point = |rng: &mut ChaCha8Rng| {
            Vector::new(
                rng.random_range(lo.x..hi.x),
                rng.random_range(lo.y..hi.y),
                rng.random_range(lo.z..hi.z),
            )
        };
        let triangles = mesh.indices().len() as u32;
        let axes = [
            Vector::X,
            Vector::Y,
            Vector::Z,
            -Vector::X,
            -Vector::Y,
            -Vector::Z,
        ];
        (0..count)
            .map(|k| {
                let triangle = mesh.triangle(rng.random_range(0..triangles));
                let [a, b, c] = [triangle.a, triangle.b, triangle.c];
                match k % 5 {
                    0 => Ray::new(point(rng), random_unit(rng)),
                    1 => {
                        // At an edge: a point between two vertices.
                        let s: f32 = rng.random();
                        let target = a + (b - a) * s;
                        let origin = point(rng);
                        Ray::new(origin, (target - origin).normalize())
                    }
                    2 => {
                        let origin = point(rng);
                        Ray::new(origin, (c - origin).normalize())
                    }
                    3 => {
                        let (u, v): (f32, f32) = (rng.random(), rng.random());
                        let (u, v) = if u + v > 1.0 {
                            (1.0 - u, 1.0 - v)
                        } else {
                            (u, v)
                        };
                        Ray::new(a + (b - a) * u + (c - a) * v, random_unit(rng))
                    }
                    _ => {
                        let mut origin = point(rng);
                        let axis = axes[rng.random_range(0..6)];
                        for k in 0..3 {
                            if axis[k] == 0.0 && rng.random_bool(0.5) {
                                origin[k] = b[k];
                            }
                        }
                        Ray::new(origin, axis)
                    }
                }
            })
            .collect()
    }

    /// The nearest hit strictly before `reach` of parry's own triangle test over every
    /// triangle of `mesh`: the ground truth of a cast.
    fn brute_force(mesh: &TriMesh, ray: &Ray, reach: f32) -> Option<(u32, f32)> {
        (0..mesh.indices().len() as u32)
            .filter_map(|i| Some((i, mesh.triangle(i).cast_local_ray(ray, reach, true)?)))
            .filter(|&(_, toi)| toi < reach)
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Checks the BVH's hit of `ray` against the expected `(distance, triangle)`: the
    /// same hit or miss and distance, and a triangle hit at that distance alone (the
    /// expected one, or at a tie through a shared edge or vertex another one), with
    /// parry's scaled normal.
    fn check(
        mesh: &TriMesh,
        bvh: &MeshBvh,
        ray: &Ray,
        reach: f32,
        ours: Option<(u32, f32, Vector)>,
        expected: Option<(u32, f32)>,
        what: &str,
    ) {
        match (ours, expected) {
            (None, None) => {}
            (Some((t, toi, scaled_normal)), Some((_, theirs))) => {
                assert!(
                    (toi - theirs).abs() <= TOLERANCE * theirs.max(1.0),
                    "{ray:?}: {toi} m against {what}'s {theirs} m"
                );
                let triangle = mesh.triangle(t);
                let alone = triangle.cast_local_ray(ray, reach, true);
                assert_eq!(alone, Some(toi), "{ray:?}: triangle {t} alone");
                let ours_alone = bvh.cast_triangle(t, ray.origin, ray.dir, reach);
                assert_eq!(ours_alone, Some(toi), "{ray:?}: triangle {t} alone");
                assert_eq!(scaled_normal, triangle.scaled_normal(), "{ray:?}");
            }
            (ours, expected) => panic!("{ray:?}: ours {ours:?}, {what}'s {expected:?}"),
        }
    }

    /// Casts `rays` against `mesh` with the BVH and with parry's `TriMesh`
    /// (`cast_local_ray_and_get_normal`), requiring the same hits and misses and
    /// distances (and, for the same triangle, parry's normal up to side). Where the
    /// two disagree, parry's own triangle test over every triangle decides, and the
    /// BVH must match it: parry's `TriMesh` search misses some hits its triangle test
    /// finds (462 of the 20 000 rays at the stairwell's column, fewer on the other
    /// meshes), the BVH none. Every 50th ray is also checked against that brute force.
    fn agree(mesh: &TriMesh, rays: &[Ray], reach: f32) {
        let bvh = MeshBvh::new(mesh).unwrap();
        let mut hits = 0;
        for (k, ray) in rays.iter().enumerate() {
            let ours = bvh.cast(ray.origin, ray.dir, reach);
            // parry reports hits at exactly `reach`; the lidar takes hits before it.
            let theirs = mesh
                .cast_local_ray_and_get_normal(ray, reach, true)
                .filter(|h| h.time_of_impact < reach);
            hits += usize::from(ours.is_some());
            let same = match (ours, theirs) {
                (None, None) => true,
                (Some((_, toi, _)), Some(hit)) => {
                    (toi - hit.time_of_impact).abs() <= TOLERANCE * hit.time_of_impact.max(1.0)
                }
                _ => false,
            };
            if same {
                let expected = theirs.map(|h| (h.subshape, h.time_of_impact));
                check(mesh, &bvh, ray, reach, ours, expected, "parry");
                if let (Some((t, _, scaled_normal)), Some(hit)) = (ours, theirs)
                    && t == hit.subshape
                {
                    let cos = scaled_normal.normalize().dot(hit.normal).abs();
                    assert!(cos > 1.0 - 1e-5, "ray {k}: normal {cos}");
                }
            }
            if !same || k % 50 == 0 {
                let truth = brute_force(mesh, ray, reach);
                check(mesh, &bvh, ray, reach, ours, truth, "brute force");
            }
        }
        assert!(hits > rays.len() / 10, "{hits} of {} rays hit", rays.len());
    }

    #[test]
    fn casts_agree_with_parry_on_a_sphere_in_a_room() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mesh = sphere_in_room();
        let rays = rays(&mesh, &mut rng, 40_000);
        agree(&mesh, &rays, 10.0);
        agree(&mesh, &rays, 0.7);
    }

    #[test]
    fn casts_agree_with_parry_on_the_stairwell_column() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mesh = column();
        let rays = rays(&mesh, &mut rng, 20_000);
        agree(&mesh, &rays, 10.0);
    }

    #[test]
    fn casts_agree_with_parry_on_a_tree_that_is_one_leaf() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let quad = TriMesh::new(
            vec![
                Vector::new(0.0, 0.0, 0.0),
                Vector::new(1.0, 0.0, 0.0),
                Vector::new(1.0, 1.0, 0.0),
                Vector::new(0.0, 1.0, 0.5),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let rays = rays(&quad, &mut rng, 5_000);
        agree(&quad, &rays, 10.0);
    }

    #[test]
    fn casts_agree_with_parry_on_a_triangle_soup() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mesh = soup(&mut rng);
        let rays = rays(&mesh, &mut rng, 20_000);
        agree(&mesh, &rays, 10.0);
        agree(&mesh, &rays, 1.0);
    }

    #[test]
    fn the_tree_holds_every_triangle_once_inside_its_boxes() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for mesh in [soup(&mut rng), sphere_in_room(), column()] {
            let bvh = MeshBvh::new(&mesh).unwrap();
            let mut seen = vec![0_u32; mesh.indices().len()];
            // (node, the box it must lie in)
            let everything = Aabb {
                lo: [f32::NEG_INFINITY; 3],
                hi: [f32::INFINITY; 3],
            };
            let mut open = vec![(0_usize, everything)];
            while let Some((index, within)) = open.pop() {
                let node = &bvh.nodes[index];
                let lanes: Vec<usize> = (0..4)
                    .filter(|&l| node.planes[0][0][l] <= node.planes[0][1][l])
                    .collect();
                assert!(!lanes.is_empty());
                for lane in lanes {
                    let lo = [0, 1, 2].map(|k| node.planes[k][0][lane]);
                    let hi = [0, 1, 2].map(|k| node.planes[k][1][lane]);
                    assert!((0..3).all(|k| lo[k] >= within.lo[k] && hi[k] <= within.hi[k]));
                    let child = node.children[lane];
                    if child & LEAF == 0 {
                        open.push((child as usize, Aabb { lo, hi }));
                        continue;
                    }
                    let index = (child & !LEAF) as usize;
                    let leaf = &bvh.leaves[index];
                    for (lane, &id) in bvh.ids[index].iter().enumerate() {
                        if id == u32::MAX {
                            assert!((0..3).all(|k| leaf.ab[k][lane] == 0.0));
                            continue;
                        }
                        seen[id as usize] += 1;
                        assert_eq!(bvh.slots[id as usize] as usize, 4 * index + lane);
                        let t = mesh.triangle(id);
                        assert_eq!(bvh.scaled_normal(id), Some(t.scaled_normal()));
                        for p in [t.a, t.b, t.c] {
                            assert!((0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]));
                        }
                    }
                }
            }
            assert!(seen.iter().all(|&n| n == 1));
        }
    }
}
