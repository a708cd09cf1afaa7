//! The general inference engine. Built once from a `FuzzySystem` (it samples every Mamdani
//! output term on the output grid up front), then evaluated with no allocation per inference.

use crate::defuzz::{defuzzify, Defuzzifier};
use crate::operator::{SNorm, TNorm};
use crate::system::{Antecedent, FuzzySystem, Kind, NoRuleFired, OutOfRange};
use crate::FuzzyError;

/// What one inference did, for plots and debugging.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// The inputs after the out-of-range policy.
    pub inputs: Vec<f64>,
    /// Firing strength of every rule (antecedent degree times weight).
    pub rule_strengths: Vec<f64>,
    /// Per output: the aggregated set as (x, mu) on the grid (Mamdani only).
    pub aggregated: Vec<Option<Vec<(f64, f64)>>>,
    /// The crisp outputs, one per output variable.
    pub outputs: Vec<f64>,
}

/// An evaluator of a fuzzy system.
#[derive(Debug, Clone)]
pub struct Engine {
    system: FuzzySystem,
    /// Per output: grid points (Mamdani).
    grids: Vec<Vec<f64>>,
    /// Per output, per term: membership on the grid (Mamdani).
    term_grid: Vec<Vec<Vec<f64>>>,
    /// With max aggregation, rules sharing a consequent term can be merged first:
    /// max_r T(w_r, mu) = T(max_r w_r, mu) for any t-norm (monotone).
    group_by_term: bool,
    strengths: Vec<f64>,
    term_strength: Vec<Vec<f64>>,
    agg: Vec<f64>,
    x: Vec<f64>,
    /// Memberships of every input term, and where each input's terms start.
    mu: Vec<f64>,
    offset: Vec<usize>,
}

/// The degree of an antecedent from the inputs' memberships `mu` (input v's term t at
/// `mu[offset[v] + t]`), so that each membership is computed once per inference.
#[inline]
fn degree(sys: &FuzzySystem, a: &Antecedent, mu: &[f64], offset: &[usize]) -> f64 {
    match a {
        Antecedent::Is(p) => p.apply_hedges(mu[offset[p.variable] + p.term]),
        Antecedent::And(l, r) => sys.and.apply(degree(sys, l, mu, offset), degree(sys, r, mu, offset)),
        Antecedent::Or(l, r) => sys.or.apply(degree(sys, l, mu, offset), degree(sys, r, mu, offset)),
    }
}

impl Engine {
    /// Validates the system and samples its Mamdani output terms on the output grid.
    pub fn new(system: FuzzySystem) -> Result<Self, FuzzyError> {
        system.validate()?;
        let mamdani = system.kind == Kind::Mamdani;
        let mut grids = Vec::new();
        let mut term_grid = Vec::new();
        for o in &system.outputs {
            if mamdani {
                let g = system.resolution.sample_points(o.min, o.max);
                term_grid.push(o.terms.iter().map(|t| g.iter().map(|&y| t.term.membership(y)).collect()).collect());
                grids.push(g);
            } else {
                grids.push(Vec::new());
                term_grid.push(Vec::new());
            }
        }
        let n = if mamdani { system.resolution.points } else { 0 };
        let mut offset = Vec::with_capacity(system.inputs.len());
        let mut total = 0;
        for v in &system.inputs {
            offset.push(total);
            total += v.terms.len();
        }
        Ok(Self {
            mu: vec![0.0; total],
            offset,
            group_by_term: system.aggregation == SNorm::Maximum,
            strengths: vec![0.0; system.rules.len()],
            term_strength: system.outputs.iter().map(|o| vec![0.0; o.terms.len()]).collect(),
            agg: vec![0.0; n],
            x: vec![0.0; system.inputs.len()],
            grids,
            term_grid,
            system,
        })
    }

    /// The system this engine evaluates.
    pub fn system(&self) -> &FuzzySystem {
        &self.system
    }

    fn no_rule_value(&self, o: usize) -> f64 {
        match self.system.no_rule {
            NoRuleFired::Midpoint => 0.5 * (self.system.outputs[o].min + self.system.outputs[o].max),
            NoRuleFired::Value(v) => v,
        }
    }

    /// Evaluates the system: one value per input in, one per output out.
    pub fn evaluate(&mut self, inputs: &[f64], outputs: &mut [f64]) -> Result<(), FuzzyError> {
        if inputs.len() != self.system.inputs.len() || outputs.len() != self.system.outputs.len() {
            return Err(FuzzyError::invalid(format!(
                "`{}` takes {} inputs and gives {} outputs; got {} and {}",
                self.system.name,
                self.system.inputs.len(),
                self.system.outputs.len(),
                inputs.len(),
                outputs.len()
            )));
        }
        self.run(inputs, outputs);
        Ok(())
    }

    /// Evaluates a single-output system.
    pub fn evaluate1(&mut self, inputs: &[f64]) -> Result<f64, FuzzyError> {
        let mut out = [0.0];
        self.evaluate(inputs, &mut out)?;
        Ok(out[0])
    }

