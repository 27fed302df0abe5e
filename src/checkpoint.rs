//! Saved states: a generated rubble, or a checkpoint of a run in progress. A state holds
//! everything the step needs (shapes by description, body states, boundaries, parameters,
//! and the forces of the last evaluation), so that a reloaded state continues bitwise as the
//! uninterrupted run would. Stored as JSON: serde_json writes every f64 in its shortest
//! round-trip form, so nothing is rounded. A large state is written gzip-compressed as
//! `NAME.gz` (see `COMPRESS_ABOVE_BYTES` and `compressed`).

use crate::dynamics::{Numerics, Physics};
use crate::geometry::{BlockShape, ShapeSource};
use crate::scene::drag::WaterDrag;
use crate::scene::Boundary;
use crate::world::{BlockInit, World};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

/// One saved block.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedBody {
    pub shape: u32,
    pub position: [f64; 3],
    /// Principal-frame orientation quaternion [w, x, y, z] (body → world).
    pub orientation: [f64; 4],
    pub velocity: [f64; 3],
    pub angular_momentum: [f64; 3],
    pub contact_force: [f64; 3],
    pub contact_torque: [f64; 3],
    pub pending_force: [f64; 3],
    pub pending_torque: [f64; 3],
}

/// A saved world.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedState {
    /// keelsim version that wrote it.
    pub version: String,
    /// What the state is ("rubble", "checkpoint").
    pub kind: String,
    pub time: f64,
    pub step: u64,
    /// Time and step at the last change of Δt (see `World::time_origin`).
    #[serde(default)]
    pub time_origin: f64,
    #[serde(default)]
    pub step_origin: u64,
    pub physics: Physics,
    pub numerics: Numerics,
    pub drag: Option<WaterDrag>,
    pub shapes: Vec<(ShapeSource, f64)>,
    pub bodies: Vec<SavedBody>,
    pub boundaries: Vec<Boundary>,
    pub boundary_force: Vec<[f64; 3]>,
    pub boundary_torque: Vec<[f64; 3]>,
    /// Blocks held fixed (`World::fix_blocks`); empty: every block moves.
    #[serde(default)]
    pub fixed: Vec<bool>,
    /// The freeze bonds (absent from the file when there are none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bonds: Option<crate::contact::bond_set::BondSet>,
    /// The contacts block pairs hold under the contact refresh (absent without it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub held_contacts: Vec<((u32, u32), crate::contact::refresh::HeldPair)>,
    /// Free-form data of the phase that wrote it (e.g. the punch's progress).
    pub phase: serde_json::Value,
}

fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl SavedState {
    /// Captures a world.
    pub fn capture(w: &World, kind: &str, phase: serde_json::Value) -> Self {
        let b = &w.bodies;
        let (pf, pt) = w.pending_forces();
        SavedState {
            version: env!("CARGO_PKG_VERSION").into(),
            kind: kind.into(),
            time: w.time,
            step: w.step_count,
            time_origin: w.time_origin,
            step_origin: w.step_origin,
            physics: w.physics,
            numerics: w.numerics,
            drag: w.drag,
            shapes: w.shapes.iter().map(|s| (s.source.clone(), s.density)).collect(),
            bodies: (0..b.len())
                .map(|j| {
                    let q = b.orientation[j].quaternion();
                    SavedBody {
                        shape: b.shape[j],
                        position: a3(&b.position[j]),
                        orientation: [q.w, q.i, q.j, q.k],
                        velocity: a3(&b.velocity[j]),
                        angular_momentum: a3(&b.angular_momentum[j]),
                        contact_force: a3(&b.contact_force[j]),
                        contact_torque: a3(&b.contact_torque[j]),
                        pending_force: a3(&pf[j]),
                        pending_torque: a3(&pt[j]),
                    }
                })
                .collect(),
            boundaries: w.boundaries.clone(),
            boundary_force: w.boundary_force.iter().map(a3).collect(),
            boundary_torque: w.boundary_torque.iter().map(a3).collect(),
            fixed: w.fixed_mask().to_vec(),
            bonds: w.bonds.clone(),
            held_contacts: w.held_contacts(),
            phase,
        }
    }

    /// Rebuilds the world exactly as it was captured.
    pub fn restore(&self) -> Result<World, String> {
        let shapes: Vec<BlockShape> = self
            .shapes
            .iter()
            .enumerate()
            .map(|(i, (src, rho))| BlockShape::from_source(src, *rho).map_err(|e| format!("shape {i}: {e}")))
            .collect::<Result<_, _>>()?;
        // Build at the saved poses, then overwrite the dynamic state field by field.
        let inits: Vec<BlockInit> = self
            .bodies
            .iter()
            .map(|sb| BlockInit {
                shape: sb.shape,
                position: Vector3::from(sb.position),
                orientation: UnitQuaternion::identity(),
                velocity: Vector3::zeros(),
                angular_velocity: Vector3::zeros(),
            })
            .collect();
        let numerics = Numerics {
            allow_dt_above_estimate: true,
            ..self.numerics
        };
        let mut w =
            World::new(shapes, &inits, self.boundaries.clone(), self.physics, numerics).map_err(|e| e.to_string())?;
        w.numerics = self.numerics;
        w.bonds = self.bonds.clone();
        w.critical_step = w.critical_step_with(&self.numerics);
        w.warnings.clear();
        w.drag = self.drag;
        w.time = self.time;
        w.step_count = self.step;
        w.time_origin = self.time_origin;
        w.step_origin = self.step_origin;
        let b = &mut w.bodies;
        for (j, sb) in self.bodies.iter().enumerate() {
            let [qw, qx, qy, qz] = sb.orientation;
            let q = UnitQuaternion::new_unchecked(Quaternion::new(qw, qx, qy, qz));
            b.position[j] = Vector3::from(sb.position);
            b.orientation[j] = q;
            b.rotation[j] = q.to_rotation_matrix().into_inner();
            b.velocity[j] = Vector3::from(sb.velocity);
            b.angular_momentum[j] = Vector3::from(sb.angular_momentum);
            b.contact_force[j] = Vector3::from(sb.contact_force);
            b.contact_torque[j] = Vector3::from(sb.contact_torque);
        }
        w.boundary_force = self.boundary_force.iter().map(|v| Vector3::from(*v)).collect();
        w.boundary_torque = self.boundary_torque.iter().map(|v| Vector3::from(*v)).collect();
        w.refresh_geometry();
        let pf = self.bodies.iter().map(|sb| Vector3::from(sb.pending_force)).collect();
        let pt = self.bodies.iter().map(|sb| Vector3::from(sb.pending_torque)).collect();
        w.restore_pending_forces(pf, pt)?;
        w.restore_held_contacts(&self.held_contacts)?;
        // Fixing zeroes the state of fixed blocks, which the saved state already has zeroed.
        w.fix_blocks(self.fixed.clone())?;
        Ok(w)
    }

    /// Writes the state atomically (to a temporary file, then renamed), so an interrupted
    /// write never leaves a half file behind. A state whose JSON is larger than
    /// `COMPRESS_ABOVE_BYTES` is written gzip-compressed as `NAME.gz` (see `compressed`).
    /// Returns the file written (`path` or `NAME.gz`), the one to name in a message.
    pub fn save(&self, path: &Path) -> Result<PathBuf, String> {
        self.save_compressing_above(path, COMPRESS_ABOVE_BYTES)
    }

    /// `save` with another size above which the state is written compressed (bytes of JSON).
    /// Whichever form is written, the other form of the same state is removed afterwards,
    /// so `load` never finds a stale copy.
    pub fn save_compressing_above(&self, path: &Path, bytes: usize) -> Result<PathBuf, String> {
        let text = serde_json::to_string(self).map_err(|e| format!("{}: {e}", path.display()))?;
        let gz = compressed(path);
        let compress = text.len() > bytes;
        let (target, stale) = if compress {
            (gz.as_path(), path)
        } else {
            (path, gz.as_path())
        };
        write_whole(target, |tmp| {
            if compress {
                std::fs::File::create(tmp).and_then(|f| {
                    let mut enc = flate2::write::GzEncoder::new(f, flate2::Compression::default());
                    enc.write_all(text.as_bytes())?;
                    enc.finish().map(drop)
                })
            } else {
                std::fs::write(tmp, &text)
            }
        })?;
        // Removed only once the new state is in place: an interruption between the two
        // leaves the previous state beside it, which `load` reads (plain first), still a
        // complete state.
        match std::fs::remove_file(stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(format!("{}: {e}", stale.display())),
            _ => Ok(target.to_path_buf()),
        }
    }

    /// Reads the state at `path`, or, if there is none, its gzip-compressed copy `path.gz`.
    /// A gzip file is recognised by its first bytes, so `path` may also name the compressed
    /// file itself (`rubble.json.gz`).
    pub fn load(path: &Path) -> Result<Self, String> {
        let read = existing(path);
        let text = std::fs::read(&read)
            .and_then(|bytes| {
                if bytes.starts_with(&GZIP_MAGIC) {
                    let mut text = String::new();
                    flate2::read::GzDecoder::new(bytes.as_slice())
                        .read_to_string(&mut text)
                        .map(|_| text)
                } else {
                    String::from_utf8(bytes).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
                }
            })
            .map_err(|e| format!("{}: cannot read saved state: {e}", read.display()))?;
        let state: Self =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a keelsim saved state: {e}", read.display()))?;
        state
            .check()
            .map_err(|e| format!("{}: not a usable saved state: {e}", read.display()))?;
        Ok(state)
    }

    /// Whether the state can be restored: array lengths that agree, shape indices in range,
    /// finite numbers, unit quaternions (to 1e-6) and a usable time step.
    pub fn check(&self) -> Result<(), String> {
        let finite = |what: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(format!("{what} holds a non-finite number: {v:?}"))
            }
        };
        finite("time", &[self.time, self.time_origin])?;
        if !(self.numerics.dt.is_finite() && self.numerics.dt > 0.0) {
            return Err(format!(
                "numerics.dt is {}; it must be a finite number > 0",
                self.numerics.dt
            ));
        }
        let nb = self.boundaries.len();
        for (what, len) in [
            ("boundary_force", self.boundary_force.len()),
            ("boundary_torque", self.boundary_torque.len()),
        ] {
            if len != nb {
                return Err(format!("{what} has {len} entries for {nb} boundaries"));
            }
        }
        for (k, (f, t)) in self.boundary_force.iter().zip(&self.boundary_torque).enumerate() {
            finite(
                &format!("boundary {k}'s force and torque"),
                &[f.as_slice(), t.as_slice()].concat(),
            )?;
        }
        if !self.fixed.is_empty() && self.fixed.len() != self.bodies.len() {
            return Err(format!(
                "fixed has {} entries for {} blocks (it must be empty or one per block)",
                self.fixed.len(),
                self.bodies.len()
            ));
        }
        for (j, b) in self.bodies.iter().enumerate() {
            if b.shape as usize >= self.shapes.len() {
                return Err(format!(
                    "block {j} names shape {}, but the state has {} shapes",
                    b.shape,
                    self.shapes.len()
                ));
            }
            let numbers: Vec<f64> = [
                &b.position[..],
                &b.orientation,
                &b.velocity,
                &b.angular_momentum,
                &b.contact_force,
                &b.contact_torque,
                &b.pending_force,
                &b.pending_torque,
            ]
            .concat();
            finite(&format!("block {j}"), &numbers)?;
            let norm = b.orientation.iter().map(|q| q * q).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > 1e-6 {
                return Err(format!(
                    "block {j}'s orientation {:?} is not a unit quaternion (norm {norm})",
                    b.orientation
                ));
            }
        }
        Ok(())
    }
}

