//! The `keelsim` command line: parses arguments, calls the library, reports errors.

use clap::{Parser, Subcommand};
use keelsim::dynamics::params::ContactRefresh;
use keelsim::experiment::phase::Control;
use keelsim::experiment::{self, ExperimentRecord, Plan};
use keelsim::scenario::{Scenario, DEFAULT_SCENARIO_NAME};
use keelsim::sweep::slurm::INTERRUPTED_EXIT;
use keelsim::sweep::Stage;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

/// `println!` for results on standard output: a reader that has gone (`keelsim sweep M
/// --list | head -3`) ends the program quietly with the status of a broken pipe, as a Unix
/// filter ends; any other write error is reported.
macro_rules! outln {
    ($($arg:tt)*) => { out(format_args!($($arg)*)) };
}

/// Exit status of a program ended by SIGPIPE (128 + 13).
const BROKEN_PIPE_EXIT: i32 = 141;

fn out(line: std::fmt::Arguments) {
    use std::io::Write;
    if let Err(e) = writeln!(std::io::stdout().lock(), "{line}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(BROKEN_PIPE_EXIT);
        }
        eprintln!("keelsim: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

#[derive(Parser)]
#[command(
    name = "keelsim",
    version,
    about = "FEM–DEM simulator of ridge-keel punch-through tests on floating ice rubble"
)]
struct Cli {
    /// Worker threads (0: one per core; at most 1024). Results do not depend on it.
    #[arg(long, global = true, default_value_t = 0, value_parser = thread_count)]
    threads: usize,
    /// Off a terminal (a batch job's log, a pipe), a progress line at least this often, in
    /// seconds (and at whole percents; 0: at every step of the progress).
    #[arg(long, global = true, default_value_t = 60.0, value_parser = seconds)]
    progress_every_s: f64,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Engine {
    Native,
    Rapier,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario file (TOML); without FILE, the built-in default scenario.
    Run {
        /// Scenario file. Omit it to run the built-in `scenarios/default.toml` (the quick punch-through case).
        file: Option<PathBuf>,
        /// Output folder: blocks.csv, boundaries.csv and the VTK snapshots of a plain run; the
        /// whole run folder (scenario, records, checkpoints, report) of a punch-through run.
        /// A folder holding files of an earlier run is refused unless --force.
        #[arg(long, short, default_value = "out")]
        out: PathBuf,
        /// Remove keelsim's files of an earlier run from --out first (other files are kept).
        #[arg(long)]
        force: bool,
        /// Override run.steps (number of steps; 0 writes the initial state only).
        #[arg(long, conflicts_with = "duration")]
        steps: Option<u64>,
        /// Override run.duration_s (simulated seconds).
        #[arg(long)]
        duration: Option<f64>,
        /// No progress (neither the bar on a terminal nor the lines of a log).
        #[arg(long)]
        quiet: bool,
    },
    /// Generate a rubble from a scenario with [rubble] and save it as OUT/rubble.json.
    Generate {
        /// Scenario file (TOML) with [rubble] (docs/method.md §3).
        file: PathBuf,
        /// Run folder: rubble.json, generation.csv, experiment.json, the scenario it ran. A
        /// folder holding files of an earlier run is refused unless --force.
        #[arg(long, short, default_value = "out")]
        out: PathBuf,
        /// Remove keelsim's files of an earlier run from --out first (other files are kept).
        #[arg(long)]
        force: bool,
        /// No progress (neither the bar on a terminal nor the lines of a log).
        #[arg(long)]
        quiet: bool,
    },
    /// Punch a saved rubble with the scenario's indenter and [punch] settings.
    Punch {
        /// Scenario file (TOML) with [indenter] and [punch]: the scene and numerics of the punch.
        file: PathBuf,
        /// The saved rubble (rubble.json written by `keelsim generate`).
        #[arg(long)]
        rubble: PathBuf,
        /// Block friction for this punch (overrides the scenario), in [0, 2].
        #[arg(long, value_parser = friction_value)]
        friction: Option<f64>,
        /// The engine of the punch: the native FEM–DEM one, or the rapier3d cross-check model
        /// of the same scene (docs/method.md §5; numerics from the scenario's [rapier]).
        #[arg(long, value_enum, default_value_t = Engine::Native)]
        engine: Engine,
        /// Run folder: force.csv, the report, VTK snapshots, the scenario it ran. A folder
        /// holding files of an earlier run is refused unless --force.
        #[arg(long, short, default_value = "out")]
        out: PathBuf,
        /// Remove keelsim's files of an earlier run from --out first (other files are kept).
        #[arg(long)]
        force: bool,
        /// No progress (neither the bar on a terminal nor the lines of a log).
        #[arg(long)]
        quiet: bool,
    },
    /// Run (or complete) an ensemble of punches listed in a manifest (TOML): rubbles × μ ×
    /// engine × variant; finished cases are kept. Writes <name>_results.csv and the report
    /// beside the manifest.
    Sweep {
        /// The ensemble's manifest (TOML; its format is documented in `keelsim::sweep`); run
        /// folders, the results table and the report go beside it.
        manifest: PathBuf,
        /// Run nothing: rewrite the results table and the report from the finished cases.
        #[arg(long)]
        report_only: bool,
        /// Punches run at the same time (on two cores, 2 pairs a serial rapier case with a
        /// native one). The results do not depend on it.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Run only these cases (comma-separated RUBBLE, RUBBLE/VARIANT, RUBBLE/VARIANT/MU or
        /// RUBBLE/VARIANT/MU/ENGINE, names from the manifest, e.g. depth_2p1m/base/0.1); the
        /// results table and the report still cover every finished case.
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// What to run: the generations and the punches, only the generations, or only the
        /// punches (of rubbles generated before).
        #[arg(long, value_enum, default_value_t = Stage::All)]
        stage: Stage,
        /// Print the work of --stage (of --only, if given), one --only entry per line in a
        /// fixed order (task N of a job array runs line N: RUBBLE for the generate stage,
        /// RUBBLE/VARIANT/MU/ENGINE otherwise), and run nothing.
        #[arg(long, conflicts_with_all = ["report_only", "slurm"])]
        list: bool,
        /// Write SLURM batch scripts of this ensemble into DIR (a generation array, a punch
        /// array that waits for it, a report job, and submit.sh that submits all three), and
        /// run nothing. The scripts cover the whole manifest, so --only is refused with it.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["report_only", "only"])]
        slurm: Option<PathBuf>,
        /// --slurm: the partition of the jobs.
        #[arg(long, requires = "slurm")]
        partition: Option<String>,
        /// --slurm: the time limit of each task (SLURM's forms, e.g. 02:00:00); two minutes
        /// before it, the task saves its state and is requeued to go on.
        #[arg(long, requires = "slurm")]
        time: Option<String>,
        /// --slurm: the account the jobs are charged to.
        #[arg(long, requires = "slurm")]
        account: Option<String>,
        /// --slurm: cores of each task, passed to --threads.
        #[arg(long, requires = "slurm", default_value_t = 2, value_parser = at_least_one::<usize>)]
        cpus_per_task: usize,
        /// --slurm: a further #SBATCH option, as written (e.g. --sbatch=--mem=8G); repeatable.
        #[arg(long, requires = "slurm", allow_hyphen_values = true)]
        sbatch: Vec<String>,
        /// No progress (neither the bar on a terminal nor the lines of a log).
        #[arg(long)]
        quiet: bool,
    },
    /// Measure stability at the corners of the parameter ranges (docs/method.md §3) and write
    /// stability.md and stability.csv into OUT.
    Stability {
        /// Folder for stability.md and stability.csv.
        #[arg(long, short, default_value = "validation")]
        out: PathBuf,
    },
    /// (Re)write the report of a finished punch run folder: summary.json, CSVs, SVGs; of a
    /// `generate` folder: the rubble's keel (h, h_δ0, porosity), kept in its experiment.json.
    Analyse {
        /// The run folder (the --out of `keelsim run`, `generate` or `punch`).
        dir: PathBuf,
    },
    /// Continue an interrupted run from DIR/checkpoint.json.
    Resume {
        /// The run folder of the interrupted run (its --out).
        dir: PathBuf,
        /// No progress (neither the bar on a terminal nor the lines of a log).
        #[arg(long)]
        quiet: bool,
    },
    /// Measure the contact kernel and whole steps of packed rubbles.
    Bench {
        /// Block counts of the packed rubbles to time.
        #[arg(long, value_delimiter = ',', default_values_t = [1000usize, 2000], num_args = 0..)]
        blocks: Vec<usize>,
        /// Steps per timing window (≥ 1).
        #[arg(long, default_value_t = 20, value_parser = at_least_one::<u64>)]
        steps: u64,
        /// Timing windows (the median is reported; ≥ 1).
        #[arg(long, default_value_t = 5, value_parser = at_least_one::<usize>)]
        repeats: usize,
        /// Block-pair evaluations per kernel timing window (≥ 1).
        #[arg(long, default_value_t = 5000, value_parser = at_least_one::<usize>)]
        kernel_samples: usize,
        /// Also time steps of this saved state (rubble.json or checkpoint.json).
        #[arg(long)]
        state: Option<PathBuf>,
        /// Also time the saved state with every block pair searched in full at every step
        /// (no contact cache), the same forces at the cost the cache saves.
        #[arg(long, requires = "state")]
        full_search: bool,
        /// Also time the saved state with its contacts frozen into bonds with the defaults
        /// of `[bonds]` (docs/scenario.md).
        #[arg(long, requires = "state")]
        bonded: bool,
        /// Also time the saved state with the contact refresh at this tolerance (m, docs/method.md
        /// §2.8; in (0, 0.001]).
        #[arg(long, requires = "state", value_parser = refresh_tolerance)]
        contact_refresh_m: Option<f64>,
        /// Also time the saved state with the far field fixed beyond this distance from the
        /// indenter's axis (m, as `punch.active_radius_m`; > 0); with --contact-refresh-m, one
        /// window with both.
        #[arg(long, requires = "state", value_parser = active_radius)]
        active_radius_m: Option<f64>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(cli.threads).build_global() {
        eprintln!("keelsim: cannot start {} threads: {e}", cli.threads);
        return ExitCode::FAILURE;
    }
    let signals = Signals {
        interrupt: Arc::new(AtomicBool::new(false)),
        signalled: Arc::new(AtomicBool::new(false)),
        progress_every: Duration::from_secs_f64(cli.progress_every_s),
    };
    match run(cli.command, &signals) {
        Ok(()) => ExitCode::SUCCESS,
        // Stopped by a signal with its state saved: the message says how to go on, and the
        // status tells a batch script to requeue (`sweep::slurm`). A sweep also raises the
        // interrupt flag to stop its other jobs when a case fails for good: that failure
        // must not be requeued, so only a signal received counts here.
        Err(e) if signals.signalled.load(Ordering::SeqCst) => {
            eprintln!("keelsim: {e}");
            ExitCode::from(INTERRUPTED_EXIT)
        }
        Err(e) => {
            eprintln!("keelsim: {e}");
            ExitCode::FAILURE
        }
    }
}

/// What the long phases share with `main`: the flag that stops them (set by a signal, or by a
/// sweep whose case failed), whether a signal was received, and how often progress lines
/// come off a terminal.
struct Signals {
    interrupt: Arc<AtomicBool>,
    signalled: Arc<AtomicBool>,
    progress_every: Duration,
}

/// `--progress-every-s`: a finite number of seconds ≥ 0.
fn seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if (0.0..1e9).contains(&x) => Ok(x),
        Ok(x) => Err(format!("{x}: allowed are 0 to 1e9 seconds")),
        Err(e) => Err(format!("{s:?} is not a number ({e})")),
    }
}