    /// Evaluates and reports fired strengths and aggregated sets.
    pub fn trace(&mut self, inputs: &[f64]) -> Result<Trace, FuzzyError> {
        let mut outputs = vec![0.0; self.system.outputs.len()];
        if inputs.len() != self.system.inputs.len() {
            return Err(FuzzyError::invalid(format!(
                "expected {} inputs, got {}",
                self.system.inputs.len(),
                inputs.len()
            )));
        }
        let mut aggregated = Vec::new();
        self.run_traced(inputs, &mut outputs, &mut aggregated);
        Ok(Trace { inputs: self.x.clone(), rule_strengths: self.strengths.clone(), aggregated, outputs })
    }

    fn run_traced(&mut self, inputs: &[f64], outputs: &mut [f64], aggregated: &mut Vec<Option<Vec<(f64, f64)>>>) {
        self.run(inputs, outputs);
        // Rebuild each output's aggregated set (run() reuses one scratch buffer for all outputs).
        aggregated.clear();
        for o in 0..self.system.outputs.len() {
            if self.system.kind == Kind::Mamdani {
                self.aggregate(o);
                aggregated.push(Some(self.grids[o].iter().copied().zip(self.agg.iter().copied()).collect()));
            } else {
                aggregated.push(None);
            }
        }
    }

    fn run(&mut self, inputs: &[f64], outputs: &mut [f64]) {
        let sys = &self.system;
        if inputs.iter().any(|v| v.is_nan()) {
            outputs.fill(f64::NAN);
            self.strengths.fill(f64::NAN);
            return;
        }
        let mut outside = false;
        for (i, v) in sys.inputs.iter().enumerate() {
            let x = inputs[i];
            outside |= x < v.min || x > v.max;
            self.x[i] = match sys.out_of_range {
                OutOfRange::Clamp => x.clamp(v.min, v.max),
                _ => x,
            };
        }
        if outside && sys.out_of_range == OutOfRange::Default {
            self.strengths.fill(0.0);
            for (o, out) in outputs.iter_mut().enumerate() {
                *out = self.no_rule_value(o);
            }
            return;
        }
        for (i, v) in sys.inputs.iter().enumerate() {
            let o = self.offset[i];
            for (t, nt) in v.terms.iter().enumerate() {
                self.mu[o + t] = nt.term.membership(self.x[i]);
            }
        }
        for (k, r) in sys.rules.iter().enumerate() {
            self.strengths[k] = r.weight * degree(sys, &r.antecedent, &self.mu, &self.offset);
        }
        let kind = sys.kind;
        for (o, out) in outputs.iter_mut().enumerate() {
            *out = match kind {
                Kind::Sugeno => self.sugeno(o),
                Kind::Mamdani => {
                    let any = self.aggregate(o);
                    let v = if any { defuzzify(self.system.defuzzifier, &self.grids[o], &self.agg) } else { None };
                    v.unwrap_or_else(|| self.no_rule_value(o))
                }
            };
        }
    }

    fn sugeno(&self, o: usize) -> f64 {
        let sys = &self.system;
        let (mut num, mut den) = (0.0, 0.0);
        for (k, r) in sys.rules.iter().enumerate() {
            let w = self.strengths[k];
            if w == 0.0 {
                continue;
            }
            for c in r.consequents.iter().filter(|c| c.variable == o) {
                num += w * sys.outputs[o].terms[c.term].term.value(&self.x);
                den += w;
            }
        }
        match sys.defuzzifier {
            Defuzzifier::WeightedSum => num,
            _ if den > 0.0 => num / den,
            _ => self.no_rule_value(o),
        }
    }

    /// Builds output o's aggregated set in `agg`; false if no rule fired for it.
    fn aggregate(&mut self, o: usize) -> bool {
        let sys = &self.system;
        let imp = sys.implication;
        let aggr = sys.aggregation;
        self.agg.fill(0.0);
        let ts = &mut self.term_strength[o];
        ts.fill(0.0);
        let mut any = false;
        for (k, r) in sys.rules.iter().enumerate() {
            let w = self.strengths[k];
            if w <= 0.0 {
                continue;
            }
            for c in r.consequents.iter().filter(|c| c.variable == o) {
                any = true;
                if self.group_by_term && c.hedges.is_empty() {
                    ts[c.term] = ts[c.term].max(w);
                } else {
                    // Implication and aggregation point by point (T(0, mu) = 0 and S(a, 0) = a make
                    // skipping unfired rules exact).
                    for (a, m) in self.agg.iter_mut().zip(&self.term_grid[o][c.term]) {
                        *a = aggr.apply(*a, imp.apply(w, c.apply_hedges(*m)));
                    }
                }
            }
        }
        if self.group_by_term {
            for (t, &w) in ts.iter().enumerate() {
                if w > 0.0 {
                    let grid = &self.term_grid[o][t];
                    // The common implications get their own loops (they vectorise).
                    match imp {
                        TNorm::Minimum => self.agg.iter_mut().zip(grid).for_each(|(a, m)| *a = a.max(w.min(*m))),
                        TNorm::Product => self.agg.iter_mut().zip(grid).for_each(|(a, m)| *a = a.max(w * m)),
                        _ => self.agg.iter_mut().zip(grid).for_each(|(a, m)| *a = a.max(imp.apply(w, *m))),
                    }
                }
            }
        }
        any
    }
}
