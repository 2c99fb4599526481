//! WGS-84 and the frames a DIS exercise is written in: the simulation's NED tangent plane about
//! a geodetic origin, geocentric (ECEF) coordinates, and DIS Euler angles (ψ, θ, φ of the body
//! about the geocentric axes, IEEE 1278.1 §1.3.2). Pure: no clock, no I/O, no allocation.
//!
//! The simulation's north, east and down metres are a flat plane tangent to the ellipsoid at the
//! origin (as every local-level vehicle simulation assumes); a point of it goes to ECEF by the
//! origin's rotation, exactly, and back the same way, so a round trip loses nothing.

use nalgebra::{Matrix3, Vector3};

/// WGS-84 semi-major axis, m.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 first eccentricity squared.
const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// A geodetic position on WGS-84: latitude and longitude, degrees, height above the ellipsoid, m.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Geodetic {
    /// Latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
    /// Height above the ellipsoid, m (negative below it).
    pub height_m: f64,
}

/// Geocentric (ECEF) coordinates of a geodetic position, m.
pub fn geodetic_to_ecef(position: &Geodetic) -> Vector3<f64> {
    let (sin_lat, cos_lat) = position.latitude_deg.to_radians().sin_cos();
    let (sin_lon, cos_lon) = position.longitude_deg.to_radians().sin_cos();
    let prime_vertical = WGS84_A / (1.0 - WGS84_E2 * sin_lat * sin_lat).sqrt();
    let h = position.height_m;
    Vector3::new(
        (prime_vertical + h) * cos_lat * cos_lon,
        (prime_vertical + h) * cos_lat * sin_lon,
        (prime_vertical * (1.0 - WGS84_E2) + h) * sin_lat,
    )
}

/// The geodetic position of geocentric coordinates (m), by Bowring's iteration (converged to
/// well under a micrometre within a few hundred kilometres of the surface).
pub fn ecef_to_geodetic(ecef: &Vector3<f64>) -> Geodetic {
    let p = ecef.x.hypot(ecef.y);
    let longitude = ecef.y.atan2(ecef.x);
    let mut latitude = ecef.z.atan2(p * (1.0 - WGS84_E2));
    let mut height = 0.0;
    for _ in 0..6 {
        let sin_lat = latitude.sin();
        let prime_vertical = WGS84_A / (1.0 - WGS84_E2 * sin_lat * sin_lat).sqrt();
        height = if latitude.cos().abs() > 1e-9 {
            p / latitude.cos() - prime_vertical
        } else {
            ecef.z.abs() / sin_lat.abs() - prime_vertical * (1.0 - WGS84_E2)
        };
        latitude = ecef.z.atan2(p * (1.0 - WGS84_E2 * prime_vertical / (prime_vertical + height)));
    }
    Geodetic { latitude_deg: latitude.to_degrees(), longitude_deg: longitude.to_degrees(), height_m: height }
}

/// The simulation's tangent plane: its geodetic origin, the origin's ECEF coordinates and the
/// rotation from NED to ECEF axes there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentPlane {
    origin: Geodetic,
    origin_ecef: Vector3<f64>,
    ned_to_ecef: Matrix3<f64>,
}

impl TangentPlane {
    /// The plane tangent to WGS-84 at `origin` (north, east, down about it).
    pub fn at(origin: Geodetic) -> TangentPlane {
        let (sin_lat, cos_lat) = origin.latitude_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = origin.longitude_deg.to_radians().sin_cos();
        let north = Vector3::new(-sin_lat * cos_lon, -sin_lat * sin_lon, cos_lat);
        let east = Vector3::new(-sin_lon, cos_lon, 0.0);
        let down = Vector3::new(-cos_lat * cos_lon, -cos_lat * sin_lon, -sin_lat);
        TangentPlane {
            origin,
            origin_ecef: geodetic_to_ecef(&origin),
            ned_to_ecef: Matrix3::from_columns(&[north, east, down]),
        }
    }

    /// The geodetic origin.
    pub fn origin(&self) -> Geodetic {
        self.origin
    }

    /// The rotation from NED axes to ECEF axes.
    pub fn ned_to_ecef(&self) -> &Matrix3<f64> {
        &self.ned_to_ecef
    }

    /// ECEF coordinates of a point `ned` metres from the origin.
    pub fn position_to_ecef(&self, ned: &Vector3<f64>) -> Vector3<f64> {
        self.origin_ecef + self.ned_to_ecef * ned
    }

    /// North, east, down metres from the origin of an ECEF point.
    pub fn position_to_ned(&self, ecef: &Vector3<f64>) -> Vector3<f64> {
        self.ned_to_ecef.transpose() * (ecef - self.origin_ecef)
    }

    /// A vector (velocity, acceleration) from NED to ECEF axes.
    pub fn vector_to_ecef(&self, ned: &Vector3<f64>) -> Vector3<f64> {
        self.ned_to_ecef * ned
    }

    /// A vector from ECEF to NED axes.
    pub fn vector_to_ned(&self, ecef: &Vector3<f64>) -> Vector3<f64> {
        self.ned_to_ecef.transpose() * ecef
    }