/// JSON size above which `SavedState::save` writes a state compressed: 1 MiB, about 1400
/// blocks (depth_3p0m's rubble takes 0.73 kB per block as JSON, 0.27 kB compressed), so that the
/// full-scale rubbles of 2000–3000 blocks stay well under the 2 MiB a committed file may have.
pub const COMPRESS_ABOVE_BYTES: usize = 1 << 20;

/// The first two bytes of every gzip file (RFC 1952 §2.3.1).
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// The gzip-compressed copy of a saved state, `NAME.gz` beside `NAME`. keelsim writes large
/// states so (`COMPRESS_ABOVE_BYTES`) and reads either form wherever `NAME` is asked for (and
/// `NAME.gz` named itself, `SavedState::load`); a state can also be compressed by hand
/// (`gzip rubble.json`). `exists` and `remove` treat the two as one state.
pub fn compressed(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".gz");
    PathBuf::from(name)
}

/// The file that holds the saved state at `path`: `path` itself unless only its compressed
/// copy exists (the same order as `SavedState::load`).
pub fn existing(path: &Path) -> PathBuf {
    let gz = compressed(path);
    if !path.exists() && gz.exists() {
        gz
    } else {
        path.to_path_buf()
    }
}

/// Whether a saved state is at `path`, uncompressed or compressed.
pub fn exists(path: &Path) -> bool {
    path.exists() || compressed(path).exists()
}

/// Removes the saved state at `path` in both forms (missing files are not an error).
pub fn remove(path: &Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(compressed(path));
}

/// Writes `target` whole or not at all: `write` fills `TARGET.partial`, which is flushed to
/// disk and then renamed onto `target`, and the folder is flushed after the rename; so no
/// reader (a resume, a sweep in another process) finds half a file, and a crash of the
/// machine leaves the old file or the new one.
pub fn write_whole(target: &Path, write: impl FnOnce(&Path) -> std::io::Result<()>) -> Result<(), String> {
    let tmp = partial(target);
    write(&tmp)
        .and_then(|()| std::fs::File::open(&tmp)?.sync_all())
        .map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, target).map_err(|e| format!("{}: {e}", target.display()))?;
    // Flushing a folder is not possible everywhere (e.g. some network file systems): the
    // rename has happened either way.
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
        let _ = std::fs::File::open(dir).and_then(|d| d.sync_all());
    }
    Ok(())
}

/// The file [`write_whole`] fills before it renames it onto `target`: `TARGET.partial`.
pub fn partial(target: &Path) -> PathBuf {
    let mut name = target.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// [`write_whole`] of the given bytes.
pub fn write_file_whole(target: &Path, bytes: impl AsRef<[u8]>) -> Result<(), String> {
    write_whole(target, |part| std::fs::write(part, bytes))
}
