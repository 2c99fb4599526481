//! The process's Linux capabilities, as `/proc/self/status` reports its effective set: what a
//! link change (CAP_NET_ADMIN) and a real-time cycle (CAP_IPC_LOCK, CAP_SYS_NICE) each ask
//! before trying, so that a refusal names what is missing instead of the kernel's bare EPERM.

/// CAP_NET_ADMIN (`linux/capability.h`): every link change needs it (root holds it).
pub const CAP_NET_ADMIN: u32 = 12;
/// CAP_IPC_LOCK: locking more memory than RLIMIT_MEMLOCK allows.
pub const CAP_IPC_LOCK: u32 = 14;
/// CAP_SYS_NICE: real-time scheduling beyond RLIMIT_RTPRIO.
pub const CAP_SYS_NICE: u32 = 23;

/// Whether the process's effective capability set holds capability number `bit`.
pub fn holds(bit: u32) -> bool {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else { return false };
    effective_set_holds(&status, bit)
}

/// Whether the `CapEff:` line of a `/proc/PID/status` text holds capability `bit`.
fn effective_set_holds(status: &str, bit: u32) -> bool {
    status
        .lines()
        .find_map(|line| line.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|caps| bit < 64 && caps & (1 << bit) != 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_effective_set_is_read_bit_by_bit() {
        let status = "Name:\thilbridge\nCapInh:\t0000000000000000\nCapEff:\t0000000000801000\n";
        assert!(effective_set_holds(status, CAP_NET_ADMIN));
        assert!(effective_set_holds(status, CAP_SYS_NICE));
        assert!(!effective_set_holds(status, CAP_IPC_LOCK));
        assert!(!effective_set_holds("Name:\tx\n", CAP_NET_ADMIN), "no CapEff line: not held");
        assert!(!effective_set_holds(status, 64), "a bit past the set is not held");
    }
}
