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
    /// `blocks_NNNNNN.vtk` (cell data: block id) and refreshes `blocks.vtk.series`, which
    /// ParaView opens as a time series.
    pub fn write_vtk(&mut self, w: &World) -> io::Result<PathBuf> {
        let name = format!("blocks_{:06}.vtk", self.vtk_series.len());
        let path = self.dir.join(&name);
        write_vtk_mesh(&path, w)?;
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

/// One VTK legacy file with every element of every block.
pub fn write_vtk_mesh(path: &Path, w: &World) -> io::Result<()> {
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
    writeln!(o, "CELL_DATA {n_cells}\nSCALARS block int 1\nLOOKUP_TABLE default")?;
    for j in 0..n_blocks {
        for _ in 0..w.shapes[w.bodies.shape[j] as usize].tets.len() {
            writeln!(o, "{j}")?;
        }
    }
    o.flush()
}
