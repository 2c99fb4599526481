//! The ocean the instructor sets: a mean current and, over it, the seeded turbulence of
//! [`crate::dynamics::turbulence`]. The bridge asks it for the current of each step it runs the
//! vehicle; the gusts advance with those steps only, so a replay that applies the same
//! commands at the same cycles meets the same gusts bit for bit.

use crate::dynamics::Current;
use crate::dynamics::turbulence::{Turbulence, TurbulenceSettings};

/// The instructor's ocean.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ocean {
    mean: Option<Current>,
    turbulence: Option<Turbulence>,
}

impl Ocean {
    /// Sets or clears the mean current.
    pub fn set_current(&mut self, current: Option<Current>) {
        self.mean = current;
    }

    /// Sets turbulence (its gusts start calm) or clears it.
    pub fn set_turbulence(&mut self, settings: Option<TurbulenceSettings>) {
        self.turbulence = settings.map(Turbulence::new);
    }

    /// The turbulence's settings, if it blows.
    pub fn turbulence(&self) -> Option<TurbulenceSettings> {
        self.turbulence.map(|t| t.settings())
    }

    /// The current for a step of `dt` seconds: the mean (none: still water) plus the gusts
    /// advanced by `dt`; `None` when the instructor has set neither (the console's or the
    /// profile's current holds).
    pub fn current_for_step(&mut self, dt: f64) -> Option<Current> {
        let Some(turbulence) = self.turbulence.as_mut() else { return self.mean };
        let gust = turbulence.step(dt);
        let mean = self.mean.map_or([0.0; 3], |c| c.ned_m_s);
        Some(Current { ned_m_s: [mean[0] + gust[0], mean[1] + gust[1], mean[2] + gust[2]] })
    }
}
