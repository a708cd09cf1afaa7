//! The compiled fast path for the case FBSC uses: two inputs partitioned by triangles (at most two
//! overlapping at any point), one Takagi-Sugeno output with constant (or singleton) terms, AND by
//! minimum or product, weighted average or sum. No allocation, no dynamic dispatch per rule: an
//! input's segment is found by a search over its breakpoints, its (at most two) active terms are
//! linear there, and at most four table cells combine.

use crate::defuzz::Defuzzifier;
use crate::operator::TNorm;
use crate::system::{Antecedent, FuzzySystem, Kind, NoRuleFired, OutOfRange};
use crate::term::Term;
use crate::FuzzyError;

/// Up to two active terms on a segment: membership = (x - anchor) scale + level. For a rising
/// side anchor = a, scale = 1/(b - a); falling: anchor = c, scale = -1/(c - b); so a degree is
/// exactly 0 where its side starts, as in the general engine. Constant pieces have scale 0.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Active {
    n: u8,
    term: [u16; 2],
    anchor: [f64; 2],
    scale: [f64; 2],
    level: [f64; 2],
}

#[derive(Debug, Clone, PartialEq)]
struct Axis {
    min: f64,
    max: f64,
    /// Sorted, deduplicated breakpoints; segment s is [bp[s], bp[s+1]].
    bp: Vec<f64>,
    seg: Vec<Active>,
    /// Active terms exactly at each breakpoint (a term's peak or shoulder lies there).
    at_bp: Vec<Active>,
    /// 1 / spacing when the breakpoints are equally spaced (the paper's are): the segment is then
    /// computed, not searched.
    uniform_inv: Option<f64>,
}

impl Axis {
    fn build(v: &crate::system::Variable, name: &str) -> Result<Self, FuzzyError> {
        let mut tri = Vec::new();
        for t in &v.terms {
            match t.term {
                Term::Triangle { a, b, c } => tri.push((a, b, c)),
                _ => {
                    return Err(FuzzyError::invalid(format!(
                        "compiled path: input `{name}` term `{}` is a {}, not a triangle",
                        t.name,
                        t.term.kind()
                    )))
                }
            }
        }
        let mut bp: Vec<f64> = tri.iter().flat_map(|&(a, b, c)| [a, b, c]).chain([v.min, v.max]).collect();
        bp.sort_by(f64::total_cmp);
        bp.dedup();
        let active_at = |x: f64, on_segment: Option<(f64, f64)>| -> Result<Active, FuzzyError> {
            let mut act = Active::default();
            for (k, &(a, b, c)) in tri.iter().enumerate() {
                let mu = crate::term::triangle(a, b, c, x);
                if mu <= 0.0 {
                    continue;
                }
                if act.n == 2 {
                    return Err(FuzzyError::invalid(format!(
                        "compiled path: more than two terms of `{name}` overlap at {x}"
                    )));
                }
                let (anchor, scale, level) = match on_segment {
                    None => (0.0, 0.0, mu),
                    Some((lo, hi)) => {
                        if hi <= b && b > a {
                            (a, 1.0 / (b - a), 0.0)
                        } else if lo >= b && c > b {
                            (c, -1.0 / (c - b), 0.0)
                        } else {
                            (0.0, 0.0, mu)
                        }
                    }
                };
                let i = act.n as usize;
                act.term[i] = k as u16;
                act.anchor[i] = anchor;
                act.scale[i] = scale;
                act.level[i] = level;
                act.n += 1;
            }
            Ok(act)
        };
        let mut seg = Vec::new();
        for w in bp.windows(2) {
            seg.push(active_at(0.5 * (w[0] + w[1]), Some((w[0], w[1])))?);
        }
        let at_bp = bp.iter().map(|&x| active_at(x, None)).collect::<Result<Vec<_>, _>>()?;
        let h = (bp[bp.len() - 1] - bp[0]) / (bp.len() - 1) as f64;
        let uniform = bp.len() > 2 && bp.windows(2).all(|w| ((w[1] - w[0]) - h).abs() <= 1e-9 * h.abs());
        let uniform_inv = uniform.then(|| 1.0 / h);
        Ok(Self { min: v.min, max: v.max, bp, seg, at_bp, uniform_inv })
    }

    /// The active terms and their degrees at x.
    #[inline(always)]
    fn eval(&self, x: f64) -> (Active, [f64; 2]) {
        let bp = &self.bp;
        let n = bp.len();
        if x <= bp[0] || x >= bp[n - 1] || n < 2 {
            let act = if x == bp[0] {
                self.at_bp[0]
            } else if x == bp[n - 1] {
                self.at_bp[n - 1]
            } else {
                Active::default()
            };
            return (act, act.level);
        }
        let s = match self.uniform_inv {
            Some(inv) => {
                // Computed index, corrected by one where rounding put it across a breakpoint.
                // x > bp[0] here, so the quotient is >= 0 (and finite): i64's conversion is
                // one instruction where usize's needs an unsigned fix-up.
                let mut s = ((((x - bp[0]) * inv) as i64) as usize).min(n - 2);
                if x < bp[s] {
                    s -= 1;
                } else if x >= bp[s + 1] {
                    s += 1;
                }
                s
            }
            None => bp.partition_point(|&b| b <= x) - 1,
        };
        let act = self.seg[s];
        let mu = |i: usize| (x - act.anchor[i]) * act.scale[i] + act.level[i];
        (act, [mu(0), mu(1)])
    }
}

