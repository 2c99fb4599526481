//! Thruster-to-thruster interaction (seed 002): "the thruster outflow velocity is used to
//! calculate the interactions between the four horizontal thrusters". A thruster's outflow, by
//! actuator-disk theory twice the induced velocity at the disk, changes the advance velocity of
//! a neighbour that sits in its slipstream, and so that neighbour's β, thrust and torque.
//!
//! The slipstream is a free turbulent jet leaving the disk along the outflow direction (−axis
//! when pushing ahead, +axis astern): radius R/√2 (the actuator disk's far-wake contraction)
//! growing by 0.1 per unit length (the growth of a round jet's half-velocity radius, after
//! Rajaratnam's *Turbulent Jets*), its full speed in a core of 6 wake diameters and falling as
//! 1/s beyond. The share of a neighbour's disk inside the jet goes linearly from 1 to 0 as the
//! jet's edge crosses it. The geometry is fixed in body axes, so the shares are computed once;
//! a step only multiplies them by the outflows (no allocation).

use nalgebra::Vector3;

use super::allocation::{Mount, THRUSTERS};

/// Growth of the jet's radius per unit length downstream.
const JET_SPREAD: f64 = 0.1;
/// Length of the jet's core, in far-wake diameters.
const CORE_DIAMETERS: f64 = 6.0;
/// A thruster whose axis has less vertical component than this is a horizontal one.
const HORIZONTAL: f64 = 0.5;

/// For each ordered pair (from, to): the share of `from`'s outflow along `to`'s axis at `to`,
/// when `from` pushes ahead and when it pushes astern.
#[derive(Clone, Debug, PartialEq)]
pub struct Interaction {
    ahead: [[f64; THRUSTERS]; THRUSTERS],
    astern: [[f64; THRUSTERS]; THRUSTERS],
}

impl Interaction {
    /// The shares for thrusters at `mounts` with propellers of `diameter_m`; only the
    /// horizontal thrusters act on each other.
    pub fn new(mounts: &[Mount; THRUSTERS], diameter_m: f64) -> Interaction {
        let share = |sign: f64| {
            std::array::from_fn(|from| {
                std::array::from_fn(|to| {
                    let horizontal = |m: &Mount| m.direction[2].abs() < HORIZONTAL;
                    if from == to || !horizontal(&mounts[from]) || !horizontal(&mounts[to]) {
                        return 0.0;
                    }
                    let jet = -sign * mounts[from].direction;
                    let reach = jet_reach(&mounts[from].position_m, &jet, &mounts[to].position_m, diameter_m);
                    reach * mounts[from].direction.dot(&mounts[to].direction)
                })
            })
        };
        Interaction { ahead: share(1.0), astern: share(-1.0) }
    }

    /// The change of each thruster's advance velocity (m/s) from the others' outflow
    /// velocities `outflow` (m/s, positive when pushing ahead).
    pub fn inflow_changes(&self, outflow: &[f64; THRUSTERS]) -> [f64; THRUSTERS] {
        std::array::from_fn(|to| {
            (0..THRUSTERS)
                .map(|from| {
                    let table = if outflow[from] >= 0.0 { &self.ahead } else { &self.astern };
                    table[from][to] * outflow[from]
                })
                .sum()
        })
    }

    /// True when no thruster sits in another's slipstream.
    pub fn is_inert(&self) -> bool {
        self.ahead.iter().chain(&self.astern).flatten().all(|share| *share == 0.0)
    }
}

/// The jet's speed at `to` as a share of its outflow speed: covered share of the disk times
/// the decay along the jet; 0 upstream of the disk.
fn jet_reach(from: &Vector3<f64>, jet: &Vector3<f64>, to: &Vector3<f64>, diameter_m: f64) -> f64 {
    let offset = to - from;
    let downstream = offset.dot(jet);
    if downstream <= 0.0 {
        return 0.0;
    }
    let across = (offset - jet * downstream).norm();
    let wake_radius = diameter_m / (2.0 * std::f64::consts::SQRT_2);
    let jet_radius = wake_radius + JET_SPREAD * downstream;
    let disk_radius = diameter_m / 2.0;
    let covered = ((jet_radius + disk_radius - across) / (2.0 * disk_radius)).clamp(0.0, 1.0);
    let core = CORE_DIAMETERS * 2.0 * wake_radius;
    let decay = if downstream <= core { 1.0 } else { core / downstream };
    covered * decay
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mount(x: f64, y: f64, direction: [f64; 3]) -> Mount {
        Mount {
            position_m: Vector3::new(x, y, 0.0),
            direction: Vector3::from(direction),
            thrust_max_n: 1000.0,
        }
    }

    /// Two surge thrusters in line (the second 0.6 m astern of the first), one beside, one
    /// across, and a vertical one.
    fn in_line() -> [Mount; THRUSTERS] {
        [
            mount(0.3, 0.0, [1.0, 0.0, 0.0]),
            mount(-0.3, 0.0, [1.0, 0.0, 0.0]),
            mount(0.3, 0.8, [1.0, 0.0, 0.0]),
            mount(-0.3, 0.8, [0.0, 1.0, 0.0]),
            mount(0.0, 0.0, [0.0, 0.0, 1.0]),
        ]
    }

    #[test]
    fn the_thruster_astern_of_another_meets_its_outflow_in_full() {
        let interaction = Interaction::new(&in_line(), 0.25);
        let change = interaction.inflow_changes(&[2.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(change[1], 2.0, "in the core, on the axis: the whole outflow along the same axis");
        assert_eq!(change[2], 0.0, "0.8 m beside the jet: nothing");
        assert_eq!(change[3], 0.0, "upstream");
        assert_eq!(change[4], 0.0, "the vertical thruster is not one of the four");
        assert_eq!(change[0], 0.0, "not on itself");
    }

    #[test]
    fn pushing_astern_blows_the_other_way() {
        let interaction = Interaction::new(&in_line(), 0.25);
        let change = interaction.inflow_changes(&[0.0, -2.0, 0.0, 0.0, 0.0]);
        assert_eq!(change[0], -2.0, "the aft thruster astern blows forward onto the fore one");
        assert_eq!(change[1..], [0.0; 4]);
    }

    #[test]
    fn the_jet_spreads_and_decays_downstream() {
        let near = jet_reach(&Vector3::zeros(), &Vector3::x(), &Vector3::new(0.5, 0.1, 0.0), 0.25);
        let edge = jet_reach(&Vector3::zeros(), &Vector3::x(), &Vector3::new(0.5, 0.25, 0.0), 0.25);
        let far = jet_reach(&Vector3::zeros(), &Vector3::x(), &Vector3::new(3.0, 0.0, 0.0), 0.25);
        assert!(near > edge && edge > 0.0, "a disk half in the jet: {near} > {edge} > 0");
        assert!((far - 6.0 * 0.25 / 2f64.sqrt() / 3.0).abs() < 1e-12, "1/s beyond the core: {far}");
    }

    #[test]
    fn no_horizontal_thruster_of_the_sub300_sits_in_anothers_slipstream() {
        let params = crate::vehicle::sub300();
        let interaction = Interaction::new(&params.mounts, params.propeller.diameter_m);
        assert!(interaction.is_inert(), "the X layout's jets all leave the frame: {interaction:?}");
    }
}
