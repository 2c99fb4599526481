//! The prime coefficients of the standard submarine equations (Gertler & Hagen, NSRDC Report
//! 2510, 1967; Feldman, DTNSRDC 1979) as terms the model evaluates: a coefficient's name says
//! which equation it belongs to and which velocities, rates and deflections it multiplies, and
//! that fixes how its non-dimensional ("prime") value is scaled back to newtons and newton-metres.
//!
//! A name is a product of factors: `u v w` (velocities through the water), `p q r` (rates),
//! their absolute values `|u| … |r|`, the deflections `dr` (rudder), `ds` (stern planes), `dbp`,
//! `dbs` (port and starboard bow planes), and at most one `n`, the propulsion factor ε(η) of
//! Healey & Lienard. `udot vdot wdot pdot qdot rdot` name the acceleration (added-mass)
//! coefficients. With the prime system (force' = F / ½ρL²U², v' = v/U, q' = qL/U), a term of
//! equation E with k velocity factors of which a are rates is
//!
//!   ½ρ L^(b + a) · E' · (product of its factors) · u^(2 − k)
//!
//! with b = 2 for the forces X, Y, Z and 3 for the moments K, M, N: the speed that makes a term
//! quadratic in speed is the surge velocity u through the water, as the standard equations write
//! it (Z'w u w, Z'δs u² δs, Z'q u q). An acceleration coefficient is ½ρ L^(b+1) for a linear
//! acceleration and ½ρ L^(b+2) for an angular one; its negative is an entry of the added mass M_A.
//! A term with `n` needs at least one power of u (the factor u·ε stays finite at rest, ε alone
//! does not), so it may have at most one velocity factor.

use std::fmt;

/// The six equations, in the order of ν: surge force X, sway Y, heave Z, roll moment K, pitch M,
/// yaw N.
pub const EQUATIONS: [char; 6] = ['X', 'Y', 'Z', 'K', 'M', 'N'];

/// What a coefficient's term multiplies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factor {
    /// A component of ν_r (0..6: u v w p q r).
    Velocity(usize),
    /// The absolute value of a component of ν_r.
    AbsVelocity(usize),
    /// A deflection (0..4: rudder, stern planes, port bow plane, starboard bow plane).
    Deflection(usize),
}

/// A coefficient's term, ready to evaluate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// Its equation, 0..6 (X Y Z K M N).
    pub equation: usize,
    /// Its factors (at most [`MAX_FACTORS`]); `count` of them are used.
    factors: [Factor; MAX_FACTORS],
    count: usize,
    /// The power of u that makes it quadratic in speed (0..=2).
    speed_power: i32,
    /// It carries the propulsion factor ε.
    propulsion: bool,
    /// ½ρ L^k × the prime coefficient: the dimensional constant, set by [`Term::scaled`].
    pub constant: f64,
}

/// An acceleration coefficient: the entry of M_A it gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AddedMass {
    /// Row (the equation).
    pub row: usize,
    /// Column (the acceleration's component of ν̇).
    pub column: usize,
    /// The power of L that scales it.
    pub length_power: i32,
}

/// What a coefficient's name means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coefficient {
    /// A force or moment term.
    Term(Term, i32),
    /// An acceleration coefficient.
    Acceleration(AddedMass),
}

/// The most factors a term may have.
pub const MAX_FACTORS: usize = 6;

/// Why a coefficient's name means nothing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TermError {
    /// A piece of the name is no factor.
    UnknownFactor(String),
    /// More than two velocity factors: the term would not scale as speed squared.
    TooManyVelocities,
    /// More than [`MAX_FACTORS`] factors.
    TooManyFactors,
    /// `n` more than once, or `n` with two velocity factors.
    Propulsion,
    /// A `…dot` name whose stem is not one velocity.
    Acceleration,
}

impl fmt::Display for TermError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TermError::UnknownFactor(piece) => write!(f, "'{piece}' is not a factor"),
            TermError::TooManyVelocities => f.write_str("more than two velocity or rate factors"),
            TermError::TooManyFactors => write!(f, "more than {MAX_FACTORS} factors"),
            TermError::Propulsion => {
                f.write_str("a propulsion term takes one `n` and at most one velocity or rate factor")
            }
            TermError::Acceleration => f.write_str("an acceleration coefficient is one of udot .. rdot"),
        }
    }
}

