//! Progress of a run on stderr (README "Long runs"): a bar on a terminal; one plain line per tenth of the run
//! otherwise (logs, pipes); nothing with `--quiet`.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Where the run is, as the progress shows it.
pub(super) struct Tick {
    pub time: f64,
    pub done: u64,
    pub failed: usize,
    pub fragments: usize,
}

enum Display {
    Quiet,
    Bar(ProgressBar),
    /// Plain lines; the tenths printed so far.
    Lines(u64),
}

pub(super) struct Progress {
    display: Display,
    /// The run's goal: `Some(steps)` with `--steps`, else the end time.
    steps: Option<u64>,
    end_time: f64,
    particles: usize,
    /// This segment's start (a resumed run counts its speed from the resume).
    started: Instant,
    fraction0: f64,
    done0: u64,
}

/// Bar positions per run.
const BAR_LENGTH: u64 = 1000;

impl Progress {
    /// Progress of a run of `particles` towards `steps` steps or else `end_time`, starting (or resuming) at `at`.
    pub fn start(quiet: bool, particles: usize, steps: Option<u64>, end_time: f64, at: &Tick) -> Progress {
        let mut p = Progress { display: Display::Quiet, steps, end_time, particles, started: Instant::now(), fraction0: 0.0, done0: at.done };
        p.fraction0 = p.fraction(at);
        p.display = if quiet {
            Display::Quiet
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(BAR_LENGTH), ProgressDrawTarget::stderr());
            bar.set_style(ProgressStyle::with_template("{bar:30} {percent:>3}%  {msg}").expect("progress template"));
            Display::Bar(bar)
        } else {
            Display::Lines((p.fraction0 * 10.0).floor() as u64)
        };
        p
    }

    fn fraction(&self, at: &Tick) -> f64 {
        let f = match self.steps {
            Some(n) => at.done as f64 / n as f64,
            None => at.time / self.end_time,
        };
        f.clamp(0.0, 1.0)
    }

    /// The state in words: simulated time of end time, ETA, particle-steps/s, failed particles, fragments.
    fn message(&self, at: &Tick, fraction: f64) -> String {
        let wall = self.started.elapsed().as_secs_f64();
        let eta = if fraction > self.fraction0 {
            let s = wall * (1.0 - fraction) / (fraction - self.fraction0);
            humantime::format_duration(Duration::from_secs(s.round() as u64)).to_string()
        } else {
            "?".to_string()
        };
        let rate = self.particles as f64 * (at.done - self.done0) as f64 / wall.max(1e-9);
        let goal = match self.steps {
            Some(n) => format!("step {} of {n}", at.done),
            None => format!("step {}", at.done),
        };
        format!(
            "t = {:.3} of {:.3} us, {goal}, ETA {eta}, {rate:.3e} particle-steps/s, failed {}, fragments {}",
            at.time * 1e6,
            self.end_time * 1e6,
            at.failed,
            at.fragments
        )
    }

    pub fn update(&mut self, at: &Tick) {
        let fraction = self.fraction(at);
        match self.display {
            Display::Quiet => {}
            Display::Bar(ref bar) => {
                bar.set_position((fraction * BAR_LENGTH as f64).round() as u64);
                bar.set_message(self.message(at, fraction));
            }
            Display::Lines(printed) => {
                let tenth = (fraction * 10.0 + 1e-9).floor() as u64;
                if tenth > printed {
                    self.display = Display::Lines(tenth);
                    eprintln!("  {:3.0}%  {}", 100.0 * fraction, self.message(at, fraction));
                }
            }
        }
    }

    /// Removes the bar (the run's summary line follows on stdout).
    pub fn finish(self) {
        if let Display::Bar(bar) = self.display {
            bar.finish_and_clear();
        }
    }
}
