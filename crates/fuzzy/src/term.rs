//! Membership functions (terms). Shapes and parameter orders follow MATLAB's Fuzzy Logic Toolbox
//! where it has the shape; `format::fll` maps fuzzylite's parameter orders.

/// A linguistic term's shape. Output-only kinds (`Constant`, `Linear`) give a value, not a degree.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    /// trimf [a b c]: 0 at a, 1 at b, 0 at c (a == b or b == c make a shoulder).
    Triangle {
        /// Left end of the support.
        a: f64,
        /// Peak (membership 1).
        b: f64,
        /// Right end of the support.
        c: f64,
    },
    /// trapmf [a b c d].
    Trapezoid {
        /// Left end of the support.
        a: f64,
        /// Left shoulder (membership 1 from here).
        b: f64,
        /// Right shoulder (membership 1 up to here).
        c: f64,
        /// Right end of the support.
        d: f64,
    },
    /// gaussmf: exp(-(x - mean)^2 / (2 sigma^2)).
    Gaussian {
        /// Centre.
        mean: f64,
        /// Standard deviation, > 0.
        sigma: f64,
    },
    /// gauss2mf: left half-Gaussian (mean1, sigma1), right half-Gaussian (mean2, sigma2), 1 between.
    Gaussian2 {
        /// Centre of the left half.
        mean1: f64,
        /// Standard deviation of the left half, > 0.
        sigma1: f64,
        /// Centre of the right half.
        mean2: f64,
        /// Standard deviation of the right half, > 0.
        sigma2: f64,
    },
    /// gbellmf [a b c]: 1 / (1 + |(x - c) / a|^(2b)).
    Bell {
        /// Half-width `a` (membership 0.5 at center +- width).
        width: f64,
        /// Exponent `b`: the larger, the steeper the flanks.
        slope: f64,
        /// Centre `c`.
        center: f64,
    },
    /// sigmf [a c]: 1 / (1 + exp(-a (x - c))).
    Sigmoid {
        /// Slope `a` at the centre (negative: falling).
        slope: f64,
        /// Centre `c`, where membership is 0.5.
        center: f64,
    },
    /// dsigmf: |sig(a1, c1) - sig(a2, c2)|.
    DiffSigmoid {
        /// Slope of the first sigmoid.
        slope1: f64,
        /// Centre of the first sigmoid.
        center1: f64,
        /// Slope of the second sigmoid.
        slope2: f64,
        /// Centre of the second sigmoid.
        center2: f64,
    },
    /// psigmf: sig(a1, c1) * sig(a2, c2).
    ProdSigmoid {
        /// Slope of the first sigmoid.
        slope1: f64,
        /// Centre of the first sigmoid.
        center1: f64,
        /// Slope of the second sigmoid.
        slope2: f64,
        /// Centre of the second sigmoid.
        center2: f64,
    },
    /// smf [a b]: spline rising from 0 at a to 1 at b.
    SShape {
        /// Where the rise starts (membership 0).
        a: f64,
        /// Where the rise ends (membership 1).
        b: f64,
    },
    /// zmf [a b]: spline falling from 1 at a to 0 at b.
    ZShape {
        /// Where the fall starts (membership 1).
        a: f64,
        /// Where the fall ends (membership 0).
        b: f64,
    },
    /// pimf [a b c d] = smf(a, b) * zmf(c, d).
    PiShape {
        /// Left foot (membership 0).
        a: f64,
        /// Left shoulder (membership 1).
        b: f64,
        /// Right shoulder (membership 1).
        c: f64,
        /// Right foot (membership 0).
        d: f64,
    },
    /// 1 at exactly `at`, 0 elsewhere. As a Takagi-Sugeno output it is the value `at`.
    Singleton {
        /// The single point (or output value).
        at: f64,
    },
    /// Piecewise-linear through points sorted by x; beyond the ends it keeps the end values
    /// (IEC 61131-7 and fuzzylite's Discrete).
    Points(Vec<(f64, f64)>),
    /// Takagi-Sugeno output: a constant.
    Constant(f64),
    /// Takagi-Sugeno output: c_1 x_1 + ... + c_n x_n + c_0, coefficients in that order (MATLAB).
    Linear(Vec<f64>),
}

#[inline]
fn sig(a: f64, c: f64, x: f64) -> f64 {
    1.0 / (1.0 + (-a * (x - c)).exp())
}

