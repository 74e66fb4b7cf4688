//! Real-time plumbing: the monotonic clock, absolute-deadline sleeping, SCHED_FIFO and CPU
//! pinning with a graceful fallback.

use std::sync::OnceLock;

/// `CLOCK_MONOTONIC` in nanoseconds.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid timespec to write to.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn epoch_ns() -> u64 {
    static EPOCH: OnceLock<u64> = OnceLock::new();
    *EPOCH.get_or_init(monotonic_ns)
}

/// Nanoseconds since the process epoch (the first call of any clock function here).
pub fn now_ns() -> u64 {
    let e = epoch_ns();
    monotonic_ns().saturating_sub(e)
}

/// Seconds since the process epoch.
pub fn now_s() -> f64 {
    now_ns() as f64 * 1e-9
}

/// Sleeps until `deadline_ns` (process-epoch nanoseconds) with `clock_nanosleep(TIMER_ABSTIME)`:
/// absolute deadlines do not drift, however long the work between them took. Returns at once
/// if the deadline has passed. Allocation-free.
pub fn sleep_until_ns(deadline_ns: u64) {
    let absolute = epoch_ns() + deadline_ns;
    let ts = libc::timespec {
        tv_sec: (absolute / 1_000_000_000) as libc::time_t,
        tv_nsec: (absolute % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; no remainder wanted for TIMER_ABSTIME.
        let r = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if r != libc::EINTR {
            break;
        }
    }
}

/// [`sleep_until_ns`] in seconds.
pub fn sleep_until_s(deadline_s: f64) {
    if deadline_s > 0.0 {
        sleep_until_ns((deadline_s * 1e9) as u64);
    }
}

static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_stop_signal(_: libc::c_int) {
    // Async-signal-safe: an atomic swap, or _exit on the second signal.
    if STOP.swap(true, std::sync::atomic::Ordering::SeqCst) {
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(130) };
    }
}

/// Installs SIGINT and SIGTERM handlers that set the returned flag (a second signal exits at
/// once with status 130). Idempotent.
pub fn install_stop_signals() -> &'static std::sync::atomic::AtomicBool {
    static INSTALLED: OnceLock<()> = OnceLock::new();
    INSTALLED.get_or_init(|| {
        // SIGHUP: the terminal went away; the run ends as on SIGINT (hold, flush, summary),
        // not killed mid-tick with the recording unfinished.
        for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction with a plain handler and an empty mask is valid.
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_stop_signal as *const () as libc::sighandler_t;
                libc::sigemptyset(&mut action.sa_mask);
                libc::sigaction(signal, &action, std::ptr::null_mut());
            }
        }
    });
    &STOP
}

/// Process-wide low-latency settings, held while the value lives: all memory locked
/// (`mlockall`, no page faults in the loop) and `/dev/cpu_dma_latency` = 0 (no deep CPU idle
/// states, so a sleeping control thread wakes fast). Each is skipped with a note when not
/// permitted.
pub struct LowLatency {
    _dma_latency: Option<std::fs::File>,
    /// What was granted or not.
    pub notes: Vec<String>,
}

impl LowLatency {
    /// Asks for both.
    pub fn request() -> Self {
        let mut notes = Vec::new();
        // SAFETY: plain syscall.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            notes.push(format!(
                "mlockall not permitted ({}): memory not locked",
                std::io::Error::last_os_error()
            ));
        }
        let dma = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/cpu_dma_latency")
            .and_then(|mut f| {
                use std::io::Write;
                f.write_all(&0i32.to_ne_bytes())?;
                Ok(f)
            });
        let dma = match dma {
            Ok(f) => Some(f),
            Err(e) => {
                notes.push(format!("/dev/cpu_dma_latency not writable ({e}): CPU idle states left alone"));
                None
            }
        };
        LowLatency { _dma_latency: dma, notes }
    }
}

impl Drop for LowLatency {
    fn drop(&mut self) {
        // SAFETY: plain syscall.
        unsafe { libc::munlockall() };
    }
}

/// Sleeps until `deadline_ns` like [`sleep_until_ns`], but wakes `spin_ns` early and spins the
/// rest (trades a little CPU for a tighter wake-up). Allocation-free.
pub fn sleep_until_ns_spin(deadline_ns: u64, spin_ns: u64) {
    if spin_ns == 0 {
        return sleep_until_ns(deadline_ns);
    }
    sleep_until_ns(deadline_ns.saturating_sub(spin_ns));
    while now_ns() < deadline_ns {
        std::hint::spin_loop();
    }
}

/// What the control thread got of what it asked for.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RtStatus {
    /// SCHED_FIFO priority in force, if granted.
    pub fifo_priority: Option<u8>,
    /// CPU the thread is pinned to, if granted.
    pub cpu: Option<usize>,
    /// Why a request was not granted (empty when everything was).
    pub notes: Vec<String>,
}