/// `--friction`: μ by the rule of the scenario key `punch.friction`.
fn friction_value(s: &str) -> Result<f64, String> {
    let mu: f64 = s.parse().map_err(|e| format!("{s:?} is not a number ({e})"))?;
    keelsim::scenario::check_friction(mu).map_err(|allowed| format!("{mu}: {allowed}"))
}

/// `--threads`: 0 (one per core) up to 1024.
fn thread_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n <= 1024 => Ok(n),
        Ok(n) => Err(format!("{n}: at most 1024 threads (0 takes one per core)")),
        Err(e) => Err(format!("{s:?} is not a whole number ({e})")),
    }
}

/// A count that must be at least 1.
fn at_least_one<T>(s: &str) -> Result<T, String>
where
    T: std::str::FromStr + From<u8> + PartialOrd,
    T::Err: std::fmt::Display,
{
    match s.parse::<T>() {
        Ok(n) if n >= T::from(1) => Ok(n),
        Ok(_) => Err("must be at least 1".into()),
        Err(e) => Err(format!("{s:?} is not a whole number ({e})")),
    }
}

/// A contact refresh tolerance (m) in (0, `MAX_CONTACT_REFRESH_M`].
fn refresh_tolerance(s: &str) -> Result<f64, String> {
    let max = keelsim::scenario::MAX_CONTACT_REFRESH_M;
    match s.parse::<f64>() {
        Ok(x) if x > 0.0 && x <= max => Ok(x),
        Ok(_) => Err(format!("must be a number in (0, {max}] m")),
        Err(e) => Err(format!("{s:?} is not a number ({e})")),
    }
}

