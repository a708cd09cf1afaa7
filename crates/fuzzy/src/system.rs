//! The description of a fuzzy system: variables, terms, rules and the inference settings.
//! `Engine` (engine.rs) evaluates it; `format` reads and writes it.

use crate::defuzz::{Defuzzifier, Resolution};
use crate::operator::{Hedge, SNorm, TNorm};
use crate::term::Term;
use crate::FuzzyError;

/// A named term of a variable.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTerm {
    /// Term name, unique within its variable.
    pub name: String,
    /// Membership function (or output value, for Takagi-Sugeno).
    pub term: Term,
}

/// An input or output variable with its range (universe of discourse).
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Variable name.
    pub name: String,
    /// Lower end of the range.
    pub min: f64,
    /// Upper end of the range.
    pub max: f64,
    /// Terms in order; rules refer to them by index.
    pub terms: Vec<NamedTerm>,
}

impl Variable {
    /// A variable on [min, max] with no terms.
    pub fn new(name: impl Into<String>, min: f64, max: f64) -> Self {
        Self { name: name.into(), min, max, terms: Vec::new() }
    }

    /// Adds a named term (builder).
    pub fn with_term(mut self, name: impl Into<String>, term: Term) -> Self {
        self.terms.push(NamedTerm { name: name.into(), term });
        self
    }

    /// Index of the term with this name.
    pub fn term_index(&self, name: &str) -> Option<usize> {
        self.terms.iter().position(|t| t.name == name)
    }
}

/// `variable is [hedges] term`; hedges in textual order (applied right to left, innermost last).
#[derive(Debug, Clone, PartialEq)]
pub struct Proposition {
    /// Index of the variable (into the system's inputs or outputs).
    pub variable: usize,
    /// Index of the term in that variable.
    pub term: usize,
    /// Hedges in textual order.
    pub hedges: Vec<Hedge>,
}

impl Proposition {
    /// `variable is term`, without hedges.
    pub fn new(variable: usize, term: usize) -> Self {
        Self { variable, term, hedges: Vec::new() }
    }

    /// Applies the hedges to a membership degree, innermost (last) first.
    #[inline]
    pub fn apply_hedges(&self, mut mu: f64) -> f64 {
        for h in self.hedges.iter().rev() {
            mu = h.apply(mu);
        }
        mu
    }
}

/// The if-part of a rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Antecedent {
    /// `variable is [hedges] term`.
    Is(Proposition),
    /// Both sides, combined with the system's `and` t-norm.
    And(Box<Antecedent>, Box<Antecedent>),
    /// Either side, combined with the system's `or` s-norm.
    Or(Box<Antecedent>, Box<Antecedent>),
}

/// The deepest antecedent tree a system may hold (parentheses and and/or chains together): the
/// evaluator recurses on it, so its depth is bounded before anything evaluates it.
pub const MAX_ANTECEDENT_DEPTH: usize = 256;
/// The most points of a Mamdani output grid (memory and time grow with it).
pub const MAX_RESOLUTION_POINTS: usize = 1_000_000;

impl Antecedent {
    /// Depth of the tree, computed without recursion (a tree deeper than the stack allows is
    /// measured all the same).
    pub fn depth(&self) -> usize {
        let mut stack = vec![(self, 1usize)];
        let mut deepest = 0;
        while let Some((a, d)) = stack.pop() {
            deepest = deepest.max(d);
            if let Antecedent::And(l, r) | Antecedent::Or(l, r) = a {
                stack.push((l, d + 1));
                stack.push((r, d + 1));
            }
        }
        deepest
    }
}

impl Drop for Antecedent {
    /// Drops deep trees iteratively: the default recursive drop would overflow the stack on the
    /// trees that `depth` refuses.
    fn drop(&mut self) {
        let mut stack: Vec<Antecedent> = Vec::new();
        let take = |a: &mut Antecedent| std::mem::replace(a, Antecedent::Is(Proposition::new(0, 0)));
        if let Antecedent::And(l, r) | Antecedent::Or(l, r) = self {
            stack.push(take(l));
            stack.push(take(r));
        }
        while let Some(mut a) = stack.pop() {
            if let Antecedent::And(l, r) | Antecedent::Or(l, r) = &mut a {
                stack.push(take(l));
                stack.push(take(r));
            }
        }
    }
}

/// A rule: if antecedent then consequents, with a weight in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// The if-part.
    pub antecedent: Antecedent,
    /// The then-part: output variables and their terms.
    pub consequents: Vec<Proposition>,
    /// Multiplies the antecedent's degree, in [0, 1].
    pub weight: f64,
}

/// Mamdani (fuzzy outputs, defuzzified) or Takagi-Sugeno (crisp outputs, weighted).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Fuzzy output sets, aggregated and defuzzified.
    Mamdani,
    /// Takagi-Sugeno: crisp rule outputs, weighted by firing strength.
    Sugeno,
}

