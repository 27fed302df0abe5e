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
                crate::scene::BoundaryKind::Indenter { motion, .. } => motion.displacement_and_speed(w.time).0,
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
    /// snapshot) and refreshes `blocks.vtk.series`, which
    /// ParaView opens as a time series.
    pub fn write_vtk(&mut self, w: &World) -> io::Result<PathBuf> {
        let name = format!("blocks_{:06}.vtk", self.vtk_series.len());
        let path = self.dir.join(&name);
        let reference = self.reference.get_or_insert_with(|| centroids(w));
        write_vtk_mesh(&path, w, Some(reference), None)?;
        self.vtk_series.push((name, w.time));
        let files: Vec<String> = self
            .vtk_series
            .iter()
            .map(|(n, t)| format!("    {{ \"name\": \"{n}\", \"time\": {t} }}"))
            .collect();
        let series = format!(
            "{{\n  \"file-series-version\": \"1.0\",\n  \"files\": [\n{}\n  ]\n}}\n",
            files.join(",\n")
        );
        let sp = self.dir.join("blocks.vtk.series");
        std::fs::write(&sp, series).map_err(|e| io_err(&sp, e))?;
        Ok(path)
    }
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