/// `bench --active-radius-m`: a finite distance > 0 (m); the bench checks it against the
/// saved state's indenter.
fn active_radius(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(_) => Err("must be a finite distance > 0 m".to_string()),
        Err(e) => Err(format!("{s:?} is not a number ({e})")),
    }
}

/// Signals this close together are one request to stop (see `control`).
const SAME_SIGNAL: Duration = Duration::from_secs(2);

/// Checkpoint interval and the interruption flag for the long phases: Ctrl-C (SIGINT),
/// SIGTERM (what a batch scheduler sends at a time limit or on cancel) and SIGHUP all
/// checkpoint the phase in progress, which `keelsim resume` continues.
fn control(quiet: bool, signals: &Signals) -> Control {
    let ctl = Control {
        progress: !quiet,
        progress_every: signals.progress_every,
        checkpoint_every: Duration::from_secs(120),
        interrupt: signals.interrupt.clone(),
    };
    let flag = ctl.interrupt.clone();
    let signalled = signals.signalled.clone();
    let first: std::sync::Mutex<Option<std::time::Instant>> = std::sync::Mutex::new(None);
    let _ = ctrlc::set_handler(move || {
        let mut first = first.lock().unwrap_or_else(|e| e.into_inner());
        // A second signal quits at once, unless it comes within `SAME_SIGNAL` of the first:
        // a batch system's cancel reaches keelsim and its batch shell, which passes it on.
        if first.is_some_and(|t| t.elapsed() >= SAME_SIGNAL) {
            std::process::exit(130);
        }
        if first.is_none() {
            *first = Some(std::time::Instant::now());
            signalled.store(true, Ordering::SeqCst);
            flag.store(true, Ordering::SeqCst);
            eprintln!(
                "\nkeelsim: interrupt or termination signal received: saving a checkpoint (another one, {} s or more later, quits at once)",
                SAME_SIGNAL.as_secs()
            );
        }
    });
    ctl
}

