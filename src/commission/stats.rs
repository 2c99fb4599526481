//! Running statistics of one signal over one step of a commissioning procedure: how many
//! samples, their mean and spread (Welford's update, so a long capture loses no precision), and
//! the lowest and highest value seen.

/// The samples of one signal over one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    count: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl Stats {
    /// Takes one sample; a value that is not finite is not a reading and is left out.
    pub fn push(&mut self, value: f64) {
        if !value.is_finite() {
            return;
        }
        if self.count == 0 {
            (self.min, self.max) = (value, value);
        }
        self.count += 1;
        let delta = value - self.mean;
        self.mean += delta / self.count as f64;
        self.m2 += delta * (value - self.mean);
        self.min = self.min.min(value);
        self.max = self.max.max(value);
    }

    /// The samples taken.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Their mean (0 before the first).
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Their standard deviation (population; 0 for fewer than two).
    pub fn std_dev(&self) -> f64 {
        if self.count < 2 { 0.0 } else { (self.m2 / self.count as f64).sqrt() }
    }

    /// The lowest sample (0 before the first).
    pub fn min(&self) -> f64 {
        self.min
    }

    /// The highest sample (0 before the first).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Highest minus lowest: how far the signal moved over the step.
    pub fn peak_to_peak(&self) -> f64 {
        self.max - self.min
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_spread_and_extremes_of_a_few_samples() {
        let mut stats = Stats::default();
        for value in [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0, f64::NAN, f64::INFINITY] {
            stats.push(value);
        }
        assert_eq!(stats.count(), 8);
        assert_eq!(stats.mean(), 5.0);
        assert_eq!(stats.std_dev(), 2.0);
        assert_eq!((stats.min(), stats.max(), stats.peak_to_peak()), (2.0, 9.0, 7.0));
    }

    #[test]
    fn a_long_capture_about_a_large_value_keeps_its_spread() {
        let mut stats = Stats::default();
        for i in 0..100_000 {
            stats.push(1e9 + f64::from(i % 2));
        }
        assert!((stats.std_dev() - 0.5).abs() < 1e-6, "{}", stats.std_dev());
        assert_eq!(Stats::default().std_dev(), 0.0);
    }
}
