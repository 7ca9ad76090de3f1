//! What every binary of the stack shares (`planner`, `sensor-sim`, `viewer-bridge`, `launch`),
//! so that each says things the same way:
//!
//! - [`init_logging`]: `tracing` to stderr, filtered by `RUST_LOG`, one line per event
//!   (`error: ...`, `warning: ...`); a process started by `launch` writes stderr to its `.log`
//!   file in the run folder.
//! - [`BadInput`] and [`exit_code`]: one error type for bad input and one mapping of a
//!   binary's result to its exit code: **0** success (the goal reached), **1** any other
//!   outcome, **2** bad input, **3** any other failure.
//! - [`Heartbeat`]: a process's sign of life for `launch`.

use std::fmt;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use planner::Outcome;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;

/// Exit code: the goal was reached (or the command did its work).
pub const EXIT_SUCCESS: u8 = 0;
/// Exit code: the run ended with another outcome.
pub const EXIT_OUTCOME: u8 = 1;
/// Exit code: bad input (a file, a flag, a parameter), reported once naming the file, the
/// field and the rule.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: anything else failed (I/O, the bus).
pub const EXIT_FAILURE: u8 = 3;

/// Bad input: the message names the file (or flag), the field and the rule. Exit code 2.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// A [`BadInput`] as an `anyhow` error.
pub fn bad(message: impl Into<String>) -> anyhow::Error {
    BadInput(message.into()).into()
}

/// The exit code of a run's outcome: 0 reached, 1 otherwise.
pub fn outcome_code(outcome: Outcome) -> ExitCode {
    if outcome == Outcome::Reached {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_OUTCOME)
    }
}

/// The exit code of a binary's result; an error is logged once, with its chain of causes.
pub fn exit_code(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            tracing::error!("{e:#}");
            if e.chain().any(|c| c.is::<BadInput>()) {
                ExitCode::from(EXIT_BAD_INPUT)
            } else {
                ExitCode::from(EXIT_FAILURE)
            }
        }
    }
}

/// The default filter when `RUST_LOG` is not set: this project's crates at `info`, the rest
/// (iceoryx2, Rerun) at `warn`.
pub const DEFAULT_FILTER: &str = "warn,planner=info,planner_app=info,planner_bus=info,planner_record=info,sensor_sim=info,viewer_bridge=info,launch=info";

/// Sets up `tracing` for a binary: to stderr, `RUST_LOG` or [`DEFAULT_FILTER`]. Call once, first
/// thing in `main`.
pub fn init_logging() {
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(DEFAULT_FILTER));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .event_format(Plain)
        .try_init();
}

/// One line per event: `error: ...`, `warning: ...`, `info: ...` (and the target at debug and
/// trace), the way command-line tools report.
struct Plain;

impl<S, N> FormatEvent<S, N> for Plain
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        let meta = event.metadata();
        match *meta.level() {
            Level::ERROR => write!(writer, "error: ")?,
            Level::WARN => write!(writer, "warning: ")?,
            Level::INFO => write!(writer, "info: ")?,
            Level::DEBUG => write!(writer, "debug {}: ", meta.target())?,
            Level::TRACE => write!(writer, "trace {}: ", meta.target())?,
        }
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

/// A process's sign of life for `launch`: `<run dir>/<name>.alive`, rewritten at most once a
/// second from the process's loop, so a hung process (stopped, deadlocked) stops beating.
#[derive(Debug)]
pub struct Heartbeat {
    path: PathBuf,
    last: Option<Instant>,
}

impl Heartbeat {
    /// The heartbeat file of process `name` in `run_dir`.
    pub fn new(run_dir: &Path, name: &str) -> Heartbeat {
        Heartbeat {
            path: Heartbeat::path(run_dir, name),
            last: None,
        }
    }

    /// Where process `name` beats.
    pub fn path(run_dir: &Path, name: &str) -> PathBuf {
        run_dir.join(format!("{name}.alive"))
    }

    /// Beats if a second has passed since the last beat (I/O errors are ignored: a missing
    /// heartbeat is what `launch` acts on).
    pub fn beat(&mut self) {
        self.beat_with(|| "alive".to_string());
    }

    /// Beats like [`Heartbeat::beat`], with a line of progress for `launch` to show
    /// (`sensor-sim`: the sim time and the distance to the goal); `line` is only called when
    /// the beat is due.
    pub fn beat_with(&mut self, line: impl FnOnce() -> String) {
        if self
            .last
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(1))
        {
            let _ = std::fs::write(&self.path, format!("{}\n", line()));
            self.last = Some(Instant::now());
        }
    }

    /// The progress line of a heartbeat file, if it carries one.
    pub fn progress(path: &Path) -> Option<String> {
        let text = std::fs::read_to_string(path).ok()?;
        let line = text.lines().next()?.trim();
        (line != "alive" && !line.is_empty()).then(|| line.to_string())
    }
}

/// Whether an executable of this name is on PATH (to say how to get the viewer when not).
pub fn on_path(name: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(name).is_file()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_follow_the_error() {
        let ok: anyhow::Result<ExitCode> = Ok(ExitCode::SUCCESS);
        assert_eq!(exit_code(ok), ExitCode::SUCCESS);
        assert_eq!(
            exit_code(Err(bad("f.toml: `x`: must be > 0"))),
            ExitCode::from(2)
        );
        let wrapped = Err(bad("inner").context("while loading"));
        assert_eq!(exit_code(wrapped), ExitCode::from(2));
        assert_eq!(exit_code(Err(anyhow::anyhow!("disk"))), ExitCode::from(3));
        assert_eq!(outcome_code(Outcome::Reached), ExitCode::SUCCESS);
        assert_eq!(outcome_code(Outcome::Timeout), ExitCode::from(1));
    }
}
