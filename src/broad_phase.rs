//! Broad phase: parry's BVH over the blocks' bounding boxes, and a neighbour list kept over
//! several steps with a safety margin (method §2.6).
//!
//! The list is built from boxes loosened by m/2 (m: margin), so two blocks left out were more
//! than m apart along some axis. Every step bounds how far any point of block j has moved
//! since the build, b_j = |Δx_j| + 2 R_j sin(θ_j/2) (centroid shift plus the chord of the
//! rotation θ_j at the bounding radius R_j). Two blocks left out cannot touch while
//! b_i + b_j ≤ m, so the list is rebuilt as soon as the two largest b exceed m together: no
//! contact is ever missed.

use crate::adapter;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};

/// Block pairs whose loosened boxes overlap, valid until the blocks move by the margin.
pub struct NeighbourList {
    margin: f64,
    pairs: Vec<(u32, u32)>,
    ref_position: Vec<Vector3<f64>>,
    ref_orientation: Vec<UnitQuaternion<f64>>,
    workspace: BvhWorkspace,
    /// Number of rebuilds so far.
    pub rebuilds: u64,
}

impl NeighbourList {
    pub fn new(margin: f64) -> Self {
        NeighbourList {
            margin,
            pairs: Vec::new(),
            ref_position: Vec::new(),
            ref_orientation: Vec::new(),
            workspace: BvhWorkspace::default(),
            rebuilds: 0,
        }
    }

    /// The candidate pairs (i < j), sorted.
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Rebuilds the list if some pair of blocks may have moved into contact since the last
    /// build. `aabbs` are the blocks' current world boxes, `radius` their bounding radii.
    /// Returns whether it rebuilt.
    pub fn update(
        &mut self,
        position: &[Vector3<f64>],
        orientation: &[UnitQuaternion<f64>],
        radius: &[f64],
        aabbs: &[(Point3<f64>, Point3<f64>)],
    ) -> bool {
        let n = position.len();
        if self.ref_position.len() == n && n > 0 {
            let (mut first, mut second) = (0.0f64, 0.0f64);
            for j in 0..n {
                let dq = orientation[j] * self.ref_orientation[j].inverse();
                let w = dq.quaternion().w.abs().min(1.0);
                let chord = 2.0 * (1.0 - w * w).max(0.0).sqrt() * radius[j];
                let b = (position[j] - self.ref_position[j]).norm() + chord;
                if b > first {
                    second = first;
                    first = b;
                } else if b > second {
                    second = b;
                }
            }
            if first + second <= self.margin {
                return false;
            }
        }
        self.rebuild(position, orientation, aabbs);
        true
    }

    fn rebuild(
        &mut self,
        position: &[Vector3<f64>],
        orientation: &[UnitQuaternion<f64>],
        aabbs: &[(Point3<f64>, Point3<f64>)],
    ) {
        let half = Vector3::repeat(self.margin / 2.0);
        let boxes: Vec<_> = aabbs
            .iter()
            .map(|(lo, hi)| adapter::aabb(&(lo - half), &(hi + half)))
            .collect();
        self.pairs.clear();
        if boxes.len() > 1 {
            let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &boxes);
            let pairs = &mut self.pairs;
            bvh.traverse_bvtt_single_tree::<false>(&mut self.workspace, &mut |a, b| {
                pairs.push((a.min(b), a.max(b)));
            });
            self.pairs.sort_unstable();
            self.pairs.dedup();
        }
        self.ref_position.clear();
        self.ref_position.extend_from_slice(position);
        self.ref_orientation.clear();
        self.ref_orientation.extend_from_slice(orientation);
        self.rebuilds += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn bvh_pairs_equal_the_brute_force_pairs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 300;
        let mut aabbs = Vec::new();
        for _ in 0..n {
            let c = Point3::new(
                rng.random_range(0.0..10.0),
                rng.random_range(0.0..3.0),
                rng.random_range(0.0..10.0),
            );
            let e = Vector3::new(rng.random_range(0.1..0.8), 0.1, rng.random_range(0.1..0.8));
            aabbs.push((c - e, c + e));
        }
        let pos = vec![Vector3::zeros(); n];
        let rot = vec![UnitQuaternion::identity(); n];
        let mut list = NeighbourList::new(0.02);
        list.update(&pos, &rot, &vec![1.0; n], &aabbs);
        let h = 0.01;
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&aabbs[i], &aabbs[j]);
                if (0..3).all(|k| a.0[k] - h <= b.1[k] + h && b.0[k] - h <= a.1[k] + h) {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(list.pairs(), &brute[..]);
    }
}
