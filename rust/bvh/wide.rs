//! A four-wide BVH collapsed from an `obvhs` `Bvh2`, for nearest-point
//! queries: each node holds its four children's boxes as structure-of-arrays
//! lanes, so one node visit measures four box distances with a handful of
//! SIMD instructions and the tree is half as deep.

use glam::{Vec3A, Vec4};
use obvhs::bvh2::Bvh2;

/// Marks a child slot that is a leaf; the low bits index `WideBvh::leaves`.
const LEAF: u32 = 1 << 31;
/// An empty child slot (its box is inverted, so its distance is infinite).
const EMPTY: u32 = u32::MAX;

/// Four child boxes, lane `i` for child `i`.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub struct WideNode {
    min: [Vec4; 3],
    max: [Vec4; 3],
    children: [u32; 4],
}

/// A run of triangles, in leaf order, that one leaf covers.
#[derive(Clone, Copy, Debug)]
pub struct Leaf {
    pub first: u32,
    pub count: u32,
}

pub struct WideBvh {
    nodes: Vec<WideNode>,
    leaves: Vec<Leaf>,
}

/// What a visit to a node yields, nearest first.
pub enum Child {
    Node(u32),
    Leaf(Leaf),
}

impl WideBvh {
    /// Collapse a forest of binary trees into one wide tree. Tree `t`'s
    /// leaves index triangles from `offset_t` on (its `primitive_indices`
    /// ranges, shifted). Every wide node takes up to four binary descendants,
    /// opening the largest-area inner one first; the root takes the top
    /// children of up to two trees, so a split build costs no extra level.
    pub fn from_forest(trees: &[(&Bvh2, u32)]) -> Self {
        assert!(!trees.is_empty() && trees.len() <= 2, "one or two trees");
        let nodes: usize = trees.iter().map(|(t, _)| t.nodes.len()).sum();
        let mut wide = WideBvh {
            nodes: Vec::with_capacity(nodes / 3 + 1),
            leaves: Vec::with_capacity(nodes / 2 + 1),
        };
        let mut top: Vec<(usize, usize)> = Vec::with_capacity(4);
        for (tree, (bvh, _)) in trees.iter().enumerate() {
            let root = &bvh.nodes[0];
            if root.is_leaf() {
                top.push((tree, 0));
            } else {
                let first = root.first_index as usize;
                top.extend([(tree, first), (tree, first + 1)]);
            }
        }
        wide.nodes.push(empty_node());
        for (slot, &(tree, binary)) in top.iter().enumerate() {
            let (bvh, offset) = trees[tree];
            wide.set_child(0, slot, bvh, binary, offset);
        }
        wide
    }

    /// Build the wide node for binary inner node `binary`; returns its index.
    fn collapse(&mut self, bvh: &Bvh2, binary: usize, offset: u32) -> u32 {
        let first = bvh.nodes[binary].first_index as usize;
        let mut group: Vec<usize> = vec![first, first + 1];
        while group.len() < 4 {
            let widest = group
                .iter()
                .enumerate()
                .filter(|&(_, &n)| !bvh.nodes[n].is_leaf())
                .max_by(|a, b| {
                    let area = |n: usize| bvh.nodes[n].aabb().half_area();
                    area(*a.1).total_cmp(&area(*b.1))
                })
                .map(|(slot, _)| slot);
            let Some(slot) = widest else { break };
            let opened = group.swap_remove(slot);
            let child = bvh.nodes[opened].first_index as usize;
            group.push(child);
            group.push(child + 1);
        }
        let index = self.nodes.len();
        self.nodes.push(empty_node());
        for (slot, &child) in group.iter().enumerate() {
            self.set_child(index, slot, bvh, child, offset);
        }
        index as u32
    }

    fn set_child(&mut self, node: usize, slot: usize, bvh: &Bvh2, binary: usize, offset: u32) {
        let source = &bvh.nodes[binary];
        let aabb = source.aabb();
        let reference = if source.is_leaf() {
            self.leaves.push(Leaf {
                first: offset + source.first_index,
                count: source.prim_count,
            });
            LEAF | (self.leaves.len() as u32 - 1)
        } else {
            self.collapse(bvh, binary, offset)
        };
        let target = &mut self.nodes[node];
        for axis in 0..3 {
            target.min[axis][slot] = aabb.min[axis];
            target.max[axis][slot] = aabb.max[axis];
        }
        target.children[slot] = reference;
    }

    /// Visit node `index` from point `p`: the children nearer than `bound`
    /// (squared distance), written nearest first into `out`; returns how many.
    #[inline(always)]
    pub fn visit(&self, index: u32, p: Vec3A, bound: f32, out: &mut [(f32, u32); 4]) -> usize {
        let node = &self.nodes[index as usize];
        let axis_gap = |axis: usize, coordinate: f32| {
            let q = Vec4::splat(coordinate);
            (node.min[axis] - q).max(q - node.max[axis]).max(Vec4::ZERO)
        };
        let (gx, gy, gz) = (axis_gap(0, p.x), axis_gap(1, p.y), axis_gap(2, p.z));
        let distances = (gx * gx + gy * gy + gz * gz).to_array();
        let mut count = 0;
        for (&distance, &child) in distances.iter().zip(&node.children) {
            // Empty slots have inverted boxes, hence infinite distance, and
            // never pass (`bound` is at most infinity).
            if distance < bound {
                // Insertion into the short sorted list.
                let mut at = count;
                while at > 0 && out[at - 1].0 > distance {
                    out[at] = out[at - 1];
                    at -= 1;
                }
                out[at] = (distance, child);
                count += 1;
            }
        }
        count
    }

    #[inline(always)]
    pub fn child(&self, reference: u32) -> Child {
        if reference & LEAF != 0 {
            Child::Leaf(self.leaves[(reference & !LEAF) as usize])
        } else {
            Child::Node(reference)
        }
    }
}

fn empty_node() -> WideNode {
    WideNode {
        min: [Vec4::INFINITY; 3],
        max: [Vec4::NEG_INFINITY; 3],
        children: [EMPTY; 4],
    }
}
