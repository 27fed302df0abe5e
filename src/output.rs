//! Output: CSV records of the blocks and boundaries, and VTK meshes of the blocks for
//! ParaView. Numbers are written in Rust's shortest round-trip form, so two runs that agree
//! bitwise write identical files.

use crate::world::World;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes `blocks.csv`, `boundaries.csv` and VTK snapshots into one folder.
pub struct Recorder {
    dir: PathBuf,
    blocks: csv::Writer<BufWriter<File>>,
    boundaries: csv::Writer<BufWriter<File>>,
    vtk_series: Vec<(String, f64)>,
    /// Centroids at the first snapshot: the reference of the displacements.
    reference: Option<Vec<[f64; 3]>>,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> io::Error {
    io::Error::other(format!("{}: {e}", path.display()))
}

impl Recorder {
    /// Creates the folder (if needed) and the CSV files with their headers.
    pub fn create(dir: &Path) -> io::Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let open = |name: &str| -> io::Result<csv::Writer<BufWriter<File>>> {
            let p = dir.join(name);
            Ok(csv::Writer::from_writer(BufWriter::new(
                File::create(&p).map_err(|e| io_err(&p, e))?,
            )))
        };
        let mut blocks = open("blocks.csv")?;
        blocks.write_record([
            "time_s", "step", "block", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz", "vx_m_s", "vy_m_s", "vz_m_s",
            "wx_rad_s", "wy_rad_s", "wz_rad_s", "fx_n", "fy_n", "fz_n", "tx_n_m", "ty_n_m", "tz_n_m",
        ])?;
        let mut boundaries = open("boundaries.csv")?;
        boundaries.write_record([
            "time_s",
            "step",
            "boundary",
            "fx_n",
            "fy_n",
            "fz_n",
            "tx_n_m",
            "ty_n_m",
            "tz_n_m",
            "indenter_displacement_m",
        ])?;
        Ok(Recorder {
            dir: dir.to_path_buf(),
            blocks,
            boundaries,
            vtk_series: Vec::new(),
            reference: None,
        })
    }

    /// Appends the current state: one row per block, one per boundary. The orientation is
    /// that of the frame the block was described in (not its principal frame); the force and
    /// torque are the block's total contact action (buoyancy excluded), torque about the
    /// centroid. Boundary rows hold the force of the blocks *on* the boundary and its torque
    /// about the boundary's reference point (walls: foot of the normal from the origin;
    /// sheet: (0, y_sheet, 0); indenter: its bottom centre).
    pub fn record(&mut self, w: &World) -> io::Result<()> {
        let (t, step) = (w.time.to_string(), w.step_count.to_string());
        let b = &w.bodies;
        for j in 0..b.len() {
            let q = b.orientation[j] * w.shapes[b.shape[j] as usize].principal_rotation.inverse();
            let om = b.angular_velocity(j);
            let mut row: Vec<String> = Vec::with_capacity(22);
            row.push(t.clone());
            row.push(step.clone());
            row.push(j.to_string());
            let vals = [
                b.position[j].x,
                b.position[j].y,
                b.position[j].z,
                q.w,
                q.i,
                q.j,
                q.k,
                b.velocity[j].x,
                b.velocity[j].y,
                b.velocity[j].z,
                om.x,
                om.y,
                om.z,
                b.contact_force[j].x,
                b.contact_force[j].y,
                b.contact_force[j].z,
                b.contact_torque[j].x,
                b.contact_torque[j].y,
                b.contact_torque[j].z,
            ];
            row.extend(vals.iter().map(|v| v.to_string()));
            self.blocks.write_record(&row)?;
        }
        for (k, bd) in w.boundaries.iter().enumerate() {
            let (f, m) = (w.boundary_force[k], w.boundary_torque[k]);
            let delta = match &bd.kind {
                crate::scene::BoundaryKind::Indenter { .. } => bd.indenter_displacement_and_speed(w.time).0,
                _ => 0.0,
            };
            let vals = [f.x, f.y, f.z, m.x, m.y, m.z, delta];
            let mut row = vec![t.clone(), step.clone(), bd.name.clone()];
            row.extend(vals.iter().map(|v| v.to_string()));
            self.boundaries.write_record(&row)?;
        }
        Ok(())
    }

