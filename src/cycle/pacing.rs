//! Pacing: the dedicated thread that runs [`Bridge::step`] at absolute deadlines
//! (start + k·period, so the rate never drifts; slept to with `clock_nanosleep(TIMER_ABSTIME)`),
//! and the statistics it leaves for the cold side.
//!
//! A cycle that finishes after the next deadline is an overrun: it is counted, reported to the
//! next cycle (status frame, ready-simulate light, fault after a streak) and the missed slots are
//! skipped, never caught up in a burst. The statistics are atomics and a fixed histogram:
//! recording a cycle allocates nothing and takes no lock.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use super::bridge::{Bridge, CycleReport};
use super::realtime::AbsoluteSleeper;
use crate::transport::CanTransport;

/// Histogram buckets: 8 per octave from 1 µs to about 1 s.
const BUCKETS: usize = 8 * 20;
const FIRST_NS: f64 = 1000.0;

/// How long a shutdown may take to park before the final frames go out anyway.
pub const SHUTDOWN_LIMIT: Duration = Duration::from_millis(1500);

/// A histogram of durations with 9 % resolution; lock-free to record.
#[derive(Debug)]
pub struct Histogram {
    buckets: [AtomicU64; BUCKETS],
    max_ns: AtomicU64,
    count: AtomicU64,
    total_ns: AtomicU64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            buckets: std::array::from_fn(|_| AtomicU64::new(0)),
            max_ns: AtomicU64::new(0),
            count: AtomicU64::new(0),
            total_ns: AtomicU64::new(0),
        }
    }
}

impl Histogram {
    fn bucket(ns: u64) -> usize {
        let octaves = (ns.max(1) as f64 / FIRST_NS).log2().max(0.0);
        ((octaves * 8.0) as usize).min(BUCKETS - 1)
    }

    /// Counts one duration.
    pub fn record(&self, duration: Duration) {
        let ns = duration.as_nanos().min(u128::from(u64::MAX)) as u64;
        self.buckets[Self::bucket(ns)].fetch_add(1, Ordering::Relaxed);
        self.max_ns.fetch_max(ns, Ordering::Relaxed);
        self.count.fetch_add(1, Ordering::Relaxed);
        self.total_ns.fetch_add(ns, Ordering::Relaxed);
    }

    /// The sum of all recorded durations.
    pub fn total(&self) -> Duration {
        Duration::from_nanos(self.total_ns.load(Ordering::Relaxed))
    }

    /// The duration below which `fraction` of the recorded ones fall (a bucket's upper edge).
    pub fn quantile(&self, fraction: f64) -> Duration {
        let total = self.count.load(Ordering::Relaxed);
        if total == 0 {
            return Duration::ZERO;
        }
        let wanted = (fraction * total as f64).ceil() as u64;
        let mut seen = 0;
        for (i, bucket) in self.buckets.iter().enumerate() {
            seen += bucket.load(Ordering::Relaxed);
            if seen >= wanted {
                let upper = FIRST_NS * 2f64.powf((i + 1) as f64 / 8.0);
                return Duration::from_nanos((upper as u64).min(self.max_ns.load(Ordering::Relaxed)));
            }
        }
        self.max()
    }

    /// The longest recorded duration.
    pub fn max(&self) -> Duration {
        Duration::from_nanos(self.max_ns.load(Ordering::Relaxed))
    }

    /// How many durations were recorded.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }
}

/// What the pacing thread publishes for the live status line.
#[derive(Debug, Default)]
pub struct LiveStats {
    /// Time spent in `step`.
    pub cycle_time: Histogram,
    /// How late each cycle woke after its deadline.
    pub lateness: Histogram,
    /// Cycles run.
    pub cycles: AtomicU64,
    /// Deadline slots skipped after overruns.
    pub skipped_slots: AtomicU64,
}

/// Runs the bridge at `rate_hz` until `stop` is set and the shutdown has parked (or
/// [`SHUTDOWN_LIMIT`] passed); then sends the final frames. `before_cycle` may change the
/// bridge just before each cycle (attach or detach its recorders); `on_cycle` sees every report
/// and the bridge after the cycle.
pub fn run_paced<T: CanTransport>(
    bridge: &mut Bridge<T>,
    rate_hz: f64,
    stop: &AtomicBool,
    stats: &LiveStats,
    mut before_cycle: impl FnMut(&mut Bridge<T>),
    mut on_cycle: impl FnMut(&CycleReport, &Bridge<T>),
) {
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let sleeper = AbsoluteSleeper::new();
    let start = Instant::now();
    let mut slot: u32 = 0;
    let mut overran = false;
    let mut shutdown_since: Option<Instant> = None;
    loop {
        slot += 1;
        let deadline = start + period * slot;
        let now = Instant::now();
        if now < deadline {
            sleeper.sleep_until(deadline);
        }
        let woke = Instant::now();
        stats.lateness.record(woke.saturating_duration_since(deadline));
        if stop.load(Ordering::Relaxed) && shutdown_since.is_none() {
            bridge.begin_shutdown();
            shutdown_since = Some(woke);
        }
        before_cycle(bridge);
        let report = bridge.step(overran);
        let finished = Instant::now();
        stats.cycle_time.record(finished - woke);
        stats.cycles.fetch_add(1, Ordering::Relaxed);
        on_cycle(&report, bridge);
        overran = finished >= deadline + period;
        if overran {
            let behind = ((finished - start).as_secs_f64() / period.as_secs_f64()) as u32;
            stats.skipped_slots.fetch_add(u64::from(behind.saturating_sub(slot)), Ordering::Relaxed);
            slot = behind;
        }
        if let Some(since) = shutdown_since
            && (bridge.shutdown_complete() || woke - since > SHUTDOWN_LIMIT)
        {
            bridge.send_final_frames();
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_fall_within_a_bucket_of_the_truth() {
        let h = Histogram::default();
        for us in 1..=1000u64 {
            h.record(Duration::from_micros(us));
        }
        let p50 = h.quantile(0.5).as_micros() as f64;
        let p99 = h.quantile(0.99).as_micros() as f64;
        assert!((500.0..=550.0).contains(&p50), "{p50}");
        assert!((990.0..=1000.0).contains(&p99), "{p99}");
        assert_eq!(h.max(), Duration::from_micros(1000));
        assert_eq!(h.count(), 1000);
    }
}