/// Prints what a run produced; fails if the analysis of its punch failed (the run's records
/// are kept: `keelsim analyse DIR` retries it).
fn report(record: &ExperimentRecord, dir: &std::path::Path) -> anyhow::Result<()> {
    let mut analysis = Ok(());
    if record.punch.is_some() {
        match keelsim::report::analyse(dir) {
            Ok(s) => {
                eprintln!(
                "keelsim: {} blocks ({} tetrahedra): F_MAX = {} kN, h = {:.3} m, h_δ0 = {:.3} m, porosity = {:.3}, τ_δ0 = {} kPa",
                s.blocks,
                s.tetrahedra,
                s.f_max_n.map_or("–".into(), |f| format!("{:.2}", f / 1e3)),
                s.h_m,
                s.h_delta0_m,
                s.porosity,
                s.tau_delta0_pa.map_or("–".into(), |t| format!("{:.3}", t / 1e3))
                );
                if s.plateau_reached == Some(false) {
                    eprintln!(
                        "keelsim: warning: the force had not levelled off by the end of the punch (plateau_reached = false): F_MAX and τ_δ0 are the mean of a record still rising; punch further (punch.delta_max_m)"
                    );
                }
            }
            Err(e) => {
                analysis = Err(anyhow::anyhow!(
                    "the analysis of {} failed: {e} (the run itself is complete; `keelsim analyse {}` tries again)",
                    dir.display(),
                    dir.display()
                ))
            }
        }
    }
    if let Some(g) = &record.generation {
        eprintln!(
            "keelsim: generation: {:.2} s simulated in {} steps, {:.1} s wall, settled: {} (rms speed {:.4} m/s)",
            g.simulated_time, g.steps, g.wall_time_s, g.settled, g.final_rms_speed
        );
    }
    if let (Some(k), None) = (&record.keel, &record.punch) {
        eprintln!(
            "keelsim: rubble: {} blocks, h = {:.3} m, h_δ0 = {:.3} m, porosity = {:.3}",
            k.blocks, k.h_m, k.h_delta0_m, k.porosity
        );
    }
    if let Some(p) = &record.punch {
        eprintln!(
            "keelsim: punch ({} engine, μ = {}): {} steps, {:.1} s wall",
            record.engine.as_deref().unwrap_or("native"),
            p.friction,
            p.steps,
            p.wall_time_s
        );
    }
    eprintln!("keelsim: results in {}", dir.display());
    analysis
}