/// What an input outside its range does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutOfRange {
    /// Clamp it to the range (default; the paper's system needs it).
    #[default]
    Clamp,
    /// Evaluate the terms at the raw value (MATLAB, fuzzylite without lock-range).
    AsIs,
    /// Give every output its no-rule value.
    Default,
}

/// What an output is when no rule fires for it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum NoRuleFired {
    /// The midpoint of the output range (MATLAB; default).
    #[default]
    Midpoint,
    /// A fixed value (fuzzylite's `default:`; NaN allowed).
    Value(f64),
}

/// A whole fuzzy inference system.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzySystem {
    /// System name.
    pub name: String,
    /// Mamdani or Takagi-Sugeno.
    pub kind: Kind,
    /// Input variables, in evaluation order.
    pub inputs: Vec<Variable>,
    /// Output variables, in evaluation order.
    pub outputs: Vec<Variable>,
    /// The rule base.
    pub rules: Vec<Rule>,
    /// T-norm for AND in antecedents.
    pub and: TNorm,
    /// S-norm for OR in antecedents.
    pub or: SNorm,
    /// T-norm applying a rule's strength to its consequent set (Mamdani).
    pub implication: TNorm,
    /// S-norm combining the rules' consequent sets (Mamdani).
    pub aggregation: SNorm,
    /// How each output is made crisp.
    pub defuzzifier: Defuzzifier,
    /// Sampling of the output range (Mamdani).
    pub resolution: Resolution,
    /// What an input outside its range does.
    pub out_of_range: OutOfRange,
    /// What an output is when no rule fires for it.
    pub no_rule: NoRuleFired,
}

impl FuzzySystem {
    /// An empty system with MATLAB's defaults for its kind (Mamdani: min, max, min, max,
    /// centroid; Sugeno: prod, probor, prod, sum, weighted average; for Sugeno systems implication
    /// and aggregation do not enter the result).
    pub fn new(name: impl Into<String>, kind: Kind) -> Self {
        let (and, or, implication, aggregation, defuzzifier) = match kind {
            Kind::Mamdani => (TNorm::Minimum, SNorm::Maximum, TNorm::Minimum, SNorm::Maximum, Defuzzifier::Centroid),
            Kind::Sugeno => (
                TNorm::Product,
                SNorm::ProbabilisticSum,
                TNorm::Product,
                SNorm::UnboundedSum,
                Defuzzifier::WeightedAverage,
            ),
        };
        Self {
            name: name.into(),
            kind,
            inputs: Vec::new(),
            outputs: Vec::new(),
            rules: Vec::new(),
            and,
            or,
            implication,
            aggregation,
            defuzzifier,
            resolution: Resolution::default(),
            out_of_range: OutOfRange::Clamp,
            no_rule: NoRuleFired::Midpoint,
        }
    }

