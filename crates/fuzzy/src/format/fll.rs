//! fuzzylite language `.fll` (fuzzylite 6, pyfuzzylite 8).
//!
//! Supported: one RuleBlock; Mamdani and Takagi-Sugeno; terms Triangle Trapezoid Rectangle
//! Gaussian GaussianProduct Bell Sigmoid SigmoidDifference SigmoidProduct SShape ZShape PiShape
//! Discrete Constant Linear; norms Minimum AlgebraicProduct BoundedDifference DrasticProduct
//! EinsteinProduct HamacherProduct / Maximum AlgebraicSum BoundedSum DrasticSum EinsteinSum
//! UnboundedSum; defuzzifiers Centroid Bisector MeanOfMaximum SmallestOfMaximum LargestOfMaximum
//! (midpoint grid of the given resolution) WeightedAverage WeightedSum; hedges not very somewhat
//! extremely seldom; `lock-range` of inputs (true: clamp). Not supported: other terms (Ramp,
//! Cosine, Spike, Concave, Binary, Function, ...), term heights other than 1, several rule blocks,
//! activation methods other than General, lock-previous, output lock-range, per-output settings
//! that differ between outputs, and fuzzylite's own Bisector algorithm (we use MATLAB's on the grid:
//! they agree to within one grid step).

use super::{fmt_num, parse_num, Directive};
use crate::defuzz::{Defuzzifier, Grid, Resolution};
use crate::operator::{SNorm, TNorm};
use crate::system::{FuzzySystem, Kind, NamedTerm, NoRuleFired, OutOfRange, Variable};
use crate::term::Term;
use crate::FuzzyError;

fn tnorm(s: &str) -> Option<TNorm> {
    Some(match s {
        "Minimum" => TNorm::Minimum,
        "AlgebraicProduct" => TNorm::Product,
        "BoundedDifference" => TNorm::BoundedDifference,
        "DrasticProduct" => TNorm::Drastic,
        "EinsteinProduct" => TNorm::EinsteinProduct,
        "HamacherProduct" => TNorm::HamacherProduct,
        _ => return None,
    })
}

fn tnorm_name(t: TNorm) -> &'static str {
    match t {
        TNorm::Minimum => "Minimum",
        TNorm::Product => "AlgebraicProduct",
        TNorm::BoundedDifference => "BoundedDifference",
        TNorm::Drastic => "DrasticProduct",
        TNorm::EinsteinProduct => "EinsteinProduct",
        TNorm::HamacherProduct => "HamacherProduct",
    }
}

fn snorm(s: &str) -> Option<SNorm> {
    Some(match s {
        "Maximum" => SNorm::Maximum,
        "AlgebraicSum" => SNorm::ProbabilisticSum,
        "BoundedSum" => SNorm::BoundedSum,
        "DrasticSum" => SNorm::Drastic,
        "EinsteinSum" => SNorm::EinsteinSum,
        "UnboundedSum" => SNorm::UnboundedSum,
        _ => return None,
    })
}

fn snorm_name(s: SNorm) -> &'static str {
    match s {
        SNorm::Maximum => "Maximum",
        SNorm::ProbabilisticSum => "AlgebraicSum",
        SNorm::BoundedSum => "BoundedSum",
        SNorm::Drastic => "DrasticSum",
        SNorm::EinsteinSum => "EinsteinSum",
        SNorm::UnboundedSum => "UnboundedSum",
    }
}

