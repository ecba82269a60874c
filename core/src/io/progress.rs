//! Progress on standard error, one implementation for the runs of `simulate` and the
//! points of `sweep`: on a terminal one line that indicatif rewrites in place (from a
//! first delay on, so that a quick job shows nothing), on a pipe or a file plain lines
//! (a run warned of as long, a sweep), or nothing. What the line says is the caller's.

use std::io::Write as _;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How a job reports its progress on standard error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProgressReport {
    /// Nothing.
    #[default]
    Quiet,
    /// A line rewritten in place (a terminal).
    Terminal,
    /// Plain lines (a pipe or a file).
    Lines,
}

/// When a [`Progress`] shows its line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cadence {
    /// After `first` seconds of wall time, then every `every` seconds.
    Every {
        /// The first delay \[s\].
        first: f64,
        /// Between lines \[s\].
        every: f64,
    },
    /// As a line: at every tenth of `total` (a position of at least k·total/10); on a
    /// terminal as [`Cadence::Every`] of a tenth of a second.
    Tenths {
        /// The position at the end.
        total: f64,
    },
}

/// A job's progress on standard error (see the module documentation).
pub struct Progress {
    report: ProgressReport,
    cadence: Cadence,
    clock: Instant,
    /// Wall time of the last line \[s\].
    shown: f64,
    /// The next tenth a line is due at ([`Cadence::Tenths`]).
    next_tenth: u32,
    /// The terminal's line, from its first showing on.
    bar: Option<ProgressBar>,
}

impl Progress {
    /// The progress of a job starting now.
    pub fn new(report: ProgressReport, cadence: Cadence) -> Progress {
        Progress { report, cadence, clock: Instant::now(), shown: 0.0, next_tenth: 1, bar: None }
    }

    /// Wall time since the start \[s\].
    pub fn elapsed(&self) -> f64 {
        self.clock.elapsed().as_secs_f64()
    }

    /// The job is at `position`: shows `message(wall seconds, tenth)` if a line is due,
    /// `tenth` the last tenth reached in per cent on lines at [`Cadence::Tenths`]
    /// (`None` otherwise).
    pub fn update(&mut self, position: f64, message: impl FnOnce(f64, Option<u32>) -> String) {
        let wall = self.elapsed();
        match (self.report, self.cadence) {
            (ProgressReport::Quiet, _) => {}
            (ProgressReport::Terminal, cadence) => {
                let (first, every) = match cadence {
                    Cadence::Every { first, every } => (first, every),
                    Cadence::Tenths { .. } => (0.1, 0.1),
                };
                if wall >= first && wall - self.shown >= every {
                    self.shown = wall;
                    let bar = self.bar.get_or_insert_with(|| {
                        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
                        bar.set_style(ProgressStyle::with_template("{msg}").expect("a valid template"));
                        bar
                    });
                    bar.set_message(message(wall, None));
                }
            }
            (ProgressReport::Lines, Cadence::Every { first, every }) => {
                if wall >= first && wall - self.shown >= every {
                    self.shown = wall;
                    line(&message(wall, None));
                }
            }
            (ProgressReport::Lines, Cadence::Tenths { total }) => {
                let reached = |tenth: u32| position * 10.0 >= f64::from(tenth) * total;
                if self.next_tenth <= 10 && reached(self.next_tenth) {
                    while self.next_tenth <= 10 && reached(self.next_tenth) {
                        self.next_tenth += 1;
                    }
                    line(&message(wall, Some((self.next_tenth - 1) * 10)));
                }
            }
        }
    }

    /// Ends the job: the terminal's line, if it was shown, says `last` (if given) and
    /// stays, the cursor on the next line.
    pub fn finish(self, last: Option<String>) {
        if let Some(bar) = self.bar {
            if let Some(last) = last {
                bar.set_message(last);
            }
            bar.abandon();
        }
    }

    /// The delay after which a sweep's reporter looks again.
    pub const POLL: Duration = Duration::from_millis(100);
}

/// One line on standard error; a standard error that cannot be written is no reason to
/// stop the job.
fn line(text: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}
