//! Rubble generation (method §3): blocks with random sizes are laid out under water below the
//! level ice, given seeded random translational and rotational velocities, and released to
//! float up under the sheet, where they settle into a keel.
//!
//! Layout (random sequential addition): each block gets a uniformly random orientation and a
//! uniformly random position in a release volume below the indenter's bottom, and is kept
//! only if it overlaps no block placed before (exact separating-axis test of the two boxes,
//! with a gap). The release volume spans the pool (less a wall gap) and is deep enough for
//! the ice to fill `release_fraction` of it; when `release_tries` tries in a row fail, it is
//! deepened by one block thickness. Randomly oriented plates jam long before they fill 0.25 of
//! a volume, so the volume is usually deepened; `RubbleLayout::ice_fraction` says how full it
//! ended, and more tries pack it closer to the jamming limit (a shallower release, which the
//! rubble rises from sooner). Random orientations and velocities make the blocks tumble, glide and
//! collide as they rise, so the keel they form is disordered (aligned blocks released on a
//! lattice would rise as tidy stacks). The number of blocks is given, or follows from a
//! target keel depth h and an assumed porosity η: N = (1 − η) h a² / V̄, with V̄ the mean
//! block volume of the size distribution.

use crate::geometry::BlockShape;
use crate::world::BlockInit;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Placement tries in a row before the release volume is deepened, unless a scenario says.
pub const DEFAULT_RELEASE_TRIES: u32 = 400;

/// Size distribution and release of a generated rubble.
#[derive(Clone, Debug, PartialEq)]
pub struct RubbleSpec {
    /// Seed of every random draw (sizes, yaws, velocities).
    pub seed: u64,
    /// Number of blocks.
    pub blocks: usize,
    /// Mean side length (m). Reference: 1.1.
    pub side_mean: f64,
    /// Half-width of the uniform side distribution (m). Reference: 0.4 (sides 0.7 … 1.5 m).
    pub side_half_range: f64,
    /// Block thickness (m). Reference: 0.2.
    pub thickness: f64,
    /// Fraction of elongated blocks: length drawn as usual, width halved (–).
    pub elongated_fraction: f64,
    /// Fraction of small blocks: both sides drawn from 0.3 … 0.7 m (–).
    pub small_fraction: f64,
    /// All blocks equal: thickness × side_mean × side_mean.
    pub uniform: bool,
    /// Largest random release speed (m/s), each component uniform in ±this.
    pub release_speed: f64,
    /// Largest random release spin (rad/s), each component uniform in ±this.
    pub release_spin: f64,
    /// Smallest gap between blocks at release (m).
    pub release_gap: f64,
    /// Volume fraction of ice in the release volume (–). Default 0.15.
    pub release_fraction: f64,
    /// Placement tries in a row that may fail before the release volume is deepened.
    pub release_tries: u32,
    /// Ice density (kg/m³).
    pub density: f64,
}

impl RubbleSpec {
    /// Mean block volume of the size distribution (m³), E(l) E(w) t for independent sides.
    pub fn mean_volume(&self) -> f64 {
        if self.uniform {
            return self.thickness * self.side_mean * self.side_mean;
        }
        let (m, t) = (self.side_mean, self.thickness);
        let normal = m * m;
        let elongated = m * m / 2.0;
        let small = 0.5 * 0.5;
        let f_n = 1.0 - self.elongated_fraction - self.small_fraction;
        t * (f_n * normal + self.elongated_fraction * elongated + self.small_fraction * small)
    }

    /// Blocks needed for a keel of depth `h` (m) in a square pool of side `a` (m) at porosity `eta`.
    pub fn blocks_for_depth(&self, h: f64, a: f64, eta: f64) -> usize {
        ((1.0 - eta) * h * a * a / self.mean_volume()).round().max(1.0) as usize
    }

    /// Draws the block sizes [length, thickness, width] (m).
    pub fn sizes(&self, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
        (0..self.blocks)
            .map(|_| {
                if self.uniform {
                    return [self.side_mean, self.thickness, self.side_mean];
                }
                let u: f64 = rng.random();
                let side =
                    |rng: &mut ChaCha8Rng| self.side_mean + self.side_half_range * (2.0 * rng.random::<f64>() - 1.0);
                let (l, w) = if u < self.small_fraction {
                    (rng.random_range(0.3..0.7), rng.random_range(0.3..0.7))
                } else if u < self.small_fraction + self.elongated_fraction {
                    (side(rng), 0.5 * side(rng))
                } else {
                    (side(rng), side(rng))
                };
                [l, self.thickness, w]
            })
            .collect()
    }
}

