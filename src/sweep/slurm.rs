//! Batch scripts that run an ensemble on a SLURM cluster (`keelsim sweep MANIFEST --slurm
//! DIR`): a job array that generates the rubbles, one task per line of `--list --stage
//! generate`; a job array of the punches that waits for it, one task per case; a report job
//! (`--report-only`) that waits for the punches; and `submit.sh`, which submits the three
//! with their dependencies.
//!
//! Each task runs `keelsim sweep MANIFEST --stage S --only LINE` with as many threads as
//! the task has cores. SLURM sends the batch shell SIGTERM two minutes before the time limit
//! (`--signal=B:TERM@120`) or on `scancel --signal=TERM --batch`; the script passes it on to
//! keelsim, which saves its state and exits with [`INTERRUPTED_EXIT`]; the script then
//! requeues its task, which resumes the case from that state when it runs again.

use super::{list, Manifest, Stage};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// keelsim's exit status when a signal stopped it with its state saved (BSD's EX_TEMPFAIL:
/// run the same command again to go on).
pub const INTERRUPTED_EXIT: u8 = 75;

/// What the scripts ask of the cluster; nothing site-specific is assumed.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` of each task (SLURM's forms: `MM`, `HH:MM:SS`, `D-HH`...).
    pub time: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--cpus-per-task`, passed to keelsim's `--threads`.
    pub cpus_per_task: usize,
    /// Further `#SBATCH` options, as written (`--qos=long`, `--mem=8G`).
    pub extra: Vec<String>,
}

impl Options {
    /// Refuses what would not reach `sbatch` as one directive of the user's meaning: a
    /// `--time` not in one of SLURM's forms, a partition or account with whitespace or a
    /// control character, an `--sbatch` option with a control character (a newline would
    /// start a directive of its own).
    pub fn check(&self) -> Result<(), String> {
        if let Some(t) = &self.time {
            if !is_slurm_time(t) {
                return Err(format!(
                    "--time {t:?}: allowed are SLURM's forms MINUTES, MINUTES:SECONDS, HOURS:MINUTES:SECONDS, DAYS-HOURS, DAYS-HOURS:MINUTES, DAYS-HOURS:MINUTES:SECONDS (whole numbers, e.g. 90 or 02:00:00 or 1-12), or UNLIMITED"
                ));
            }
        }
        for (option, value) in [("--partition", &self.partition), ("--account", &self.account)] {
            if let Some(v) = value {
                if v.is_empty() || v.chars().any(|c| c.is_whitespace() || c.is_control()) {
                    return Err(format!(
                        "{option} {v:?}: a name without whitespace or control characters is allowed"
                    ));
                }
            }
        }
        for e in &self.extra {
            if e.trim().is_empty() || e.chars().any(char::is_control) {
                return Err(format!(
                    "--sbatch {e:?}: one #SBATCH option without control characters (a newline among them) is allowed; repeat --sbatch for another"
                ));
            }
        }
        Ok(())
    }
}

/// Whether `t` is a time limit in one of SLURM's forms: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`,
/// `D-H:M:S` (whole numbers), or `UNLIMITED` / `INFINITE`.
fn is_slurm_time(t: &str) -> bool {
    if t == "UNLIMITED" || t == "INFINITE" {
        return true;
    }
    let number = |s: &str| !s.is_empty() && s.len() <= 9 && s.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, rest)) => (Some(d), rest),
        None => (None, t),
    };
    let fields: Vec<&str> = rest.split(':').collect();
    days.is_none_or(number) && fields.len() <= 3 && fields.iter().all(|f| number(f))
}

/// The scripts written, and their tasks.
#[derive(Debug)]
pub struct Written {
    pub dir: PathBuf,
    pub generations: usize,
    pub punches: usize,
}

