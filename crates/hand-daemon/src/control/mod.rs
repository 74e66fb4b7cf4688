//! The control loop and the I/O loop.
//!
//! * [`ControlLoop::run`] is the control thread: absolute deadlines `start + n·period`
//!   (`clock_nanosleep(TIMER_ABSTIME)`, no drift), and per tick [`ControlLoop::tick`]: read the
//!   latest joint state from a [`Latest`](crate::io::Latest) slot, check it, run the controller (solver time
//!   t = n·period from the tick clock, never a wall-clock dt), pass the result through the
//!   [`Supervisor`](crate::safety::Supervisor), and publish an [`Output`](crate::io::Output) into the outbound slot every
//!   `command_decimation` ticks. Nothing here allocates, locks or does I/O after construction
//!   (`tests/no_alloc.rs` counts).
//! * [`io_loop()`] is an I/O thread: `port.poll` → joint-state slot (dropped messages counted in
//!   [`InputFaultCounters`]); a new output → `port.send`.
//!
//! Phases: waiting for the first joint state (nothing is sent) → start-up (the virtual hand is
//! put at the measured posture and moved to the pre-shape along [`StartUp`](crate::safety::StartUp), via
//! [`vm_grasp::Controller::reset_to`]; the first command is the measured posture) → running
//! (the controller steps; controller time counts from the end of the start-up). While the
//! supervisor holds on a stale state or a dropped message, the controller keeps stepping on the
//! last good measurement (its schedule stays on the tick clock) and the hand gets the held
//! command; when the input is good again the commands move on from the held one within the slew
//! limit. A latched stop (energy bound, controller fault) stops the stepping.
//!
//! Run-time commands ([`crate::runtime`], taken between ticks from a lock-free ring, so the
//! tick stays allocation-free): `hold` holds the last safe command ([`fault::COMMANDED_HOLD`](crate::io::fault::COMMANDED_HOLD))
//! and freezes the phase (controller and schedule time stop); `start` resumes it, or starts
//! the grasp from the pre-shape when released / idle; `release` moves the virtual hand back to
//! the pre-shape along a [`StartUp`](crate::safety::StartUp) path from where it is ([`Phase::Releasing`]) and waits
//! there ([`Phase::Idle`]) for `start`; a profile switch swaps the controller in (the old one
//! goes back to the command thread to be dropped) and runs the start-up from the measured
//! posture to the new pre-shape, then the grasp if it was started; an object goes to
//! [`Controller::set_object`](vm_grasp::Controller::set_object). With `[loop] start_on_command` the loop waits at the
//! pre-shape after the start-up for `start`.
//!
//! Files, bottom to top: [`shared`] (what the threads share), [`phase`] (the phase machine's
//! states), [`bits`] (this tick's [`Faults`] and [`Status`], composed into the wire word),
//! [`wait`] (what starts a tick: [`Wait`]), [`control_loop`] ([`ControlLoop`]: the tick as a
//! pipeline, `check_input` → `advance_phase` → `filter` → `publish`, and the thread's loop),
//! [`io_loop()`].

pub mod bits;
pub mod control_loop;
pub mod io_loop;
pub mod phase;
pub mod shared;
pub mod wait;

pub use bits::{Faults, Status};
pub use control_loop::ControlLoop;
pub use io_loop::{io_loop, io_loop_tapped, poll_timeout};
pub use phase::Phase;
pub use shared::{InputFaultCounters, Shared};
pub use wait::Wait;
