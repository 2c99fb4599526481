//! The instructor's turbulence (seed 000: the instructor sets "currents, turbulence"): a
//! seeded, deterministic disturbance of the ocean current, a first-order Gauss–Markov process
//! on each NED axis,
//!
//!   g(t + h) = g(t)·e^(−h/T) + σ·√(1 − e^(−2h/T))·n,   n ~ N(0, 1),
//!
//! whose standard deviation is σ on the horizontal axes and σ/2 vertically (the sea's vertical
//! motion is smaller), and whose correlation time is T. The step is exact for any h, so the
//! statistics do not depend on the cycle rate. The normal deviates come from SplitMix64 and the
//! Box–Muller transform written here, not from a crate, so that a recording made today replays
//! bit for bit after any dependency upgrade. Pure: no clock, no allocation.

/// What the instructor sets.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TurbulenceSettings {
    /// σ of the horizontal gusts, m/s.
    pub intensity_m_s: f64,
    /// T, the gusts' correlation time, s.
    pub time_scale_s: f64,
    /// The seed of the sequence.
    pub seed: u64,
}

/// The gusts of one setting as they evolve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turbulence {
    settings: TurbulenceSettings,
    gust_ned_m_s: [f64; 3],
    random: SplitMix64,
    spare: Option<f64>,
}

impl Turbulence {
    /// Calm gusts (zero) that start to blow from the next step.
    pub fn new(settings: TurbulenceSettings) -> Turbulence {
        Turbulence { settings, gust_ned_m_s: [0.0; 3], random: SplitMix64(settings.seed), spare: None }
    }

    /// Its settings.
    pub fn settings(&self) -> TurbulenceSettings {
        self.settings
    }

    /// The gust now, NED, m/s.
    pub fn gust_ned_m_s(&self) -> [f64; 3] {
        self.gust_ned_m_s
    }

    /// Advances the gusts by `h` seconds and returns them, NED, m/s.
    pub fn step(&mut self, h: f64) -> [f64; 3] {
        let TurbulenceSettings { intensity_m_s, time_scale_s, .. } = self.settings;
        let decay = (-h / time_scale_s).exp();
        let drive = (1.0 - decay * decay).sqrt();
        for (axis, gust) in self.gust_ned_m_s.iter_mut().enumerate() {
            let sigma = if axis == 2 { intensity_m_s / 2.0 } else { intensity_m_s };
            let deviate = match self.spare.take() {
                Some(spare) => spare,
                None => {
                    let (first, second) = self.random.normal_pair();
                    self.spare = Some(second);
                    first
                }
            };
            *gust = *gust * decay + sigma * drive * deviate;
        }
        self.gust_ned_m_s
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a 64-bit generator whose output sequence is fixed by
/// its seed alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform deviate in (0, 1]: the top 53 bits, never zero (Box–Muller takes its log).
    fn unit(&mut self) -> f64 {
        ((self.next() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }

    /// Two independent standard normal deviates (Box–Muller).
    fn normal_pair(&mut self) -> (f64, f64) {
        let radius = (-2.0 * self.unit().ln()).sqrt();
        let (sin, cos) = (std::f64::consts::TAU * self.unit()).sin_cos();
        (radius * cos, radius * sin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETTINGS: TurbulenceSettings =
        TurbulenceSettings { intensity_m_s: 0.2, time_scale_s: 10.0, seed: 7 };

    #[test]
    fn the_same_seed_gives_the_same_gusts_bit_for_bit() {
        let (mut a, mut b) = (Turbulence::new(SETTINGS), Turbulence::new(SETTINGS));
        for _ in 0..10_000 {
            assert_eq!(a.step(0.01), b.step(0.01));
        }
        let mut other = Turbulence::new(TurbulenceSettings { seed: 8, ..SETTINGS });
        assert_ne!(other.step(0.01), Turbulence::new(SETTINGS).step(0.01));
    }

    #[test]
    fn the_gusts_have_the_set_intensity_and_correlation_time() {
        let mut turbulence = Turbulence::new(SETTINGS);
        let (h, steps) = (0.1, 2_000_000);
        let (mut sum_sq, mut sum_lag, mut sum_sq_down) = (0.0, 0.0, 0.0);
        let lag = (SETTINGS.time_scale_s / h) as usize;
        let mut history = vec![0.0; lag];
        for i in 0..steps {
            let [north, _, down] = turbulence.step(h);
            sum_sq += north * north;
            sum_sq_down += down * down;
            sum_lag += north * history[i % lag];
            history[i % lag] = north;
        }
        let sigma = (sum_sq / steps as f64).sqrt();
        assert!((sigma / 0.2 - 1.0).abs() < 0.03, "σ {sigma}");
        assert!(((sum_sq_down / steps as f64).sqrt() / 0.1 - 1.0).abs() < 0.03, "vertical σ/2");
        let correlation = sum_lag / sum_sq;
        assert!((correlation - (-1.0f64).exp()).abs() < 0.03, "correlation at T: {correlation}");
    }

    #[test]
    fn uniform_deviates_never_reach_zero() {
        let mut random = SplitMix64(0);
        assert!((0..100_000).all(|_| {
            let u = random.unit();
            u > 0.0 && u <= 1.0
        }));
    }
}
