//! The I/O thread's loop over a [`HandPort`]: joint states in, commands out.

use std::sync::atomic::Ordering;
use std::time::Duration;

use super::Shared;
use crate::io::HandPort;
use crate::rt;

/// The I/O thread's loop: poll the port (joint states → [`Shared::measured`], dropped messages
/// counted), send each new output; after [`Shared::io_stop`] one more pass flushes the last
/// output (the shutdown hold).
pub fn io_loop(port: &mut dyn HandPort, shared: &Shared, poll_timeout: Duration) {
    io_loop_tapped(port, shared, poll_timeout, None)
}

/// [`io_loop`] that also hands each received joint state (with its version, the one the
/// control loop's [`StateRecord::measured_version`](crate::state_record::StateRecord::measured_version) names) and each sent output to `tap` (the
/// recorder; non-blocking, allocation-free: a full tap drops and counts).
pub fn io_loop_tapped(port: &mut dyn HandPort, shared: &Shared, poll_timeout: Duration, tap: Option<&crate::recording::IoTap>) {
    let mut last_sent = 0;
    loop {
        let stopping = shared.io_stop.load(Ordering::Acquire);
        match port.poll(poll_timeout) {
            Some(Ok(state)) => {
                shared.publish_state(state);
                shared.states_received.fetch_add(1, Ordering::Relaxed);
                if let Some(tap) = tap {
                    tap.offer_state(shared.measured.published(), &state);
                }
            }
            Some(Err(f)) => shared.input_faults.count(f),
            None => {}
        }
        if let Some((version, output)) = shared.outputs.read() {
            if version != last_sent {
                port.send(&output);
                if let Some(tap) = tap {
                    tap.offer_output(rt::now_ns(), &output);
                }
                last_sent = version;
                shared.note_sent(output.seq);
            }
        }
        if stopping {
            port.flush();
            break;
        }
    }
}

/// The poll timeout the I/O thread uses for a control period: half a period, within
/// [0.1, 2] ms, so new commands go out promptly.
pub fn poll_timeout(period_s: f64) -> Duration {
    Duration::from_secs_f64((period_s / 2.0).clamp(1e-4, 2e-3))
}