fn term(kind: &str, p: &[f64], line: usize) -> Result<Term, FuzzyError> {
    let arity = match kind {
        "Triangle" => 3,
        "Trapezoid" | "GaussianProduct" | "SigmoidDifference" | "SigmoidProduct" | "PiShape" => 4,
        "Rectangle" | "Gaussian" | "Sigmoid" | "SShape" | "ZShape" => 2,
        "Bell" => 3,
        "Constant" => 1,
        "Discrete" | "Linear" => 0,
        other => return Err(FuzzyError::parse(line, format!("unsupported term type `{other}`"))),
    };
    let p = if arity > 0 {
        // fuzzylite allows one trailing height parameter.
        if p.len() == arity + 1 {
            if p[arity] != 1.0 {
                return Err(FuzzyError::parse(line, format!("term height {} is not supported (only 1)", p[arity])));
            }
            &p[..arity]
        } else if p.len() != arity {
            return Err(FuzzyError::parse(line, format!("{kind} takes {arity} parameters, found {}", p.len())));
        } else {
            p
        }
    } else {
        p
    };
    Ok(match kind {
        "Triangle" => Term::Triangle { a: p[0], b: p[1], c: p[2] },
        "Trapezoid" => Term::Trapezoid { a: p[0], b: p[1], c: p[2], d: p[3] },
        "Rectangle" => Term::Trapezoid { a: p[0], b: p[0], c: p[1], d: p[1] },
        "Gaussian" => Term::Gaussian { mean: p[0], sigma: p[1] },
        "GaussianProduct" => Term::Gaussian2 { mean1: p[0], sigma1: p[1], mean2: p[2], sigma2: p[3] },
        "Bell" => Term::Bell { center: p[0], width: p[1], slope: p[2] },
        "Sigmoid" => Term::Sigmoid { center: p[0], slope: p[1] },
        "SigmoidDifference" => Term::DiffSigmoid { center1: p[0], slope1: p[1], slope2: p[2], center2: p[3] },
        "SigmoidProduct" => Term::ProdSigmoid { center1: p[0], slope1: p[1], slope2: p[2], center2: p[3] },
        "SShape" => Term::SShape { a: p[0], b: p[1] },
        "ZShape" => Term::ZShape { a: p[0], b: p[1] },
        "PiShape" => Term::PiShape { a: p[0], b: p[1], c: p[2], d: p[3] },
        "Constant" => Term::Constant(p[0]),
        "Linear" => Term::Linear(p.to_vec()),
        _ => {
            if p.len() % 2 != 0 || p.is_empty() {
                return Err(FuzzyError::parse(line, "Discrete takes pairs x y"));
            }
            Term::Points(p.chunks(2).map(|c| (c[0], c[1])).collect())
        }
    })
}

fn term_text(t: &Term) -> Result<String, FuzzyError> {
    let j = |v: &[f64]| v.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(" ");
    Ok(match t {
        Term::Triangle { a, b, c } => format!("Triangle {}", j(&[*a, *b, *c])),
        Term::Trapezoid { a, b, c, d } => format!("Trapezoid {}", j(&[*a, *b, *c, *d])),
        Term::Gaussian { mean, sigma } => format!("Gaussian {}", j(&[*mean, *sigma])),
        Term::Gaussian2 { mean1, sigma1, mean2, sigma2 } => {
            format!("GaussianProduct {}", j(&[*mean1, *sigma1, *mean2, *sigma2]))
        }
        Term::Bell { width, slope, center } => format!("Bell {}", j(&[*center, *width, *slope])),
        Term::Sigmoid { slope, center } => format!("Sigmoid {}", j(&[*center, *slope])),
        Term::DiffSigmoid { slope1, center1, slope2, center2 } => {
            format!("SigmoidDifference {}", j(&[*center1, *slope1, *slope2, *center2]))
        }
        Term::ProdSigmoid { slope1, center1, slope2, center2 } => {
            format!("SigmoidProduct {}", j(&[*center1, *slope1, *slope2, *center2]))
        }
        Term::SShape { a, b } => format!("SShape {}", j(&[*a, *b])),
        Term::ZShape { a, b } => format!("ZShape {}", j(&[*a, *b])),
        Term::PiShape { a, b, c, d } => format!("PiShape {}", j(&[*a, *b, *c, *d])),
        Term::Points(p) => format!(
            "Discrete {}",
            p.iter().map(|(x, y)| format!("{} {}", fmt_num(*x), fmt_num(*y))).collect::<Vec<_>>().join(" ")
        ),
        Term::Constant(c) | Term::Singleton { at: c } => format!("Constant {}", fmt_num(*c)),
        Term::Linear(c) => format!("Linear {}", j(c)),
    })
}

#[derive(Default)]
struct OutSettings {
    aggregation: Option<Option<SNorm>>,
    defuzzifier: Option<(Defuzzifier, Option<usize>)>,
    default: Option<f64>,
}

