//! Progress of a long stage: on a terminal, a bar (stages with a count) or a spinner
//! (the rest) drawn in place; off a terminal (a log file, a farm, CI), a line every few
//! seconds with the time since the process started, done/total, the stage's elapsed time
//! and an estimate of what is left. `QUAVER_PROGRESS=log` forces lines, `off` silences
//! both; quiet stages show nothing.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// How often a stage logs a line off a terminal.
pub const LOG_EVERY: Duration = Duration::from_secs(5);

/// When the process first showed progress: the clock of every log line.
fn process_start() -> Instant {
    static START: OnceLock<Instant> = OnceLock::new();
    *START.get_or_init(Instant::now)
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    Draw,
    Log,
    Off,
}

fn mode(quiet: bool) -> Mode {
    match std::env::var("QUAVER_PROGRESS").as_deref() {
        _ if quiet => Mode::Off,
        Ok("off") => Mode::Off,
        Ok("log") => Mode::Log,
        Ok("bar") => Mode::Draw,
        _ if std::io::stderr().is_terminal() => Mode::Draw,
        _ => Mode::Log,
    }
}

/// What a logging stage shares with its ticker thread.
struct Shared {
    message: Mutex<String>,
    position: AtomicU64,
    /// 0: no count (a spinner).
    length: u64,
    started: Instant,
    forecast: Mutex<Option<Forecast>>,
}

/// What a stage adds to its lines from the seconds it has left: the whole bake's
/// estimate, say.
pub type Forecast = Box<dyn Fn(f64) -> Option<String> + Send + Sync>;

impl Shared {
    fn line(&self, last: bool) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let message = self.message.lock().map(|m| m.clone()).unwrap_or_default();
        let clock = format!("[{:>7.1} s]", process_start().elapsed().as_secs_f64());
        if last {
            return format!("{clock} {message}: done in {}", duration(elapsed));
        }
        let position = self.position.load(Ordering::Relaxed);
        if self.length == 0 {
            return format!("{clock} {message}: {} so far", duration(elapsed));
        }
        let left = if position > 0 {
            let left_s = elapsed * (self.length - position.min(self.length)) as f64 / position as f64;
            let forecast = self.forecast.lock().ok().and_then(|f| f.as_ref().and_then(|f| f(left_s)));
            format!(", about {} left{}", duration(left_s), forecast.map(|f| format!("; {f}")).unwrap_or_default())
        } else {
            String::new()
        };
        format!("{clock} {message}: {position}/{} ({:.0}%), {}{left}", self.length, 100.0 * position as f64 / self.length.max(1) as f64, duration(elapsed))
    }
}

/// Seconds as people read them: 42 s, 3 min 05 s, 1 h 02 min.
pub(crate) fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// One stage's progress; finishing (or dropping) it ends its line or clears its bar.
pub struct Progress {
    bar: ProgressBar,
    shared: Option<Arc<Shared>>,
    ticker: Mutex<Option<(Sender<()>, JoinHandle<()>)>>,
}

impl Progress {
    fn new(quiet: bool, length: u64, message: &str) -> Progress {
        match mode(quiet) {
            Mode::Off => Progress { bar: ProgressBar::hidden(), shared: None, ticker: Mutex::new(None) },
            Mode::Draw => {
                let bar = if length == 0 {
                    let s = ProgressBar::new_spinner();
                    s.set_style(ProgressStyle::with_template("{spinner} {msg} {elapsed_precise}").unwrap_or_else(|_| ProgressStyle::default_spinner()));
                    s.enable_steady_tick(Duration::from_millis(250));
                    s
                } else {
                    let b = ProgressBar::new(length);
                    b.set_style(
                        ProgressStyle::with_template("{msg:>12} [{bar:30}] {pos}/{len} {elapsed_precise} ETA {eta}")
                            .unwrap_or_else(|_| ProgressStyle::default_bar()),
                    );
                    b
                };
                bar.set_message(message.to_string());
                Progress { bar, shared: None, ticker: Mutex::new(None) }
            }
            Mode::Log => {
                process_start();
                let shared = Arc::new(Shared {
                    message: Mutex::new(message.to_string()),
                    position: AtomicU64::new(0),
                    length,
                    started: Instant::now(),
                    forecast: Mutex::new(None),
                });
                let (stop, stopped) = channel::<()>();
                let ticker = Arc::clone(&shared);
                let say = |line: String| {
                    let _ = writeln!(std::io::stderr().lock(), "{line}");
                };
                // The first line before the stage starts, so it says 0 done.
                say(shared.line(false));
                let handle = std::thread::spawn(move || {
                    while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(LOG_EVERY) {
                        say(ticker.line(false));
                    }
                    say(ticker.line(true));
                });
                Progress { bar: ProgressBar::hidden(), shared: Some(shared), ticker: Mutex::new(Some((stop, handle))) }
            }
        }
    }

    /// Adds `n` done.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        if let Some(shared) = &self.shared {
            shared.position.fetch_add(n, Ordering::Relaxed);
        }
    }

    /// Renames the stage.
    pub fn set_message(&self, message: impl Into<String>) {
        let message = message.into();
        if let Some(shared) = &self.shared {
            if let Ok(mut m) = shared.message.lock() {
                *m = message.clone();
            }
        }
        self.bar.set_message(message);
    }

    /// Adds `forecast`'s words to each line that says what is left (off a terminal).
    pub fn set_forecast(&self, forecast: Forecast) {
        if let Some(shared) = &self.shared {
            if let Ok(mut f) = shared.forecast.lock() {
                *f = Some(forecast);
            }
        }
    }

    /// Ends the stage: clears the bar, or logs its last line (once).
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
        if let Some((stop, handle)) = self.ticker.lock().ok().and_then(|mut t| t.take()) {
            let _ = stop.send(());
            let _ = handle.join();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish_and_clear();
    }
}

/// A stage of `len` steps with a name, its elapsed time and an estimate of what is left.
pub(crate) fn bar(quiet: bool, len: u64, message: &str) -> Progress {
    Progress::new(quiet, len.max(1), message)
}

/// A stage without a count: its name and its elapsed time.
pub(crate) fn spinner(quiet: bool, message: &str) -> Progress {
    Progress::new(quiet, 0, message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_lines_say_done_total_and_what_is_left() {
        let shared = Shared {
            message: Mutex::new("sampling".into()),
            position: AtomicU64::new(25),
            length: 100,
            started: Instant::now() - Duration::from_secs(30),
            forecast: Mutex::new(None),
        };
        let line = shared.line(false);
        assert!(line.ends_with("sampling: 25/100 (25%), 30 s, about 1 min 30 s left"), "{line}");
        *shared.forecast.lock().unwrap() = Some(Box::new(|left_s| Some(format!("whole bake about {} left", duration(2.0 * left_s)))));
        let line = shared.line(false);
        assert!(line.ends_with("about 1 min 30 s left; whole bake about 3 min 00 s left"), "{line}");
        assert!(shared.line(true).ends_with("sampling: done in 30 s"));
        assert_eq!(duration(3725.0), "1 h 02 min");
    }
}
