//! MATLAB Fuzzy Logic Toolbox `.fis` (version 2.0 text format).
//!
//! Supported: mamdani and sugeno; AndMethod min/prod, OrMethod max/probor, ImpMethod min/prod,
//! AggMethod max/sum/probor, DefuzzMethod centroid/bisector/mom/som/lom/wtaver/wtsum; MF types
//! trimf trapmf gaussmf gauss2mf gbellmf sigmf dsigmf psigmf smf zmf pimf constant linear; rules
//! with weights, NOT (negative indices) and AND/OR connection. Not expressible in .fis: hedges other
//! than NOT, nested AND/OR, piecewise-linear terms, singletons outside Sugeno outputs, the other
//! norms. MATLAB evaluates inputs outside their range as they are (our import: `AsIs`), and an
//! output with no rule fired takes the range's midpoint.

use super::{fmt_num, parse_num, Directive};
use crate::defuzz::{Defuzzifier, Resolution};
use crate::operator::{Hedge, SNorm, TNorm};
use crate::system::{Antecedent, FuzzySystem, Kind, NoRuleFired, OutOfRange, Proposition, Rule, Variable};
use crate::term::Term;
use crate::FuzzyError;

fn unquote(s: &str) -> String {
    s.trim().trim_matches('\'').to_string()
}

fn parse_vec(s: &str, line: usize) -> Result<Vec<f64>, FuzzyError> {
    let s = s.trim();
    let inner = s
        .strip_prefix('[')
        .and_then(|r| r.strip_suffix(']'))
        .ok_or_else(|| FuzzyError::parse(line, format!("expected a vector like [0 1 2], found `{s}`")))?;
    inner
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| parse_num(t).ok_or_else(|| FuzzyError::parse(line, format!("`{t}` is not a number"))))
        .collect()
}

fn mf(kind: &str, p: &[f64], line: usize) -> Result<Term, FuzzyError> {
    let need = |n: usize| {
        if p.len() == n {
            Ok(())
        } else {
            Err(FuzzyError::parse(line, format!("{kind} takes {n} parameters, found {}", p.len())))
        }
    };
    Ok(match kind {
        "trimf" => {
            need(3)?;
            Term::Triangle { a: p[0], b: p[1], c: p[2] }
        }
        "trapmf" => {
            need(4)?;
            Term::Trapezoid { a: p[0], b: p[1], c: p[2], d: p[3] }
        }
        "gaussmf" => {
            need(2)?;
            Term::Gaussian { sigma: p[0], mean: p[1] }
        }
        "gauss2mf" => {
            need(4)?;
            Term::Gaussian2 { sigma1: p[0], mean1: p[1], sigma2: p[2], mean2: p[3] }
        }
        "gbellmf" => {
            need(3)?;
            Term::Bell { width: p[0], slope: p[1], center: p[2] }
        }
        "sigmf" => {
            need(2)?;
            Term::Sigmoid { slope: p[0], center: p[1] }
        }
        "dsigmf" => {
            need(4)?;
            Term::DiffSigmoid { slope1: p[0], center1: p[1], slope2: p[2], center2: p[3] }
        }
        "psigmf" => {
            need(4)?;
            Term::ProdSigmoid { slope1: p[0], center1: p[1], slope2: p[2], center2: p[3] }
        }
        "smf" => {
            need(2)?;
            Term::SShape { a: p[0], b: p[1] }
        }
        "zmf" => {
            need(2)?;
            Term::ZShape { a: p[0], b: p[1] }
        }
        "pimf" => {
            need(4)?;
            Term::PiShape { a: p[0], b: p[1], c: p[2], d: p[3] }
        }
        "constant" => {
            need(1)?;
            Term::Constant(p[0])
        }
        "linear" => Term::Linear(p.to_vec()),
        other => return Err(FuzzyError::parse(line, format!("unsupported membership function type `{other}`"))),
    })
}

#[derive(PartialEq)]
enum Section {
    None,
    System,
    Input(usize),
    Output(usize),
    Rules,
}

