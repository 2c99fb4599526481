//! Calibration curves and the stateless part of analog conditioning.
//!
//! A [`Curve`] maps one axis onto another: two-point linear (extrapolates) or a piecewise-linear
//! table (strictly increasing in x, strictly monotonic in y, clamps to its end points as gauge
//! interpolation tables do). [`Conditioning`] adds invert, clamp and a deadband that is
//! continuous: the output leaves zero smoothly at the deadband edge and still reaches the ends of
//! the range, so a stick never jumps when it leaves the centre.

use std::fmt;

/// A calibration curve from an input axis (x) to an output axis (y).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Curve {
    /// y = y0 + (x − x0)·(y1 − y0)/(x1 − x0), also outside [x0, x1].
    Linear {
        /// Two x values, increasing.
        x: [f64; 2],
        /// The y values they map to, increasing.
        y: [f64; 2],
    },
    /// Piecewise linear through the points, clamped to the first and last point.
    Table {
        /// (x, y) points, x strictly increasing, y strictly monotonic.
        points: Vec<(f64, f64)>,
    },
}

/// Why a curve is unusable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CurveError {
    /// A value is NaN or infinite.
    NotFinite,
    /// The two ends of the named axis are equal.
    Degenerate(&'static str),
    /// The named axis runs downward.
    Inverted(&'static str),
    /// A table with fewer than two points.
    TooFewPoints,
    /// Table point `index` does not continue the direction of the points before it.
    NotMonotonic {
        /// The index of the offending point.
        index: usize,
        /// The axis that broke monotonicity.
        axis: &'static str,
    },
}

impl fmt::Display for CurveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CurveError::NotFinite => write!(f, "values must be finite numbers"),
            CurveError::Degenerate(axis) => write!(f, "the {axis} range has equal ends"),
            CurveError::Inverted(axis) => {
                write!(f, "the {axis} range runs downward (hint: give [low, high] and set invert = true)")
            }
            CurveError::TooFewPoints => write!(f, "a table needs at least two points"),
            CurveError::NotMonotonic { index, axis } => write!(
                f,
                "point {index} breaks the table's monotonic {axis} (hint: {axis} values must keep one direction, with no repeats)"
            ),
        }
    }
}

impl std::error::Error for CurveError {}

impl Curve {
    /// A two-point linear curve; both ranges must be finite and increasing.
    pub fn linear(
        x: [f64; 2],
        y: [f64; 2],
        x_name: &'static str,
        y_name: &'static str,
    ) -> Result<Curve, CurveError> {
        check_range(x, x_name)?;
        check_range(y, y_name)?;
        Ok(Curve::Linear { x, y })
    }

    /// A table; x strictly increasing, y strictly increasing or strictly decreasing.
    pub fn table(
        points: Vec<(f64, f64)>,
        x_name: &'static str,
        y_name: &'static str,
    ) -> Result<Curve, CurveError> {
        if points.len() < 2 {
            return Err(CurveError::TooFewPoints);
        }
        if points.iter().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
            return Err(CurveError::NotFinite);
        }
        let rising = points[1].1 > points[0].1;
        for (index, pair) in points.windows(2).enumerate() {
            if pair[1].0 <= pair[0].0 {
                return Err(CurveError::NotMonotonic { index: index + 1, axis: x_name });
            }
            if pair[1].1 == pair[0].1 || (pair[1].1 > pair[0].1) != rising {
                return Err(CurveError::NotMonotonic { index: index + 1, axis: y_name });
            }
        }
        Ok(Curve::Table { points })
    }

    /// y for an x.
    pub fn eval(&self, x: f64) -> f64 {
        match self {
            Curve::Linear { x: xs, y: ys } => lerp(x, xs[0], xs[1], ys[0], ys[1]),
            Curve::Table { points } => table_eval(points.iter().copied(), x),
        }
    }

    /// x for a y: the inverse curve.
    pub fn inverse(&self, y: f64) -> f64 {
        match self {
            Curve::Linear { x: xs, y: ys } => lerp(y, ys[0], ys[1], xs[0], xs[1]),
            Curve::Table { points } if points[0].1 < points[points.len() - 1].1 => {
                table_eval(points.iter().map(|&(x, y)| (y, x)), y)
            }
            Curve::Table { points } => table_eval(points.iter().rev().map(|&(x, y)| (y, x)), y),
        }
    }

    /// The lowest and highest y the curve reaches over its x range.
    pub fn y_range(&self) -> (f64, f64) {
        let (a, b) = match self {
            Curve::Linear { y, .. } => (y[0], y[1]),
            Curve::Table { points } => (points[0].1, points[points.len() - 1].1),
        };
        (a.min(b), a.max(b))
    }

    /// The lowest and highest x of the curve's defining points.
    pub fn x_range(&self) -> (f64, f64) {
        match self {
            Curve::Linear { x, .. } => (x[0], x[1]),
            Curve::Table { points } => (points[0].0, points[points.len() - 1].0),
        }
    }
}

fn check_range(range: [f64; 2], name: &'static str) -> Result<(), CurveError> {
    if !range[0].is_finite() || !range[1].is_finite() {
        return Err(CurveError::NotFinite);
    }
    if range[0] == range[1] {
        return Err(CurveError::Degenerate(name));
    }
    if range[0] > range[1] {
        return Err(CurveError::Inverted(name));
    }
    Ok(())
}

fn lerp(x: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    y0 + (x - x0) * (y1 - y0) / (x1 - x0)
}

