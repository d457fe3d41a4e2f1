//! Progress of a sweep, one trait for every display: [`TerminalBar`] (an indicatif bar on
//! stderr, the CLI's when stderr is a terminal), [`NoProgress`], and [`FnProgress`] (a callback,
//! e.g. the Python binding's notebook bar).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::sync::Mutex;

/// What a sweep tells its progress display. `start` comes once before the first chunk,
/// `advance` from the engine's worker threads (so `Sync`), `finish` once at the end (`done`:
/// every chunk ran; false on an interruption or error).
pub trait Progress: Sync {
    /// The run integrates `total` lane-steps; `what` says what (lanes, steps, chunks).
    fn start(&self, total: u64, what: &str) {
        let _ = (total, what);
    }
    /// `lane_steps` more done, of `total`.
    fn advance(&self, lane_steps: u64, total: u64);
    /// The run stopped (`done`: completed).
    fn finish(&self, done: bool) {
        let _ = done;
    }
}

/// No display.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn advance(&self, _: u64, _: u64) {}
}

/// A callback with (lane-steps done since the last call, lane-steps this process integrates).
pub struct FnProgress<'a>(pub &'a (dyn Fn(u64, u64) + Sync));

impl Progress for FnProgress<'_> {
    fn advance(&self, lane_steps: u64, total: u64) {
        (self.0)(lane_steps, total)
    }
}

/// The terminal bar on stderr (lane-steps, rate, ETA).
#[derive(Default)]
pub struct TerminalBar(Mutex<Option<ProgressBar>>);

impl TerminalBar {
    /// A bar that draws itself once the run starts.
    pub fn new() -> Self {
        Self::default()
    }

    fn bar(&self) -> Option<ProgressBar> {
        self.0.lock().ok().and_then(|b| b.clone())
    }
}

impl Progress for TerminalBar {
    fn start(&self, total: u64, what: &str) {
        if total == 0 {
            return;
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}%  {steps} lane-steps  {rate}  ETA {eta}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .with_key("steps", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.3e}/{:.3e}", s.pos() as f64, s.len().unwrap_or(0) as f64);
            })
            .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.2e} lane-steps/s", s.per_sec());
            }),
        );
        bar.set_message(what.to_string());
        if let Ok(mut b) = self.0.lock() {
            *b = Some(bar);
        }
    }

    fn advance(&self, lane_steps: u64, _: u64) {
        if let Some(b) = self.bar() {
            b.inc(lane_steps);
        }
    }

    fn finish(&self, done: bool) {
        if let Some(b) = self.0.lock().ok().and_then(|mut b| b.take()) {
            if done {
                b.finish_and_clear();
            } else {
                b.abandon();
            }
        }
    }
}
