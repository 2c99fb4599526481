//! The cross-flow drag integral of the standard equations (Feldman 1979): each station of the
//! hull, at x forward of the origin with breadth b(x) and height h(x), meets the water at the
//! local cross-flow velocity (v + x r, w − x q) and drags against it as a bluff section, with
//! drag coefficients C_Dy (sideways, on the height) and C_Dz (vertically, on the breadth):
//!
//!   dY = −½ρ [C_Dy h (v + xr)² + C_Dz b (w − xq)²] (v + xr) / U_cf(x) dx,
//!   dZ = −½ρ [C_Dy h (v + xr)² + C_Dz b (w − xq)²] (w − xq) / U_cf(x) dx,
//!   dM = −x dZ,  dN = x dY,   U_cf = √((v + xr)² + (w − xq)²),
//!
//! integrated over the stations by the trapezoidal rule. Every station's force opposes its own
//! cross-flow, so the drag never does positive work on the hull.

/// One station of the hull.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Station {
    /// Distance forward of the body origin, m.
    pub x_m: f64,
    /// Breadth, m.
    pub breadth_m: f64,
    /// Height, m.
    pub height_m: f64,
}

/// The hull's stations (ordered from aft to forward) and its section drag coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossFlow {
    /// The stations, x increasing.
    pub stations: Vec<Station>,
    /// Sideways drag coefficient C_Dy.
    pub cdy: f64,
    /// Vertical drag coefficient C_Dz.
    pub cdz: f64,
}

impl CrossFlow {
    /// [Y, Z, M, N] of the cross-flow drag, N and N·m, at velocities through the water `nu_r`
    /// (u v w p q r) in water of density `rho`.
    pub fn forces(&self, nu_r: &[f64; 6], rho: f64) -> [f64; 4] {
        let mut total = [0.0; 4];
        let mut previous: Option<(f64, [f64; 4])> = None;
        for station in &self.stations {
            let here = self.per_length(station, nu_r);
            if let Some((x, before)) = previous {
                let half_width = (station.x_m - x) / 2.0;
                for i in 0..4 {
                    total[i] += (before[i] + here[i]) * half_width;
                }
            }
            previous = Some((station.x_m, here));
        }
        total.map(|f| f * rho / 2.0)
    }

    /// [dY, dZ, dM, dN] per metre of hull at `station`, over ½ρ.
    fn per_length(&self, station: &Station, nu_r: &[f64; 6]) -> [f64; 4] {
        let x = station.x_m;
        let sway = nu_r[1] + x * nu_r[5];
        let heave = nu_r[2] - x * nu_r[4];
        let speed = sway.hypot(heave);
        if speed == 0.0 {
            return [0.0; 4];
        }
        let drag = (self.cdy * station.height_m * sway * sway + self.cdz * station.breadth_m * heave * heave)
            / speed;
        let (dy, dz) = (-drag * sway, -drag * heave);
        [dy, dz, -x * dz, x * dy]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block() -> CrossFlow {
        let stations = (0..=10)
            .map(|i| Station { x_m: -2.65 + 0.53 * f64::from(i), breadth_m: 0.53, height_m: 0.53 })
            .collect();
        CrossFlow { stations, cdy: 0.5, cdz: 0.6 }
    }

    #[test]
    fn pure_sway_drags_as_a_bluff_body_of_the_hulls_side_area() {
        let [y, z, m, n] = block().forces(&[0.0, 0.4, 0.0, 0.0, 0.0, 0.0], 1025.0);
        let expected = -1025.0 / 2.0 * 0.5 * 0.53 * 5.3 * 0.4 * 0.4;
        assert!((y - expected).abs() < 1e-9 * expected.abs());
        assert!(z.abs() < 1e-12 && m.abs() < 1e-9 && n.abs() < 1e-9, "a symmetric hull: no moment");
    }

    #[test]
    fn it_never_does_positive_work() {
        let hull = block();
        for nu in [
            [1.5, 0.2, -0.3, 0.0, 0.1, -0.2],
            [0.0, -0.5, 0.5, 0.0, -0.3, 0.4],
            [2.0, 0.0, 0.0, 0.0, 0.0, 0.3],
        ] {
            let [y, z, m, n] = hull.forces(&nu, 1025.0);
            let power = y * nu[1] + z * nu[2] + m * nu[4] + n * nu[5];
            assert!(power <= 1e-9, "{nu:?}: {power} W");
        }
    }

    #[test]
    fn a_heave_with_a_pitch_rate_moments_as_its_heave_drag() {
        let hull = block();
        let nu = [1.5, 0.0, 0.3, 0.0, 0.2, 0.0];
        let [_, z, m, _] = hull.forces(&nu, 1025.0);
        let (mut heave_force, mut pitch_moment) = (0.0, 0.0);
        for (i, station) in hull.stations.iter().enumerate() {
            let weight = if i == 0 || i == hull.stations.len() - 1 { 0.265 } else { 0.53 };
            let heave = nu[2] - station.x_m * nu[4];
            let dz = -1025.0 / 2.0 * 0.6 * 0.53 * heave * heave.abs() * weight;
            heave_force += dz;
            pitch_moment -= station.x_m * dz;
        }
        assert!((z - heave_force).abs() < 1e-9 * heave_force.abs());
        assert!((m - pitch_moment).abs() < 1e-9 * pitch_moment.abs());
        assert!(m < 0.0 && z < 0.0, "the drag opposes the heave and the pitch rate: {z} N, {m} N m");
    }

    #[test]
    fn a_yaw_rate_alone_gives_a_damping_moment_and_no_net_side_force() {
        let [y, _, _, n] = block().forces(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.2], 1025.0);
        assert!(y.abs() < 1e-9, "fore and aft halves cancel");
        assert!(n < 0.0, "the yaw moment opposes r");
    }
}
