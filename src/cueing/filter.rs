//! Linear filters for motion cueing, as exact discrete state-space systems.
//!
//! Each filter is a strictly proper transfer function of order N in controllable canonical form,
//! discretised once, at the cycle's nominal step h₀, by the zero-order-hold map
//! Φ = e^{A h₀}, Γ = ∫₀^{h₀} e^{A s} ds B (series with scaling and squaring). Stepping is then exact for a held input and cannot
//! diverge whatever the poles. A longer step (a stalled host) is taken as at most four nominal
//! sub-steps, so the filter never sees a huge dt. Nothing here allocates.

use nalgebra::{SMatrix, SVector};

/// A SISO filter of order `N`: y = C x, x' = A x + B u, held input between samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter<const N: usize> {
    phi: SMatrix<f64, N, N>,
    gamma: SVector<f64, N>,
    c: SVector<f64, N>,
    a: SMatrix<f64, N, N>,
    b: SVector<f64, N>,
    x: SVector<f64, N>,
    step_s: f64,
}

/// The most nominal sub-steps one call takes.
pub const MAX_SUBSTEPS: usize = 4;

impl<const N: usize> Filter<N> {
    /// The filter numerator(s)/denominator(s) with `denominator` = [a0, a1, ..., a_{N−1}] of
    /// s^N + a_{N−1}s^{N−1} + ... + a0 and `numerator` = [b0, ..., b_{N−1}], at step `step_s`.
    pub fn new(numerator: [f64; N], denominator: [f64; N], step_s: f64) -> Filter<N> {
        let mut a = SMatrix::<f64, N, N>::zeros();
        for i in 0..N - 1 {
            a[(i, i + 1)] = 1.0;
        }
        for (j, coefficient) in denominator.iter().enumerate() {
            a[(N - 1, j)] = -coefficient;
        }
        let mut b = SVector::<f64, N>::zeros();
        b[N - 1] = 1.0;
        let c = SVector::<f64, N>::from_column_slice(&numerator);
        let (phi, gamma) = zero_order_hold(&a, &b, step_s);
        Filter { phi, gamma, c, a, b, x: SVector::zeros(), step_s }
    }

    /// Advances by `dt` (rounded to whole nominal steps, 1..=4) with input `u`; returns y.
    pub fn step(&mut self, u: f64, dt: f64) -> f64 {
        let steps = ((dt / self.step_s).round() as usize).clamp(1, MAX_SUBSTEPS);
        for _ in 0..steps {
            self.x = self.phi * self.x + self.gamma * u;
        }
        self.output()
    }

    /// The current output.
    pub fn output(&self) -> f64 {
        self.c.dot(&self.x)
    }

    /// Sets the state to the steady state for a constant input `u` (pre-settling): x = −A⁻¹Bu.
    pub fn settle(&mut self, u: f64) {
        self.x = match self.a.try_inverse() {
            Some(inverse) => -(inverse * self.b) * u,
            None => SVector::zeros(),
        };
    }
}

/// Φ = e^{Ah} = Σ (Ah)^k/k! and Γ = Σ A^k h^{k+1}/(k+1)! · B, each summed until its terms
/// vanish; with |Ah| ≪ 1 at cycle rates a dozen terms reach machine precision. A step with
/// |Ah| ≥ 0.5 is halved first and the result squared back (scaling and squaring).
fn zero_order_hold<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    h: f64,
) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
    let norm = (a * h).abs().max() * N as f64;
    if norm >= 0.5 {
        let (phi, gamma) = zero_order_hold(a, b, h / 2.0);
        return (phi * phi, phi * gamma + gamma);
    }
    let mut phi = SMatrix::<f64, N, N>::identity();
    let mut power = SMatrix::<f64, N, N>::identity();
    let mut gamma = *b * h;
    let mut gamma_term = gamma;
    for k in 1..40 {
        power = power * a * (h / k as f64);
        phi += power;
        gamma_term = a * gamma_term * (h / (k as f64 + 1.0));
        gamma += gamma_term;
        if power.abs().max() < 1e-18 && gamma_term.norm() <= 1e-18 * gamma.norm().max(1e-300) {
            break;
        }
    }
    (phi, gamma)
}

/// The translational washout from acceleration to position: the 2nd-order high-pass
/// s²/(s² + 2ζωs + ω²) with the 1st-order return s/(s + ω_b), integrated twice:
/// x/a = s / ((s + ω_b)(s² + 2ζωs + ω²)). Stable, with no free integrator to wind up.
pub fn translational(omega: f64, zeta: f64, omega_return: f64, step_s: f64) -> Filter<3> {
    let (w, z, wb) = (omega, zeta, omega_return);
    Filter::new([0.0, 1.0, 0.0], [w * w * wb, w * w + 2.0 * z * w * wb, 2.0 * z * w + wb], step_s)
}

/// The rotational washout from angular rate to angle: the 2nd-order high-pass integrated once,
/// θ/ω = s / (s² + 2ζωs + ω²).
pub fn rotational(omega: f64, zeta: f64, step_s: f64) -> Filter<2> {
    Filter::new([0.0, 1.0], [omega * omega, 2.0 * zeta * omega], step_s)
}

