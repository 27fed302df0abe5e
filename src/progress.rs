//! Progress of a long phase: a bar on a terminal; elsewhere (a batch job's log, a pipe) a line
//! at a steady interval, so that `tail -f` of the log shows where a run is.

use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Progress of one phase over `len` units.
pub struct Progress {
    bar: Option<ProgressBar>,
    lines: Option<Mutex<Lines>>,
}

struct Lines {
    what: String,
    unit: String,
    len: u64,
    every: Duration,
    started: Instant,
    first_pos: Option<u64>,
    pos: u64,
    last_line: Instant,
    last_percent: u64,
    message: String,
}

/// Whether a progress line is due, `since_last` after the last one: at every `every`, and at
/// each whole percent of the phase if at least a twelfth of `every` has passed (so a fast
/// phase prints at most twelve lines a period, a slow one at least one).
pub fn line_due(since_last: Duration, every: Duration, percent: u64, last_percent: u64) -> bool {
    since_last >= every || (percent > last_percent && since_last >= every / 12)
}

/// `h:mm:ss`.
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

impl Lines {
    fn percent(&self) -> u64 {
        (100 * self.pos).checked_div(self.len).unwrap_or(100)
    }

    fn line(&self, state: &str) -> String {
        let elapsed = self.started.elapsed();
        let done = self.pos.saturating_sub(self.first_pos.unwrap_or(self.pos));
        let eta = if done > 0 && self.pos < self.len {
            let rest = elapsed.as_secs_f64() * (self.len - self.pos) as f64 / done as f64;
            format!(", ETA {}", clock(Duration::from_secs_f64(rest)))
        } else {
            String::new()
        };
        let message = if self.message.is_empty() {
            String::new()
        } else {
            format!(", {}", self.message)
        };
        format!(
            "keelsim {}: {state}{}/{} {} ({} %){message}, {} elapsed{eta}",
            self.what,
            self.pos,
            self.len,
            self.unit,
            self.percent(),
            clock(elapsed)
        )
    }
}

impl Progress {
    /// Progress of `what` over `len` units named `unit`; nothing if `show` is false. Off a
    /// terminal, a line every `every` (and at whole percents, [`line_due`]).
    pub fn new(show: bool, every: Duration, len: u64, unit: &str, what: &str) -> Progress {
        use std::io::IsTerminal;
        if !show {
            return Progress { bar: None, lines: None };
        }
        if std::io::stderr().is_terminal() {
            let b = ProgressBar::new(len);
            let template = format!(
                "{{prefix}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed_precise}} elapsed, ETA {{eta_precise}} {{msg}}"
            );
            if let Ok(style) = ProgressStyle::with_template(&template) {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(what.to_string());
            return Progress {
                bar: Some(b),
                lines: None,
            };
        }
        let now = Instant::now();
        Progress {
            bar: None,
            lines: Some(Mutex::new(Lines {
                what: what.into(),
                unit: unit.into(),
                len,
                every,
                started: now,
                first_pos: None,
                pos: 0,
                last_line: now,
                last_percent: 0,
                message: String::new(),
            })),
        }
    }

    fn with_lines(&self, f: impl FnOnce(&mut Lines)) {
        if let Some(l) = &self.lines {
            f(&mut l.lock().unwrap_or_else(|e| e.into_inner()));
        }
    }

    pub fn set_message(&self, message: String) {
        if let Some(b) = &self.bar {
            b.set_message(message.clone());
        }
        self.with_lines(|l| l.message = message);
    }

    pub fn set_position(&self, pos: u64) {
        if let Some(b) = &self.bar {
            b.set_position(pos);
        }
        self.with_lines(|l| {
            l.pos = pos;
            let first = *l.first_pos.get_or_insert(pos);
            if first == pos {
                l.last_percent = l.percent();
            }
            let percent = l.percent();
            if line_due(l.last_line.elapsed(), l.every, percent, l.last_percent) {
                eprintln!("{}", l.line(""));
                l.last_line = Instant::now();
                l.last_percent = percent;
            }
        });
    }

    /// The phase stopped before its end (interrupted or unstable).
    pub fn abandon(&self) {
        if let Some(b) = &self.bar {
            b.abandon();
        }
        self.with_lines(|l| eprintln!("{}", l.line("stopped at ")));
    }

    /// The phase ended.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        self.with_lines(|l| eprintln!("{}", l.line("ended at ")));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_comes_every_period_and_at_percents_spaced_a_twelfth_apart() {
        let every = Duration::from_secs(60);
        assert!(line_due(every, every, 3, 3));
        assert!(!line_due(Duration::from_secs(59), every, 3, 3));
        assert!(line_due(Duration::from_secs(5), every, 4, 3));
        assert!(!line_due(Duration::from_secs(4), every, 4, 3));
        // With no period, every position gets its line.
        assert!(line_due(Duration::ZERO, Duration::ZERO, 3, 3));
    }

    #[test]
    fn clock_reads_hours_minutes_seconds() {
        assert_eq!(clock(Duration::from_secs(3 * 3600 + 62)), "3:01:02");
    }
}
