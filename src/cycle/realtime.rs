//! How the cycle thread asks Linux for its deadlines: a 1 ns timer slack and absolute
//! `clock_nanosleep` wake-ups always; under `--realtime` also SCHED_FIFO at a priority (this thread
//! only: the cold side's threads stay under the default scheduler), a CPU of its own if asked,
//! every page of the process locked in memory and the cycle's stack faulted in before START.
//! Nothing here falls back silently: what the kernel refuses is an error naming the limit and
//! the fix.

use std::time::Instant;

use crate::capabilities::{self, CAP_IPC_LOCK, CAP_SYS_NICE};

/// The SCHED_FIFO priorities a cycle may ask for.
pub const PRIORITY_RANGE: std::ops::RangeInclusive<i32> = 1..=99;

/// The priority `--realtime` runs at unless told.
pub const DEFAULT_PRIORITY: i32 = 50;

/// Stack touched before START, so that the deepest cycle never page-faults, bytes.
const PREFAULT_STACK_BYTES: usize = 256 * 1024;

/// A real-time cycle, as asked on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RealtimeRequest {
    /// SCHED_FIFO priority, within [`PRIORITY_RANGE`].
    pub priority: i32,
    /// The CPU the cycle thread is pinned to, if any.
    pub cpu: Option<usize>,
}

impl std::fmt::Display for RealtimeRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SCHED_FIFO {}", self.priority)?;
        match self.cpu {
            Some(cpu) => write!(f, " on cpu {cpu}"),
            None => Ok(()),
        }
    }
}

/// What the kernel refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RealtimeError {
    /// The priority is outside [`PRIORITY_RANGE`].
    Priority(i32),
    /// The CPU is not one this process may run on.
    NoSuchCpu {
        /// The CPU asked for.
        cpu: usize,
        /// The CPUs allowed.
        allowed: Vec<usize>,
    },
    /// `sched_setscheduler(SCHED_FIFO)` failed.
    Scheduler {
        /// The priority asked for.
        priority: i32,
        /// The kernel's errno.
        errno: i32,
        /// RLIMIT_RTPRIO's soft limit.
        rtprio_limit: u64,
        /// The process holds CAP_SYS_NICE.
        cap_sys_nice: bool,
    },
    /// `sched_setaffinity` failed.
    Affinity {
        /// The CPU asked for.
        cpu: usize,
        /// The kernel's errno.
        errno: i32,
    },
    /// `mlockall` failed.
    MemoryLock {
        /// The kernel's errno.
        errno: i32,
        /// RLIMIT_MEMLOCK's soft limit, bytes (`u64::MAX`: unlimited).
        memlock_limit: u64,
        /// The process holds CAP_IPC_LOCK.
        cap_ipc_lock: bool,
    },
}

fn errno_text(errno: i32) -> String {
    std::io::Error::from_raw_os_error(errno).to_string().to_lowercase()
}

fn limit_text(limit: u64) -> String {
    if limit == libc::RLIM_INFINITY { "unlimited".into() } else { limit.to_string() }
}

impl std::fmt::Display for RealtimeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RealtimeError::Priority(p) => {
                write!(
                    f,
                    "--priority {p} is outside 1..=99 (hint: 50 leaves room above for the CAN interrupts' threads)"
                )
            }
            RealtimeError::NoSuchCpu { cpu, allowed } => write!(
                f,
                "--cpu {cpu}: this process may run on cpus {allowed:?} only (hint: see `nproc` and the service's CPUAffinity)"
            ),
            RealtimeError::Scheduler { priority, errno, rtprio_limit, cap_sys_nice } => write!(
                f,
                "cannot run the cycle under SCHED_FIFO priority {priority}: {} (RLIMIT_RTPRIO is {}, CAP_SYS_NICE {}) (hint: run as the systemd unit in deploy/ does, with AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK, or raise `rtprio` to {priority} for this user in /etc/security/limits.conf, or `setcap cap_sys_nice,cap_ipc_lock+ep` the binary)",
                errno_text(*errno),
                limit_text(*rtprio_limit),
                if *cap_sys_nice { "held" } else { "not held" }
            ),
            RealtimeError::Affinity { cpu, errno } => {
                write!(f, "cannot pin the cycle to cpu {cpu}: {}", errno_text(*errno))
            }
            RealtimeError::MemoryLock { errno, memlock_limit, cap_ipc_lock } => write!(
                f,
                "cannot lock the bridge's memory (mlockall): {} (RLIMIT_MEMLOCK is {} bytes, CAP_IPC_LOCK {}) (hint: LimitMEMLOCK=infinity in the systemd unit, `memlock unlimited` in /etc/security/limits.conf, or CAP_IPC_LOCK)",
                errno_text(*errno),
                limit_text(*memlock_limit),
                if *cap_ipc_lock { "held" } else { "not held" }
            ),
        }
    }
}