/// The factor names, longest first so that `dbp` is not read as `d`…
const FACTOR_NAMES: [(&str, Option<Factor>); 17] = [
    ("|u|", Some(Factor::AbsVelocity(0))),
    ("|v|", Some(Factor::AbsVelocity(1))),
    ("|w|", Some(Factor::AbsVelocity(2))),
    ("|p|", Some(Factor::AbsVelocity(3))),
    ("|q|", Some(Factor::AbsVelocity(4))),
    ("|r|", Some(Factor::AbsVelocity(5))),
    ("dbp", Some(Factor::Deflection(2))),
    ("dbs", Some(Factor::Deflection(3))),
    ("dr", Some(Factor::Deflection(0))),
    ("ds", Some(Factor::Deflection(1))),
    ("u", Some(Factor::Velocity(0))),
    ("v", Some(Factor::Velocity(1))),
    ("w", Some(Factor::Velocity(2))),
    ("p", Some(Factor::Velocity(3))),
    ("q", Some(Factor::Velocity(4))),
    ("r", Some(Factor::Velocity(5))),
    ("n", None),
];

/// Every factor's name, for hints and the README.
pub fn factor_names() -> impl Iterator<Item = &'static str> {
    FACTOR_NAMES.iter().map(|(name, _)| *name)
}

/// The coefficients the standard equations (Gertler & Hagen 1967, Feldman 1979) and Healey &
/// Lienard (1993) use, by equation: what `hw-profiles/README.md` documents, and the names an
/// unknown coefficient's hint is chosen from. Any other product of factors is accepted too.
pub const STANDARD_NAMES: [&[&str]; 6] = [
    &[
        "udot", "u|u|", "vv", "ww", "pp", "qq", "rr", "pr", "wq", "vp", "vr", "qds", "qdbp", "qdbs", "rdr",
        "vdr", "wds", "wdbp", "wdbs", "dsds", "drdr", "qdsn", "wdsn", "dsdsn",
    ],
    &["vdot", "pdot", "rdot", "v", "p", "r", "pq", "qr", "vq", "wp", "wr", "vw", "v|v|", "dr"],
    &[
        "wdot", "qdot", "w", "q", "pp", "pr", "rr", "vp", "vr", "vv", "w|w|", "ds", "dbp", "dbs", "qn", "wn",
        "dsn",
    ],
    &["pdot", "vdot", "rdot", "v", "p", "r", "pq", "qr", "vq", "wp", "wr", "vw", "dbp", "dbs", "pn"],
    &[
        "qdot", "wdot", "uw", "uq", "w", "q", "pp", "pr", "rr", "vp", "vr", "vv", "ds", "dbp", "dbs", "qn",
        "wn", "dsn",
    ],
    &["rdot", "pdot", "vdot", "v", "p", "r", "pq", "qr", "vq", "wp", "wr", "vw", "dr"],
];

/// The meaning of coefficient `name` of equation `equation` (0..6).
pub fn parse(equation: usize, name: &str) -> Result<Coefficient, TermError> {
    let base = if equation < 3 { 2 } else { 3 };
    if let Some(stem) = name.strip_suffix("dot") {
        let column =
            ["u", "v", "w", "p", "q", "r"].iter().position(|v| *v == stem).ok_or(TermError::Acceleration)?;
        let length_power = base + if column < 3 { 1 } else { 2 };
        return Ok(Coefficient::Acceleration(AddedMass { row: equation, column, length_power }));
    }
    let mut term = Term {
        equation,
        factors: [Factor::Deflection(0); MAX_FACTORS],
        count: 0,
        speed_power: 0,
        propulsion: false,
        constant: 0.0,
    };
    let mut rest = name;
    let (mut velocities, mut rates) = (0, 0);
    while !rest.is_empty() {
        let (piece, factor) = FACTOR_NAMES
            .iter()
            .find(|(piece, _)| rest.starts_with(piece))
            .ok_or_else(|| TermError::UnknownFactor(rest.to_owned()))?;
        rest = &rest[piece.len()..];
        match factor {
            None if term.propulsion => return Err(TermError::Propulsion),
            None => term.propulsion = true,
            Some(factor) => {
                if term.count == MAX_FACTORS {
                    return Err(TermError::TooManyFactors);
                }
                if let Factor::Velocity(i) | Factor::AbsVelocity(i) = factor {
                    velocities += 1;
                    rates += i32::from(*i >= 3);
                }
                term.factors[term.count] = *factor;
                term.count += 1;
            }
        }
    }
    if velocities > 2 {
        return Err(TermError::TooManyVelocities);
    }
    term.speed_power = 2 - velocities;
    if term.propulsion && term.speed_power == 0 {
        return Err(TermError::Propulsion);
    }
    Ok(Coefficient::Term(term, base + rates))
}

impl Term {
    /// The term with its dimensional constant: `half_rho_l` is ½ρ L^k for the k its name gave.
    pub fn scaled(self, prime: f64, half_rho_l: f64) -> Term {
        Term { constant: prime * half_rho_l, ..self }
    }

