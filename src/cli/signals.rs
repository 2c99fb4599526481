//! The stop signals a command that must end cleanly catches (SIGINT, SIGTERM, SIGHUP): each only
//! sets a flag the command's loop reads, so a panel test parks and an emulation stops its
//! devices at the end of a period, never in the middle of one.

use std::sync::atomic::{AtomicI32, Ordering};

/// The signal that asked the command to stop, 0 while none has.
static STOP: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop(signal: libc::c_int) {
    STOP.store(signal, Ordering::Relaxed);
}

/// From now on SIGINT, SIGTERM and SIGHUP set the flag instead of ending the process at once.
pub(super) fn catch_stop_signals() {
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only stores into an atomic, which is async-signal-safe.
        unsafe { libc::signal(signal, on_stop as *const () as libc::sighandler_t) };
    }
}

/// The signal that asked the command to stop, by name.
pub(super) fn stop_signal() -> Option<&'static str> {
    match STOP.load(Ordering::Relaxed) {
        0 => None,
        libc::SIGINT => Some("SIGINT"),
        libc::SIGTERM => Some("SIGTERM"),
        _ => Some("SIGHUP"),
    }
}