/// A generated layout: one shape per block and the release states.
pub struct RubbleLayout {
    pub shapes: Vec<BlockShape>,
    pub blocks: Vec<BlockInit>,
    /// Deepest block centroid at release (m, negative).
    pub lowest_y: f64,
    /// Depth of the release volume below its top at the end of the layout (m).
    pub release_depth: f64,
    /// Ice fraction of that volume (–): `release_fraction` unless placement jammed.
    pub ice_fraction: f64,
}

/// Half extents along the world axes of a box with axes `r` (columns) and half extents `h`:
/// Σ_m h_m |r_km| along axis k.
pub fn box_extent(r: &Matrix3<f64>, h: &Vector3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|k, _| (0..3).map(|m| h[m] * r[(k, m)].abs()).sum::<f64>())
}

/// Do two boxes (centres, rotation matrices with the box axes as columns, half extents)
/// overlap, each grown by `gap/2`? Separating-axis test over the 15 candidate axes.
pub fn boxes_overlap(
    c1: &Vector3<f64>,
    r1: &Matrix3<f64>,
    h1: &Vector3<f64>,
    c2: &Vector3<f64>,
    r2: &Matrix3<f64>,
    h2: &Vector3<f64>,
    gap: f64,
) -> bool {
    let g = Vector3::repeat(gap / 2.0);
    let (h1, h2) = (h1 + g, h2 + g);
    let d = c2 - c1;
    let mut axes: Vec<Vector3<f64>> = Vec::with_capacity(15);
    for i in 0..3 {
        axes.push(r1.column(i).into());
        axes.push(r2.column(i).into());
    }
    for i in 0..3 {
        for j in 0..3 {
            let a = r1.column(i).cross(&r2.column(j));
            if a.norm_squared() > 1e-12 {
                axes.push(a.normalize());
            }
        }
    }
    for ax in &axes {
        let p1: f64 = (0..3).map(|i| h1[i] * r1.column(i).dot(ax).abs()).sum();
        let p2: f64 = (0..3).map(|i| h2[i] * r2.column(i).dot(ax).abs()).sum();
        if d.dot(ax).abs() > p1 + p2 {
            return false;
        }
    }
    true
}