    /// What the term multiplies, however its name spells it (`w` and `uw` are both u·w): how
    /// many times each factor, the powers of u included, and whether ε.
    pub fn product(&self) -> ([u8; 16], bool) {
        let mut counts = [0u8; 16];
        for factor in &self.factors[..self.count] {
            let slot = match *factor {
                Factor::Velocity(i) => i,
                Factor::AbsVelocity(i) => 6 + i,
                Factor::Deflection(i) => 12 + i,
            };
            counts[slot] += 1;
        }
        counts[0] += self.speed_power as u8;
        (counts, self.propulsion)
    }

    /// Its value in N or N·m for the velocities through the water `nu_r`, the deflections
    /// `deflections` (rad), and the propulsion factor u·ε (`u_epsilon`, m/s).
    pub fn value(&self, nu_r: &[f64; 6], deflections: &[f64; 4], u_epsilon: f64) -> f64 {
        let mut product = self.constant;
        for factor in &self.factors[..self.count] {
            product *= match *factor {
                Factor::Velocity(i) => nu_r[i],
                Factor::AbsVelocity(i) => nu_r[i].abs(),
                Factor::Deflection(i) => deflections[i],
            };
        }
        let u = nu_r[0];
        if self.propulsion {
            product * u_epsilon * u.powi(self.speed_power - 1)
        } else {
            product * u.powi(self.speed_power)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn term(equation: usize, name: &str) -> (Term, i32) {
        match parse(equation, name) {
            Ok(Coefficient::Term(term, power)) => (term, power),
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn names_scale_as_the_prime_system_says() {
        assert_eq!(term(2, "w").1, 2, "Z'w u w: ½ρL²");
        assert_eq!(term(2, "q").1, 3, "Z'q u q: ½ρL³");
        assert_eq!(term(2, "pp").1, 4, "Z'pp p²: ½ρL⁴");
        assert_eq!(term(4, "uw").1, 3, "M'uw u w: ½ρL³");
        assert_eq!(term(4, "uq").1, 4, "M'uq u q: ½ρL⁴");
        assert_eq!(term(3, "pq").1, 5, "K'pq p q: ½ρL⁵");
        assert_eq!(term(0, "qdsn").1, 3, "X'qδsn u q δs ε: ½ρL³");
        assert_eq!(term(1, "v|v|").1, 2, "Y'v|v| v|v|: ½ρL²");
        assert_eq!(term(5, "|v|r").1, 4, "N'|v|r |v| r: ½ρL⁴");
    }

    #[test]
    fn a_term_multiplies_its_factors_and_the_missing_powers_of_u() {
        let nu = [2.0, 0.3, -0.1, 0.05, 0.02, -0.04];
        let deflections = [0.1, -0.2, 0.05, 0.07];
        let zw = term(2, "w").0.scaled(-0.3, 10.0);
        assert_eq!(zw.value(&nu, &deflections, 0.0), -0.3 * 10.0 * 2.0 * -0.1);
        let zds = term(2, "ds").0.scaled(-0.073, 10.0);
        assert_eq!(zds.value(&nu, &deflections, 0.0), -0.073 * 10.0 * -0.2 * 4.0);
        let yvv = term(1, "v|v|").0.scaled(-1.0, 1.0);
        assert_eq!(yvv.value(&nu, &deflections, 0.0), -(0.3 * 0.3));
        let xdbp = term(0, "wdbp").0.scaled(1.0, 1.0);
        assert_eq!(xdbp.value(&nu, &deflections, 0.0), -0.1 * 0.05 * 2.0);
        let mqn = term(4, "qn").0.scaled(1.0, 1.0);
        assert_eq!(mqn.value(&nu, &deflections, 0.5), 0.02 * 0.5, "u q ε = q · (u ε)");
        let zdsn = term(2, "dsn").0.scaled(1.0, 1.0);
        assert_eq!(zdsn.value(&nu, &deflections, 0.5), -0.2 * 0.5 * 2.0, "u² δs ε = u δs (u ε)");
    }

    #[test]
    fn acceleration_coefficients_are_added_mass_entries() {
        assert_eq!(
            parse(1, "rdot"),
            Ok(Coefficient::Acceleration(AddedMass { row: 1, column: 5, length_power: 4 }))
        );
        assert_eq!(
            parse(3, "vdot"),
            Ok(Coefficient::Acceleration(AddedMass { row: 3, column: 1, length_power: 4 }))
        );
        assert_eq!(
            parse(4, "qdot"),
            Ok(Coefficient::Acceleration(AddedMass { row: 4, column: 4, length_power: 5 }))
        );
    }

    #[test]
    fn names_that_mean_nothing_say_why() {
        assert_eq!(parse(0, "vx"), Err(TermError::UnknownFactor("x".into())));
        assert_eq!(parse(0, "uvw"), Err(TermError::TooManyVelocities));
        assert_eq!(parse(0, "vwn"), Err(TermError::Propulsion));
        assert_eq!(parse(0, "qnn"), Err(TermError::Propulsion));
        assert_eq!(parse(0, "dsdot"), Err(TermError::Acceleration));
    }
}