/// A word quoted for the shell.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The `#SBATCH` lines shared by the three jobs.
fn header(job: &str, log: &str, o: &Options) -> String {
    let mut h = format!(
        "#!/bin/bash\n#SBATCH --job-name={job}\n#SBATCH --output={log}\n#SBATCH --open-mode=append\n#SBATCH --cpus-per-task={}\n",
        o.cpus_per_task
    );
    for (key, value) in [("partition", &o.partition), ("time", &o.time), ("account", &o.account)] {
        if let Some(v) = value {
            let _ = writeln!(h, "#SBATCH --{key}={v}");
        }
    }
    for e in &o.extra {
        let _ = writeln!(h, "#SBATCH {e}");
    }
    h
}

/// The script of one job array: task N runs line N of the stage's list.
fn array_script(
    stage: &str,
    lines: usize,
    name: &str,
    keelsim: &str,
    manifest: &str,
    logs: &Path,
    o: &Options,
) -> String {
    let log = logs.join(format!("{stage}-%A_%a.out"));
    let mut s = header(&format!("keelsim-{name}-{stage}"), &log.display().to_string(), o);
    let _ = write!(
        s,
        r#"#SBATCH --array=1-{lines}
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
# Written by `keelsim sweep --slurm`: task N of this array runs line N of
# `keelsim sweep MANIFEST --list --stage {stage}`.
set -u
keelsim={keelsim}
manifest={manifest}
entries=$("$keelsim" sweep "$manifest" --list --stage {stage}) || exit 1
count=$(printf '%s\n' "$entries" | grep -c .)
if [ "$count" -ne {lines} ]; then
  echo "keelsim: $manifest now lists $count {stage} entries, not {lines}: write the scripts again (keelsim sweep --slurm)" >&2
  exit 1
fi
entry=$(printf '%s\n' "$entries" | sed -n "${{SLURM_ARRAY_TASK_ID}}p")
echo "keelsim: task ${{SLURM_ARRAY_TASK_ID}} of {lines} on $(hostname) (restart ${{SLURM_RESTART_COUNT:-0}}): {stage} $entry"
"$keelsim" --threads "${{SLURM_CPUS_PER_TASK:-{cpus}}}" sweep "$manifest" --stage {stage} --only "$entry" &
pid=$!
# SLURM signals this shell before the time limit, or on scancel --signal=TERM --batch:
# keelsim saves its state and exits with {code}.
trap 'kill -TERM "$pid"' TERM
wait "$pid"
status=$?
if [ "$status" -gt 128 ] && kill -0 "$pid" 2>/dev/null; then
  wait "$pid"
  status=$?
fi
if [ "$status" -eq {code} ]; then
  echo "keelsim: stopped with its state saved: requeueing task ${{SLURM_ARRAY_TASK_ID}} to go on"
  scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}"
fi
exit "$status"
"#,
        keelsim = quoted(keelsim),
        manifest = quoted(manifest),
        cpus = o.cpus_per_task,
        code = INTERRUPTED_EXIT,
    );
    s
}

