//! The station's memory of the last minutes: the vehicle's position, heading and readings
//! sampled from the rig's snapshot a few times a second, kept in a ring of bounded length, so a
//! page loaded mid-session draws its strip chart, plan view and depth profile at once instead
//! of starting empty. It lives on the station's side of the rig link: the cycle neither knows
//! nor waits for it.

use std::collections::VecDeque;

use serde::Serialize;

/// Samples a second.
pub const HISTORY_HZ: f64 = 10.0;

/// How far back the station remembers, s.
pub const HISTORY_S: f64 = 600.0;

/// One moment of the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The cycle it was taken at.
    pub tick: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// North, east and down from the simulation's origin, m.
    pub ned_m: [f64; 3],
    /// Heading, degrees 0..360.
    pub heading_deg: f64,
    /// The vehicle's readings, in the order of the session's `readings`.
    pub readings: Vec<f64>,
}

/// The samples of the last [`HISTORY_S`], oldest first.
#[derive(Debug)]
pub struct History {
    samples: VecDeque<Sample>,
    capacity: usize,
}

/// What `GET /api/history` answers: the samples as columns, oldest first.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct HistoryView {
    /// Each sample's cycle.
    pub tick: Vec<u64>,
    /// Each sample's simulated time, s.
    pub time_s: Vec<f64>,
    /// North, m.
    pub north_m: Vec<f64>,
    /// East, m.
    pub east_m: Vec<f64>,
    /// Depth (down), m.
    pub depth_m: Vec<f64>,
    /// Heading, degrees.
    pub heading_deg: Vec<f64>,
    /// Each sample's readings.
    pub readings: Vec<Vec<f64>>,
}

impl Default for History {
    fn default() -> History {
        History::with_capacity((HISTORY_S * HISTORY_HZ) as usize)
    }
}

impl History {
    /// A history of at most `capacity` samples (at least one).
    pub fn with_capacity(capacity: usize) -> History {
        let capacity = capacity.max(1);
        History { samples: VecDeque::with_capacity(capacity), capacity }
    }

    /// Adds `sample` unless it is of a cycle already kept; a cycle before the newest (a rig
    /// started again) forgets the rest. The oldest goes when the ring is full.
    pub fn push(&mut self, sample: Sample) {
        match self.samples.back() {
            Some(newest) if newest.tick == sample.tick => return,
            Some(newest) if newest.tick > sample.tick => self.samples.clear(),
            _ => {}
        }
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back(sample);
    }

    /// How many samples it holds.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when it holds none.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The samples of the last `seconds` of simulated time before the newest, as columns.
    pub fn view(&self, seconds: f64) -> HistoryView {
        let Some(newest) = self.samples.back() else { return HistoryView::default() };
        let since = newest.time_s - seconds;
        let mut view = HistoryView::default();
        for sample in self.samples.iter().filter(|s| s.time_s >= since) {
            view.tick.push(sample.tick);
            view.time_s.push(sample.time_s);
            view.north_m.push(sample.ned_m[0]);
            view.east_m.push(sample.ned_m[1]);
            view.depth_m.push(sample.ned_m[2]);
            view.heading_deg.push(sample.heading_deg);
            view.readings.push(sample.readings.clone());
        }
        view
    }
}

/// The heading of a yaw, degrees 0..360.
pub fn heading_deg(yaw_rad: f64) -> f64 {
    yaw_rad.to_degrees().rem_euclid(360.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(tick: u64) -> Sample {
        let t = tick as f64 / 100.0;
        Sample { tick, time_s: t, ned_m: [t, -t, 2.0 * t], heading_deg: 10.0, readings: vec![t, 1.0] }
    }

    #[test]
    fn a_full_ring_drops_its_oldest_and_a_cycle_already_kept_is_not_kept_twice() {
        let mut history = History::with_capacity(3);
        for tick in [10, 20, 20, 30, 40] {
            history.push(sample(tick));
        }
        assert_eq!(history.len(), 3);
        assert_eq!(history.view(f64::INFINITY).tick, [20, 30, 40]);
    }

    #[test]
    fn a_rig_started_again_forgets_the_earlier_session() {
        let mut history = History::with_capacity(10);
        for tick in [100, 200, 300, 5] {
            history.push(sample(tick));
        }
        assert_eq!(history.view(f64::INFINITY).tick, [5]);
    }

    #[test]
    fn the_view_holds_the_last_seconds_as_columns() {
        let mut history = History::default();
        assert!(history.is_empty() && history.view(60.0) == HistoryView::default());
        for tick in (0..=1000).step_by(10) {
            history.push(sample(tick));
        }
        let view = history.view(2.0);
        assert_eq!(view.tick.first(), Some(&800));
        assert_eq!(view.tick.last(), Some(&1000));
        assert_eq!(view.time_s.len(), 21);
        assert_eq!((view.north_m[20], view.east_m[20], view.depth_m[20]), (10.0, -10.0, 20.0));
        assert_eq!(view.readings[0], [8.0, 1.0]);
        assert_eq!(view.heading_deg[0], 10.0);
    }

    #[test]
    fn a_yaw_is_a_compass_heading() {
        assert!((heading_deg(-std::f64::consts::FRAC_PI_2) - 270.0).abs() < 1e-12);
        assert!((heading_deg(std::f64::consts::PI * 2.5) - 90.0).abs() < 1e-12);
    }
}