/// Parses an .fll file.
pub fn parse(text: &str) -> Result<FuzzySystem, FuzzyError> {
    let mut sys = FuzzySystem::new("", Kind::Mamdani);
    enum Block {
        None,
        Engine,
        Input(usize),
        Output(usize),
        Rules,
    }
    let mut block = Block::None;
    let mut locks: Vec<bool> = Vec::new();
    let mut outs: Vec<OutSettings> = Vec::new();
    let mut rules: Vec<(usize, String)> = Vec::new();
    let mut directive = Directive::default();
    let mut blocks = 0;
    let (mut and, mut or, mut imp) = (None, None, None);
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let (content, comment) = match raw.split_once('#') {
            Some((a, b)) => (a, Some(b)),
            None => (raw, None),
        };
        if let Some(c) = comment {
            if let Some(d) = Directive::parse(c, line)? {
                directive = d;
            }
        }
        let l = content.trim();
        if l.is_empty() {
            continue;
        }
        let (key, value) =
            l.split_once(':').ok_or_else(|| FuzzyError::parse(line, format!("expected `key: value`, found `{l}`")))?;
        let (key, value) = (key.trim(), value.trim());
        match key {
            "Engine" => {
                sys.name = value.to_string();
                block = Block::Engine;
                continue;
            }
            "InputVariable" => {
                sys.inputs.push(Variable::new(value, 0.0, 1.0));
                locks.push(false);
                block = Block::Input(sys.inputs.len() - 1);
                continue;
            }
            "OutputVariable" => {
                sys.outputs.push(Variable::new(value, 0.0, 1.0));
                outs.push(OutSettings::default());
                block = Block::Output(sys.outputs.len() - 1);
                continue;
            }
            "RuleBlock" => {
                blocks += 1;
                if blocks > 1 {
                    return Err(FuzzyError::parse(line, "several rule blocks are not supported"));
                }
                block = Block::Rules;
                continue;
            }
            _ => {}
        }
        let bool_of = |v: &str| match v {
            "true" => Ok(true),
            "false" => Ok(false),
            _ => Err(FuzzyError::parse(line, format!("`{key}` takes true or false, found `{v}`"))),
        };
        match block {
            Block::None => {
                return Err(FuzzyError::parse(
                    line,
                    format!("`{key}` outside any block: an .fll file starts with `Engine:`"),
                ))
            }
            Block::Engine => match key {
                "description" => {}
                _ => return Err(FuzzyError::parse(line, format!("unknown Engine key `{key}`"))),
            },
            Block::Input(k) | Block::Output(k) => {
                let is_in = matches!(block, Block::Input(_));
                let v = if is_in { &mut sys.inputs[k] } else { &mut sys.outputs[k] };
                match key {
                    "description" => {}
                    "enabled" => {
                        if !bool_of(value)? {
                            return Err(FuzzyError::parse(line, "disabled variables are not supported"));
                        }
                    }
                    "range" => {
                        let r: Vec<f64> = value
                            .split_whitespace()
                            .map(parse_num)
                            .collect::<Option<_>>()
                            .ok_or_else(|| FuzzyError::parse(line, "range takes two numbers"))?;
                        if r.len() != 2 {
                            return Err(FuzzyError::parse(line, "range takes two numbers"));
                        }
                        v.min = r[0];
                        v.max = r[1];
                    }
                    "lock-range" => {
                        let b = bool_of(value)?;
                        if is_in {
                            locks[k] = b;
                        } else if b {
                            return Err(FuzzyError::parse(line, "lock-range on an output is not supported"));
                        }
                    }
                    "lock-previous" if !is_in => {
                        if bool_of(value)? {
                            return Err(FuzzyError::parse(line, "lock-previous is not supported"));
                        }
                    }
                    "aggregation" if !is_in => {
                        outs[k].aggregation =
                            Some(if value == "none" {
                                None
                            } else {
                                Some(snorm(value).ok_or_else(|| {
                                    FuzzyError::parse(line, format!("unsupported aggregation `{value}`"))
                                })?)
                            })
                    }
                    "defuzzifier" if !is_in => {
                        let mut it = value.split_whitespace();
                        let name = it.next().unwrap_or("");
                        let arg = it.next();
                        let d = match name {
                            "Centroid" => Defuzzifier::Centroid,
                            "Bisector" => Defuzzifier::Bisector,
                            "MeanOfMaximum" => Defuzzifier::MeanOfMaximum,
                            "SmallestOfMaximum" => Defuzzifier::SmallestOfMaximum,
                            "LargestOfMaximum" => Defuzzifier::LargestOfMaximum,
                            "WeightedAverage" => Defuzzifier::WeightedAverage,
                            "WeightedSum" => Defuzzifier::WeightedSum,
                            _ => return Err(FuzzyError::parse(line, format!("unsupported defuzzifier `{name}`"))),
                        };
                        let res = match (d, arg) {
                            (Defuzzifier::WeightedAverage | Defuzzifier::WeightedSum, Some(t))
                                if t != "TakagiSugeno" && t != "Automatic" =>
                            {
                                return Err(FuzzyError::parse(
                                    line,
                                    format!("weighted defuzzifier type `{t}` is not supported"),
                                ))
                            }
                            (Defuzzifier::WeightedAverage | Defuzzifier::WeightedSum, _) => None,
                            (_, Some(n)) => Some(
                                n.parse::<usize>()
                                    .ok()
                                    .filter(|n| (2..=crate::system::MAX_RESOLUTION_POINTS).contains(n))
                                    .ok_or_else(|| {
                                        FuzzyError::parse(
                                            line,
                                            format!(
                                                "resolution `{n}`: expected an integer from 2 to {}",
                                                crate::system::MAX_RESOLUTION_POINTS
                                            ),
                                        )
                                    })?,
                            ),
                            (_, None) => Some(100),
                        };
                        outs[k].defuzzifier = Some((d, res));
                    }
                    "default" if !is_in => {
                        outs[k].default = Some(
                            parse_num(value)
                                .ok_or_else(|| FuzzyError::parse(line, format!("default `{value}` is not a number")))?,
                        )
                    }
                    "term" => {
                        let mut it = value.split_whitespace();
                        let name = it.next().ok_or_else(|| FuzzyError::parse(line, "term needs a name and a type"))?;
                        let ty = it.next().ok_or_else(|| FuzzyError::parse(line, "term needs a type"))?;
                        let p: Vec<f64> = it
                            .map(|t| {
                                parse_num(t).ok_or_else(|| FuzzyError::parse(line, format!("`{t}` is not a number")))
                            })
                            .collect::<Result<_, _>>()?;
                        let t = term(ty, &p, line)?;
                        v.terms.push(NamedTerm { name: name.to_string(), term: t });
                    }
                    _ => return Err(FuzzyError::parse(line, format!("unknown variable key `{key}`"))),
                }
            }
            Block::Rules => match key {
                "description" => {}
                "enabled" => {
                    if !bool_of(value)? {
                        return Err(FuzzyError::parse(line, "a disabled rule block is not supported"));
                    }
                }
                "conjunction" => {
                    and = if value == "none" {
                        None
                    } else {
                        Some(
                            tnorm(value)
                                .ok_or_else(|| FuzzyError::parse(line, format!("unsupported conjunction `{value}`")))?,
                        )
                    }
                }
                "disjunction" => {
                    or = if value == "none" {
                        None
                    } else {
                        Some(
                            snorm(value)
                                .ok_or_else(|| FuzzyError::parse(line, format!("unsupported disjunction `{value}`")))?,
                        )
                    }
                }
                "implication" => {
                    imp = if value == "none" {
                        None
                    } else {
                        Some(
                            tnorm(value)
                                .ok_or_else(|| FuzzyError::parse(line, format!("unsupported implication `{value}`")))?,
                        )
                    }
                }
                "activation" => {
                    if value != "General" && value != "none" {
                        return Err(FuzzyError::parse(
                            line,
                            format!("activation `{value}` is not supported (only General)"),
                        ));
                    }
                }
                "rule" => rules.push((line, value.to_string())),
                _ => return Err(FuzzyError::parse(line, format!("unknown RuleBlock key `{key}`"))),
            },
        }
    }
    if sys.outputs.is_empty() {
        return Err(FuzzyError::parse(text.lines().count().max(1), "no OutputVariable"));
    }
    // System-wide settings from the outputs: they must agree.
    let first = &outs[0];
    let (d, res) = first.defuzzifier.unwrap_or((Defuzzifier::Centroid, Some(100)));
    for (k, o) in outs.iter().enumerate().skip(1) {
        if o.defuzzifier.unwrap_or((Defuzzifier::Centroid, Some(100))) != (d, res)
            || o.aggregation != first.aggregation
            || o.default.map(f64::to_bits) != first.default.map(f64::to_bits)
        {
            return Err(FuzzyError::invalid(format!(
                "output `{}` has settings different from the first output's: not supported",
                sys.outputs[k].name
            )));
        }
    }
    sys.kind =
        if matches!(d, Defuzzifier::WeightedAverage | Defuzzifier::WeightedSum) { Kind::Sugeno } else { Kind::Mamdani };
    sys.defuzzifier = d;
    if let Some(n) = res {
        sys.resolution = Resolution { points: n, grid: Grid::Midpoint };
    }
    sys.aggregation = first.aggregation.flatten().unwrap_or(SNorm::Maximum);
    sys.no_rule = NoRuleFired::Value(first.default.unwrap_or(f64::NAN));
    sys.and = and.unwrap_or(TNorm::Minimum);
    sys.or = or.unwrap_or(SNorm::Maximum);
    sys.implication = imp.unwrap_or(TNorm::Minimum);
    sys.out_of_range = match (locks.iter().all(|b| *b), locks.iter().all(|b| !*b)) {
        (true, _) => OutOfRange::Clamp,
        (_, true) => OutOfRange::AsIs,
        _ => return Err(FuzzyError::invalid("inputs with different lock-range settings are not supported")),
    };
    directive.apply(&mut sys);
    for (line, r) in rules {
        sys.add_rule_text(&r).map_err(|e| FuzzyError::parse(line, e.to_string()))?;
    }
    Ok(sys)
}