    /// DIS Euler angles [ψ, θ, φ] (rad) of a body whose roll, pitch and yaw about NED are
    /// `euler` (rad).
    pub fn euler_to_dis(&self, euler: &[f64; 3]) -> [f64; 3] {
        let body_to_ned = body_to_frame(&[euler[2], euler[1], euler[0]]);
        let [psi, theta, phi] = frame_angles(&(self.ned_to_ecef * body_to_ned));
        [psi, theta, phi]
    }

    /// Roll, pitch and yaw about NED (rad) of a body whose DIS Euler angles are `dis` [ψ, θ, φ].
    pub fn dis_to_euler(&self, dis: &[f64; 3]) -> [f64; 3] {
        let body_to_ned = self.ned_to_ecef.transpose() * body_to_frame(dis);
        let [yaw, pitch, roll] = frame_angles(&body_to_ned);
        [roll, pitch, yaw]
    }
}

/// The rotation from body axes to a frame's axes for z-y-x Euler angles [ψ, θ, φ] (heading,
/// pitch, roll about that frame): the convention of DIS and of the simulation alike.
pub fn body_to_frame(angles: &[f64; 3]) -> Matrix3<f64> {
    let (sp, cp) = angles[2].sin_cos();
    let (st, ct) = angles[1].sin_cos();
    let (ss, cs) = angles[0].sin_cos();
    Matrix3::new(
        cs * ct,
        cs * st * sp - ss * cp,
        cs * st * cp + ss * sp,
        ss * ct,
        ss * st * sp + cs * cp,
        ss * st * cp - cs * sp,
        -st,
        ct * sp,
        ct * cp,
    )
}

/// The z-y-x Euler angles [ψ, θ, φ] of a body-to-frame rotation.
pub fn frame_angles(body_to_frame: &Matrix3<f64>) -> [f64; 3] {
    let m = body_to_frame;
    let theta = (-m[(2, 0)]).clamp(-1.0, 1.0).asin();
    [m[(1, 0)].atan2(m[(0, 0)]), theta, m[(2, 1)].atan2(m[(2, 2)])]
}

/// The angle (rad, 0..π) of the rotation taking orientation `a` to orientation `b`.
pub fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let relative = a.transpose() * b;
    ((relative.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn near(a: f64, b: f64, tolerance: f64) -> bool {
        (a - b).abs() <= tolerance
    }

    #[test]
    fn known_points_convert_as_published() {
        let equator = geodetic_to_ecef(&Geodetic { latitude_deg: 0.0, longitude_deg: 0.0, height_m: 0.0 });
        assert_eq!(equator, Vector3::new(WGS84_A, 0.0, 0.0));
        let pole = geodetic_to_ecef(&Geodetic { latitude_deg: 90.0, longitude_deg: 0.0, height_m: 0.0 });
        assert!(near(pole.z, 6_356_752.314_245, 1e-6), "{}", pole.z);
    }

    #[test]
    fn geodetic_round_trips_under_a_micrometre() {
        for (lat, lon, h) in
            [(32.7, -117.2, -30.0), (-45.0, 170.0, 0.0), (89.9, 10.0, -6000.0), (0.0, 0.0, 1e5)]
        {
            let start = Geodetic { latitude_deg: lat, longitude_deg: lon, height_m: h };
            let back = ecef_to_geodetic(&geodetic_to_ecef(&start));
            assert!(near(back.latitude_deg, lat, 1e-11) && near(back.longitude_deg, lon, 1e-11), "{back:?}");
            assert!(near(back.height_m, h, 1e-6), "{back:?}");
        }
    }

    #[test]
    fn down_points_to_the_earth_and_heading_survives_the_round_trip() {
        let plane = TangentPlane::at(Geodetic { latitude_deg: 32.7, longitude_deg: -117.2, height_m: 0.0 });
        let below = ecef_to_geodetic(&plane.position_to_ecef(&Vector3::new(0.0, 0.0, 100.0)));
        assert!(near(below.height_m, -100.0, 1e-6), "{below:?}");
        for euler in [[0.1, -0.2, 2.5], [0.0, 0.0, -3.0], [-0.5, 0.4, 0.0]] {
            let back = plane.dis_to_euler(&plane.euler_to_dis(&euler));
            for (a, b) in back.iter().zip(euler) {
                assert!(near(*a, b, 1e-12), "{back:?} vs {euler:?}");
            }
        }
    }

    #[test]
    fn on_the_equator_at_longitude_zero_a_level_body_heading_east_has_dis_angles_90_0_minus_90() {
        let plane = TangentPlane::at(Geodetic { latitude_deg: 0.0, longitude_deg: 0.0, height_m: 0.0 });
        let [psi, theta, phi] = plane.euler_to_dis(&[0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        // Body x (east) is ECEF +y, body y (south) is -z, body z (down) is -x.
        let quarter = std::f64::consts::FRAC_PI_2;
        assert!(near(psi, quarter, 1e-12) && near(theta, 0.0, 1e-12) && near(phi, -quarter, 1e-12));
    }
}