/// A compiled two-input grid system.
#[derive(Debug, Clone, PartialEq)]
pub struct CompiledGrid2 {
    axes: [Axis; 2],
    /// Per cell (i, j): [sum of rule weight times output value, sum of rule weights].
    cells: Vec<[f64; 2]>,
    cols: usize,
    and: TNorm,
    weighted_sum: bool,
    out_of_range: OutOfRange,
    no_rule: f64,
}

impl CompiledGrid2 {
    /// Compiles a system of the supported shape; the error says what does not fit.
    pub fn compile(sys: &FuzzySystem) -> Result<Self, FuzzyError> {
        sys.validate()?;
        let fail = |m: &str| Err(FuzzyError::invalid(format!("compiled path: {m}")));
        if sys.kind != Kind::Sugeno {
            return fail("needs a Takagi-Sugeno system");
        }
        if sys.inputs.len() != 2 || sys.outputs.len() != 1 {
            return fail("needs exactly two inputs and one output");
        }
        if !matches!(sys.and, TNorm::Minimum | TNorm::Product) {
            return fail("needs AND by minimum or product");
        }
        let weighted_sum = match sys.defuzzifier {
            Defuzzifier::WeightedAverage => false,
            Defuzzifier::WeightedSum => true,
            _ => return fail("needs weighted average or weighted sum"),
        };
        let axes =
            [Axis::build(&sys.inputs[0], &sys.inputs[0].name)?, Axis::build(&sys.inputs[1], &sys.inputs[1].name)?];
        let (rows, cols) = (sys.inputs[0].terms.len(), sys.inputs[1].terms.len());
        let mut num = vec![0.0; rows * cols];
        let mut den = vec![0.0; rows * cols];
        for (k, r) in sys.rules.iter().enumerate() {
            let (p, q) = match &r.antecedent {
                Antecedent::And(a, b) => match (a.as_ref(), b.as_ref()) {
                    (Antecedent::Is(p), Antecedent::Is(q)) if p.hedges.is_empty() && q.hedges.is_empty() => (p, q),
                    _ => return fail(&format!("rule {} is not `a is X and b is Y` without hedges", k + 1)),
                },
                _ => return fail(&format!("rule {} is not `a is X and b is Y`", k + 1)),
            };
            let (i, j) = match (p.variable, q.variable) {
                (0, 1) => (p.term, q.term),
                (1, 0) => (q.term, p.term),
                _ => return fail(&format!("rule {} does not name both inputs", k + 1)),
            };
            for c in &r.consequents {
                let z = match sys.outputs[0].terms[c.term].term {
                    Term::Constant(z) | Term::Singleton { at: z } => z,
                    _ => return fail("output terms must be constants or singletons"),
                };
                num[i * cols + j] += r.weight * z;
                den[i * cols + j] += r.weight;
            }
        }
        let o = &sys.outputs[0];
        let no_rule = match sys.no_rule {
            NoRuleFired::Midpoint => 0.5 * (o.min + o.max),
            NoRuleFired::Value(v) => v,
        };
        let cells = num.iter().zip(&den).map(|(n, d)| [*n, *d]).collect();
        Ok(Self { axes, cells, cols, and: sys.and, weighted_sum, out_of_range: sys.out_of_range, no_rule })
    }

    /// Evaluates at (a, b).
    #[inline]
    pub fn eval(&self, a: f64, b: f64) -> f64 {
        if a.is_nan() || b.is_nan() {
            return f64::NAN;
        }
        let (ax, bx) = (&self.axes[0], &self.axes[1]);
        let (a, b) = match self.out_of_range {
            OutOfRange::Clamp => (a.clamp(ax.min, ax.max), b.clamp(bx.min, bx.max)),
            OutOfRange::AsIs => (a, b),
            OutOfRange::Default => {
                if a < ax.min || a > ax.max || b < bx.min || b > bx.max {
                    return self.no_rule;
                }
                (a, b)
            }
        };
        let (pa, ma) = ax.eval(a);
        let (pb, mb) = bx.eval(b);
        // Always 2 x 2: an unused slot has degree 0 and term 0, so it adds nothing (T(0, y) = 0),
        // and the loop has no data-dependent branch.
        let (mut num, mut den) = (0.0, 0.0);
        let product = self.and == TNorm::Product;
        for (ti, ma) in pa.term.iter().zip(ma) {
            let row = *ti as usize * self.cols;
            for (tj, mb) in pb.term.iter().zip(mb) {
                let w = if product { ma * mb } else { ma.min(mb) };
                let c = self.cells[row + *tj as usize];
                num += w * c[0];
                den += w * c[1];
            }
        }
        if self.weighted_sum {
            num
        } else if den > 0.0 {
            num / den
        } else {
            self.no_rule
        }
    }
}