    /// Flushes both CSV files (called after every record, so an interrupted run keeps them).
    pub fn flush(&mut self) -> io::Result<()> {
        self.blocks.flush()?;
        self.boundaries.flush()
    }

    /// Writes the tetrahedral meshes of all blocks as a legacy VTK unstructured grid
    /// `blocks_NNNNNN.vtk` (cell data of [`write_vtk_mesh`], displacements from the first
    /// snapshot) and the boundaries as `boundaries_NNNNNN.vtk` ([`write_vtk_boundaries`]),
    /// and refreshes `blocks.vtk.series` and `boundaries.vtk.series`, which ParaView opens
    /// as time series.
    pub fn write_vtk(&mut self, w: &World) -> io::Result<PathBuf> {
        let n = self.vtk_series.len();
        let name = format!("blocks_{n:06}.vtk");
        let path = self.dir.join(&name);
        let reference = self.reference.get_or_insert_with(|| centroids(w));
        write_vtk_mesh(&path, w, Some(reference), None)?;
        write_vtk_boundaries(&self.dir.join(format!("boundaries_{n:06}.vtk")), w)?;
        self.vtk_series.push((name, w.time));
        let boundaries: Vec<(String, f64)> = (0..=n)
            .map(|i| (format!("boundaries_{i:06}.vtk"), self.vtk_series[i].1))
            .collect();
        for (file, series) in [
            ("blocks.vtk.series", &self.vtk_series),
            ("boundaries.vtk.series", &boundaries),
        ] {
            let sp = self.dir.join(file);
            std::fs::write(&sp, vtk_series_text(series)).map_err(|e| io_err(&sp, e))?;
        }
        Ok(path)
    }
}

/// The freeze bonds as VTK legacy points (cell type 1, vertex), one per bond at its anchor
/// in block A: point data `state` (0 intact, 1 broken in tension, 2 broken in shear),
/// `damage` (of an intact bond), `area_m2` (its A_b) and `delta_broken_m` (the indenter's δ
/// when it broke, −1 while intact; `delta_at` turns a time into δ). Shown as points over the
/// blocks, the broken ones trace the failure surface as it forms.
pub fn write_vtk_bonds(path: &Path, w: &World, delta_at: impl Fn(f64) -> f64) -> io::Result<()> {
    use crate::contact::bond::FailureMode;
    use crate::contact::bond_set::BondState;
    let Some(set) = &w.bonds else { return Ok(()) };
    let f = File::create(path).map_err(|e| io_err(path, e))?;
    let mut o = BufWriter::new(f);
    let n = set.bonds.len();
    writeln!(
        o,
        "# vtk DataFile Version 3.0\nkeelsim bonds t = {} s\nASCII\nDATASET UNSTRUCTURED_GRID",
        w.time
    )?;
    writeln!(o, "POINTS {n} double")?;
    for b in &set.bonds {
        let a = b.a as usize;
        let p = w.bodies.position[a] + w.bodies.orientation[a] * nalgebra::Vector3::from(b.anchor_a);
        writeln!(o, "{} {} {}", p.x, p.y, p.z)?;
    }
    writeln!(o, "CELLS {n} {}", 2 * n)?;
    for i in 0..n {
        writeln!(o, "1 {i}")?;
    }
    writeln!(o, "CELL_TYPES {n}")?;
    for _ in 0..n {
        writeln!(o, "1")?;
    }
    writeln!(o, "POINT_DATA {n}")?;
    let column = |o: &mut BufWriter<File>,
                  name: &str,
                  value: &dyn Fn(&crate::contact::bond_set::Bond) -> f64|
     -> io::Result<()> {
        writeln!(o, "SCALARS {name} double 1\nLOOKUP_TABLE default")?;
        for b in &set.bonds {
            writeln!(o, "{}", value(b))?;
        }
        Ok(())
    };
    column(&mut o, "state", &|b| match b.state {
        BondState::Intact { .. } => 0.0,
        BondState::Broken {
            mode: FailureMode::Tension,
            ..
        } => 1.0,
        BondState::Broken {
            mode: FailureMode::Shear,
            ..
        } => 2.0,
    })?;
    column(&mut o, "damage", &|b| match b.state {
        BondState::Intact { damage } => damage,
        BondState::Broken { .. } => 1.0,
    })?;
    column(&mut o, "area_m2", &|b| b.patch.area)?;
    column(&mut o, "delta_broken_m", &|b| match b.state {
        BondState::Intact { .. } => -1.0,
        BondState::Broken { time, .. } => delta_at(time),
    })?;
    o.flush()
}

