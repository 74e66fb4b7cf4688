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
    /// own policy back. As root it is granted; without the permission both stay normal and
    /// the status says so.
    #[test]
    fn threads_started_in_the_scope_inherit_its_priority() {
        let before = policy_of_current_thread();
        let (child, status) = with_inherited_scheduling(Some(7), None, || std::thread::spawn(policy_of_current_thread).join().unwrap());
        assert_eq!(policy_of_current_thread(), before, "the caller keeps its policy");
        if is_root() {
            assert_eq!(status.fifo_priority, Some(7), "as root SCHED_FIFO is granted: {:?}", status.notes);
        }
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
        if is_root() {
            assert_eq!(status.cpu, Some(last), "as root the pinning is granted: {:?}", status.notes);
        }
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

    fn policy_of_current_thread() -> (i32, i32) {
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: queries of the calling thread.
        unsafe {
            let policy = libc::sched_getscheduler(0);
            libc::sched_getparam(0, &mut param);
            (policy, param.sched_priority)
        }
    }

    /// Locked memory of this process (`VmLck` in /proc/self/status, kB).
    fn locked_kb() -> u64 {
        let status = std::fs::read_to_string("/proc/self/status").unwrap();
        let line = status.lines().find(|l| l.starts_with("VmLck:")).expect("VmLck line");
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    }

    /// The PM QoS CPU latency in force (µs): reading the device gives the current target.
    fn dma_latency_us() -> i32 {
        let bytes = std::fs::read("/dev/cpu_dma_latency").unwrap();
        i32::from_ne_bytes(bytes[..4].try_into().unwrap())
    }

    fn is_root() -> bool {
        // SAFETY: plain query.
        unsafe { libc::geteuid() == 0 }
    }

    /// As root (CI runs as root) every real-time setting takes effect: SCHED_FIFO at the
    /// asked priority and the pinning, seen by the kernel's own queries; `mlockall` (the
    /// process' locked memory becomes non-zero, and zero again on drop) and
    /// `/dev/cpu_dma_latency` = 0 while held. Not as root, the refusals are what
    /// `fallback_when_refused` checks; here only that a grant and a note exclude each other.
    #[test]
    fn as_root_sched_fifo_mlockall_and_dma_latency_take_effect() {
        let cpu = *core_affinity::get_core_ids().unwrap().first().map(|c| &c.id).unwrap();
        let (status, policy, cpus) = std::thread::spawn(move || {
            let status = make_current_thread_realtime(Some(10), Some(cpu));
            let cpus: Vec<usize> = core_affinity::get_core_ids().unwrap().iter().map(|c| c.id).collect();
            (status, policy_of_current_thread(), cpus)
        })
        .join()
        .unwrap();
        if !is_root() {
            eprintln!("not root: SCHED_FIFO {:?}, notes {:?}", status.fifo_priority, status.notes);
            assert_eq!(
                status.fifo_priority.is_some() && status.cpu.is_some(),
                status.notes.is_empty(),
                "{status:?}"
            );
            return;
        }
        assert_eq!(
            status,
            RtStatus {
                fifo_priority: Some(10),
                cpu: Some(cpu),
                notes: vec![]
            }
        );
        assert_eq!(policy, (libc::SCHED_FIFO, 10), "the kernel's view of the thread");
        assert_eq!(cpus, vec![cpu], "the kernel's affinity of the thread");
        let held = LowLatency::request();
        assert!(held.notes.is_empty(), "{:?}", held.notes);
        assert!(locked_kb() > 0, "mlockall: VmLck {} kB", locked_kb());
        assert_eq!(dma_latency_us(), 0, "/dev/cpu_dma_latency while held");
        drop(held);
        assert_eq!(locked_kb(), 0, "munlockall on drop");
    }

    /// Where the settings are refused, the loop runs on with a note for each: checked in a
    /// child process (this test binary again, running this test with
    /// `HAND_DAEMON_REFUSED_CHILD` set) that has no real-time rights — RLIMIT_RTPRIO and
    /// RLIMIT_MEMLOCK 0, and, started as root, switched to `nobody` (which drops every
    /// capability and the right to open the root-only device).
    #[test]
    fn fallback_when_refused() {
        if std::env::var_os("HAND_DAEMON_REFUSED_CHILD").is_some() {
            refused_child();
            println!("refused_child: every refusal noted");
            return;
        }
        use std::os::unix::process::CommandExt;
        let mut child = std::process::Command::new(std::env::current_exe().unwrap());
        child
            .args(["--exact", "rt::tests::fallback_when_refused", "--nocapture", "--test-threads", "1"])
            .env("HAND_DAEMON_REFUSED_CHILD", "1");
        // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            child.pre_exec(|| {
                let zero = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
                for resource in [libc::RLIMIT_RTPRIO, libc::RLIMIT_MEMLOCK] {
                    if libc::setrlimit(resource, &zero) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        let out = child.output().unwrap();
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "{text}");
        assert!(
            text.contains("refused_child: every refusal noted"),
            "the child ran the checks: {text}"
        );
    }

    /// The checks of [`fallback_when_refused`] in its child.
    fn refused_child() {
        if is_root() {
            // SAFETY: plain syscalls; glibc applies them to every thread of the process.
            unsafe {
                assert_eq!(libc::setgid(65534), 0, "setgid: {}", std::io::Error::last_os_error());
                assert_eq!(libc::setuid(65534), 0, "setuid: {}", std::io::Error::last_os_error());
            }
        }
        let before = policy_of_current_thread();
        let status = make_current_thread_realtime(Some(10), None);
        assert_eq!(status.fifo_priority, None, "{status:?}");
        assert!(
            status.notes.iter().any(|n| n.contains("SCHED_FIFO 10 not permitted")),
            "{:?}",
            status.notes
        );
        assert_eq!(policy_of_current_thread(), before, "the thread runs on at its policy");
        let held = LowLatency::request();
        assert_eq!(held.notes.len(), 2, "{:?}", held.notes);
        assert!(held.notes[0].starts_with("mlockall not permitted"), "{:?}", held.notes);
        assert!(held.notes[1].starts_with("/dev/cpu_dma_latency not writable"), "{:?}", held.notes);
        assert_eq!(locked_kb(), 0);
    }
}