#[inline]
fn smf(a: f64, b: f64, x: f64) -> f64 {
    if x <= a {
        0.0
    } else if x >= b {
        1.0
    } else if x <= 0.5 * (a + b) {
        let t = (x - a) / (b - a);
        2.0 * t * t
    } else {
        let t = (x - b) / (b - a);
        1.0 - 2.0 * t * t
    }
}

#[inline]
fn zmf(a: f64, b: f64, x: f64) -> f64 {
    if x <= a {
        1.0
    } else if x >= b {
        0.0
    } else if x <= 0.5 * (a + b) {
        let t = (x - a) / (b - a);
        1.0 - 2.0 * t * t
    } else {
        let t = (x - b) / (b - a);
        2.0 * t * t
    }
}

/// Triangle membership with shoulders handled as MATLAB's trimf does.
#[inline]
pub fn triangle(a: f64, b: f64, c: f64, x: f64) -> f64 {
    if x < a || x > c {
        0.0
    } else if x == b {
        1.0
    } else if x < b {
        (x - a) / (b - a)
    } else {
        (c - x) / (c - b)
    }
}

impl Term {
    /// The degree of membership of x (for `Constant`/`Linear`, see `value`).
    #[inline]
    pub fn membership(&self, x: f64) -> f64 {
        if x.is_nan() {
            return f64::NAN;
        }
        match self {
            Term::Triangle { a, b, c } => triangle(*a, *b, *c, x),
            Term::Trapezoid { a, b, c, d } => {
                if x < *a || x > *d {
                    0.0
                } else if x < *b {
                    if b > a {
                        (x - a) / (b - a)
                    } else {
                        1.0
                    }
                } else if x <= *c {
                    1.0
                } else if d > c {
                    (d - x) / (d - c)
                } else {
                    1.0
                }
            }
            Term::Gaussian { mean, sigma } => {
                let t = (x - mean) / sigma;
                (-0.5 * t * t).exp()
            }
            Term::Gaussian2 { mean1, sigma1, mean2, sigma2 } => {
                let l = if x < *mean1 { (-0.5 * ((x - mean1) / sigma1).powi(2)).exp() } else { 1.0 };
                let r = if x > *mean2 { (-0.5 * ((x - mean2) / sigma2).powi(2)).exp() } else { 1.0 };
                l * r
            }
            Term::Bell { width, slope, center } => 1.0 / (1.0 + ((x - center) / width).abs().powf(2.0 * slope)),
            Term::Sigmoid { slope, center } => sig(*slope, *center, x),
            Term::DiffSigmoid { slope1, center1, slope2, center2 } => {
                (sig(*slope1, *center1, x) - sig(*slope2, *center2, x)).abs()
            }
            Term::ProdSigmoid { slope1, center1, slope2, center2 } => {
                sig(*slope1, *center1, x) * sig(*slope2, *center2, x)
            }
            Term::SShape { a, b } => smf(*a, *b, x),
            Term::ZShape { a, b } => zmf(*a, *b, x),
            Term::PiShape { a, b, c, d } => smf(*a, *b, x) * zmf(*c, *d, x),
            Term::Singleton { at } => {
                if x == *at {
                    1.0
                } else {
                    0.0
                }
            }
            Term::Points(p) => points(p, x),
            Term::Constant(_) | Term::Linear(_) => f64::NAN,
        }
    }

    /// The value of a Takagi-Sugeno output term for the inputs (`Singleton` counts as a constant).
    #[inline]
    pub fn value(&self, inputs: &[f64]) -> f64 {
        match self {
            Term::Constant(c) => *c,
            Term::Singleton { at } => *at,
            Term::Linear(c) => {
                let n = inputs.len().min(c.len().saturating_sub(1));
                let mut v = c.last().copied().unwrap_or(0.0);
                for i in 0..n {
                    v += c[i] * inputs[i];
                }
                v
            }
            _ => f64::NAN,
        }
    }

    /// True for the kinds that are only meaningful as Takagi-Sugeno outputs.
    pub fn is_sugeno_output(&self) -> bool {
        matches!(self, Term::Constant(_) | Term::Linear(_))
    }