/// Makes `out` ready for a new run: a folder holding keelsim's files of an earlier run is
/// refused (their records would mix with the new run's), or with `force` cleared of them;
/// other files are left alone.
fn prepare_out(out: &std::path::Path, force: bool) -> anyhow::Result<()> {
    let old = keelsim::experiment::run_folder::keelsim_files(out).map_err(|e| anyhow::anyhow!(e))?;
    if old.is_empty() {
        return Ok(());
    }
    if !force {
        let resumable = keelsim::checkpoint::exists(&keelsim::experiment::run_folder::RunFolder::new(out).checkpoint());
        anyhow::bail!(
            "{}: holds {} files of an earlier run (e.g. {}); {}add --force to remove them first, or choose another --out",
            out.display(),
            old.len(),
            old[0].display(),
            if resumable {
                format!("it was interrupted: `keelsim resume {}` continues it; ", out.display())
            } else {
                String::new()
            }
        );
    }
    for p in &old {
        if p.is_dir() {
            std::fs::remove_dir_all(p)
        } else {
            std::fs::remove_file(p)
        }
        .map_err(|e| anyhow::anyhow!("{}: cannot remove: {e}", p.display()))?;
    }
    eprintln!(
        "keelsim: --force: removed {} files of an earlier run from {}",
        old.len(),
        out.display()
    );
    Ok(())
}

fn read_text(f: &std::path::Path) -> anyhow::Result<String> {
    std::fs::read_to_string(f).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", f.display()))
}

