//! The bound on worker threads every front end applies (`--threads` of the `sweep` program,
//! `threads=` of the Python package): one constant and one check.

use std::fmt::Display;

/// The most worker threads a run, a batch or a benchmark may ask for (4096): more than any
/// machine the engine runs on has cores, and a count far beyond it (a typing mistake such as
/// `10**9`) would spend minutes creating threads before any work.
pub const MAX_THREADS: usize = 4096;

/// The message refusing a thread count `value` (as the caller wrote it): names `threads` and
/// the allowed range 1 to [`MAX_THREADS`].
pub fn threads_refused(value: impl Display) -> String {
    format!(
        "threads: {value} is not allowed (allowed: 1 to {MAX_THREADS}; 1 runs on one thread, \
         no value on every core)"
    )
}

/// `n` worker threads, checked: 1 to [`MAX_THREADS`], else the error of [`threads_refused`].
pub fn check_threads(n: u64) -> Result<usize, String> {
    match usize::try_from(n) {
        Ok(t) if (1..=MAX_THREADS).contains(&t) => Ok(t),
        _ => Err(threads_refused(n)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_counts_from_1_to_4096_are_allowed() {
        assert_eq!(check_threads(1), Ok(1));
        assert_eq!(check_threads(4096), Ok(4096));
        for n in [0, 4097, 1_000_000_000, u64::MAX] {
            let e = check_threads(n).unwrap_err();
            assert!(
                e.starts_with(&format!("threads: {n} is not allowed")) && e.contains("1 to 4096"),
                "{e}"
            );
        }
    }
}