    /// Index of the input with this name.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|v| v.name == name)
    }
    /// Index of the output with this name.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|v| v.name == name)
    }

    /// Adds the rules of a table: `table[i][j]` is the output term for `a`'s i-th term and `b`'s
    /// j-th term (term names as in the variables; "" leaves the cell empty).
    pub fn add_rule_table(&mut self, a: &str, b: &str, output: &str, table: &[Vec<&str>]) -> Result<(), FuzzyError> {
        let ia = self.input_index(a).ok_or_else(|| FuzzyError::invalid(format!("no input `{a}`")))?;
        let ib = self.input_index(b).ok_or_else(|| FuzzyError::invalid(format!("no input `{b}`")))?;
        let io = self.output_index(output).ok_or_else(|| FuzzyError::invalid(format!("no output `{output}`")))?;
        if table.len() != self.inputs[ia].terms.len() {
            return Err(FuzzyError::invalid(format!(
                "the table has {} rows; `{a}` has {} terms",
                table.len(),
                self.inputs[ia].terms.len()
            )));
        }
        for (i, row) in table.iter().enumerate() {
            if row.len() != self.inputs[ib].terms.len() {
                return Err(FuzzyError::invalid(format!(
                    "table row {i} has {} cells; `{b}` has {} terms",
                    row.len(),
                    self.inputs[ib].terms.len()
                )));
            }
            for (j, cell) in row.iter().enumerate() {
                if cell.is_empty() {
                    continue;
                }
                let t = self.outputs[io].term_index(cell).ok_or_else(|| {
                    FuzzyError::invalid(format!("table cell ({i}, {j}): output `{output}` has no term `{cell}`"))
                })?;
                self.rules.push(Rule {
                    antecedent: Antecedent::And(
                        Box::new(Antecedent::Is(Proposition::new(ia, i))),
                        Box::new(Antecedent::Is(Proposition::new(ib, j))),
                    ),
                    consequents: vec![Proposition::new(io, t)],
                    weight: 1.0,
                });
            }
        }
        Ok(())
    }

    /// Checks everything an engine relies on.
    pub fn validate(&self) -> Result<(), FuzzyError> {
        if self.inputs.is_empty() || self.outputs.is_empty() {
            return Err(FuzzyError::invalid("a system needs at least one input and one output"));
        }
        for (what, vars) in [("input", &self.inputs), ("output", &self.outputs)] {
            for v in vars.iter() {
                // The width too must be a finite number: grids and plots divide it.
                if !(v.min.is_finite() && v.max.is_finite() && v.min < v.max && (v.max - v.min).is_finite()) {
                    return Err(FuzzyError::invalid(format!(
                        "{what} `{}`: range [{}, {}] must be finite, increasing and no wider than a float holds",
                        v.name, v.min, v.max
                    )));
                }
                for t in &v.terms {
                    t.term
                        .validate()
                        .map_err(|e| FuzzyError::invalid(format!("{what} `{}`, term `{}`: {e}", v.name, t.name)))?;
                    let sugeno_only = t.term.is_sugeno_output();
                    if sugeno_only && (what == "input" || self.kind == Kind::Mamdani) {
                        return Err(FuzzyError::invalid(format!(
                            "{what} `{}`, term `{}`: {} terms only serve as Takagi-Sugeno outputs",
                            v.name,
                            t.name,
                            t.term.kind()
                        )));
                    }
                    if what == "output"
                        && self.kind == Kind::Sugeno
                        && !matches!(t.term, Term::Constant(_) | Term::Linear(_) | Term::Singleton { .. })
                    {
                        return Err(FuzzyError::invalid(format!(
                            "output `{}`, term `{}`: a Takagi-Sugeno output term must be constant, linear or singleton",
                            v.name, t.name
                        )));
                    }
                    if let Term::Linear(c) = &t.term {
                        if c.len() != self.inputs.len() + 1 {
                            return Err(FuzzyError::invalid(format!(
                                "output `{}`, term `{}`: a linear term needs {} coefficients (one per input and a constant)",
                                v.name,
                                t.name,
                                self.inputs.len() + 1
                            )));
                        }
                    }
                }
            }
        }
        let sugeno_defuzz = matches!(self.defuzzifier, Defuzzifier::WeightedAverage | Defuzzifier::WeightedSum);
        if (self.kind == Kind::Sugeno) != sugeno_defuzz {
            return Err(FuzzyError::invalid(format!(
                "defuzzifier {:?} does not suit a {:?} system",
                self.defuzzifier, self.kind
            )));
        }
        if self.resolution.points < 2 || self.resolution.points > MAX_RESOLUTION_POINTS {
            return Err(FuzzyError::invalid(format!(
                "resolution of {} points: use 2 to {MAX_RESOLUTION_POINTS} (each output grid takes 8 bytes a point)",
                self.resolution.points
            )));
        }
        for (k, r) in self.rules.iter().enumerate() {
            let d = r.antecedent.depth();
            if d > MAX_ANTECEDENT_DEPTH {
                return Err(FuzzyError::invalid(format!(
                    "rule {}: its antecedent nests {d} deep; at most {MAX_ANTECEDENT_DEPTH} (split the rule)",
                    k + 1
                )));
            }
            if !(r.weight.is_finite() && (0.0..=1.0).contains(&r.weight)) {
                return Err(FuzzyError::invalid(format!("rule {}: weight {} must lie in [0, 1]", k + 1, r.weight)));
            }
            let mut bad = None;
            visit(&r.antecedent, &mut |p| {
                if p.variable >= self.inputs.len() || p.term >= self.inputs[p.variable].terms.len() {
                    bad = Some(format!("rule {}: antecedent names a missing input or term", k + 1));
                }
            });
            if let Some(b) = bad {
                return Err(FuzzyError::invalid(b));
            }
            if r.consequents.is_empty() {
                return Err(FuzzyError::invalid(format!("rule {}: no consequent", k + 1)));
            }
            for c in &r.consequents {
                if c.variable >= self.outputs.len() || c.term >= self.outputs[c.variable].terms.len() {
                    return Err(FuzzyError::invalid(format!(
                        "rule {}: consequent names a missing output or term",
                        k + 1
                    )));
                }
                if self.kind == Kind::Sugeno && !c.hedges.is_empty() {
                    return Err(FuzzyError::invalid(format!("rule {}: hedges on a Takagi-Sugeno consequent", k + 1)));
                }
            }
        }
        Ok(())
    }
}

/// Calls `f` on every proposition of an antecedent.
pub fn visit(a: &Antecedent, f: &mut impl FnMut(&Proposition)) {
    match a {
        Antecedent::Is(p) => f(p),
        Antecedent::And(x, y) | Antecedent::Or(x, y) => {
            visit(x, f);
            visit(y, f);
        }
    }
}