/// Parses a .fis file.
pub fn parse(text: &str) -> Result<FuzzySystem, FuzzyError> {
    let mut sys = FuzzySystem::new("", Kind::Mamdani);
    let mut section = Section::None;
    let mut kind_set = false;
    let mut methods: Vec<(String, String, usize)> = Vec::new();
    let mut counts: Vec<(&'static str, usize, usize)> = Vec::new();
    let mut directive = Directive::default();
    let mut rule_lines: Vec<(usize, String)> = Vec::new();
    let mut saw_system = false;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let l = raw.trim();
        if l.is_empty() {
            continue;
        }
        if let Some(c) = l.strip_prefix('%').or_else(|| l.strip_prefix('#')) {
            if let Some(d) = Directive::parse(c, line)? {
                directive = d;
            }
            continue;
        }
        if l.starts_with('[') {
            let name = l.trim_start_matches('[').trim_end_matches(']');
            section = if name == "System" {
                saw_system = true;
                Section::System
            } else if name == "Rules" {
                Section::Rules
            } else if let Some(n) = name.strip_prefix("Input").and_then(|n| n.parse::<usize>().ok()) {
                if n != sys.inputs.len() + 1 {
                    return Err(FuzzyError::parse(
                        line,
                        format!("expected [Input{}], found [{name}]", sys.inputs.len() + 1),
                    ));
                }
                sys.inputs.push(Variable::new("", 0.0, 1.0));
                Section::Input(n - 1)
            } else if let Some(n) = name.strip_prefix("Output").and_then(|n| n.parse::<usize>().ok()) {
                if n != sys.outputs.len() + 1 {
                    return Err(FuzzyError::parse(
                        line,
                        format!("expected [Output{}], found [{name}]", sys.outputs.len() + 1),
                    ));
                }
                sys.outputs.push(Variable::new("", 0.0, 1.0));
                Section::Output(n - 1)
            } else {
                return Err(FuzzyError::parse(line, format!("unknown section [{name}]")));
            };
            continue;
        }
        if section == Section::Rules {
            rule_lines.push((line, l.to_string()));
            continue;
        }
        let (key, value) =
            l.split_once('=').ok_or_else(|| FuzzyError::parse(line, format!("expected key=value, found `{l}`")))?;
        let (key, value) = (key.trim(), value.trim());
        match &section {
            Section::None => return Err(FuzzyError::parse(line, "a .fis file starts with [System]")),
            Section::Rules => {}
            Section::System => match key {
                "Name" => sys.name = unquote(value),
                "Type" => {
                    let k = unquote(value).to_ascii_lowercase();
                    sys.kind = match k.as_str() {
                        "mamdani" => Kind::Mamdani,
                        "sugeno" => Kind::Sugeno,
                        other => {
                            return Err(FuzzyError::parse(
                                line,
                                format!("Type `{other}`: expected 'mamdani' or 'sugeno'"),
                            ))
                        }
                    };
                    kind_set = true;
                }
                "Version" => {}
                "NumInputs" | "NumOutputs" | "NumRules" => {
                    let n = value
                        .parse::<usize>()
                        .map_err(|_| FuzzyError::parse(line, format!("{key} `{value}` is not a count")))?;
                    let k: &'static str = match key {
                        "NumInputs" => "inputs",
                        "NumOutputs" => "outputs",
                        _ => "rules",
                    };
                    counts.push((k, n, line));
                }
                "AndMethod" | "OrMethod" | "ImpMethod" | "AggMethod" | "DefuzzMethod" => {
                    methods.push((key.to_string(), unquote(value).to_ascii_lowercase(), line))
                }
                other => return Err(FuzzyError::parse(line, format!("unknown [System] key `{other}`"))),
            },
            Section::Input(k) | Section::Output(k) => {
                let k = *k;
                let v = if matches!(section, Section::Input(_)) { &mut sys.inputs[k] } else { &mut sys.outputs[k] };
                match key {
                    "Name" => v.name = unquote(value),
                    "Range" => {
                        let r = parse_vec(value, line)?;
                        if r.len() != 2 {
                            return Err(FuzzyError::parse(line, "Range takes two numbers [min max]"));
                        }
                        v.min = r[0];
                        v.max = r[1];
                    }
                    "NumMFs" => {}
                    k if k.starts_with("MF") => {
                        // MF1='name':'type',[params]
                        let (name, rest) = value
                            .split_once(':')
                            .ok_or_else(|| FuzzyError::parse(line, "expected MFn='name':'type',[params]"))?;
                        let (ty, params) = rest
                            .split_once(',')
                            .ok_or_else(|| FuzzyError::parse(line, "expected 'type',[params] after the colon"))?;
                        let p = parse_vec(params, line)?;
                        v.terms
                            .push(crate::system::NamedTerm { name: unquote(name), term: mf(&unquote(ty), &p, line)? });
                    }
                    other => return Err(FuzzyError::parse(line, format!("unknown variable key `{other}`"))),
                }
            }
        }
    }
    if !saw_system {
        return Err(FuzzyError::parse(1, "no [System] section: is this a .fis file?"));
    }
    if !kind_set {
        return Err(FuzzyError::parse(1, "[System] needs Type='mamdani' or Type='sugeno'"));
    }
    // Defaults follow the kind, then the methods override them.
    let defaults = FuzzySystem::new("", sys.kind);
    sys.and = defaults.and;
    sys.or = defaults.or;
    sys.defuzzifier = defaults.defuzzifier;
    sys.implication = defaults.implication;
    sys.aggregation = defaults.aggregation;
    for (key, v, line) in &methods {
        let bad = || FuzzyError::parse(*line, format!("{key} `{v}` is not supported"));
        match key.as_str() {
            "AndMethod" => {
                sys.and = match v.as_str() {
                    "min" => TNorm::Minimum,
                    "prod" => TNorm::Product,
                    _ => return Err(bad()),
                }
            }
            "OrMethod" => {
                sys.or = match v.as_str() {
                    "max" => SNorm::Maximum,
                    "probor" => SNorm::ProbabilisticSum,
                    _ => return Err(bad()),
                }
            }
            "ImpMethod" => {
                sys.implication = match v.as_str() {
                    "min" => TNorm::Minimum,
                    "prod" => TNorm::Product,
                    _ => return Err(bad()),
                }
            }
            "AggMethod" => {
                sys.aggregation = match v.as_str() {
                    "max" => SNorm::Maximum,
                    "sum" => SNorm::UnboundedSum,
                    "probor" => SNorm::ProbabilisticSum,
                    _ => return Err(bad()),
                }
            }
            _ => {
                sys.defuzzifier = match v.as_str() {
                    "centroid" => Defuzzifier::Centroid,
                    "bisector" => Defuzzifier::Bisector,
                    "mom" => Defuzzifier::MeanOfMaximum,
                    "som" => Defuzzifier::SmallestOfMaximum,
                    "lom" => Defuzzifier::LargestOfMaximum,
                    "wtaver" => Defuzzifier::WeightedAverage,
                    "wtsum" => Defuzzifier::WeightedSum,
                    _ => return Err(bad()),
                }
            }
        }
    }
    sys.out_of_range = OutOfRange::AsIs;
    sys.no_rule = NoRuleFired::Midpoint;
    sys.resolution = Resolution::default();
    directive.apply(&mut sys);
    for (line, l) in &rule_lines {
        sys.rules.push(parse_rule(&sys, l, *line)?);
    }
    for (what, n, line) in counts {
        let have = match what {
            "inputs" => sys.inputs.len(),
            "outputs" => sys.outputs.len(),
            _ => sys.rules.len(),
        };
        if have != n {
            return Err(FuzzyError::parse(line, format!("declares {n} {what} but the file has {have}")));
        }
    }
    Ok(sys)
}