/// Writes `generate.sbatch`, `punch.sbatch`, `report.sbatch` and `submit.sh` into `dir`
/// for the manifest at `manifest_path`, run by the keelsim at `keelsim`.
pub fn write(manifest_path: &Path, dir: &Path, keelsim: &Path, o: &Options) -> Result<Written, String> {
    o.check()?;
    let m = Manifest::load(manifest_path)?;
    let manifest = std::fs::canonicalize(manifest_path).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    let generations = list(&manifest, Stage::Generate, &[])?.len();
    let punches = list(&manifest, Stage::Punch, &[])?.len();
    std::fs::create_dir_all(dir.join("logs")).map_err(|e| format!("{}: {e}", dir.display()))?;
    let dir = std::fs::canonicalize(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let logs = dir.join("logs");
    let (k, mf) = (keelsim.display().to_string(), manifest.display().to_string());
    let write = |file: &str, text: String| -> Result<(), String> {
        let path = dir.join(file);
        crate::checkpoint::write_file_whole(&path, text)?;
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| format!("{}: {e}", path.display()))
    };
    if generations > 0 {
        write(
            "generate.sbatch",
            array_script("generate", generations, &m.name, &k, &mf, &logs, o),
        )?;
    }
    if punches > 0 {
        write(
            "punch.sbatch",
            array_script("punch", punches, &m.name, &k, &mf, &logs, o),
        )?;
    }
    let report_options = Options {
        cpus_per_task: 1,
        ..o.clone()
    };
    let mut report = header(
        &format!("keelsim-{}-report", m.name),
        &logs.join("report-%j.out").display().to_string(),
        &report_options,
    );
    let _ = write!(
        report,
        "# Written by `keelsim sweep --slurm`: the results table and the report of what finished.\nexec {} sweep {} --report-only\n",
        quoted(&k),
        quoted(&mf)
    );
    write("report.sbatch", report)?;
    // submit.sh: each job waits for the one before; the report runs whatever the punches'
    // outcome (afterany), so it covers every case that finished.
    let mut submit = String::from(
        "#!/bin/sh\n# Written by `keelsim sweep --slurm`: submits the ensemble's jobs with their dependencies.\nset -eu\ncd \"$(dirname \"$0\")\"\nafter=\"\"\n",
    );
    if generations > 0 {
        submit += "generate=$(sbatch --parsable generate.sbatch)\ngenerate=${generate%%;*}\necho \"generation array: job $generate\"\nafter=\"--dependency=afterok:$generate\"\n";
    }
    if punches > 0 {
        submit += "punch=$(sbatch --parsable $after punch.sbatch)\npunch=${punch%%;*}\necho \"punch array: job $punch\"\nafter=\"--dependency=afterany:$punch\"\n";
    }
    submit += "report=$(sbatch --parsable $after report.sbatch)\nreport=${report%%;*}\necho \"report: job $report\"\necho \"logs: $(pwd)/logs\"\n";
    write("submit.sh", submit)?;
    Ok(Written {
        dir,
        generations,
        punches,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_word_with_quotes_reaches_the_shell_as_written() {
        assert_eq!(quoted("a b"), "'a b'");
        assert_eq!(quoted("it's"), r"'it'\''s'");
    }

    #[test]
    fn time_limits_in_slurms_forms_pass_and_others_are_refused() {
        for t in ["90", "90:30", "02:00:00", "1-12", "1-12:30", "1-12:30:00", "UNLIMITED"] {
            assert!(is_slurm_time(t), "{t} is one of SLURM's forms");
        }
        for t in [
            "",
            "abc",
            "1:2:3:4",
            "1-",
            "-1",
            "1-2-3",
            "1:",
            "1.5",
            "1 h",
            "1-2:3:4:5",
            "02:00:00\n",
        ] {
            assert!(!is_slurm_time(t), "{t:?} is none of SLURM's forms");
        }
    }

    #[test]
    fn options_that_would_write_directives_of_their_own_are_refused() {
        let with = |f: &dyn Fn(&mut Options)| {
            let mut o = Options {
                cpus_per_task: 1,
                ..Options::default()
            };
            f(&mut o);
            o.check()
        };
        assert!(with(&|o| o.time = Some("abc".into()))
            .unwrap_err()
            .contains("--time \"abc\""));
        let e = with(&|o| o.account = Some("a\n#SBATCH --uid=0".into())).unwrap_err();
        assert!(e.starts_with("--account"), "{e}");
        assert!(with(&|o| o.partition = Some("long queue".into())).is_err());
        assert!(with(&|o| o.extra = vec!["--mem=8G\n#SBATCH --uid=0".into()]).is_err());
        with(&|o| {
            o.time = Some("1-00:00:00".into());
            o.partition = Some("short".into());
            o.extra = vec!["--mem=8G".into()];
        })
        .expect("ordinary options pass");
    }

    #[test]
    fn the_header_carries_only_the_options_given() {
        let o = Options {
            partition: Some("short".into()),
            cpus_per_task: 4,
            extra: vec!["--mem=8G".into()],
            ..Options::default()
        };
        let h = header("j", "l", &o);
        assert!(h.contains("#SBATCH --partition=short\n") && h.contains("#SBATCH --cpus-per-task=4\n"));
        assert!(h.contains("#SBATCH --mem=8G\n") && !h.contains("--time") && !h.contains("--account"));
    }
}
