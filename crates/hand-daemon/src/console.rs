//! Lines for the person running the daemon (warnings, command verdicts, the progress line on
//! stderr; the summary on stdout), written so that a dead or stalled output never stops the
//! run.
//!
//! `eprintln!`/`print!` panic when a write fails — a closed pipe (`hand-daemon run … 2>&1 |
//! head -1`), a terminal gone after SIGHUP, a full disk behind `2>log` — and the panic kills
//! the thread that wrote mid-run (the progress line is the main thread's: no final hold, exit
//! 101). A write to a pipe nobody reads blocks, and would hold up whichever thread wrote (the
//! I/O thread logs rejected commands). So [`line()`] only queues the line (bounded, never
//! blocking; a full queue drops it and counts), and one thread, `hand-console`, writes the
//! queue to stderr, counting the lines it could not write. [`flush`] waits (bounded) for the
//! queue to empty at the end of a run; [`lines_lost`] is what the summary reports.

use std::fmt;
use std::io::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Lines queued for stderr at most (a burst of command verdicts; the progress line is one a
/// second).
pub const QUEUE_LINES: usize = 256;

struct Console {
    tx: Option<SyncSender<String>>,
    /// Lines queued and not yet written (or failed).
    pending: &'static AtomicU64,
    /// Lines dropped (queue full) or whose write failed.
    lost: &'static AtomicU64,
}

static CONSOLE: OnceLock<Console> = OnceLock::new();
static PENDING: AtomicU64 = AtomicU64::new(0);
static LOST: AtomicU64 = AtomicU64::new(0);

fn console() -> &'static Console {
    CONSOLE.get_or_init(|| {
        let (tx, rx) = sync_channel::<String>(QUEUE_LINES);
        let spawned = std::thread::Builder::new().name("hand-console".into()).spawn(move || {
            for text in rx {
                if std::io::stderr().lock().write_all(text.as_bytes()).is_err() {
                    LOST.fetch_add(1, Ordering::Relaxed);
                }
                PENDING.fetch_sub(1, Ordering::Release);
            }
        });
        Console {
            // Without the thread (it could not be started) lines are written directly.
            tx: spawned.ok().map(|_| tx),
            pending: &PENDING,
            lost: &LOST,
        }
    })
}

/// Queues `{args}\n` for stderr: never blocks, never panics (a full queue drops the line and
/// counts it).
pub fn line(args: fmt::Arguments) {
    let c = console();
    let text = format!("{args}\n");
    match &c.tx {
        Some(tx) => {
            c.pending.fetch_add(1, Ordering::AcqRel);
            if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = tx.try_send(text) {
                c.pending.fetch_sub(1, Ordering::AcqRel);
                c.lost.fetch_add(1, Ordering::Relaxed);
            }
        }
        None => {
            if std::io::stderr().lock().write_all(text.as_bytes()).is_err() {
                c.lost.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// [`line()`] with the `hand-daemon: ` prefix.
pub fn warn(args: fmt::Arguments) {
    line(format_args!("hand-daemon: {args}"))
}

/// Waits up to `timeout` for the queued lines to be written (or fail); whether they were.
pub fn flush(timeout: Duration) -> bool {
    let c = console();
    let deadline = Instant::now() + timeout;
    while c.pending.load(Ordering::Acquire) > 0 {
        if Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    true
}

/// Lines for stderr dropped (the queue was full) or not written (the write failed) so far,
/// plus those still queued.
pub fn lines_lost() -> u64 {
    let c = console();
    c.lost.load(Ordering::Relaxed) + c.pending.load(Ordering::Acquire)
}

/// Writes `text` to stdout and flushes; a failure (e.g. `EPIPE`) is returned, not panicked on.
pub fn stdout(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_written_and_none_is_lost() {
        let before = lines_lost();
        for i in 0..10 {
            warn(format_args!("console test line {i}"));
        }
        assert!(flush(Duration::from_secs(5)));
        assert_eq!(lines_lost(), before);
    }
}