impl std::error::Error for RealtimeError {}

fn last_errno() -> i32 {
    std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
}

fn soft_limit(resource: libc::__rlimit_resource_t) -> u64 {
    let mut limit = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: `limit` is a valid, writable rlimit for the duration of the call.
    let read = unsafe { libc::getrlimit(resource, &mut limit) };
    if read == 0 { limit.rlim_cur } else { 0 }
}

/// The CPUs this process may run on.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: an all-zero cpu_set_t is valid; the call writes at most its size.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is writable and its size is passed.
    let read = unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if read != 0 {
        return Vec::new();
    }
    // SAFETY: `set` was filled by the kernel; CPU_ISSET reads within CPU_SETSIZE.
    (0..libc::CPU_SETSIZE as usize).filter(|cpu| unsafe { libc::CPU_ISSET(*cpu, &set) }).collect()
}

/// Checks a request before anything starts: the priority's range and the CPU's existence.
pub fn check(request: &RealtimeRequest) -> Result<(), RealtimeError> {
    if !PRIORITY_RANGE.contains(&request.priority) {
        return Err(RealtimeError::Priority(request.priority));
    }
    match request.cpu {
        Some(cpu) if !allowed_cpus().contains(&cpu) => {
            Err(RealtimeError::NoSuchCpu { cpu, allowed: allowed_cpus() })
        }
        _ => Ok(()),
    }
}

/// Prepares the calling thread (the cycle's) for its deadlines: the 1 ns timer slack always, and
/// under `request` the memory lock, the CPU, SCHED_FIFO and a faulted-in stack, in that order.
pub fn prepare_cycle_thread(request: Option<&RealtimeRequest>) -> Result<(), RealtimeError> {
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument and touches no memory of ours.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    let Some(request) = request else { return Ok(()) };
    check(request)?;
    lock_memory()?;
    if let Some(cpu) = request.cpu {
        pin_to(cpu)?;
    }
    enter_fifo(request.priority)?;
    prefault_stack();
    Ok(())
}

fn lock_memory() -> Result<(), RealtimeError> {
    // SAFETY: mlockall takes flags only.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        return Ok(());
    }
    Err(RealtimeError::MemoryLock {
        errno: last_errno(),
        memlock_limit: soft_limit(libc::RLIMIT_MEMLOCK),
        cap_ipc_lock: capabilities::holds(CAP_IPC_LOCK),
    })
}

fn pin_to(cpu: usize) -> Result<(), RealtimeError> {
    // SAFETY: an all-zero cpu_set_t is valid; CPU_SET writes within it (cpu was checked to be
    // below CPU_SETSIZE by `check`).
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    unsafe { libc::CPU_SET(cpu, &mut set) };
    // SAFETY: `set` is a valid cpu_set_t of the size passed; pid 0 is the calling thread.
    if unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) } == 0 {
        return Ok(());
    }
    Err(RealtimeError::Affinity { cpu, errno: last_errno() })
}

fn enter_fifo(priority: i32) -> Result<(), RealtimeError> {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: `param` is valid for the call; pid 0 is the calling thread only.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        return Ok(());
    }
    Err(RealtimeError::Scheduler {
        priority,
        errno: last_errno(),
        rtprio_limit: soft_limit(libc::RLIMIT_RTPRIO),
        cap_sys_nice: capabilities::holds(CAP_SYS_NICE),
    })
}

