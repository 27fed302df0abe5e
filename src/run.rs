//! Driving a world through a run: the step loop with its records, snapshots and progress.

use crate::output::Recorder;
use crate::progress::Progress;
use crate::scenario::RunSettings;
use crate::world::{Instability, World};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What a finished run did.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub steps: u64,
    pub records: u64,
    pub vtk_files: Vec<PathBuf>,
    pub wall_time: Duration,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{source} Records so far are in {}.", .dir.display())]
    Unstable { source: Instability, dir: PathBuf },
}

/// Runs `settings.steps` steps, writing CSV records every `output_every` steps (and at the
/// first and last step) and VTK snapshots every `vtk_every` steps (first and last always).
/// Files are flushed after each record, so a run that stops keeps what it wrote. With
/// `progress_every`, progress is shown (off a terminal, a line at least that often).
pub fn run(
    world: &mut World,
    settings: &RunSettings,
    out_dir: &Path,
    progress_every: Option<Duration>,
) -> Result<RunOutcome, RunError> {
    let mut rec = Recorder::create(out_dir)?;
    let start = Instant::now();
    let bar = Progress::new(
        progress_every.is_some() && settings.steps > 0,
        progress_every.unwrap_or_default(),
        settings.steps,
        "steps",
        &format!("run {} ({})", settings.name, out_dir.display()),
    );
    let mut records = 0;
    let mut vtk = Vec::new();
    rec.record(world)?;
    rec.flush()?;
    records += 1;
    vtk.push(rec.write_vtk(world)?);
    for s in 1..=settings.steps {
        if let Err(e) = world.step() {
            rec.flush()?;
            bar.abandon();
            return Err(RunError::Unstable {
                source: e,
                dir: out_dir.to_path_buf(),
            });
        }
        let last = s == settings.steps;
        if s % settings.output_every == 0 || last {
            rec.record(world)?;
            rec.flush()?;
            records += 1;
        }
        if (settings.vtk_every > 0 && s % settings.vtk_every == 0) || last {
            vtk.push(rec.write_vtk(world)?);
        }
        if s % 64 == 0 || last {
            bar.set_position(s);
        }
    }
    bar.finish();
    Ok(RunOutcome {
        steps: settings.steps,
        records,
        vtk_files: vtk,
        wall_time: start.elapsed(),
    })
}