/// Asks for SCHED_FIFO at `priority` (1–99; `None` = leave the policy alone) and pinning to
/// `cpu` (`None` = no pinning) for the calling thread. Never fails: what was not permitted is
/// reported in [`RtStatus::notes`] and the thread runs on as it was.
pub fn make_current_thread_realtime(priority: Option<u8>, cpu: Option<usize>) -> RtStatus {
    let mut status = RtStatus::default();
    // 1 ns timer slack (the default 50 µs would delay every wake-up of a non-RT thread).
    // SAFETY: plain prctl on the calling thread.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    if let Some(p) = priority {
        use thread_priority::{
            set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
            ThreadSchedulePolicy,
        };
        match ThreadPriorityValue::try_from(p.clamp(1, 99)) {
            Ok(value) => match set_thread_priority_and_policy(
                thread_native_id(),
                ThreadPriority::Crossplatform(value),
                ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
            ) {
                Ok(()) => status.fifo_priority = Some(p),
                Err(e) => status
                    .notes
                    .push(format!("SCHED_FIFO {p} not permitted ({e:?}): running at normal priority")),
            },
            Err(e) => status.notes.push(format!("SCHED_FIFO priority {p}: {e}")),
        }
    }
    if let Some(c) = cpu {
        let available = core_affinity::get_core_ids().unwrap_or_default();
        match available.iter().find(|id| id.id == c) {
            Some(id) if core_affinity::set_for_current(*id) => status.cpu = Some(c),
            Some(_) => status.notes.push(format!("pinning to CPU {c} not permitted: not pinned")),
            None => status.notes.push(format!(
                "CPU {c} not available (have {:?}): not pinned",
                available.iter().map(|i| i.id).collect::<Vec<_>>()
            )),
        }
    }
    status
}

/// Runs `f` with the calling thread at SCHED_FIFO `priority` and pinned to `cpu`, then puts
/// the thread's previous policy and CPU set back: the threads `f` starts inherit both (Linux
/// threads inherit their creator's policy and affinity), the caller does not keep them. Used
/// to open the DDS participant so that RustDDS's event-loop and discovery threads run
/// real-time, next to the I/O thread. `None` (either), or not permitted: that part is left
/// alone, and the returned status says why.
pub fn with_inherited_scheduling<T>(priority: Option<u8>, cpu: Option<usize>, f: impl FnOnce() -> T) -> (T, RtStatus) {
    if priority.is_none() && cpu.is_none() {
        return (f(), RtStatus::default());
    }
    let mut previous = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain scheduler queries of the calling thread (pid 0) into valid, owned memory.
    let (previous_policy, previous_cpus, have_cpus) = unsafe {
        let policy = libc::sched_getscheduler(0);
        libc::sched_getparam(0, &mut previous);
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        let ok = libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0;
        (policy, set, ok)
    };
    let status = make_current_thread_realtime(priority, cpu);
    let result = f();
    if status.fifo_priority.is_some() && previous_policy >= 0 {
        // SAFETY: as above; restoring what sched_getscheduler/sched_getparam returned.
        unsafe { libc::sched_setscheduler(0, previous_policy, &previous) };
    }
    if status.cpu.is_some() && have_cpus {
        // SAFETY: restoring the set sched_getaffinity returned, with its own size.
        unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &previous_cpus) };
    }
    (result, status)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A thread started inside the scope runs at the scope's priority; the caller gets its
    /// own policy back. Without the permission both stay normal and the status says so.
    #[test]
    fn threads_started_in_the_scope_inherit_its_priority() {
        fn policy_of_current_thread() -> (i32, i32) {
            let mut param = libc::sched_param { sched_priority: 0 };
            // SAFETY: queries of the calling thread.
            unsafe {
                let policy = libc::sched_getscheduler(0);
                libc::sched_getparam(0, &mut param);
                (policy, param.sched_priority)
            }
        }
        let before = policy_of_current_thread();
        let (child, status) = with_inherited_scheduling(Some(7), None, || std::thread::spawn(policy_of_current_thread).join().unwrap());
        assert_eq!(policy_of_current_thread(), before, "the caller keeps its policy");
        match status.fifo_priority {
            Some(p) => {
                assert_eq!(p, 7);
                assert_eq!(child, (libc::SCHED_FIFO, 7), "the child inherited SCHED_FIFO 7");
            }
            None => {
                assert_eq!(child, before, "not permitted: the child runs as the caller");
                assert!(!status.notes.is_empty(), "and the status says why");
            }
        }
    }

    /// A thread started inside the scope runs on the scope's CPU; the caller gets its CPU set
    /// back. A CPU that is not available is reported and nothing changes.
    #[test]
    fn threads_started_in_the_scope_inherit_its_cpu() {
        fn cpus_of_current_thread() -> Vec<usize> {
            core_affinity::get_core_ids().unwrap_or_default().iter().map(|c| c.id).collect()
        }
        let before = cpus_of_current_thread();
        let last = *before.last().expect("a CPU");
        let (child, status) = with_inherited_scheduling(None, Some(last), || std::thread::spawn(cpus_of_current_thread).join().unwrap());
        assert_eq!(cpus_of_current_thread(), before, "the caller keeps its CPU set");
        match status.cpu {
            Some(c) => {
                assert_eq!(c, last);
                assert_eq!(child, vec![last], "the child inherited the pinning");
            }
            None => assert!(!status.notes.is_empty(), "not permitted: the status says why"),
        }
        let missing = before.iter().max().unwrap() + 1000;
        let (child, status) = with_inherited_scheduling(None, Some(missing), || std::thread::spawn(cpus_of_current_thread).join().unwrap());
        assert_eq!((status.cpu, child), (None, before));
        assert!(
            status.notes[0].contains(&format!("CPU {missing} not available")),
            "{:?}",
            status.notes
        );
    }

    #[test]
    fn absolute_sleep_reaches_the_deadline() {
        let start = now_ns();
        for k in 1..=20u64 {
            sleep_until_ns(start + k * 1_000_000);
            assert!(now_ns() >= start + k * 1_000_000);
        }
        // 20 ms of deadlines: no drift beyond one late wake-up.
        assert!(now_ns() - start < 20_000_000 + 10_000_000);
        sleep_until_ns(0); // the past: returns at once
    }

    #[test]
    fn realtime_request_never_fails() {
        let s = make_current_thread_realtime(None, Some(usize::MAX));
        assert_eq!(s.cpu, None);
        assert!(!s.notes.is_empty());
    }
}