/// Piecewise-linear evaluation over points sorted by increasing x, clamped to the ends.
fn table_eval(points: impl Iterator<Item = (f64, f64)> + Clone, x: f64) -> f64 {
    let mut previous: Option<(f64, f64)> = None;
    for (px, py) in points.clone() {
        match previous {
            None if x <= px => return py,
            Some((qx, qy)) if x <= px => return lerp(x, qx, px, qy, py),
            _ => previous = Some((px, py)),
        }
    }
    previous.map_or(f64::NAN, |(_, y)| y)
}

/// Curve, invert, clamp and deadband for one channel, in that order.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Conditioning {
    /// From the signal value to engineering units.
    pub curve: Curve,
    /// Mirror the value within the curve's engineering range.
    pub invert: bool,
    /// Clamp to the curve's engineering range.
    pub clamp: bool,
    /// Values closer to zero than this read as zero; the rest is rescaled to stay continuous.
    pub deadband: f64,
}

impl Conditioning {
    /// Engineering value for a signal value.
    pub fn apply(&self, signal_value: f64) -> f64 {
        let (low, high) = self.curve.y_range();
        let mut value = self.curve.eval(signal_value);
        if self.invert {
            value = low + high - value;
        }
        if self.clamp {
            value = value.clamp(low, high);
        }
        apply_deadband(value, self.deadband, low, high)
    }

    /// The signal value that reads as `engineering`: the inverse, for encoding test frames.
    pub fn unapply(&self, engineering: f64) -> f64 {
        let (low, high) = self.curve.y_range();
        let mut value = remove_deadband(engineering, self.deadband, low, high);
        if self.invert {
            value = low + high - value;
        }
        self.curve.inverse(value)
    }
}

fn apply_deadband(value: f64, band: f64, low: f64, high: f64) -> f64 {
    if band <= 0.0 || value.abs() <= band {
        return if band > 0.0 { 0.0 } else { value };
    }
    if value > 0.0 { high * (value - band) / (high - band) } else { low * (value + band) / (low + band) }
}

fn remove_deadband(value: f64, band: f64, low: f64, high: f64) -> f64 {
    if band <= 0.0 || value == 0.0 {
        return value;
    }
    if value > 0.0 { band + value * (high - band) / high } else { -band + value * (low + band) / low }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_maps_and_inverts() {
        let c = Curve::linear([0.0, 4095.0], [-90.0, 90.0], "raw", "eng").unwrap();
        assert_eq!(c.eval(0.0), -90.0);
        assert_eq!(c.eval(4095.0), 90.0);
        assert!((c.eval(2047.5)).abs() < 1e-12);
        assert!((c.inverse(45.0) - 3071.25).abs() < 1e-9);
    }

    #[test]
    fn table_interpolates_and_clamps() {
        let points = vec![(0.0, 0.0), (1000.0, 10.0), (3000.0, 100.0)];
        let c = Curve::table(points, "raw", "eng").unwrap();
        assert_eq!(c.eval(-5.0), 0.0);
        assert_eq!(c.eval(500.0), 5.0);
        assert_eq!(c.eval(2000.0), 55.0);
        assert_eq!(c.eval(9000.0), 100.0);
        assert_eq!(c.inverse(55.0), 2000.0);
        let falling = Curve::table(vec![(0.0, 10.0), (10.0, 0.0)], "raw", "eng").unwrap();
        assert_eq!(falling.inverse(2.5), 7.5);
    }

    #[test]
    fn rejects_bad_curves() {
        assert_eq!(Curve::linear([1.0, 1.0], [0.0, 1.0], "raw", "eng"), Err(CurveError::Degenerate("raw")));
        assert_eq!(Curve::linear([0.0, 1.0], [5.0, -5.0], "raw", "eng"), Err(CurveError::Inverted("eng")));
        let err = Curve::table(vec![(0.0, 0.0), (2.0, 3.0), (1.0, 4.0)], "raw", "eng").unwrap_err();
        assert_eq!(err, CurveError::NotMonotonic { index: 2, axis: "raw" });
        let err = Curve::table(vec![(0.0, 0.0), (1.0, 3.0), (2.0, 2.0)], "raw", "eng").unwrap_err();
        assert_eq!(err, CurveError::NotMonotonic { index: 2, axis: "eng" });
    }

    #[test]
    fn deadband_is_continuous_and_reaches_the_ends() {
        let cond = Conditioning {
            curve: Curve::linear([-1.0, 1.0], [-1.0, 1.0], "raw", "eng").unwrap(),
            invert: false,
            clamp: true,
            deadband: 0.1,
        };
        assert_eq!(cond.apply(0.05), 0.0);
        assert_eq!(cond.apply(-0.1), 0.0);
        assert!(cond.apply(0.1001) > 0.0 && cond.apply(0.1001) < 1e-3);
        assert_eq!(cond.apply(1.0), 1.0);
        assert_eq!(cond.apply(-1.0), -1.0);
        assert!((cond.apply(0.55) - 0.5).abs() < 1e-12);
        for eng in [-0.9, -0.3, 0.0, 0.4, 1.0] {
            assert!((cond.apply(cond.unapply(eng)) - eng).abs() < 1e-12, "{eng}");
        }
    }

    #[test]
    fn invert_mirrors_within_the_range() {
        let cond = Conditioning {
            curve: Curve::linear([0.0, 4095.0], [0.0, 1.0], "raw", "eng").unwrap(),
            invert: true,
            clamp: true,
            deadband: 0.0,
        };
        assert_eq!(cond.apply(0.0), 1.0);
        assert_eq!(cond.apply(4095.0), 0.0);
        assert_eq!(cond.apply(99999.0), 0.0);
        assert!((cond.unapply(0.25) - 3071.25).abs() < 1e-9);
    }
}