fn run(cmd: Command, signals: &Signals) -> anyhow::Result<()> {
    match cmd {
        Command::Generate {
            file,
            out,
            force,
            quiet,
        } => {
            let text = read_text(&file)?;
            prepare_out(&out, force)?;
            let rec = experiment::start(
                &text,
                &file.display().to_string(),
                Plan::Generate,
                &out,
                &control(quiet, signals),
            )?;
            report(&rec, &out)
        }
        Command::Punch {
            file,
            rubble,
            friction,
            engine,
            out,
            force,
            quiet,
        } => {
            let text = read_text(&file)?;
            prepare_out(&out, force)?;
            let plan = match engine {
                Engine::Native => Plan::Punch { rubble, friction },
                Engine::Rapier => Plan::Crosscheck { rubble, friction },
            };
            let rec = experiment::start(&text, &file.display().to_string(), plan, &out, &control(quiet, signals))?;
            report(&rec, &out)
        }
        Command::Sweep {
            manifest,
            report_only,
            jobs,
            only,
            stage,
            list,
            slurm,
            partition,
            time,
            account,
            cpus_per_task,
            sbatch,
            quiet,
        } => {
            if list {
                for line in keelsim::sweep::list(&manifest, stage, &only).map_err(|e| anyhow::anyhow!(e))? {
                    outln!("{line}");
                }
                return Ok(());
            }
            if let Some(dir) = slurm {
                let options = keelsim::sweep::slurm::Options {
                    partition,
                    time,
                    account,
                    cpus_per_task,
                    extra: sbatch,
                };
                let exe = std::env::current_exe()?;
                let w =
                    keelsim::sweep::slurm::write(&manifest, &dir, &exe, &options).map_err(|e| anyhow::anyhow!(e))?;
                eprintln!(
                    "keelsim sweep: wrote the SLURM scripts of {} generations and {} punches into {}; submit them with: sh {}",
                    w.generations,
                    w.punches,
                    w.dir.display(),
                    w.dir.join("submit.sh").display()
                );
                return Ok(());
            }
            let done = keelsim::sweep::run_stage(&manifest, &control(quiet, signals), !report_only, jobs, &only, stage)
                .map_err(|e| anyhow::anyhow!(e))?;
            match stage {
                Stage::Generate => eprintln!("keelsim sweep: the generate stage is done"),
                _ => eprintln!("keelsim sweep: {} cases finished", done.len()),
            }
            Ok(())
        }
        Command::Stability { out } => {
            let mut limits = Vec::new();
            for c in keelsim::extremes::corners() {
                let l = keelsim::extremes::measure(&c)?;
                eprintln!(
                    "keelsim stability: {}: estimate {:.3e} s, stable up to {} × ({} runs)",
                    c.name,
                    l.estimate,
                    l.stable_factor(),
                    l.runs.len()
                );
                limits.push(l);
            }
            std::fs::create_dir_all(&out)?;
            keelsim::extremes::write_report(&out, &limits, &format!("keelsim stability --out {}", out.display()))
                .map_err(|e| anyhow::anyhow!(e))?;
            eprintln!("keelsim stability: wrote {}", out.join("stability.md").display());
            Ok(())
        }
        Command::Analyse { dir } => {
            if !dir.is_dir() {
                anyhow::bail!(
                    "{}: no such folder; analyse takes the folder of a finished run or of a \
                     `keelsim generate` (the --out of that run)",
                    dir.display()
                );
            }
            let generated_only = {
                let run = keelsim::experiment::run_folder::RunFolder::new(&dir);
                !run.force_csv().exists() && keelsim::checkpoint::exists(&run.rubble())
            };
            if generated_only {
                let k = keelsim::report::analyse_rubble(&dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
                outln!("{}", serde_json::to_string_pretty(&k)?);
            } else {
                let s = keelsim::report::analyse(&dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
                outln!("{}", serde_json::to_string_pretty(&s)?);
            }
            Ok(())
        }
        Command::Resume { dir, quiet } => {
            let rec = experiment::resume(&dir, &control(quiet, signals))?;
            report(&rec, &dir)
        }
        Command::Run {
            file,
            out,
            force,
            steps,
            duration,
            quiet,
        } => {
            let (text, name) = match &file {
                Some(f) => (read_text(f)?, f.display().to_string()),
                None => (
                    keelsim::scenario::DEFAULT_SCENARIO.to_string(),
                    DEFAULT_SCENARIO_NAME.to_string(),
                ),
            };
            let mut scenario = Scenario::parse(&text, &name)?;
            prepare_out(&out, force)?;
            if scenario.rubble.is_some() {
                if steps.is_some() || duration.is_some() {
                    anyhow::bail!("{name}: --steps and --duration apply to plain runs; a [rubble] run ends when the rubble has settled and the punch has reached punch.delta_max_m");
                }
                let plan = if scenario.punch.is_some() {
                    Plan::Full
                } else {
                    Plan::Generate
                };
                let rec = experiment::start(&text, &name, plan, &out, &control(quiet, signals))?;
                return report(&rec, &out);
            }
            if steps.is_some() || duration.is_some() {
                scenario.run.steps = steps;
                scenario.run.duration_s = duration;
            }
            let (mut world, settings) = scenario.build(&name)?;
            for w in &world.warnings {
                eprintln!("keelsim: {w}");
            }
            let tets: usize = world
                .bodies
                .shape
                .iter()
                .map(|&s| world.shapes[s as usize].tets.len())
                .sum();
            eprintln!(
                "keelsim: {name}: {} blocks ({tets} tetrahedra), {} boundaries, dt = {:e} s (critical estimate {:.3e} s), {} steps → {}",
                world.bodies.len(),
                world.boundaries.len(),
                world.numerics.dt,
                world.critical_step.as_ref().map_or(f64::NAN, |c| c.dt),
                settings.steps,
                out.display()
            );
            let outcome = keelsim::run::run(&mut world, &settings, &out, (!quiet).then_some(signals.progress_every))?;
            eprintln!(
                "keelsim: done: {} steps in {:.2} s wall ({:.3} ms/step), {} records, {} VTK snapshots, {} neighbour-list rebuilds",
                outcome.steps,
                outcome.wall_time.as_secs_f64(),
                1e3 * outcome.wall_time.as_secs_f64() / outcome.steps.max(1) as f64,
                outcome.records,
                outcome.vtk_files.len(),
                world.neighbour_rebuilds()
            );
            Ok(())
        }
        Command::Bench {
            blocks,
            steps,
            repeats,
            kernel_samples,
            state,
            full_search,
            bonded,
            contact_refresh_m,
            active_radius_m,
        } => {
            // The saved state under each setting asked for, set up (and so checked) before
            // anything is timed.
            let mut states = Vec::new();
            if let Some(path) = &state {
                let exact = keelsim::bench::StateSetting {
                    contact_skin: Some(keelsim::world::DEFAULT_CONTACT_SKIN),
                    ..Default::default()
                };
                let mut settings = vec![(String::new(), exact)];
                if full_search {
                    let setting = keelsim::bench::StateSetting {
                        contact_skin: None,
                        ..exact
                    };
                    settings.push((", full search".into(), setting));
                }
                let rule = keelsim::contact::bond_set::Freezing::default();
                if bonded {
                    let setting = keelsim::bench::StateSetting {
                        bonds: Some(&rule),
                        ..exact
                    };
                    settings.push((", bonded".into(), setting));
                }
                if contact_refresh_m.is_some() || active_radius_m.is_some() {
                    let mut what = String::new();
                    let mut setting = exact;
                    if let Some(tolerance) = contact_refresh_m {
                        what += &format!(", contact refresh {tolerance} m");
                        setting.refresh = ContactRefresh {
                            tolerance,
                            ..ContactRefresh::default()
                        };
                    }
                    if let Some(radius) = active_radius_m {
                        what += &format!(", far field fixed beyond {radius} m");
                        setting.active_radius_m = Some(radius);
                    }
                    settings.push((what, setting));
                }
                for (what, setting) in &settings {
                    let w = keelsim::bench::saved_state(path, setting).map_err(|e| anyhow::anyhow!(e))?;
                    states.push((what.clone(), w));
                }
            }
            outln!("keelsim bench on {} threads", rayon::current_num_threads());
            for (name, rate, active) in keelsim::bench::kernel_throughput(kernel_samples) {
                outln!(
                    "block-pair kernel {name}: {rate:.0} evaluations/s ({:.2} µs each, {active:.1} active element pairs), median of 7",
                    1e6 / rate
                );
            }
            for (n, tilt) in blocks.iter().flat_map(|&n| [(n, 0.0), (n, 0.01)]) {
                let b = keelsim::bench::step_timing(n, tilt, 50, steps, repeats).map_err(|e| anyhow::anyhow!(e))?;
                outln!("packed rubble (tilts ≤ {}°): {b}", b.tilt_deg);
            }
            if let Some(path) = &state {
                for (what, w) in states {
                    let b = keelsim::bench::saved_state_timing(path, w, 5, steps, repeats)
                        .map_err(|e| anyhow::anyhow!(e))?;
                    outln!("saved state {}{what}: {b}", path.display());
                }
            }
            Ok(())
        }
    }
}
