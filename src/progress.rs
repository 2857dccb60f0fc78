//! A progress line per stage on stderr, for the command line: shown only when stderr is a
//! terminal and the run has lasted [`PROGRESS_DELAY`], so quick runs and pipes stay silent.

use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::options::ProgressHook;
use crate::pipeline::Stage;

/// How long a run goes before its progress appears.
pub const PROGRESS_DELAY: Duration = Duration::from_secs(1);

/// Progress lines of one run; does nothing when disabled.
pub struct Progress {
    inner: Option<Arc<Inner>>,
}

struct Inner {
    lines: MultiProgress,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    /// True once the delay has passed: lines are drawn from then on.
    shown: bool,
    done: bool,
    /// Steps that ended, with how long they took.
    finished: Vec<(String, Duration)>,
    /// The running step: label, start, and its line once shown.
    current: Option<(String, Instant, Option<ProgressBar>)>,
}

impl Progress {
    /// Starts the clock; `wanted` false (`--quiet`) or a stderr that is not a terminal gives a
    /// silent progress.
    pub fn start(wanted: bool) -> Progress {
        if !(wanted && std::io::stderr().is_terminal()) {
            return Progress { inner: None };
        }
        let inner = Arc::new(Inner {
            lines: MultiProgress::with_draw_target(ProgressDrawTarget::hidden()),
            state: Mutex::new(State::default()),
        });
        let timer = inner.clone();
        std::thread::spawn(move || {
            std::thread::sleep(PROGRESS_DELAY);
            timer.show();
        });
        Progress { inner: Some(inner) }
    }

    /// A hook for [`Options::progress`](crate::Options::progress) that starts a line per
    /// pipeline stage (and repair round).
    pub fn hook(&self) -> Option<ProgressHook> {
        let inner = self.inner.clone()?;
        Some(ProgressHook(Arc::new(move |stage: Stage, round: usize| {
            let label = if round == 0 {
                stage.name().to_string()
            } else {
                format!("{} (repair round {round})", stage.name())
            };
            inner.begin(Some(label));
        })))
    }

    /// Starts a line for a step outside the pipeline (reading, checking, writing).
    pub fn phase(&self, name: &str) {
        if let Some(inner) = &self.inner {
            inner.begin(Some(name.to_string()));
        }
    }

    /// Ends the last line; nothing more is drawn.
    pub fn done(&self) {
        if let Some(inner) = &self.inner {
            inner.begin(None);
            inner.state.lock().unwrap().done = true;
        }
    }
}

impl Inner {
    /// Ends the running step and starts `label`, if any.
    fn begin(&self, label: Option<String>) {
        let mut state = self.state.lock().unwrap();
        if state.done {
            return;
        }
        if let Some((old, start, bar)) = state.current.take() {
            if let Some(bar) = bar {
                bar.finish();
            }
            state.finished.push((old, start.elapsed()));
        }
        if let Some(label) = label {
            let bar = state.shown.then(|| self.line(&label, Duration::ZERO));
            state.current = Some((label, Instant::now(), bar));
        }
    }

    /// Called once the delay has passed: draws the steps so far and the running one.
    fn show(&self) {
        let mut state = self.state.lock().unwrap();
        if state.done {
            return;
        }
        state.shown = true;
        self.lines.set_draw_target(ProgressDrawTarget::stderr());
        for (label, took) in &state.finished {
            self.line(label, *took).finish();
        }
        if let Some((label, start, bar)) = &mut state.current {
            *bar = Some(self.line(label, start.elapsed()));
        }
    }

    /// A spinning line for step `label`, already running for `elapsed`.
    fn line(&self, label: &str, elapsed: Duration) -> ProgressBar {
        let style = ProgressStyle::with_template("{spinner} {msg:<32} {elapsed_precise}")
            .expect("the template is valid")
            .tick_chars("⠋⠙⠹⠸⠼⠴⠦⠧⠇⠏✓");
        let bar = self.lines.add(
            ProgressBar::new_spinner()
                .with_style(style)
                .with_message(label.to_string())
                .with_elapsed(elapsed),
        );
        bar.enable_steady_tick(Duration::from_millis(100));
        bar
    }
}