/// One VTK legacy file with every element of every block (cell type 10, tetrahedron). Cell
/// data, per block on each of its elements: `block` (its index), `y0_m` (the height of its
/// centroid in the reference state: blocks coloured by it show how the rubble moved, as the
/// reference study's snapshots do), `displacement_m` (of its centroid from the reference
/// state), `velocity_m_s` (of its centroid) and `contact_force_n` (the magnitude of its total
/// contact force). `reference` holds the reference centroids (None: the current state, so the
/// displacement is zero); field data gives the simulated time and, in a punch, δ.
pub fn write_vtk_mesh(path: &Path, w: &World, reference: Option<&[[f64; 3]]>, delta_m: Option<f64>) -> io::Result<()> {
    let f = File::create(path).map_err(|e| io_err(path, e))?;
    let mut o = BufWriter::new(f);
    let n_blocks = w.bodies.len();
    let n_points: usize = (0..n_blocks).map(|j| w.block_vertices(j).len()).sum();
    let n_cells: usize = w.bodies.shape.iter().map(|&s| w.shapes[s as usize].tets.len()).sum();
    writeln!(
        o,
        "# vtk DataFile Version 3.0\nkeelsim blocks t = {} s\nASCII\nDATASET UNSTRUCTURED_GRID",
        w.time
    )?;
    let fields = 1 + usize::from(delta_m.is_some());
    writeln!(o, "FIELD FieldData {fields}\ntime_s 1 1 double\n{}", w.time)?;
    if let Some(d) = delta_m {
        writeln!(o, "delta_m 1 1 double\n{d}")?;
    }
    writeln!(o, "POINTS {n_points} double")?;
    for j in 0..n_blocks {
        for p in w.block_vertices(j) {
            writeln!(o, "{} {} {}", p.x, p.y, p.z)?;
        }
    }
    writeln!(o, "CELLS {n_cells} {}", n_cells * 5)?;
    let mut base = 0;
    for j in 0..n_blocks {
        let sh = &w.shapes[w.bodies.shape[j] as usize];
        for t in &sh.tet_vertices {
            writeln!(
                o,
                "4 {} {} {} {}",
                base + t[0] as usize,
                base + t[1] as usize,
                base + t[2] as usize,
                base + t[3] as usize
            )?;
        }
        base += sh.vertices.len();
    }
    writeln!(o, "CELL_TYPES {n_cells}")?;
    for _ in 0..n_cells {
        writeln!(o, "10")?;
    }
    let tets = |j: usize| w.shapes[w.bodies.shape[j] as usize].tets.len();
    let reference_of = |j: usize| {
        let c = &w.bodies.position[j];
        reference.and_then(|r| r.get(j)).copied().unwrap_or([c.x, c.y, c.z])
    };
    // Each block's values, repeated on each of its cells.
    let per_cell = |o: &mut BufWriter<File>, header: &str, value: &dyn Fn(usize) -> String| -> io::Result<()> {
        writeln!(o, "{header}")?;
        for j in 0..n_blocks {
            let v = value(j);
            for _ in 0..tets(j) {
                writeln!(o, "{v}")?;
            }
        }
        Ok(())
    };
    writeln!(o, "CELL_DATA {n_cells}")?;
    per_cell(&mut o, "SCALARS block int 1\nLOOKUP_TABLE default", &|j| j.to_string())?;
    per_cell(&mut o, "SCALARS y0_m double 1\nLOOKUP_TABLE default", &|j| {
        reference_of(j)[1].to_string()
    })?;
    per_cell(&mut o, "VECTORS displacement_m double", &|j| {
        let (c, r) = (&w.bodies.position[j], reference_of(j));
        format!("{} {} {}", c.x - r[0], c.y - r[1], c.z - r[2])
    })?;
    per_cell(&mut o, "VECTORS velocity_m_s double", &|j| {
        let v = &w.bodies.velocity[j];
        format!("{} {} {}", v.x, v.y, v.z)
    })?;
    per_cell(&mut o, "SCALARS contact_force_n double 1\nLOOKUP_TABLE default", &|j| {
        w.bodies.contact_force[j].norm().to_string()
    })?;
    o.flush()
}