/// Lays out `spec.blocks` blocks in a pool of side `pool` (m) below `top_y` (m, the highest
/// allowed block point: the indenter's bottom), by random sequential addition (module docs).
pub fn layout(spec: &RubbleSpec, pool: f64, top_y: f64) -> Result<RubbleLayout, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let sizes = spec.sizes(&mut rng);
    let margin = spec.release_gap + 0.01;
    let half = pool / 2.0 - margin;
    let l_max = sizes.iter().map(|s| s[0].max(s[2])).fold(0.0, f64::max);
    if 2.0 * half < l_max {
        return Err(format!(
            "the pool ({pool} m) is too small for a {l_max:.3} m block plus the release gap"
        ));
    }
    let ice: f64 = sizes.iter().map(|s| s[0] * s[1] * s[2]).sum();
    let mut depth = (ice / (pool * pool * spec.release_fraction)).max(l_max);
    let mut shapes = Vec::with_capacity(spec.blocks);
    let mut blocks = Vec::with_capacity(spec.blocks);
    // Placed boxes: centre, rotation, half extents, bounding radius; hashed on a grid of
    // cells as wide as the largest block's diameter.
    type Placed = (Vector3<f64>, Matrix3<f64>, Vector3<f64>, f64);
    let mut placed: Vec<Placed> = Vec::with_capacity(spec.blocks);
    let cell = 2.0 * (0.25 * l_max * l_max * 2.0 + 0.25 * spec.thickness * spec.thickness).sqrt() + spec.release_gap;
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = std::collections::HashMap::new();
    let key = |p: &Vector3<f64>| {
        (
            (p.x / cell).floor() as i64,
            (p.y / cell).floor() as i64,
            (p.z / cell).floor() as i64,
        )
    };
    let mut lowest_y: f64 = 0.0;
    for (i, size) in sizes.iter().enumerate() {
        let h = Vector3::new(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
        let radius = h.norm();
        let mut fails = 0;
        let (c, q) = loop {
            // Uniform random rotation (normalised Gaussian quaternion).
            let g = |rng: &mut ChaCha8Rng| {
                // Box–Muller.
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
            };
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                g(&mut rng),
                g(&mut rng),
                g(&mut rng),
                g(&mut rng),
            ));
            let r = q.to_rotation_matrix().into_inner();
            let ext = box_extent(&r, &h);
            let lo = Vector3::new(-half + ext.x, top_y - depth + ext.y, -half + ext.z);
            let hi = Vector3::new(half - ext.x, top_y - ext.y - spec.release_gap, half - ext.z);
            if lo.x < hi.x && lo.y < hi.y && lo.z < hi.z {
                let c = Vector3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    rng.random_range(lo.z..hi.z),
                );
                let (kx, ky, kz) = key(&c);
                let mut free = true;
                'search: for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            for &o in grid.get(&(kx + dx, ky + dy, kz + dz)).map_or(&[][..], |v| &v[..]) {
                                let (c2, r2, h2, rad2) = &placed[o];
                                if (c - c2).norm() <= radius + rad2 + spec.release_gap
                                    && boxes_overlap(&c, &r, &h, c2, r2, h2, spec.release_gap)
                                {
                                    free = false;
                                    break 'search;
                                }
                            }
                        }
                    }
                }
                if free {
                    placed.push((c, r, h, radius));
                    grid.entry(key(&c)).or_default().push(placed.len() - 1);
                    break (c, q);
                }
            }
            fails += 1;
            if fails >= spec.release_tries {
                depth += spec.thickness;
                fails = 0;
            }
        };
        let mut rand3 = |m: f64| {
            if m > 0.0 {
                Vector3::new(
                    rng.random_range(-m..m),
                    rng.random_range(-m..m),
                    rng.random_range(-m..m),
                )
            } else {
                Vector3::zeros()
            }
        };
        let velocity = rand3(spec.release_speed);
        let angular_velocity = rand3(spec.release_spin);
        shapes.push(BlockShape::cuboid(*size, spec.density).map_err(|e| format!("block {i}: {e}"))?);
        blocks.push(BlockInit {
            shape: i as u32,
            position: c,
            orientation: q,
            velocity,
            angular_velocity,
        });
        lowest_y = lowest_y.min(c.y);
    }
    Ok(RubbleLayout {
        shapes,
        blocks,
        lowest_y,
        release_depth: depth,
        ice_fraction: ice / (pool * pool * depth),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> RubbleSpec {
        RubbleSpec {
            seed: 4,
            blocks: 300,
            side_mean: 1.1,
            side_half_range: 0.4,
            thickness: 0.2,
            elongated_fraction: 0.1,
            small_fraction: 0.1,
            uniform: false,
            release_speed: 0.2,
            release_spin: 0.5,
            release_gap: 0.05,
            release_fraction: 0.15,
            release_tries: DEFAULT_RELEASE_TRIES,
            density: 920.0,
        }
    }

    #[test]
    fn sizes_follow_the_reference_distribution() {
        let s = RubbleSpec {
            blocks: 20_000,
            elongated_fraction: 0.0,
            small_fraction: 0.0,
            ..spec()
        };
        let sizes = s.sizes(&mut ChaCha8Rng::seed_from_u64(1));
        let mean = sizes.iter().map(|v| v[0]).sum::<f64>() / sizes.len() as f64;
        // Uniform on 1.1 ± 0.4: standard deviation 0.8/√12 = 0.23, so the mean of 20 000 is
        // within 3 σ/√n = 0.005 of 1.1.
        assert!((mean - 1.1).abs() < 0.005, "{mean}");
        assert!(sizes
            .iter()
            .all(|v| (0.7..=1.5).contains(&v[0]) && (0.7..=1.5).contains(&v[2]) && v[1] == 0.2));
    }

    #[test]
    fn more_placement_tries_pack_the_release_shallower_and_the_fraction_is_reported() {
        // 300 blocks asking for 0.25 of the volume: placement jams, so the volume deepens.
        let asked = RubbleSpec {
            release_fraction: 0.25,
            ..spec()
        };
        let few = layout(&asked, 12.0, -0.03).unwrap();
        let many = layout(
            &RubbleSpec {
                release_tries: 20 * DEFAULT_RELEASE_TRIES,
                ..asked.clone()
            },
            12.0,
            -0.03,
        )
        .unwrap();
        let ice: f64 = few.shapes.iter().map(|s| s.volume).sum();
        for l in [&few, &many] {
            // The fraction reported is the ice over the final volume. `ice` here is summed
            // from the blocks' tetrahedra, the layout's from the side products, so the two
            // agree to rounding only: 1e-12 relative is a few hundred ulps of f64.
            let f = ice / (12.0 * 12.0 * l.release_depth);
            assert!((l.ice_fraction - f).abs() < 1e-12 * f, "{} {f}", l.ice_fraction);
            assert!(l.ice_fraction < 0.25 && -l.lowest_y < l.release_depth + 0.03);
        }
        // 20 × the tries reach a denser release (0.102 → 0.132 at this seed).
        assert!(
            many.ice_fraction > few.ice_fraction + 0.02,
            "{} {}",
            few.ice_fraction,
            many.ice_fraction
        );
        assert!(many.lowest_y > few.lowest_y);
    }

    #[test]
    fn release_layout_has_no_overlaps_and_is_reproducible() {
        let a = layout(&spec(), 12.0, -0.03).unwrap();
        let b = layout(&spec(), 12.0, -0.03).unwrap();
        assert_eq!(a.blocks.len(), 300);
        for (x, y) in a.blocks.iter().zip(&b.blocks) {
            assert_eq!(x.position, y.position);
            assert_eq!(x.orientation, y.orientation);
            assert_eq!(x.velocity, y.velocity);
        }
        // Every pair of boxes is apart (checked exhaustively), every corner inside the pool
        // and below the indenter's bottom.
        let boxes: Vec<_> = a
            .blocks
            .iter()
            .map(|bi| {
                let s = &a.shapes[bi.shape as usize];
                let size = match s.source {
                    crate::geometry::ShapeSource::Cuboid { size } => size,
                    _ => unreachable!(),
                };
                (
                    bi.position,
                    bi.orientation.to_rotation_matrix().into_inner(),
                    Vector3::from(size) / 2.0,
                )
            })
            .collect();
        for (i, (c, r, h)) in boxes.iter().enumerate() {
            for k in 0..8 {
                let corner = Vector3::new(
                    if k & 1 != 0 { h.x } else { -h.x },
                    if k & 2 != 0 { h.y } else { -h.y },
                    if k & 4 != 0 { h.z } else { -h.z },
                );
                let p = c + r * corner;
                assert!(
                    p.y <= -0.03 && p.x.abs() <= 6.0 && p.z.abs() <= 6.0,
                    "block {i} corner {p:?}"
                );
            }
            for (c2, r2, h2) in &boxes[i + 1..] {
                assert!(!boxes_overlap(c, r, h, c2, r2, h2, 0.0));
            }
        }
    }

    #[test]
    fn separating_axis_test_knows_touching_from_apart() {
        let (r, h) = (Matrix3::identity(), Vector3::new(0.5, 0.1, 0.5));
        // A box at the origin against the same box, rotated by r2, centred at (x, 0, 0).
        let meets = |x: f64, r2: &Matrix3<f64>, gap: f64| {
            boxes_overlap(&Vector3::zeros(), &r, &h, &Vector3::new(x, 0.0, 0.0), r2, &h, gap)
        };
        assert!(meets(0.99, &r, 0.0));
        assert!(!meets(1.01, &r, 0.0));
        assert!(meets(1.01, &r, 0.05));
        // A box turned 45° about y reaches 0.5 √2 along x.
        let r45 = nalgebra::Rotation3::from_euler_angles(0.0, std::f64::consts::FRAC_PI_4, 0.0).into_inner();
        assert!(meets(1.2, &r45, 0.0));
        assert!(!meets(1.22, &r45, 0.0));
    }

    #[test]
    fn block_count_for_a_keel_depth() {
        let s = RubbleSpec {
            uniform: true,
            ..spec()
        };
        // (1 − 0.35) · 2 m · 400 m² / 0.242 m³ = 2149 blocks.
        assert_eq!(s.blocks_for_depth(2.0, 20.0, 0.35), 2149);
    }
}
