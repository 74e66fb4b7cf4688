//! `hand-daemon watch`: the state records a running daemon publishes in shared memory
//! ([`crate::shm`]), printed as lines or JSON.

#[cfg(feature = "shm")]
use std::time::{Duration, Instant};

#[cfg(feature = "shm")]
use crate::shm::{record_json, record_line, ShmError, StateSubscriber, SubscriberOptions, DEFAULT_SERVICE};
#[cfg(feature = "shm")]
use crate::state_record::StateRecord;

/// `hand-daemon watch` from the command line: `service` defaults to `[shm] service` of
/// `configs/daemon.toml` (if it exists). Prints to stdout; returns nothing more to print.
#[cfg(feature = "shm")]
pub fn cli(service: Option<String>, once: bool, json: bool, timeout_s: Option<f64>) -> crate::Result<String> {
    let service = match service {
        Some(s) => s,
        None => crate::config::DaemonConfig::load_default()?.shm.service,
    };
    let request = WatchRequest {
        service,
        once,
        json,
        timeout_s,
        ..Default::default()
    };
    watch(&request, &mut std::io::stdout().lock())
        .map(|_| String::new())
        .map_err(|e| crate::Error::Shm(e.to_string()))
}

/// Without the `shm` feature there is nothing to watch.
#[cfg(not(feature = "shm"))]
pub fn cli(_: Option<String>, _: bool, _: bool, _: Option<f64>) -> crate::Result<String> {
    Err(crate::Error::NoShm)
}

/// What `hand-daemon watch` was asked to do.
#[cfg(feature = "shm")]
#[derive(Clone, Debug, PartialEq)]
pub struct WatchRequest {
    /// The service name.
    pub service: String,
    /// Exit after the first record.
    pub once: bool,
    /// One JSON object per record instead of human lines.
    pub json: bool,
    /// Stop when no record arrived for this long (s); `None` = wait for ever.
    pub timeout_s: Option<f64>,
    /// Human lines at most this often (s).
    pub line_interval_s: f64,
}

#[cfg(feature = "shm")]
impl Default for WatchRequest {
    fn default() -> Self {
        WatchRequest {
            service: DEFAULT_SERVICE.into(),
            once: false,
            json: false,
            timeout_s: None,
            line_interval_s: 0.2,
        }
    }
}

/// `hand-daemon watch`: prints records from the service to `out` as they arrive (JSON: each
/// record; human: the latest at most every `line_interval_s`). Returns the number of records
/// received; an error when none arrived within the timeout. SIGINT/SIGTERM end it (Ok).
#[cfg(feature = "shm")]
pub fn watch(request: &WatchRequest, out: &mut dyn std::io::Write) -> Result<u64, ShmError> {
    let subscriber = StateSubscriber::open(
        &request.service,
        SubscriberOptions {
            history: 1,
            handle_signals: true,
            ..SubscriberOptions::default()
        },
    )?;
    let io_err = |e: std::io::Error| ShmError(format!("cannot write: {e}"));
    let timeout = request.timeout_s.map(Duration::from_secs_f64);
    let interval = Duration::from_secs_f64(request.line_interval_s.max(0.0));
    let mut received = 0u64;
    let mut last_record = Instant::now();
    let mut last_line: Option<Instant> = None;
    let mut pending: Option<StateRecord> = None;
    loop {
        let mut got = false;
        while let Some(r) = subscriber.try_recv()? {
            got = true;
            received += 1;
            if request.json {
                writeln!(out, "{}", record_json(&r)).map_err(io_err)?;
            } else {
                pending = Some(r);
            }
            if request.once {
                break;
            }
        }
        if got {
            last_record = Instant::now();
        }
        if let Some(r) = pending {
            if request.once || last_line.is_none_or(|t| t.elapsed() >= interval) {
                writeln!(out, "{}", record_line(&r)).map_err(io_err)?;
                last_line = Some(Instant::now());
                pending = None;
            }
        }
        if got {
            out.flush().map_err(io_err)?;
        }
        if request.once && received > 0 {
            return Ok(received);
        }
        if subscriber.termination_requested() {
            return Ok(received);
        }
        if let Some(t) = timeout {
            if last_record.elapsed() >= t {
                if received == 0 {
                    return Err(ShmError(format!(
                        "no state record on '{}' within {:.3} s (is hand-daemon run publishing there?)",
                        request.service,
                        t.as_secs_f64()
                    )));
                }
                if let Some(r) = pending {
                    writeln!(out, "{}", record_line(&r)).map_err(io_err)?;
                }
                return Ok(received);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