/// `1 2, 3 (0.5) : 1`
fn parse_rule(sys: &FuzzySystem, l: &str, line: usize) -> Result<Rule, FuzzyError> {
    let (lhs, rest) = l
        .split_once(',')
        .ok_or_else(|| FuzzyError::parse(line, "a rule is `in1 in2 ..., out1 ... (weight) : connection`"))?;
    let (outs, rest) =
        rest.split_once('(').ok_or_else(|| FuzzyError::parse(line, "expected `(weight)` after the outputs"))?;
    let (w, conn) = rest.split_once(')').ok_or_else(|| FuzzyError::parse(line, "expected `)` after the weight"))?;
    let conn = conn.trim().trim_start_matches(':').trim();
    let ints = |s: &str| -> Result<Vec<i64>, FuzzyError> {
        s.split_whitespace()
            .map(|t| {
                // MATLAB writes integers; accept "1.0" too.
                let v = parse_num(t).ok_or_else(|| FuzzyError::parse(line, format!("`{t}` is not an index")))?;
                if v.fract() != 0.0 || !v.is_finite() {
                    return Err(FuzzyError::parse(line, format!("`{t}` is not an integer index")));
                }
                Ok(v as i64)
            })
            .collect()
    };
    let ins = ints(lhs)?;
    let outs = ints(outs)?;
    if ins.len() != sys.inputs.len() || outs.len() != sys.outputs.len() {
        return Err(FuzzyError::parse(
            line,
            format!(
                "expected {} input and {} output indices, found {} and {}",
                sys.inputs.len(),
                sys.outputs.len(),
                ins.len(),
                outs.len()
            ),
        ));
    }
    let weight =
        parse_num(w.trim()).ok_or_else(|| FuzzyError::parse(line, format!("weight `{}` is not a number", w.trim())))?;
    let is_and = match conn {
        "1" => true,
        "2" => false,
        other => return Err(FuzzyError::parse(line, format!("connection `{other}`: expected 1 (AND) or 2 (OR)"))),
    };
    let prop = |var: usize, idx: i64, terms: usize| -> Result<Option<Proposition>, FuzzyError> {
        if idx == 0 {
            return Ok(None);
        }
        let t = idx.unsigned_abs() as usize;
        if t > terms {
            return Err(FuzzyError::parse(
                line,
                format!("term index {idx} beyond the {terms} terms of variable {}", var + 1),
            ));
        }
        Ok(Some(Proposition { variable: var, term: t - 1, hedges: if idx < 0 { vec![Hedge::Not] } else { vec![] } }))
    };
    let mut ante: Option<Antecedent> = None;
    for (k, &idx) in ins.iter().enumerate() {
        if let Some(p) = prop(k, idx, sys.inputs[k].terms.len())? {
            let leaf = Antecedent::Is(p);
            ante = Some(match ante {
                None => leaf,
                Some(a) if is_and => Antecedent::And(Box::new(a), Box::new(leaf)),
                Some(a) => Antecedent::Or(Box::new(a), Box::new(leaf)),
            });
        }
    }
    let antecedent = ante.ok_or_else(|| FuzzyError::parse(line, "a rule needs at least one non-zero input index"))?;
    let mut consequents = Vec::new();
    for (k, &idx) in outs.iter().enumerate() {
        if let Some(p) = prop(k, idx, sys.outputs[k].terms.len())? {
            consequents.push(p);
        }
    }
    if consequents.is_empty() {
        return Err(FuzzyError::parse(line, "a rule needs at least one non-zero output index"));
    }
    Ok(Rule { antecedent, consequents, weight })
}

