//! Progress of long work on stderr: a bar on a terminal, a plain line every 10 s otherwise,
//! nothing with `--quiet` but the warnings.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use drivesweep_sweep::Progress;

/// The `sweep` program's [`Progress`]: points as a bar (or plain lines when stderr is not a
/// terminal), lines and notes on stderr unless quiet, warnings always.
pub struct Terminal {
    quiet: bool,
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    total: u64,
    done: u64,
    /// Of `done`, the points kept from an earlier run (not simulated, so not in the rate).
    kept: u64,
    start: Instant,
    last: Instant,
}

impl Terminal {
    /// Progress that shows everything, or (`quiet`) only the warnings.
    pub fn new(quiet: bool) -> Self {
        Self {
            quiet,
            bar: None,
            plain: false,
            total: 0,
            done: 0,
            kept: 0,
            start: Instant::now(),
            last: Instant::now(),
        }
    }
}

impl Terminal {
    /// The plain progress line: points done (kept ones included), the rate and the time left
    /// from the points simulated.
    fn print_line(&self) {
        let t = self.start.elapsed().as_secs_f64();
        let simulated = self.done - self.kept;
        let rate = simulated as f64 / t.max(1e-9);
        let eta = (self.total - self.done) as f64 / rate.max(1e-9);
        let (kept, simulated_rate) = if self.kept > 0 {
            (
                format!(", {} kept from an earlier run", self.kept),
                " simulated",
            )
        } else {
            (String::new(), "")
        };
        eprintln!(
            "{}/{} points ({:.1} %{kept}), {:.0} points/s{simulated_rate}, elapsed {:.0} s, ETA {:.0} s",
            self.done,
            self.total,
            100.0 * self.done as f64 / self.total.max(1) as f64,
            rate,
            t,
            eta
        );
    }
}

impl Progress for Terminal {
    fn start(&mut self, total: u64) {
        let quiet = self.quiet;
        let terminal = std::io::stderr().is_terminal();
        self.bar = (!quiet && terminal).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} points  {per_sec}  ETA {eta}  {msg}",
                )
                .expect("static template"),
            );
            b
        });
        self.plain = !quiet && !terminal;
        self.total = total;
        self.done = 0;
        self.kept = 0;
        self.start = Instant::now();
        self.last = Instant::now();
    }

    fn advance(&mut self, n: u64) {
        self.done += n;
        if let Some(b) = &self.bar {
            b.inc(n);
        } else if self.plain
            && (self.last.elapsed() >= Duration::from_secs(10) || self.done == self.total)
        {
            self.last = Instant::now();
            self.print_line();
        }
    }

    fn kept(&mut self, n: u64) {
        self.done += n;
        self.kept += n;
        // the bar and its rate count the points this run simulates
        if let Some(b) = &self.bar {
            b.set_length(self.total - self.kept);
            b.set_message(format!("({} kept from an earlier run)", self.kept));
        } else if self.plain && self.done == self.total {
            self.print_line();
        }
    }

    fn finish(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    fn line(&mut self, text: &str) {
        if !self.quiet {
            eprintln!("{text}");
        }
    }

    fn note(&mut self, text: &str) {
        if !self.quiet {
            eprintln!("note: {text}");
        }
    }

    fn warning(&mut self, text: &str) {
        eprintln!("warning: {text}");
    }
}
