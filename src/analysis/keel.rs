//! The keel of a rubble in its scene (method §4): the blocks as convex solids in world
//! coordinates, and the keel thickness h, the thickness under the indenter h_δ0, the porosity
//! η_r and the ice volume, by the rules of [`super`].

use super::ConvexBlock;
use crate::world::World;
use serde::{Deserialize, Serialize};

/// Column size of the keel-thickness rule (m).
pub const KEEL_CELL: f64 = 0.2;

/// World face planes of every block, for the keel-bottom rule.
pub fn convex_blocks(w: &World) -> Vec<ConvexBlock> {
    (0..w.bodies.len())
        .map(|j| {
            let sh = &w.shapes[w.bodies.shape[j] as usize];
            let (r, c) = (&w.bodies.rotation[j], &w.bodies.position[j]);
            let planes = sh.face_planes.iter().map(|(n, o)| {
                let nw = r * n;
                ([nw.x, nw.y, nw.z], o + nw.dot(c))
            });
            let v = w.block_vertices(j);
            let (mut b, planes) = (
                [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
                planes.collect(),
            );
            for p in v {
                b = [b[0].min(p.x), b[1].max(p.x), b[2].min(p.z), b[3].max(p.z)];
            }
            ConvexBlock { planes, bounds: b }
        })
        .collect()
}

/// The keel of a rubble by the method §4 rules: thickness h, thickness under the indenter h_δ0,
/// porosity η_r and ice volume.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct KeelGeometry {
    pub blocks: usize,
    /// h (m): the mean keel thickness below the sheet (`super::keel_thickness`).
    pub h_m: f64,
    /// h_δ0 (m): the mean thickness under the indenter, below its initial bottom.
    pub h_delta0_m: f64,
    /// η_r = (V_r − V_i) / V_r (–).
    pub porosity: f64,
    /// V_i (m³).
    pub ice_volume_m3: f64,
    /// Column size of the keel-bottom rule (m).
    pub keel_cell_m: f64,
}

/// Where a keel is measured: the pool, the sheet and the indenter of the scene (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeelScene {
    pub pool_side_m: f64,
    /// Bottom of the level ice.
    pub sheet_y_m: f64,
    pub indenter_diameter_m: f64,
    /// Bottom of the indenter before the punch.
    pub indenter_bottom_y_m: f64,
}

impl KeelScene {
    /// δ0 (m): how far the indenter's bottom starts below the sheet's.
    pub fn delta0(&self) -> f64 {
        self.sheet_y_m - self.indenter_bottom_y_m
    }
}

/// The keel geometry of `rubble` in scene `scene`.
pub fn keel_of(rubble: &World, scene: &KeelScene) -> KeelGeometry {
    let (pool, sheet_y) = (scene.pool_side_m, scene.sheet_y_m);
    let (d, delta0) = (scene.indenter_diameter_m, scene.delta0());
    let keel = super::keel_thickness(&convex_blocks(rubble), pool, KEEL_CELL, sheet_y, d, delta0);
    let ice: f64 = rubble
        .bodies
        .shape
        .iter()
        .map(|&s| rubble.shapes[s as usize].volume)
        .sum();
    KeelGeometry {
        blocks: rubble.bodies.len(),
        h_m: keel.h,
        h_delta0_m: keel.h_delta0,
        porosity: super::porosity(keel.h, pool, d, delta0, ice),
        ice_volume_m3: ice,
        keel_cell_m: keel.cell,
    }
}