fn unsupported(what: impl Into<String>) -> FuzzyError {
    FuzzyError::Unsupported { format: "fuzzylite .fll", what: what.into() }
}

/// Writes an .fll file.
pub fn write(sys: &FuzzySystem) -> Result<String, FuzzyError> {
    let native_res = match sys.kind {
        Kind::Mamdani => Some(Resolution { points: sys.resolution.points, grid: Grid::Midpoint }),
        Kind::Sugeno => Some(sys.resolution),
    };
    let native_nr = match sys.no_rule {
        NoRuleFired::Value(v) => Some(NoRuleFired::Value(v)),
        NoRuleFired::Midpoint => None,
    };
    let lock = match sys.out_of_range {
        OutOfRange::Clamp => "true",
        OutOfRange::AsIs => "false",
        OutOfRange::Default => return Err(unsupported("the out-of-range policy `default`")),
    };
    let mut s = String::new();
    if let Some(d) = Directive::text(sys, native_res, sys.out_of_range, native_nr) {
        s.push_str(&format!("# {d}\n"));
    }
    s.push_str(&format!("Engine: {}\n", sys.name));
    for v in &sys.inputs {
        s.push_str(&format!(
            "InputVariable: {}\n  enabled: true\n  range: {} {}\n  lock-range: {lock}\n",
            v.name,
            fmt_num(v.min),
            fmt_num(v.max)
        ));
        for t in &v.terms {
            s.push_str(&format!("  term: {} {}\n", t.name, term_text(&t.term)?));
        }
    }
    let default = match sys.no_rule {
        NoRuleFired::Value(v) => fmt_num(v),
        // The directive carries the midpoint policy; fuzzylite itself sees the midpoint value.
        NoRuleFired::Midpoint => "nan".to_string(),
    };
    for v in &sys.outputs {
        let (agg, defuzz) = match sys.kind {
            Kind::Sugeno => (
                "none".to_string(),
                match sys.defuzzifier {
                    Defuzzifier::WeightedSum => "WeightedSum TakagiSugeno".to_string(),
                    _ => "WeightedAverage TakagiSugeno".to_string(),
                },
            ),
            Kind::Mamdani => {
                let name = match sys.defuzzifier {
                    Defuzzifier::Centroid => "Centroid",
                    Defuzzifier::Bisector => "Bisector",
                    Defuzzifier::MeanOfMaximum => "MeanOfMaximum",
                    Defuzzifier::SmallestOfMaximum => "SmallestOfMaximum",
                    Defuzzifier::LargestOfMaximum => "LargestOfMaximum",
                    _ => return Err(unsupported("a weighted defuzzifier on a Mamdani system")),
                };
                (snorm_name(sys.aggregation).to_string(), format!("{name} {}", sys.resolution.points))
            }
        };
        let default =
            if sys.no_rule == NoRuleFired::Midpoint { fmt_num(0.5 * (v.min + v.max)) } else { default.clone() };
        s.push_str(&format!(
            "OutputVariable: {}\n  enabled: true\n  range: {} {}\n  lock-range: false\n  aggregation: {agg}\n  defuzzifier: {defuzz}\n  default: {default}\n  lock-previous: false\n",
            v.name,
            fmt_num(v.min),
            fmt_num(v.max)
        ));
        for t in &v.terms {
            s.push_str(&format!("  term: {} {}\n", t.name, term_text(&t.term)?));
        }
    }
    let imp = if sys.kind == Kind::Sugeno { "none" } else { tnorm_name(sys.implication) };
    s.push_str(&format!(
        "RuleBlock: rules\n  enabled: true\n  conjunction: {}\n  disjunction: {}\n  implication: {imp}\n  activation: General\n",
        tnorm_name(sys.and),
        snorm_name(sys.or)
    ));
    for r in &sys.rules {
        s.push_str(&format!("  rule: {}\n", sys.rule_text(r)));
    }
    Ok(s)
}
