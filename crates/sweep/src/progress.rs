//! What long work tells whoever started it: how far a sweep is, a line per generation of an
//! optimisation, notes on the input and warnings on the results. The engine never writes to
//! the terminal itself; a front end implements [`Progress`] (the `sweep` program draws a bar
//! and prints the lines on stderr), a test or a notebook can count or ignore.

/// Receiver of a long run's progress (`Send`: a sweep reports from inside its thread pool).
/// Every method does nothing by default.
pub trait Progress: Send {
    /// Work of `total` units begins (the points of a sweep).
    fn start(&mut self, _total: u64) {}
    /// `n` more units are done (points simulated).
    fn advance(&mut self, _n: u64) {}
    /// `n` units were found done by an earlier run (the points of a part `--resume` keeps):
    /// done, but no measure of this run's speed. Counted as [`Progress::advance`] unless a
    /// front end tells them apart.
    fn kept(&mut self, n: u64) {
        self.advance(n);
    }
    /// The work is over.
    fn finish(&mut self) {}
    /// One line of progress, such as a generation of an optimisation.
    fn line(&mut self, _text: &str) {}
    /// A note on the input, such as a key the chosen mode does not use.
    fn note(&mut self, _text: &str) {}
    /// A warning on the results, such as points that did not settle: worth showing even to a
    /// front end that shows no progress.
    fn warning(&mut self, _text: &str) {}
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}
