//! Locks of a sweep's folders and files, safe where several nodes of a cluster share one file
//! system: a lock is a file created only if none exists (`O_EXCL`, atomic on local and network
//! file systems alike) that names its holder (host, process, start time), and a lease: while
//! the holder runs, a thread renews the file's modification time every [`RENEW_S`] seconds.
//!
//! A lock found in place is judged by [`judge`]: taken over if its holder is a process of this
//! host that no longer runs, or if its holder is on another host and has not renewed it for
//! [`LEASE_S`] seconds (the holder's node died or lost the file system); held otherwise. A
//! take-over is always said, naming the holder. Clocks of the nodes must agree to well within
//! the lease (as NTP keeps them).

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// File in a case folder while a sweep runs that case (or generates that rubble).
pub const CASE_LOCK: &str = "sweep.lock";

/// A lock of another host not renewed for this long (s) is taken over.
pub const LEASE_S: u64 = 600;

/// The holder renews its lock this often (s): ten renewals fit in one lease.
pub const RENEW_S: u64 = 60;

/// Who holds a lock, as its file says.
#[derive(Debug, Clone, PartialEq)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    pub started_unix_s: u64,
}

impl Holder {
    /// This process.
    pub fn me() -> Holder {
        Holder {
            host: hostname(),
            pid: std::process::id(),
            started_unix_s: unix_s(SystemTime::now()),
        }
    }

    fn text(&self) -> String {
        format!(
            "host = \"{}\"\npid = {}\nstarted_unix_s = {}\n",
            self.host, self.pid, self.started_unix_s
        )
    }

    /// Reads a lock file's text; a bare process id (the form older sweeps wrote) is a
    /// process of this host. `None` if the text is neither (a lock being written).
    pub fn parse(text: &str) -> Option<Holder> {
        if let Ok(pid) = text.trim().parse::<u32>() {
            return Some(Holder {
                host: hostname(),
                pid,
                started_unix_s: 0,
            });
        }
        let t: toml::Table = toml::from_str(text).ok()?;
        Some(Holder {
            host: t.get("host")?.as_str()?.to_string(),
            pid: u32::try_from(t.get("pid")?.as_integer()?).ok()?,
            started_unix_s: u64::try_from(t.get("started_unix_s")?.as_integer()?).ok()?,
        })
    }

    fn describe(&self) -> String {
        format!("process {} on host {}", self.pid, self.host)
    }
}

/// This machine's name (`/proc/sys/kernel/hostname`, else `$HOSTNAME`, else "unknown-host":
/// then every lock looks like another host's and only the lease frees it).
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown-host".into())
}

fn unix_s(t: SystemTime) -> u64 {
    t.duration_since(SystemTime::UNIX_EPOCH).map_or(0, |d| d.as_secs())
}

/// Whether process `pid` of this host runs (`None` where the system cannot tell: no `/proc`).
fn alive(pid: u32) -> Option<bool> {
    Path::new("/proc/self")
        .exists()
        .then(|| Path::new("/proc").join(pid.to_string()).exists())
}

/// What to do with a lock found in place.
#[derive(Debug, PartialEq)]
pub enum Verdict {
    /// Someone holds it: why we think so.
    Held(String),
    /// Its holder is gone: why we think so (said when it is taken over).
    Stale(String),
}

/// Judges a lock of `holder`, renewed `age_s` seconds ago, seen from host `here`, where
/// `alive` tells whether a process of this host runs.
pub fn judge(holder: &Holder, age_s: f64, here: &str, alive: impl Fn(u32) -> Option<bool>) -> Verdict {
    let who = holder.describe();
    let lease = LEASE_S as f64;
    if holder.host == here {
        match alive(holder.pid) {
            Some(false) => return Verdict::Stale(format!("{who} no longer runs")),
            Some(true) => return Verdict::Held(format!("{who} runs")),
            None => {}
        }
    }
    if age_s > lease {
        Verdict::Stale(format!(
            "{who} has not renewed it for {age_s:.0} s (its lease is {LEASE_S} s)"
        ))
    } else {
        Verdict::Held(format!(
            "{who} renewed it {age_s:.0} s ago (it is taken over if not renewed for {LEASE_S} s)"
        ))
    }
}

/// A lock taken by this process; renewed while it lives, removed when it drops (however
/// the work it guards ended).
#[derive(Debug)]
pub struct Lease {
    path: PathBuf,
    stop: Option<std::sync::mpsc::Sender<()>>,
    renewer: Option<std::thread::JoinHandle<()>>,
}