/// Writes a stack frame of [`PREFAULT_STACK_BYTES`], so that its pages are resident (and, with
/// the memory locked, stay so) before the first cycle runs.
#[inline(never)]
fn prefault_stack() {
    let mut page = [0u8; PREFAULT_STACK_BYTES];
    for byte in page.iter_mut().step_by(4096) {
        *byte = 1;
    }
    std::hint::black_box(&page);
}

/// Whether the calling thread runs under SCHED_FIFO now.
pub fn runs_fifo() -> bool {
    // SAFETY: sched_getscheduler takes a pid only; 0 is the calling thread.
    unsafe { libc::sched_getscheduler(0) == libc::SCHED_FIFO }
}

/// Sleeps to absolute instants of the monotonic clock (the clock `Instant` reads on Linux):
/// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`, so a wake-up is never later by the time
/// it took to compute how long to sleep, and an interrupted sleep resumes to the same instant.
#[derive(Clone, Copy, Debug)]
pub struct AbsoluteSleeper {
    origin: Instant,
    origin_ns: u128,
}

impl Default for AbsoluteSleeper {
    fn default() -> Self {
        AbsoluteSleeper::new()
    }
}

impl AbsoluteSleeper {
    /// A sleeper whose instants are read against the monotonic clock now.
    pub fn new() -> AbsoluteSleeper {
        let mut now = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        let origin = Instant::now();
        // SAFETY: `now` is a valid, writable timespec.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
        let origin_ns = now.tv_sec as u128 * 1_000_000_000 + now.tv_nsec as u128;
        AbsoluteSleeper { origin, origin_ns }
    }

    /// Sleeps until `deadline` (at once if it has passed).
    pub fn sleep_until(&self, deadline: Instant) {
        let ns = self.origin_ns + deadline.saturating_duration_since(self.origin).as_nanos();
        let at = libc::timespec {
            tv_sec: (ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `at` is a valid timespec; no remainder is asked for (absolute sleep).
            let result = unsafe {
                libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &at, std::ptr::null_mut())
            };
            if result != libc::EINTR {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn an_absolute_sleep_wakes_at_its_instant_never_before() {
        let sleeper = AbsoluteSleeper::new();
        for ms in [1u64, 3, 7] {
            let deadline = Instant::now() + Duration::from_millis(ms);
            sleeper.sleep_until(deadline);
            assert!(Instant::now() >= deadline);
        }
        let past = Instant::now() - Duration::from_millis(5);
        let before = Instant::now();
        sleeper.sleep_until(past);
        assert!(before.elapsed() < Duration::from_millis(5));
    }

    #[test]
    fn a_priority_outside_1_to_99_or_a_cpu_not_allowed_is_refused_before_anything_changes() {
        let refused = check(&RealtimeRequest { priority: 0, cpu: None }).unwrap_err();
        assert_eq!(refused, RealtimeError::Priority(0));
        assert!(refused.to_string().contains("outside 1..=99"));
        let cpu = 100_000;
        let refused = check(&RealtimeRequest { priority: 50, cpu: Some(cpu) }).unwrap_err();
        assert!(matches!(refused, RealtimeError::NoSuchCpu { cpu: 100_000, .. }), "{refused}");
        assert!(!allowed_cpus().is_empty());
    }

    #[test]
    fn a_refused_scheduler_names_the_limit_the_capability_and_the_fix() {
        let text = RealtimeError::Scheduler {
            priority: 50,
            errno: libc::EPERM,
            rtprio_limit: 0,
            cap_sys_nice: false,
        }
        .to_string();
        assert!(
            text.starts_with("cannot run the cycle under SCHED_FIFO priority 50: operation not permitted"),
            "{text}"
        );
        assert!(text.contains("RLIMIT_RTPRIO is 0, CAP_SYS_NICE not held"), "{text}");
        assert!(text.contains("AmbientCapabilities=CAP_SYS_NICE"), "{text}");
        let text =
            RealtimeError::MemoryLock { errno: libc::ENOMEM, memlock_limit: 65536, cap_ipc_lock: false }
                .to_string();
        assert!(text.contains("RLIMIT_MEMLOCK is 65536 bytes"), "{text}");
        assert!(text.contains("LimitMEMLOCK=infinity"), "{text}");
    }
}