fn unsupported(what: impl Into<String>) -> FuzzyError {
    FuzzyError::Unsupported { format: "MATLAB .fis", what: what.into() }
}

fn mf_text(t: &Term) -> Result<(String, Vec<f64>), FuzzyError> {
    Ok(match t {
        Term::Triangle { a, b, c } => ("trimf".into(), vec![*a, *b, *c]),
        Term::Trapezoid { a, b, c, d } => ("trapmf".into(), vec![*a, *b, *c, *d]),
        Term::Gaussian { mean, sigma } => ("gaussmf".into(), vec![*sigma, *mean]),
        Term::Gaussian2 { mean1, sigma1, mean2, sigma2 } => ("gauss2mf".into(), vec![*sigma1, *mean1, *sigma2, *mean2]),
        Term::Bell { width, slope, center } => ("gbellmf".into(), vec![*width, *slope, *center]),
        Term::Sigmoid { slope, center } => ("sigmf".into(), vec![*slope, *center]),
        Term::DiffSigmoid { slope1, center1, slope2, center2 } => {
            ("dsigmf".into(), vec![*slope1, *center1, *slope2, *center2])
        }
        Term::ProdSigmoid { slope1, center1, slope2, center2 } => {
            ("psigmf".into(), vec![*slope1, *center1, *slope2, *center2])
        }
        Term::SShape { a, b } => ("smf".into(), vec![*a, *b]),
        Term::ZShape { a, b } => ("zmf".into(), vec![*a, *b]),
        Term::PiShape { a, b, c, d } => ("pimf".into(), vec![*a, *b, *c, *d]),
        Term::Constant(c) | Term::Singleton { at: c } => ("constant".into(), vec![*c]),
        Term::Linear(c) => ("linear".into(), c.clone()),
        Term::Points(_) => return Err(unsupported("piecewise-linear (points) terms")),
    })
}

/// Flattens an antecedent into per-input indices if it is a flat AND or OR chain.
fn flat(sys: &FuzzySystem, a: &Antecedent, idx: &mut [i64], conn: &mut Option<bool>) -> Result<(), FuzzyError> {
    match a {
        Antecedent::Is(p) => {
            let neg = match p.hedges.as_slice() {
                [] => false,
                [Hedge::Not] => true,
                _ => return Err(unsupported("hedges other than `not`")),
            };
            if idx[p.variable] != 0 {
                return Err(unsupported(format!(
                    "two propositions on input `{}` in one rule",
                    sys.inputs[p.variable].name
                )));
            }
            idx[p.variable] = (p.term as i64 + 1) * if neg { -1 } else { 1 };
            Ok(())
        }
        Antecedent::And(x, y) | Antecedent::Or(x, y) => {
            let is_and = matches!(a, Antecedent::And(..));
            if conn.is_some_and(|c| c != is_and) {
                return Err(unsupported("rules mixing AND and OR"));
            }
            *conn = Some(is_and);
            flat(sys, x, idx, conn)?;
            flat(sys, y, idx, conn)
        }
    }
}

