//! A run folder: what an experiment writes and the analysis, the report and the sweeps read.
//! [`RunFolder`] owns the names of its files and reads and writes its experiment record, so
//! that no other module spells them.
//!
//! A punch run's folder holds `scenario.toml` (the scenario it ran, verbatim), `plan.json`
//! (what it is for), `experiment.json` (the record of its phases), `checkpoint.json` while a
//! phase is under way, `generation.csv` or `force.csv` (the records of its phases), and
//! `summary.json` once analysed; a generation's folder holds `rubble.json`. A punch whose
//! rubble re-settles first does so in the subfolder `settle/`, itself a generation folder,
//! which names in `reused_from.txt` the run it was copied from if a sweep copied it.

use super::record::{ExperimentRecord, GenerationOutcome};
use crate::checkpoint::{self, SavedState};
use std::path::{Path, PathBuf};

/// The folder of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunFolder {
    dir: PathBuf,
}

impl RunFolder {
    pub fn new(dir: impl Into<PathBuf>) -> RunFolder {
        RunFolder { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The scenario the run ran, verbatim.
    pub fn scenario(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }

    /// What the run is for (`Plan`).
    pub fn plan(&self) -> PathBuf {
        self.dir.join("plan.json")
    }

    /// The record of the run's phases (`ExperimentRecord`).
    pub fn record(&self) -> PathBuf {
        self.dir.join("experiment.json")
    }

    /// The state of the phase under way (or its compressed form, `checkpoint::existing`).
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.json")
    }

    /// The generated (or re-settled) rubble.
    pub fn rubble(&self) -> PathBuf {
        self.dir.join("rubble.json")
    }

    /// The generation's record: time, rms speed, kinetic energy, boundary forces.
    pub fn generation_csv(&self) -> PathBuf {
        self.dir.join("generation.csv")
    }

    /// The punch's force record F(δ).
    pub fn force_csv(&self) -> PathBuf {
        self.dir.join("force.csv")
    }

    /// The bonds' record of a bonded punch (one row per force record).
    pub fn bonds_csv(&self) -> PathBuf {
        self.dir.join("bonds.csv")
    }

    /// Every scalar result of the analysed run.
    pub fn summary(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// The block poses the punch saved at δ = `delta_m` (`PoseSample`).
    pub fn poses(&self, delta_m: f64) -> PathBuf {
        self.dir
            .join(format!("poses_delta_{:03}mm.json", (delta_m * 1000.0).round() as u64))
    }

    /// The displacement field v_r(r, y) the analysis wrote for δ = `delta_m`.
    pub fn field_csv(&self, delta_m: f64) -> PathBuf {
        self.dir
            .join(format!("field_{:03}mm.csv", (delta_m * 1000.0).round() as u64))
    }

    /// The fine keel-bottom record of the punch's start (`punch.bottom_profile_*`).
    pub fn bottom_fine_csv(&self) -> PathBuf {
        self.dir.join("bottom_fine.csv")
    }

    /// The keel-bottom profile v_b(r) the analysis wrote for δ = `delta_m`.
    pub fn keel_bottom_csv(&self, delta_m: f64) -> PathBuf {
        self.dir
            .join(format!("keel_bottom_{:03}mm.csv", (delta_m * 1000.0).round() as u64))
    }

    /// ParaView's index of the punch's VTK snapshots.
    pub fn vtk_series(&self) -> PathBuf {
        self.dir.join("punch.vtk.series")
    }

    /// Whether the run has been analysed (its summary written).
    pub fn finished(&self) -> bool {
        self.summary().exists()
    }

    /// The subfolder where the rubble re-settles at the punch μ before the punch.
    pub fn settle(&self) -> RunFolder {
        RunFolder::new(self.dir.join("settle"))
    }

    /// In the settle subfolder: the run whose re-settle a sweep copied there.
    pub fn reused_from(&self) -> PathBuf {
        self.dir.join("reused_from.txt")
    }

    /// A saved state the record names, as found now: the recorded path if it exists; else, for
    /// a folder moved or copied since it ran, the same file in this folder (its own
    /// `rubble.json`, or `settle/rubble.json` for a re-settled rubble); else the recorded path
    /// (whose error then names it).
    pub fn locate(&self, recorded: &Path) -> PathBuf {
        if checkpoint::exists(recorded) {
            return recorded.to_path_buf();
        }
        let in_settle = recorded
            .parent()
            .and_then(|p| p.file_name())
            .is_some_and(|n| n == "settle");
        let here = if in_settle {
            self.settle().rubble()
        } else {
            self.rubble()
        };
        let same_name = recorded.file_name() == here.file_name();
        if same_name && checkpoint::exists(&here) {
            here
        } else {
            recorded.to_path_buf()
        }
    }

    /// The scenario text and the name messages give it (its path).
    pub fn read_scenario(&self) -> Result<(String, String), String> {
        let path = self.scenario();
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok((text, path.display().to_string()))
    }

    /// The experiment record.
    pub fn read_record(&self) -> Result<ExperimentRecord, String> {
        let path = self.record();
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Writes the experiment record whole.
    pub fn write_record(&self, r: &ExperimentRecord) -> Result<(), String> {
        let text = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
        checkpoint::write_file_whole(&self.record(), text)
    }

    /// Fills in the re-settle of a punch run whose record lacks it from `settle/rubble.json`
    /// (a punch with a re-settled rubble started from it), and points a finished punch's
    /// `rubble` at that rubble. Older records lack it when a sweep had copied the re-settle,
    /// or when it finished in an earlier leg, and the punch was then interrupted and resumed.
    /// Returns whether the record changed.
    pub fn recover_settle(&self, record: &mut ExperimentRecord) -> Result<bool, String> {
        let settled = self.settle().rubble();
        if record.settle.is_some() || !checkpoint::exists(&settled) {
            return Ok(false);
        }
        let saved = SavedState::load(&settled)?;
        let outcome: GenerationOutcome = serde_json::from_value(saved.phase.clone())
            .map_err(|e| format!("{}: no re-settle record in its phase: {e}", settled.display()))?;
        record.settle = Some(outcome);
        if record.punch.is_some() {
            record.rubble = Some(settled);
        }
        Ok(true)
    }
}

/// Whether `name` (a file or folder name) is one keelsim writes into a run folder (or a plain
/// run's output folder): what `--force` removes before a new run there.
pub fn is_keelsim_file(name: &str) -> bool {
    const NAMES: &[&str] = &[
        "scenario.toml",
        "plan.json",
        "experiment.json",
        "checkpoint.json",
        "checkpoint.json.gz",
        "rubble.json",
        "rubble.json.gz",
        "rubble.vtk",
        "generation.csv",
        "force.csv",
        "summary.json",
        "blocks.csv",
        "boundaries.csv",
        "blocks.vtk.series",
        "punch.vtk.series",
        "boundaries.vtk.series",
        "punch_boundaries.vtk.series",
        "force.svg",
        "keel_bottom.svg",
        "failure_angle.csv",
        "bottom_fine.csv",
        "failure_angle.svg",
        "side_view.svg",
        "settle",
    ];
    let patterns: &[(&str, &str)] = &[
        ("blocks_", ".vtk"),
        ("boundaries_", ".vtk"),
        ("punch_", "mm_boundaries.vtk"),
        ("punch_", "mm.vtk"),
        ("poses_delta_", "mm.json"),
        ("field_", "mm.csv"),
        ("field_", "mm.svg"),
        ("cutaway_", "mm.svg"),
        ("keel_bottom_", "mm.csv"),
    ];
    NAMES.contains(&name)
        || name.ends_with(".partial")
        || patterns.iter().any(|(p, s)| name.starts_with(p) && name.ends_with(s))
}

/// The files of an earlier run in folder `dir` ([`is_keelsim_file`]), sorted; none if the
/// folder does not exist.
pub fn keelsim_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(format!("{}: {e}", dir.display())),
    };
    let mut out = Vec::new();
    for e in entries {
        let e = e.map_err(|e| format!("{}: {e}", dir.display()))?;
        if e.file_name().to_str().is_some_and(is_keelsim_file) {
            out.push(e.path());
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_written_reads_back() {
        let dir = std::env::temp_dir().join(format!("keelsim_run_folder_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let run = RunFolder::new(&dir);
        let record = ExperimentRecord {
            engine: Some("native".into()),
            ..ExperimentRecord::default()
        };
        run.write_record(&record).unwrap();
        assert_eq!(run.read_record().unwrap().engine.as_deref(), Some("native"));
        assert_eq!(run.settle().dir(), dir.join("settle"));
        assert!(!run.finished());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_moved_folder_finds_its_own_rubble() {
        let dir = std::env::temp_dir().join(format!("keelsim_locate_{}", std::process::id()));
        std::fs::create_dir_all(dir.join("settle")).unwrap();
        let run = RunFolder::new(&dir);
        std::fs::write(run.rubble(), "{}").unwrap();
        std::fs::write(run.settle().rubble(), "{}").unwrap();
        let gone = Path::new("/nowhere/runs/old_place");
        assert_eq!(run.locate(&gone.join("rubble.json")), run.rubble());
        assert_eq!(run.locate(&gone.join("settle/rubble.json")), run.settle().rubble());
        // A rubble of another name, or one that exists, is taken as recorded.
        assert_eq!(run.locate(&gone.join("other.json")), gone.join("other.json"));
        assert_eq!(run.locate(&run.rubble()), run.rubble());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn keelsim_knows_its_own_files_and_no_others() {
        for ours in [
            "force.csv",
            "blocks_000012.vtk",
            "punch_250mm.vtk",
            "field_100mm.svg",
            "settle",
            "rubble.json.gz",
        ] {
            assert!(is_keelsim_file(ours), "{ours}");
        }
        for theirs in ["notes.md", "force.xlsx", "blocks.vtk.bak", "my_field_100mm.svg"] {
            assert!(!is_keelsim_file(theirs), "{theirs}");
        }
    }
}