impl Lease {
    /// Takes the lock file `path`, or returns `Ok(Err(message))` naming its holder (`Err`
    /// is an I/O failure). A stale lock ([`judge`]) is taken over, and `say` is told so.
    pub fn take(path: &Path, say: impl Fn(&str)) -> Result<Result<Lease, String>, String> {
        let io = |e: std::io::Error| format!("{}: {e}", path.display());
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        for _ in 0..3 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(path) {
                Ok(mut f) => {
                    use std::io::Write;
                    f.write_all(Holder::me().text().as_bytes())
                        .and_then(|()| f.sync_all())
                        .map_err(io)?;
                    return Ok(Ok(Lease::renewed(path.to_path_buf(), Duration::from_secs(RENEW_S))));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(path).unwrap_or_default();
                    let age_s = std::fs::metadata(path)
                        .and_then(|m| m.modified())
                        .ok()
                        .and_then(|t| SystemTime::now().duration_since(t).ok())
                        .map_or(0.0, |d| d.as_secs_f64());
                    let Some(holder) = Holder::parse(&text) else {
                        // Being written this instant, or damaged: held until its lease ends.
                        if age_s > LEASE_S as f64 {
                            say(&format!(
                                "{}: an unreadable lock {age_s:.0} s old: taken over",
                                path.display()
                            ));
                            std::fs::remove_file(path).map_err(io)?;
                            continue;
                        }
                        return Ok(Err(format!(
                            "its lock {} is unreadable; if no sweep runs it, remove that file",
                            path.display()
                        )));
                    };
                    match judge(&holder, age_s, &hostname(), alive) {
                        Verdict::Held(why) => {
                            return Ok(Err(format!(
                                "another sweep holds it: {why}; if none does, remove {}",
                                path.display()
                            )))
                        }
                        Verdict::Stale(why) => {
                            say(&format!("{}: taken over: {why}", path.display()));
                            match std::fs::remove_file(path) {
                                Ok(()) => {}
                                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                                Err(e) => return Err(io(e)),
                            }
                        }
                    }
                }
                Err(e) => return Err(io(e)),
            }
        }
        Err(format!("{}: could not be taken", path.display()))
    }

    /// [`Lease::take`], waiting while another process holds the lock (a results table being
    /// written); says once what it waits for.
    pub fn wait(path: &Path, say: impl Fn(&str)) -> Result<Lease, String> {
        let mut said = false;
        loop {
            match Lease::take(path, &say)? {
                Ok(lease) => return Ok(lease),
                Err(held) if !said => {
                    say(&format!("waiting for {}: {held}", path.display()));
                    said = true;
                }
                Err(_) => {}
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Starts renewing the taken lock `path` every `every`.
    fn renewed(path: PathBuf, every: Duration) -> Lease {
        let (stop, stopped) = std::sync::mpsc::channel::<()>();
        let file = path.clone();
        let renewer = std::thread::spawn(move || {
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = stopped.recv_timeout(every) {
                // A failed renewal (the file system away for a moment) is retried at the next.
                let _ = std::fs::File::options()
                    .write(true)
                    .open(&file)
                    .and_then(|f| f.set_modified(SystemTime::now()));
            }
        });
        Lease {
            path,
            stop: Some(stop),
            renewer: Some(renewer),
        }
    }
}

impl Drop for Lease {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.renewer.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn holder(host: &str) -> Holder {
        Holder {
            host: host.into(),
            pid: 42,
            started_unix_s: 1,
        }
    }

    #[test]
    fn a_lock_of_this_host_is_held_while_its_process_runs() {
        let running = |_| Some(true);
        let gone = |_| Some(false);
        assert!(matches!(judge(&holder("a"), 1e6, "a", running), Verdict::Held(_)));
        assert!(matches!(judge(&holder("a"), 0.0, "a", gone), Verdict::Stale(_)));
    }

    #[test]
    fn a_lock_of_another_host_is_held_until_its_lease_ends() {
        // Whether a process of that number runs here says nothing of the other host.
        let gone = |_| Some(false);
        let lease = LEASE_S as f64;
        let Verdict::Held(why) = judge(&holder("b"), lease - 1.0, "a", gone) else {
            panic!("a renewed lock of another host was taken over");
        };
        assert!(why.contains("process 42 on host b"), "{why}");
        assert!(matches!(judge(&holder("b"), lease + 1.0, "a", gone), Verdict::Stale(_)));
        // Where processes cannot be seen, this host's locks too wait for their lease.
        let unknown = |_| None;
        assert!(matches!(
            judge(&holder("a"), lease - 1.0, "a", unknown),
            Verdict::Held(_)
        ));
    }

    #[test]
    fn a_held_lock_is_renewed_and_removed_when_dropped() {
        let path = std::env::temp_dir().join(format!("keelsim_lease_{}", std::process::id()));
        std::fs::write(&path, Holder::me().text()).unwrap();
        let old = SystemTime::now() - Duration::from_secs(3600);
        std::fs::File::options()
            .write(true)
            .open(&path)
            .unwrap()
            .set_modified(old)
            .unwrap();
        let lease = Lease::renewed(path.clone(), Duration::from_millis(20));
        std::thread::sleep(Duration::from_millis(200));
        let age = SystemTime::now()
            .duration_since(std::fs::metadata(&path).unwrap().modified().unwrap())
            .unwrap_or_default();
        assert!(age < Duration::from_secs(60), "not renewed: {age:?} old");
        drop(lease);
        assert!(!path.exists());
    }

    #[test]
    fn a_lock_file_names_its_holder_and_reads_back() {
        let me = Holder::me();
        assert_eq!(Holder::parse(&me.text()), Some(me.clone()));
        assert_eq!(Holder::parse("123\n").map(|h| (h.host, h.pid)), Some((me.host, 123)));
        assert_eq!(Holder::parse("host = \"x\"\n"), None);
    }
}