/// The tilt-coordination low-pass ω² / (s² + 2ζωs + ω²).
pub fn low_pass(omega: f64, zeta: f64, step_s: f64) -> Filter<2> {
    Filter::new([omega * omega, 0.0], [omega * omega, 2.0 * zeta * omega], step_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The low-pass's step response over `steps` steps of `h` against 1 − e^{−ζωt}(cos ω_d t +
    /// ζω/ω_d sin ω_d t).
    fn assert_low_pass_step_response_is_analytic(w: f64, z: f64, h: f64, steps: usize) {
        let mut lp = low_pass(w, z, h);
        let wd = w * (1.0f64 - z * z).sqrt();
        for k in 1..=steps {
            let y = lp.step(1.0, h);
            let t = k as f64 * h;
            let exact = 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
            assert!((y - exact).abs() < 1e-12, "ω {w}, t = {t}: {y} vs {exact}");
        }
    }

    #[test]
    fn the_low_pass_step_response_is_the_analytic_one() {
        assert_low_pass_step_response_is_analytic(2.0, 0.5, 0.01, 500);
    }

    /// A step long against the filter's time constants (ω h = 1 here) is discretised by
    /// scaling and squaring, and is as exact as a short one.
    #[test]
    fn a_stiff_low_pass_at_a_long_step_is_still_the_analytic_one() {
        assert_low_pass_step_response_is_analytic(100.0, 0.5, 0.01, 20);
    }

    /// x/a = s / ((s + ω_b)(s² + 2ζωs + ω²)): a sustained acceleration moves the platform out
    /// and back, and the area under that excursion is X(0)·a = a / (ω_b ω²).
    #[test]
    fn the_translational_washout_of_a_sustained_acceleration_has_the_area_of_its_transfer_function() {
        let (w, z, wb, h) = (1.25, 0.7, 0.125, 0.01);
        let mut washout = translational(w, z, wb, h);
        let (mut area, mut peak) = (0.0, 0.0f64);
        let a = 2.0;
        for _ in 0..40_000 {
            let x = washout.step(a, h);
            area += x * h;
            peak = peak.max(x);
        }
        let expected = a / (wb * w * w);
        assert!((area - expected).abs() < 1e-3 * expected, "area {area} m·s against {expected}");
        assert!(washout.output().abs() < 1e-6, "returned to neutral: {}", washout.output());
        assert!(peak > 0.1, "moved out first: {peak} m");
    }

    /// A held input is stepped exactly, so the translational washout's response to a step of
    /// acceleration is its partial fractions to rounding: X(s) = a / ((s + ω_b)(s² + 2ζωs + ω²))
    /// = a (P/(s + ω_b) + (Qs + R)/(s² + 2ζωs + ω²)).
    #[test]
    fn the_translational_step_response_is_the_analytic_one() {
        let (w, z, wb, h, a) = (1.6, 0.6, 0.3, 0.01, 2.0);
        let mut washout = translational(w, z, wb, h);
        let p = 1.0 / (wb * wb - 2.0 * z * w * wb + w * w);
        let (q, r) = (-p, (1.0 - p * w * w) / wb);
        let wd = w * (1.0f64 - z * z).sqrt();
        for k in 1..=1000 {
            let x = washout.step(a, h);
            let t = k as f64 * h;
            let oscillation = q * (wd * t).cos() + (r - q * z * w) / wd * (wd * t).sin();
            let exact = a * (p * (-wb * t).exp() + (-z * w * t).exp() * oscillation);
            assert!((x - exact).abs() < 1e-12, "t = {t}: {x} vs {exact}");
        }
    }

    /// θ/ω = s / (s² + 2ζωs + ω²): a step of rate gives θ = (rate/ω_d) e^{−ζωt} sin ω_d t.
    #[test]
    fn the_rotational_step_response_is_the_analytic_one() {
        let (w, z, h, rate) = (2.5, 0.4, 0.01, 3.0);
        let mut washout = rotational(w, z, h);
        let wd = w * (1.0f64 - z * z).sqrt();
        for k in 1..=500 {
            let angle = washout.step(rate, h);
            let t = k as f64 * h;
            let exact = rate / wd * (-z * w * t).exp() * (wd * t).sin();
            assert!((angle - exact).abs() < 1e-12, "t = {t}: {angle} vs {exact}");
        }
    }

    #[test]
    fn a_stalled_step_is_taken_as_at_most_four_nominal_steps() {
        let mut a = low_pass(2.0, 0.7, 0.01);
        let mut b = a;
        a.step(1.0, 10.0);
        for _ in 0..4 {
            b.step(1.0, 0.01);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn settling_sets_the_steady_state() {
        let mut lp = low_pass(2.0, 0.7, 0.01);
        lp.settle(3.0);
        assert!((lp.output() - 3.0).abs() < 1e-12);
        assert!((lp.step(3.0, 0.01) - 3.0).abs() < 1e-12);
        let mut washout = translational(1.25, 0.7, 0.125, 0.01);
        washout.settle(2.0);
        assert!(washout.output().abs() < 1e-12, "a sustained acceleration settles at neutral");
    }
}
