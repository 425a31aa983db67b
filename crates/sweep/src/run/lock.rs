//! The advisory lock of a dataset folder: one run at a time, or shards side by side.
//!
//! An unsharded run holds `.drivesweep/lock` exclusively. A shard holds it shared, and holds
//! its own `.drivesweep/lock-shard-I-of-N` exclusively: the shards of a Slurm array write one
//! folder together, while a second run of the whole sweep, or the same shard twice, is refused
//! with a message naming the run that holds the folder. Each holder writes who it is (command
//! line, process, host) into the file it holds exclusively. The operating system releases the
//! locks when the process ends, however it ends.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

use super::record::STATE_DIR;

/// Locks held on a dataset folder until dropped.
#[derive(Debug)]
pub struct FolderLock {
    _held: Vec<File>,
}

/// Who this process is, for a message of another run that finds the folder held.
fn holder() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "this machine".to_string());
    let args: Vec<String> = std::env::args().collect();
    format!(
        "`{}` (process {} on {host})",
        args.join(" "),
        std::process::id()
    )
}

fn open(path: &Path) -> anyhow::Result<File> {
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .with_context(|| format!("cannot open the lock file {}", path.display()))
}

/// The holder written into a lock file (empty when none is written).
fn written_holder(mut file: &File) -> String {
    let mut s = String::new();
    let _ = file.rewind();
    let _ = file.read_to_string(&mut s);
    s.trim().to_string()
}

fn claim(file: &mut File) -> anyhow::Result<()> {
    file.set_len(0)?;
    file.rewind()?;
    file.write_all(holder().as_bytes())?;
    Ok(())
}

/// The holders of the shard locks in `state` that are held now.
fn shard_holders(state: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(state) else {
        return out;
    };
    let mut paths: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    paths.sort();
    for p in paths {
        let is_shard = p
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with("lock-shard-"));
        if !is_shard {
            continue;
        }
        if let Ok(f) = File::open(&p) {
            if matches!(f.try_lock_shared(), Err(TryLockError::WouldBlock)) {
                out.push(written_holder(&f));
            }
        }
    }
    out
}

/// How long a run that finds the folder held waits for the holder to write who it is: a holder
/// writes it just after taking its lock, so a run arriving in that moment reads an empty file.
const HOLDER_WAIT: Duration = Duration::from_millis(500);

/// The holders `gather` reads, read again every 5 ms until one has written who it is or
/// [`HOLDER_WAIT`] has passed.
fn holders_named(gather: impl Fn() -> Vec<String>) -> Vec<String> {
    let start = Instant::now();
    loop {
        let holders = gather();
        if holders.iter().any(|h| !h.is_empty()) || start.elapsed() >= HOLDER_WAIT {
            return holders;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn busy(dir: &Path, holders: &[String]) -> anyhow::Error {
    let who = if holders.iter().all(|h| h.is_empty()) {
        format!(
            "another run, which holds the lock in {} but had not written who it is {} ms \
             later (a process other than a drivesweep run, or one stopped as it took the lock)",
            dir.join(STATE_DIR).display(),
            HOLDER_WAIT.as_millis()
        )
    } else {
        holders
            .iter()
            .filter(|h| !h.is_empty())
            .cloned()
            .collect::<Vec<_>>()
            .join(", ")
    };
    anyhow::anyhow!(
        "output folder {} is in use by {who}; wait until it ends, or choose another --out",
        dir.display()
    )
}

impl FolderLock {
    /// Takes the lock of the dataset folder `dir` (which must exist) for the whole sweep
    /// (`shard: None`) or for shard I of N; an error naming the holder when it is taken.
    pub fn acquire(dir: &Path, shard: Option<(u64, u64)>) -> anyhow::Result<Self> {
        let state = dir.join(STATE_DIR);
        std::fs::create_dir_all(&state)
            .with_context(|| format!("cannot create {}", state.display()))?;
        let mut main = open(&state.join("lock"))?;
        let fail =
            |e: std::io::Error, path: &Path| anyhow::anyhow!("cannot lock {}: {e}", path.display());
        match shard {
            None => match main.try_lock() {
                Ok(()) => {
                    claim(&mut main)?;
                    Ok(Self { _held: vec![main] })
                }
                Err(TryLockError::WouldBlock) => {
                    let holders = holders_named(|| {
                        let mut holders = shard_holders(&state);
                        if holders.is_empty() {
                            holders.push(written_holder(&main));
                        }
                        holders
                    });
                    Err(busy(dir, &holders))
                }
                Err(TryLockError::Error(e)) => Err(fail(e, &state.join("lock"))),
            },
            Some((i, n)) => {
                match main.try_lock_shared() {
                    Ok(()) => {}
                    Err(TryLockError::WouldBlock) => {
                        let holders = holders_named(|| vec![written_holder(&main)]);
                        return Err(busy(dir, &holders));
                    }
                    Err(TryLockError::Error(e)) => return Err(fail(e, &state.join("lock"))),
                }
                let path = state.join(format!("lock-shard-{i:05}-of-{n:05}"));
                let mut own = open(&path)?;
                match own.try_lock() {
                    Ok(()) => {
                        claim(&mut own)?;
                        Ok(Self {
                            _held: vec![main, own],
                        })
                    }
                    Err(TryLockError::WouldBlock) => {
                        let holders = holders_named(|| vec![written_holder(&own)]);
                        bail!(busy(dir, &holders))
                    }
                    Err(TryLockError::Error(e)) => Err(fail(e, &path)),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_whole_run_or_distinct_shards_hold_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        {
            let _whole = FolderLock::acquire(d, None).unwrap();
            let again = FolderLock::acquire(d, None).unwrap_err().to_string();
            assert!(again.contains("is in use by `"), "{again}");
            assert!(
                again.contains(&format!("process {}", std::process::id())),
                "{again}"
            );
            assert!(FolderLock::acquire(d, Some((0, 2))).is_err());
        }
        let s0 = FolderLock::acquire(d, Some((0, 2))).unwrap();
        let s1 = FolderLock::acquire(d, Some((1, 2))).unwrap();
        assert!(FolderLock::acquire(d, Some((1, 2))).is_err());
        let whole = FolderLock::acquire(d, None).unwrap_err().to_string();
        assert!(whole.contains("in use by `"), "{whole}");
        drop((s0, s1));
        FolderLock::acquire(d, None).unwrap();
    }

    /// A holder writes who it is just after taking the lock; a run that finds the lock held
    /// in that moment still names it, and says why when it never does.
    #[test]
    fn the_holder_is_named_when_it_writes_itself_just_after_locking() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir_all(d.join(STATE_DIR)).unwrap();
        let path = d.join(STATE_DIR).join("lock");
        let held = open(&path).unwrap();
        held.try_lock().unwrap();
        held.set_len(0).unwrap();
        let writer = {
            let mut f = held.try_clone().unwrap();
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(60));
                f.write_all(b"`sweep run late.yaml` (process 1 on elsewhere)")
                    .unwrap();
            })
        };
        let e = FolderLock::acquire(d, None).unwrap_err().to_string();
        writer.join().unwrap();
        assert!(e.contains("in use by `sweep run late.yaml`"), "{e}");
        let e = FolderLock::acquire(d, Some((0, 2)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("in use by `sweep run late.yaml`"), "{e}");

        held.set_len(0).unwrap();
        let e = FolderLock::acquire(d, None).unwrap_err().to_string();
        assert!(e.contains("had not written who it is 500 ms later"), "{e}");
    }
}
