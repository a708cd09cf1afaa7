//! Fuzzy operators: t-norms (AND, implication), s-norms (OR, aggregation), hedges.

/// Triangular norms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TNorm {
    /// min(a, b).
    Minimum,
    /// Algebraic product.
    Product,
    /// Lukasiewicz: max(0, a + b - 1).
    BoundedDifference,
    /// b if a = 1, a if b = 1, else 0.
    Drastic,
    /// ab / (2 - (a + b - ab)).
    EinsteinProduct,
    /// ab / (a + b - ab), 0 at a = b = 0.
    HamacherProduct,
}

impl TNorm {
    /// The t-norm of two degrees in [0, 1].
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            TNorm::Minimum => a.min(b),
            TNorm::Product => a * b,
            TNorm::BoundedDifference => (a + b - 1.0).max(0.0),
            TNorm::Drastic => {
                if a == 1.0 {
                    b
                } else if b == 1.0 {
                    a
                } else {
                    0.0
                }
            }
            TNorm::EinsteinProduct => a * b / (2.0 - (a + b - a * b)),
            TNorm::HamacherProduct => {
                if a + b == 0.0 {
                    0.0
                } else {
                    a * b / (a + b - a * b)
                }
            }
        }
    }
}

/// Triangular conorms, plus the unbounded sum that MATLAB's `sum` aggregation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SNorm {
    /// max(a, b).
    Maximum,
    /// a + b - ab.
    ProbabilisticSum,
    /// min(1, a + b).
    BoundedSum,
    /// b if a = 0, a if b = 0, else 1.
    Drastic,
    /// (a + b) / (1 + ab).
    EinsteinSum,
    /// a + b (not an s-norm; MATLAB's `sum` aggregation and fuzzylite's UnboundedSum).
    UnboundedSum,
}

impl SNorm {
    /// The s-norm of two degrees in [0, 1].
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            SNorm::Maximum => a.max(b),
            SNorm::ProbabilisticSum => a + b - a * b,
            SNorm::BoundedSum => (a + b).min(1.0),
            SNorm::Drastic => {
                if a == 0.0 {
                    b
                } else if b == 0.0 {
                    a
                } else {
                    1.0
                }
            }
            SNorm::EinsteinSum => (a + b) / (1.0 + a * b),
            SNorm::UnboundedSum => a + b,
        }
    }
}

/// Linguistic hedges, with fuzzylite's definitions (the golden anchor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Hedge {
    /// x^2
    Very,
    /// sqrt(x)
    Somewhat,
    /// fuzzylite: 2x^2 for x <= 0.5, else 1 - 2(1 - x)^2 (not Zadeh's x^3)
    Extremely,
    /// fuzzylite: sqrt(x/2) for x <= 0.5, else 1 - sqrt((1 - x)/2)
    Seldom,
    /// 1 - x
    Not,
}

impl Hedge {
    /// The hedged degree of x in [0, 1].
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Hedge::Very => x * x,
            Hedge::Somewhat => x.sqrt(),
            Hedge::Extremely => {
                if x <= 0.5 {
                    2.0 * x * x
                } else {
                    let y = 1.0 - x;
                    1.0 - 2.0 * y * y
                }
            }
            Hedge::Seldom => {
                if x <= 0.5 {
                    (0.5 * x).sqrt()
                } else {
                    1.0 - (0.5 * (1.0 - x)).sqrt()
                }
            }
            Hedge::Not => 1.0 - x,
        }
    }

    /// The hedge's keyword (`very`, `somewhat`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Hedge::Very => "very",
            Hedge::Somewhat => "somewhat",
            Hedge::Extremely => "extremely",
            Hedge::Seldom => "seldom",
            Hedge::Not => "not",
        }
    }

    /// The hedge with this keyword; None for an unknown one.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "very" => Hedge::Very,
            "somewhat" => Hedge::Somewhat,
            "extremely" => Hedge::Extremely,
            "seldom" => Hedge::Seldom,
            "not" => Hedge::Not,
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TS: [TNorm; 6] = [
        TNorm::Minimum,
        TNorm::Product,
        TNorm::BoundedDifference,
        TNorm::Drastic,
        TNorm::EinsteinProduct,
        TNorm::HamacherProduct,
    ];
    const SS: [SNorm; 5] =
        [SNorm::Maximum, SNorm::ProbabilisticSum, SNorm::BoundedSum, SNorm::Drastic, SNorm::EinsteinSum];

    proptest! {
        #[test]
        fn norms_have_their_identities_and_commute(a in 0.0..=1.0f64, b in 0.0..=1.0f64) {
            for t in TS {
                prop_assert!((t.apply(a, 1.0) - a).abs() < 1e-12, "{t:?}");
                prop_assert!((t.apply(a, b) - t.apply(b, a)).abs() < 1e-12);
                prop_assert!(t.apply(a, b) <= a.min(b) + 1e-12);
            }
            for s in SS {
                prop_assert!((s.apply(a, 0.0) - a).abs() < 1e-12, "{s:?}");
                prop_assert!((s.apply(a, b) - s.apply(b, a)).abs() < 1e-12);
                prop_assert!(s.apply(a, b) >= a.max(b) - 1e-12);
            }
        }
    }
}