/// Writes a .fis file.
pub fn write(sys: &FuzzySystem) -> Result<String, FuzzyError> {
    let mut s = String::new();
    let kind = match sys.kind {
        Kind::Mamdani => "mamdani",
        Kind::Sugeno => "sugeno",
    };
    let and = match sys.and {
        TNorm::Minimum => "min",
        TNorm::Product => "prod",
        o => return Err(unsupported(format!("AND by {o:?}"))),
    };
    let or = match sys.or {
        SNorm::Maximum => "max",
        SNorm::ProbabilisticSum => "probor",
        o => return Err(unsupported(format!("OR by {o:?}"))),
    };
    let imp = match sys.implication {
        TNorm::Minimum => "min",
        TNorm::Product => "prod",
        o => return Err(unsupported(format!("implication by {o:?}"))),
    };
    let agg = match sys.aggregation {
        SNorm::Maximum => "max",
        SNorm::UnboundedSum => "sum",
        SNorm::ProbabilisticSum => "probor",
        o => return Err(unsupported(format!("aggregation by {o:?}"))),
    };
    let defuzz = match sys.defuzzifier {
        Defuzzifier::Centroid => "centroid",
        Defuzzifier::Bisector => "bisector",
        Defuzzifier::MeanOfMaximum => "mom",
        Defuzzifier::SmallestOfMaximum => "som",
        Defuzzifier::LargestOfMaximum => "lom",
        Defuzzifier::WeightedAverage => "wtaver",
        Defuzzifier::WeightedSum => "wtsum",
    };
    if let Some(d) = Directive::text(sys, Some(Resolution::default()), OutOfRange::AsIs, Some(NoRuleFired::Midpoint)) {
        s.push_str(&format!("% {d}\n"));
    }
    s.push_str(&format!(
        "[System]\nName='{}'\nType='{kind}'\nVersion=2.0\nNumInputs={}\nNumOutputs={}\nNumRules={}\nAndMethod='{and}'\nOrMethod='{or}'\nImpMethod='{imp}'\nAggMethod='{agg}'\nDefuzzMethod='{defuzz}'\n",
        sys.name,
        sys.inputs.len(),
        sys.outputs.len(),
        sys.rules.len()
    ));
    for (label, vars) in [("Input", &sys.inputs), ("Output", &sys.outputs)] {
        for (k, v) in vars.iter().enumerate() {
            s.push_str(&format!(
                "\n[{label}{}]\nName='{}'\nRange=[{} {}]\nNumMFs={}\n",
                k + 1,
                v.name,
                fmt_num(v.min),
                fmt_num(v.max),
                v.terms.len()
            ));
            for (j, t) in v.terms.iter().enumerate() {
                let (ty, p) = mf_text(&t.term)?;
                let p: Vec<String> = p.iter().map(|x| fmt_num(*x)).collect();
                s.push_str(&format!("MF{}='{}':'{ty}',[{}]\n", j + 1, t.name, p.join(" ")));
            }
        }
    }
    s.push_str("\n[Rules]\n");
    for r in &sys.rules {
        let mut ins = vec![0i64; sys.inputs.len()];
        let mut conn = None;
        flat(sys, &r.antecedent, &mut ins, &mut conn)?;
        let mut outs = vec![0i64; sys.outputs.len()];
        for c in &r.consequents {
            let neg = match c.hedges.as_slice() {
                [] => false,
                [Hedge::Not] => true,
                _ => return Err(unsupported("hedges on consequents")),
            };
            if outs[c.variable] != 0 {
                return Err(unsupported("two consequents on one output"));
            }
            outs[c.variable] = (c.term as i64 + 1) * if neg { -1 } else { 1 };
        }
        let js = |v: &[i64]| v.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ");
        s.push_str(&format!(
            "{}, {} ({}) : {}\n",
            js(&ins),
            js(&outs),
            fmt_num(r.weight),
            if conn == Some(false) { 2 } else { 1 }
        ));
    }
    Ok(s)
}