/// Block centroids as the reference state of [`write_vtk_mesh`].
pub fn centroids(w: &World) -> Vec<[f64; 3]> {
    w.bodies.position.iter().map(|c| [c.x, c.y, c.z]).collect()
}

/// The corners of the convex polygon bounded by vertical `planes` (outward normals, in the
/// order they go round), in the horizontal (x, z) plane: each corner where one plane meets the
/// next.
fn prism_corners(planes: &[crate::scene::boundary::Plane]) -> Vec<[f64; 2]> {
    (0..planes.len())
        .filter_map(|i| {
            let (a, b) = (&planes[i], &planes[(i + 1) % planes.len()]);
            let det = a.normal.x * b.normal.z - a.normal.z * b.normal.x;
            (det.abs() > 1e-12).then(|| {
                [
                    (a.offset * b.normal.z - b.offset * a.normal.z) / det,
                    (a.normal.x * b.offset - b.normal.x * a.offset) / det,
                ]
            })
        })
        .collect()
}

/// The boundaries of the scene as surfaces for ParaView (a legacy VTK unstructured grid of
/// polygons, which mesh readers take as well as ParaView): each wall as a
/// square patch around the blocks, the sheet's bottom as a ring from its hole out to the
/// pool, and the indenter as its side and bottom faces at its current position, reaching 1 m
/// above the highest block. Cell data: `boundary` (its index in the scene) and `force_n`
/// (the magnitude of the blocks' force on it); field data: the simulated time.
pub fn write_vtk_boundaries(path: &Path, w: &World) -> io::Result<()> {
    use crate::scene::BoundaryKind;
    use nalgebra::Vector3;
    // The blocks' extent sizes the walls and the sheet's ring.
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for j in 0..w.bodies.len() {
        for p in w.block_vertices(j) {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
    }
    if w.bodies.is_empty() {
        (lo, hi) = (Vector3::repeat(-1.0), Vector3::repeat(1.0));
    }
    let (lo, hi) = (lo.add_scalar(-1.0), hi.add_scalar(1.0));
    let centre = (lo + hi) / 2.0;
    let half = (hi - lo).amax() / 2.0;
    let mut points: Vec<Vector3<f64>> = Vec::new();
    let mut polygons: Vec<(usize, Vec<usize>)> = Vec::new();
    let mut add = |k: usize, corners: &[Vector3<f64>], points: &mut Vec<Vector3<f64>>| {
        let first = points.len();
        points.extend_from_slice(corners);
        polygons.push((k, (first..first + corners.len()).collect()));
    };
    for (k, b) in w.boundaries.iter().enumerate() {
        match &b.kind {
            BoundaryKind::HalfSpace { plane } => {
                let n = plane.normal;
                let c = centre - n * (n.dot(&centre) - plane.offset);
                let t1 = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
                let t1 = (t1 - n * n.dot(&t1)).normalize() * half;
                let t2 = n.cross(&t1);
                add(k, &[c - t1 - t2, c + t1 - t2, c + t1 + t2, c - t1 + t2], &mut points);
            }
            BoundaryKind::Sheet { bottom_y, hole, .. } => {
                let at = |x: f64, z: f64| Vector3::new(x, *bottom_y, z);
                let ring = prism_corners(hole);
                if ring.len() < 3 {
                    add(
                        k,
                        &[at(-half, -half), at(half, -half), at(half, half), at(-half, half)],
                        &mut points,
                    );
                    continue;
                }
                // Quads from each edge of the hole out to the square around the scene.
                let out = |p: [f64; 2]| {
                    let s = half / p[0].abs().max(p[1].abs()).max(1e-12);
                    at(p[0] * s, p[1] * s)
                };
                for i in 0..ring.len() {
                    let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                    add(k, &[at(a[0], a[1]), at(b[0], b[1]), out(b), out(a)], &mut points);
                }
            }
            BoundaryKind::Indenter { sides, .. } => {
                let bottom = b.indenter_bottom(w.time).expect("an indenter");
                let top = hi.y.max(bottom + 1.0);
                let ring = prism_corners(sides);
                for i in 0..ring.len() {
                    let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                    add(
                        k,
                        &[
                            Vector3::new(a[0], bottom, a[1]),
                            Vector3::new(b[0], bottom, b[1]),
                            Vector3::new(b[0], top, b[1]),
                            Vector3::new(a[0], top, a[1]),
                        ],
                        &mut points,
                    );
                }
                let disc: Vec<Vector3<f64>> = ring.iter().map(|p| Vector3::new(p[0], bottom, p[1])).collect();
                add(k, &disc, &mut points);
            }
        }
    }
    let f = File::create(path).map_err(|e| io_err(path, e))?;
    let mut o = BufWriter::new(f);
    writeln!(
        o,
        "# vtk DataFile Version 3.0\nkeelsim boundaries t = {} s\nASCII\nDATASET UNSTRUCTURED_GRID",
        w.time
    )?;
    writeln!(o, "FIELD FieldData 1\ntime_s 1 1 double\n{}", w.time)?;
    writeln!(o, "POINTS {} double", points.len())?;
    for p in &points {
        writeln!(o, "{} {} {}", p.x, p.y, p.z)?;
    }
    let size: usize = polygons.iter().map(|(_, v)| v.len() + 1).sum();
    writeln!(o, "CELLS {} {size}", polygons.len())?;
    for (_, v) in &polygons {
        let ids: Vec<String> = v.iter().map(|i| i.to_string()).collect();
        writeln!(o, "{} {}", v.len(), ids.join(" "))?;
    }
    // Cell type 7: a polygon.
    writeln!(o, "CELL_TYPES {}", polygons.len())?;
    for _ in &polygons {
        writeln!(o, "7")?;
    }
    writeln!(
        o,
        "CELL_DATA {}\nSCALARS boundary int 1\nLOOKUP_TABLE default",
        polygons.len()
    )?;
    for (k, _) in &polygons {
        writeln!(o, "{k}")?;
    }
    writeln!(o, "SCALARS force_n double 1\nLOOKUP_TABLE default")?;
    for (k, _) in &polygons {
        writeln!(o, "{}", w.boundary_force[*k].norm())?;
    }
    o.flush()
}

/// A ParaView `.series` index of `files` (name, simulated time).
pub fn vtk_series_text(files: &[(String, f64)]) -> String {
    let files: Vec<String> = files
        .iter()
        .map(|(n, t)| format!("    {{ \"name\": \"{n}\", \"time\": {t} }}"))
        .collect();
    format!(
        "{{\n  \"file-series-version\": \"1.0\",\n  \"files\": [\n{}\n  ]\n}}\n",
        files.join(",\n")
    )
}