    /// Short kind name for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Term::Triangle { .. } => "triangle",
            Term::Trapezoid { .. } => "trapezoid",
            Term::Gaussian { .. } => "gaussian",
            Term::Gaussian2 { .. } => "gaussian2",
            Term::Bell { .. } => "bell",
            Term::Sigmoid { .. } => "sigmoid",
            Term::DiffSigmoid { .. } => "diff_sigmoid",
            Term::ProdSigmoid { .. } => "prod_sigmoid",
            Term::SShape { .. } => "s_shape",
            Term::ZShape { .. } => "z_shape",
            Term::PiShape { .. } => "pi_shape",
            Term::Singleton { .. } => "singleton",
            Term::Points(_) => "points",
            Term::Constant(_) => "constant",
            Term::Linear(_) => "linear",
        }
    }

    /// Checks the parameters; returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let ok = match self {
            Term::Triangle { a, b, c } => finite(&[*a, *b, *c]) && a <= b && b <= c && a < c,
            Term::Trapezoid { a, b, c, d } => finite(&[*a, *b, *c, *d]) && a <= b && b <= c && c <= d && a < d,
            Term::Gaussian { mean, sigma } => finite(&[*mean, *sigma]) && *sigma > 0.0,
            Term::Gaussian2 { mean1, sigma1, mean2, sigma2 } => {
                finite(&[*mean1, *sigma1, *mean2, *sigma2]) && *sigma1 > 0.0 && *sigma2 > 0.0
            }
            Term::Bell { width, slope, center } => finite(&[*width, *slope, *center]) && *width != 0.0,
            Term::Sigmoid { slope, center } => finite(&[*slope, *center]),
            Term::DiffSigmoid { slope1, center1, slope2, center2 }
            | Term::ProdSigmoid { slope1, center1, slope2, center2 } => finite(&[*slope1, *center1, *slope2, *center2]),
            Term::SShape { a, b } | Term::ZShape { a, b } => finite(&[*a, *b]) && a < b,
            Term::PiShape { a, b, c, d } => finite(&[*a, *b, *c, *d]) && a < b && c < d,
            Term::Singleton { at } => at.is_finite(),
            Term::Points(p) => {
                !p.is_empty()
                    && p.iter().all(|(x, y)| x.is_finite() && y.is_finite())
                    && p.windows(2).all(|w| w[0].0 <= w[1].0)
            }
            Term::Constant(c) => c.is_finite(),
            Term::Linear(c) => !c.is_empty() && finite(c),
        };
        if ok {
            Ok(())
        } else {
            Err(format!("invalid {} parameters {:?}", self.kind(), self))
        }
    }
}

fn points(p: &[(f64, f64)], x: f64) -> f64 {
    let (first, last) = (p[0], p[p.len() - 1]);
    if x <= first.0 {
        return first.1;
    }
    if x >= last.0 {
        return last.1;
    }
    // Few points: a linear scan beats a binary search here.
    for w in p.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x <= x1 {
            if x1 == x0 {
                return y1;
            }
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
        }
    }
    last.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_at_key_points() {
        let t = Term::Triangle { a: 0.0, b: 1.0, c: 3.0 };
        assert_eq!((t.membership(0.0), t.membership(1.0), t.membership(2.0), t.membership(4.0)), (0.0, 1.0, 0.5, 0.0));
        let sh = Term::Triangle { a: 0.0, b: 0.0, c: 2.0 };
        assert_eq!((sh.membership(0.0), sh.membership(1.0)), (1.0, 0.5));
        let tr = Term::Trapezoid { a: 0.0, b: 1.0, c: 2.0, d: 4.0 };
        assert_eq!((tr.membership(0.5), tr.membership(1.5), tr.membership(3.0)), (0.5, 1.0, 0.5));
        let g = Term::Gaussian { mean: 1.0, sigma: 2.0 };
        assert!((g.membership(3.0) - (-0.5f64).exp()).abs() < 1e-15);
        let b = Term::Bell { width: 2.0, slope: 1.0, center: 0.0 };
        assert!((b.membership(2.0) - 0.5).abs() < 1e-15);
        let s = Term::SShape { a: 0.0, b: 2.0 };
        assert_eq!((s.membership(0.0), s.membership(1.0), s.membership(2.0)), (0.0, 0.5, 1.0));
        let z = Term::ZShape { a: 0.0, b: 2.0 };
        assert_eq!(z.membership(1.0), 0.5);
        let p = Term::Points(vec![(0.0, 0.2), (1.0, 1.0), (2.0, 0.0)]);
        assert_eq!((p.membership(-5.0), p.membership(9.0)), (0.2, 0.0));
        assert!((p.membership(0.5) - 0.6).abs() < 1e-15);
        assert_eq!(Term::Linear(vec![2.0, -1.0, 0.5]).value(&[1.0, 3.0]), 2.0 - 3.0 + 0.5);
    }
}
