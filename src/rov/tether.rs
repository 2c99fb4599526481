//! The SUB 300's tether between its garage and the ROV, as seed 002's simulator models it
//! (module 5, the quasi-static model): a parabola through both ends, of the tether's length, in
//! the plane of the chord and the load on the tether (its drag in the flow relative to the
//! water, plus its weight in water); the dynamics are a series of static shapes.
//!
//! With chord c (garage → ROV), length L ≥ c, the sag of a shallow parabola of that arc length
//! is f = √(3c(L − c)/8), from L ≈ c + 8f²/(3c). A load w per metre across the chord gives the
//! ends a tension with a component H = w c²/(8f) along the chord and V = w c/2 across it, towards
//! the side the tether bows to. A tether pulled taut (c > L) acts as a spring of `stiffness_n_m`
//! along the chord.

use nalgebra::Vector3;

/// The tether's properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tether {
    /// Length paid out, m.
    pub length_m: f64,
    /// Diameter, m.
    pub diameter_m: f64,
    /// Drag coefficient of the cable across the flow.
    pub drag_coefficient: f64,
    /// Weight in water per metre, N/m (positive sinks).
    pub weight_in_water_n_m: f64,
    /// Axial stiffness once taut, N/m.
    pub stiffness_n_m: f64,
    /// Water density, kg/m³.
    pub density_kg_m3: f64,
}

/// The smallest sag, m, below which the tether is treated as straight.
const MIN_SAG_M: f64 = 1e-3;

impl Tether {
    /// The force the tether puts on the ROV (NED, N) with the garage at `garage`, the ROV at
    /// `rov` (NED, m) and the water moving at `flow` relative to the tether (NED, m/s; the
    /// current minus the tether's own motion, taken as the mean of its ends').
    pub fn force_on_rov(
        &self,
        garage: &Vector3<f64>,
        rov: &Vector3<f64>,
        flow: &Vector3<f64>,
    ) -> Vector3<f64> {
        let chord = rov - garage;
        let c = chord.norm();
        if c < 1e-9 || !c.is_finite() {
            return Vector3::zeros();
        }
        let along = chord / c;
        if c >= self.length_m {
            return -along * self.stiffness_n_m * (c - self.length_m);
        }
        let load = self.load_per_metre(&along, flow);
        let w = load.norm();
        if w < 1e-12 {
            return Vector3::zeros();
        }
        let across = load / w;
        let sag = (3.0 * c * (self.length_m - c) / 8.0).sqrt().max(MIN_SAG_M);
        let h = w * c * c / (8.0 * sag);
        -along * h + across * (w * c / 2.0)
    }

    /// The load per metre across the chord: cross-flow drag plus weight in water, each without
    /// its component along the chord (which the parabola does not carry).
    fn load_per_metre(&self, along: &Vector3<f64>, flow: &Vector3<f64>) -> Vector3<f64> {
        let cross_flow = flow - along * along.dot(flow);
        let drag = cross_flow
            * (0.5 * self.density_kg_m3 * self.drag_coefficient * self.diameter_m * cross_flow.norm());
        let weight = Vector3::new(0.0, 0.0, self.weight_in_water_n_m);
        let load = drag + weight;
        load - along * along.dot(&load)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tether() -> Tether {
        Tether {
            length_m: 50.0,
            diameter_m: 0.025,
            drag_coefficient: 1.2,
            weight_in_water_n_m: 0.0,
            stiffness_n_m: 2.0e5,
            density_kg_m3: 1025.0,
        }
    }

    #[test]
    fn a_slack_tether_in_still_water_pulls_nothing() {
        let f = tether().force_on_rov(&Vector3::zeros(), &Vector3::new(30.0, 0.0, 0.0), &Vector3::zeros());
        assert_eq!(f, Vector3::zeros());
    }

    #[test]
    fn a_cross_current_bows_the_tether_and_pulls_the_rov_back_and_downstream() {
        let t = tether();
        let (garage, rov, flow) =
            (Vector3::zeros(), Vector3::new(40.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0));
        let f = t.force_on_rov(&garage, &rov, &flow);
        let w = 0.5 * 1025.0 * 1.2 * 0.025 * 1.0;
        let sag = (3.0 * 40.0 * 10.0 / 8.0f64).sqrt();
        assert!((f[0] + w * 1600.0 / (8.0 * sag)).abs() < 1e-9, "towards the garage: H = wc²/8f: {f}");
        assert!((f[1] - w * 20.0).abs() < 1e-9, "downstream: V = wc/2: {f}");
        assert!(f[2].abs() < 1e-12, "no vertical part without weight: {f}");
        let shorter = t.force_on_rov(&garage, &Vector3::new(30.0, 0.0, 0.0), &flow);
        assert!(shorter[0].abs() < f[0].abs(), "more slack, less pull along the chord: {shorter} vs {f}");
    }

    #[test]
    fn a_taut_tether_is_a_stiff_spring_and_weight_pulls_down() {
        let t = tether();
        let f = t.force_on_rov(&Vector3::zeros(), &Vector3::new(50.01, 0.0, 0.0), &Vector3::zeros());
        assert!((f[0] + 2.0e5 * 0.01).abs() < 1e-6 && f[1] == 0.0, "{f}");
        let heavy = Tether { weight_in_water_n_m: 3.0, ..t };
        let f = heavy.force_on_rov(&Vector3::zeros(), &Vector3::new(40.0, 0.0, 0.0), &Vector3::zeros());
        assert!(f[2] > 0.0 && (f[2] - 3.0 * 20.0).abs() < 1e-9, "its weight, half at each end: {f}");
    }
}
