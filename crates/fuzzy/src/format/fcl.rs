//! IEC 61131-7 Fuzzy Control Language `.fcl`.
//!
//! Supported: one FUNCTION_BLOCK, one RULEBLOCK; terms as point lists `(x, y) ...` and singletons
//! `TERM z := 0.2;`, plus jFuzzyLogic's `trian`, `trape`, `gauss`, `gbell`, `sigm`; `RANGE := (a ..
//! b);` in FUZZIFY/DEFUZZIFY; AND MIN/PROD/BDIF, OR MAX/ASUM/BSUM, ACT MIN/PROD, ACCU MAX/BSUM/ASUM
//! and SUM (unbounded, jFuzzyLogic); METHOD COG, COGS, COA, LM, RM, MM; DEFAULT := value; rules
//! `RULE n : IF ... THEN ... WITH w;` with NOT and parentheses; our hedges as an extension.
//! Singleton outputs become a Takagi-Sugeno system (COG of singletons = their weighted average).
//! Not expressible: linear Takagi-Sugeno outputs, the sigmoid-difference/product, S/Z/Pi shapes,
//! two-sided Gaussians, DEFAULT := NC, weighted sum.

use super::{fmt_num, parse_num, Directive};
use crate::defuzz::{Defuzzifier, Grid, Resolution};
use crate::operator::{SNorm, TNorm};
use crate::system::{FuzzySystem, Kind, NamedTerm, NoRuleFired, OutOfRange, Variable};
use crate::term::Term;
use crate::FuzzyError;

/// Splits into statements (ending with `;`) or block keywords, keeping line numbers, dropping
/// `(* comments *)` (and reading a rotorlab directive from them).
fn statements(text: &str) -> Result<(Vec<(usize, String)>, Directive), FuzzyError> {
    let mut out = Vec::new();
    let mut directive = Directive::default();
    let mut cur = String::new();
    let mut cur_line = 1;
    let mut line = 1;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '(' && chars.peek() == Some(&'*') {
            chars.next();
            let start = line;
            let mut body = String::new();
            let mut closed = false;
            while let Some(d) = chars.next() {
                if d == '\n' {
                    line += 1;
                }
                if d == '*' && chars.peek() == Some(&')') {
                    chars.next();
                    closed = true;
                    break;
                }
                body.push(d);
            }
            if !closed {
                return Err(FuzzyError::parse(start, "unterminated comment `(*`"));
            }
            if let Some(d) = Directive::parse(&body, start)? {
                directive = d;
            }
            continue;
        }
        if c == '/' && chars.peek() == Some(&'/') {
            for d in chars.by_ref() {
                if d == '\n' {
                    line += 1;
                    break;
                }
            }
            push_words(&mut out, &mut cur, cur_line);
            continue;
        }
        if c == '\n' {
            line += 1;
            push_words(&mut out, &mut cur, cur_line);
            continue;
        }
        if cur.trim().is_empty() {
            cur_line = line;
        }
        if c == ';' {
            out.push((cur_line, cur.trim().to_string()));
            cur.clear();
            continue;
        }
        cur.push(c);
    }
    push_words(&mut out, &mut cur, cur_line);
    Ok((out, directive))
}

/// A line without `;` is a block keyword line (FUNCTION_BLOCK x, VAR_INPUT, END_VAR, ...) or the
/// start of a statement continued on the next line.
fn push_words(out: &mut Vec<(usize, String)>, cur: &mut String, line: usize) {
    let t = cur.trim();
    if t.is_empty() {
        cur.clear();
        return;
    }
    let first = t.split_whitespace().next().unwrap_or("").to_ascii_uppercase();
    let block = [
        "FUNCTION_BLOCK",
        "END_FUNCTION_BLOCK",
        "VAR_INPUT",
        "VAR_OUTPUT",
        "END_VAR",
        "FUZZIFY",
        "END_FUZZIFY",
        "DEFUZZIFY",
        "END_DEFUZZIFY",
        "RULEBLOCK",
        "END_RULEBLOCK",
    ];
    if block.contains(&first.as_str()) {
        out.push((line, t.to_string()));
        cur.clear();
    } else {
        cur.push(' ');
    }
}

fn parse_points(s: &str, line: usize) -> Result<Vec<(f64, f64)>, FuzzyError> {
    let mut pts = Vec::new();
    let mut rest = s.trim();
    while !rest.is_empty() {
        let body = rest
            .strip_prefix('(')
            .ok_or_else(|| FuzzyError::parse(line, format!("expected `(x, y)`, found `{rest}`")))?;
        let (inner, after) = body.split_once(')').ok_or_else(|| FuzzyError::parse(line, "expected `)`"))?;
        let (x, y) =
            inner.split_once(',').ok_or_else(|| FuzzyError::parse(line, format!("expected `x, y` in `({inner})`")))?;
        let num = |t: &str| {
            parse_num(t.trim()).ok_or_else(|| FuzzyError::parse(line, format!("`{}` is not a number", t.trim())))
        };
        pts.push((num(x)?, num(y)?));
        rest = after.trim();
    }
    if pts.is_empty() {
        return Err(FuzzyError::parse(line, "a point list needs at least one point"));
    }
    Ok(pts)
}

fn parse_term(def: &str, line: usize) -> Result<Term, FuzzyError> {
    let d = def.trim();
    if d.starts_with('(') {
        let p = parse_points(d, line)?;
        // Point lists that are triangles or trapezoids (zero outside, as the standard holds end
        // values) become those shapes: the same function, and the compiled path knows them.
        return Ok(match p.as_slice() {
            [(a, 0.0), (b, 1.0), (c, 0.0)] if a < b && b < c => Term::Triangle { a: *a, b: *b, c: *c },
            [(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)] if a < b && b <= c && c < d => {
                Term::Trapezoid { a: *a, b: *b, c: *c, d: *d }
            }
            _ => Term::Points(p),
        });
    }
    let mut it = d.split_whitespace();
    let head = it.next().unwrap_or("");
    let nums = |it: std::str::SplitWhitespace| -> Result<Vec<f64>, FuzzyError> {
        it.map(|t| parse_num(t).ok_or_else(|| FuzzyError::parse(line, format!("`{t}` is not a number")))).collect()
    };
    let p = nums(it)?;
    let need = |n: usize| {
        if p.len() == n {
            Ok(())
        } else {
            Err(FuzzyError::parse(line, format!("`{head}` takes {n} numbers, found {}", p.len())))
        }
    };
    Ok(match head.to_ascii_lowercase().as_str() {
        "trian" => {
            need(3)?;
            Term::Triangle { a: p[0], b: p[1], c: p[2] }
        }
        "trape" => {
            need(4)?;
            Term::Trapezoid { a: p[0], b: p[1], c: p[2], d: p[3] }
        }
        "gauss" => {
            need(2)?;
            Term::Gaussian { mean: p[0], sigma: p[1] }
        }
        "gbell" => {
            need(3)?;
            Term::Bell { width: p[0], slope: p[1], center: p[2] }
        }
        "sigm" => {
            need(2)?;
            Term::Sigmoid { slope: p[0], center: p[1] }
        }
        _ => {
            let v = parse_num(d).ok_or_else(|| {
                FuzzyError::parse(
                    line,
                    format!("`{d}`: expected points, a singleton value or trian/trape/gauss/gbell/sigm"),
                )
            })?;
            Term::Singleton { at: v }
        }
    })
}

fn range(v: &str, line: usize) -> Result<(f64, f64), FuzzyError> {
    let inner = v.trim().trim_start_matches('(').trim_end_matches(')');
    let (a, b) = inner.split_once("..").ok_or_else(|| FuzzyError::parse(line, "RANGE is written `(min .. max)`"))?;
    let num =
        |t: &str| parse_num(t.trim()).ok_or_else(|| FuzzyError::parse(line, format!("`{}` is not a number", t.trim())));
    Ok((num(a)?, num(b)?))
}

/// Keywords to lower case so the shared rule parser reads them; names keep their case.
fn rule_to_text(s: &str) -> String {
    let spaced = s.replace('(', " ( ").replace(')', " ) ");
    spaced
        .split_whitespace()
        .map(|w| match w.to_ascii_uppercase().as_str() {
            k @ ("IF" | "THEN" | "AND" | "OR" | "IS" | "NOT" | "WITH") => k.to_ascii_lowercase(),
            _ => w.to_string(),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Parses an .fcl file.
pub fn parse(text: &str) -> Result<FuzzySystem, FuzzyError> {
    let (stmts, directive) = statements(text)?;
    let mut sys = FuzzySystem::new("", Kind::Mamdani);
    #[derive(PartialEq)]
    enum B {
        Top,
        Fb,
        VarIn,
        VarOut,
        Fuzz(usize),
        Defuzz(usize),
        Rules,
    }
    let mut b = B::Top;
    let mut ranges_set: Vec<bool> = Vec::new();
    let mut out_ranges_set: Vec<bool> = Vec::new();
    let mut method: Option<(Defuzzifier, usize)> = None;
    let mut default: Option<f64> = None;
    let (mut and, mut or, mut act, mut accu) = (None, None, None, None);
    let mut rules: Vec<(usize, String)> = Vec::new();
    let mut blocks = 0;
    for (line, st) in stmts {
        let upper = st.to_ascii_uppercase();
        let first = upper.split_whitespace().next().unwrap_or("").to_string();
        let name_after = || {
            st.split_whitespace()
                .nth(1)
                .map(str::to_string)
                .ok_or_else(|| FuzzyError::parse(line, format!("`{first}` needs a name")))
        };
        match first.as_str() {
            "FUNCTION_BLOCK" => {
                sys.name = st.split_whitespace().nth(1).unwrap_or("").to_string();
                b = B::Fb;
                continue;
            }
            "END_FUNCTION_BLOCK" => {
                b = B::Top;
                continue;
            }
            "VAR_INPUT" => {
                b = B::VarIn;
                continue;
            }
            "VAR_OUTPUT" => {
                b = B::VarOut;
                continue;
            }
            "END_VAR" | "END_FUZZIFY" | "END_DEFUZZIFY" | "END_RULEBLOCK" => {
                b = B::Fb;
                continue;
            }
            "FUZZIFY" => {
                let n = name_after()?;
                let k = sys
                    .input_index(&n)
                    .ok_or_else(|| FuzzyError::parse(line, format!("FUZZIFY `{n}`: not declared in VAR_INPUT")))?;
                b = B::Fuzz(k);
                continue;
            }
            "DEFUZZIFY" => {
                let n = name_after()?;
                let k = sys
                    .output_index(&n)
                    .ok_or_else(|| FuzzyError::parse(line, format!("DEFUZZIFY `{n}`: not declared in VAR_OUTPUT")))?;
                b = B::Defuzz(k);
                continue;
            }
            "RULEBLOCK" => {
                blocks += 1;
                if blocks > 1 {
                    return Err(FuzzyError::parse(line, "several RULEBLOCKs are not supported"));
                }
                b = B::Rules;
                continue;
            }
            _ => {}
        }
        match &b {
            B::Top => return Err(FuzzyError::parse(line, "expected FUNCTION_BLOCK")),
            B::Fb => return Err(FuzzyError::parse(line, format!("unexpected `{st}` between blocks"))),
            B::VarIn | B::VarOut => {
                let (n, ty) = st
                    .split_once(':')
                    .ok_or_else(|| FuzzyError::parse(line, "a variable is declared `name : REAL;`"))?;
                if !ty.trim().eq_ignore_ascii_case("REAL") {
                    return Err(FuzzyError::parse(line, format!("type `{}`: only REAL", ty.trim())));
                }
                let v = Variable::new(n.trim(), f64::NAN, f64::NAN);
                if b == B::VarIn {
                    sys.inputs.push(v);
                    ranges_set.push(false);
                } else {
                    sys.outputs.push(v);
                    out_ranges_set.push(false);
                }
            }
            B::Fuzz(k) | B::Defuzz(k) => {
                let k = *k;
                let is_in = matches!(b, B::Fuzz(_));
                if first == "TERM" {
                    let body = st[4..].trim();
                    let (n, def) = body
                        .split_once(":=")
                        .ok_or_else(|| FuzzyError::parse(line, "a term is `TERM name := definition;`"))?;
                    let t = parse_term(def, line)?;
                    let v = if is_in { &mut sys.inputs[k] } else { &mut sys.outputs[k] };
                    v.terms.push(NamedTerm { name: n.trim().to_string(), term: t });
                } else if first == "RANGE" {
                    let (_, r) =
                        st.split_once(":=").ok_or_else(|| FuzzyError::parse(line, "RANGE := (min .. max);"))?;
                    let (lo, hi) = range(r, line)?;
                    let v = if is_in { &mut sys.inputs[k] } else { &mut sys.outputs[k] };
                    v.min = lo;
                    v.max = hi;
                    if is_in {
                        ranges_set[k] = true;
                    } else {
                        out_ranges_set[k] = true;
                    }
                } else if !is_in && first == "METHOD" {
                    let m = upper.split(':').nth(1).unwrap_or("").trim().to_string();
                    let d = match m.as_str() {
                        "COG" => Defuzzifier::Centroid,
                        "COGS" => Defuzzifier::WeightedAverage,
                        "COA" => Defuzzifier::Bisector,
                        "LM" => Defuzzifier::SmallestOfMaximum,
                        "RM" => Defuzzifier::LargestOfMaximum,
                        "MM" => Defuzzifier::MeanOfMaximum,
                        other => {
                            return Err(FuzzyError::parse(
                                line,
                                format!("METHOD `{other}`: expected COG, COGS, COA, LM, RM or MM"),
                            ))
                        }
                    };
                    if method.is_some_and(|(m, _)| m != d) {
                        return Err(FuzzyError::parse(line, "outputs with different METHODs are not supported"));
                    }
                    method = Some((d, line));
                } else if !is_in && first == "DEFAULT" {
                    let (_, v) = st.split_once(":=").ok_or_else(|| FuzzyError::parse(line, "DEFAULT := value;"))?;
                    let v = v.trim();
                    if v.eq_ignore_ascii_case("NC") {
                        return Err(FuzzyError::parse(line, "DEFAULT := NC (keep the last value) is not supported"));
                    }
                    default = Some(
                        parse_num(v)
                            .ok_or_else(|| FuzzyError::parse(line, format!("DEFAULT `{v}` is not a number")))?,
                    );
                } else if !is_in && first == "ACCU" {
                    accu = Some((upper.split(':').nth(1).unwrap_or("").trim().to_string(), line));
                } else {
                    return Err(FuzzyError::parse(line, format!("unexpected `{st}`")));
                }
            }
            B::Rules => {
                let val = || upper.split(':').nth(1).unwrap_or("").trim().to_string();
                match first.as_str() {
                    "AND" => and = Some((val(), line)),
                    "OR" => or = Some((val(), line)),
                    "ACT" => act = Some((val(), line)),
                    "ACCU" => accu = Some((val(), line)),
                    "RULE" => {
                        let (_, r) = st
                            .split_once(':')
                            .ok_or_else(|| FuzzyError::parse(line, "a rule is `RULE n : IF ... THEN ...;`"))?;
                        rules.push((line, rule_to_text(r)));
                    }
                    _ => return Err(FuzzyError::parse(line, format!("unexpected `{st}` in RULEBLOCK"))),
                }
            }
        }
    }
    if sys.inputs.is_empty() || sys.outputs.is_empty() {
        return Err(FuzzyError::parse(1, "an FCL function block needs VAR_INPUT and VAR_OUTPUT declarations"));
    }
    // Without RANGE, a variable spans its terms.
    let span = |v: &Variable| -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for t in &v.terms {
            let xs: Vec<f64> = match &t.term {
                Term::Points(p) => p.iter().map(|q| q.0).collect(),
                Term::Singleton { at } => vec![*at],
                Term::Triangle { a, c, .. } => vec![*a, *c],
                Term::Trapezoid { a, d, .. } => vec![*a, *d],
                Term::Gaussian { mean, sigma } => vec![mean - 3.0 * sigma, mean + 3.0 * sigma],
                Term::Bell { width, center, .. } => vec![center - 3.0 * width.abs(), center + 3.0 * width.abs()],
                _ => vec![],
            };
            for x in xs {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        (lo, hi)
    };
    for (k, set) in ranges_set.iter().enumerate() {
        if !set {
            let (lo, hi) = span(&sys.inputs[k]);
            sys.inputs[k].min = lo;
            sys.inputs[k].max = hi;
        }
    }
    for (k, set) in out_ranges_set.iter().enumerate() {
        if !set {
            let (lo, hi) = span(&sys.outputs[k]);
            sys.outputs[k].min = lo;
            sys.outputs[k].max = hi;
        }
    }
    let singletons = sys.outputs.iter().all(|o| o.terms.iter().all(|t| matches!(t.term, Term::Singleton { .. })));
    let d =
        method.map(|m| m.0).unwrap_or(if singletons { Defuzzifier::WeightedAverage } else { Defuzzifier::Centroid });
    if singletons && matches!(d, Defuzzifier::Centroid | Defuzzifier::WeightedAverage) {
        sys.kind = Kind::Sugeno;
        sys.defuzzifier = Defuzzifier::WeightedAverage;
    } else if d == Defuzzifier::WeightedAverage {
        return Err(FuzzyError::parse(method.map(|m| m.1).unwrap_or(1), "METHOD COGS needs singleton output terms"));
    } else {
        sys.kind = Kind::Mamdani;
        sys.defuzzifier = d;
    }
    let mut tand = TNorm::Minimum;
    let mut sor = None;
    if let Some((s, line)) = &and {
        if !matches!(s.as_str(), "MIN" | "PROD" | "BDIF") {
            return Err(FuzzyError::parse(*line, format!("AND `{s}`: expected MIN, PROD or BDIF")));
        }
    }
    if let Some((s, _)) = &and {
        (tand, sor) = match s.as_str() {
            "MIN" => (TNorm::Minimum, Some(SNorm::Maximum)),
            "PROD" => (TNorm::Product, Some(SNorm::ProbabilisticSum)),
            _ => (TNorm::BoundedDifference, Some(SNorm::BoundedSum)),
        };
    }
    sys.and = tand;
    sys.or = sor.unwrap_or(SNorm::Maximum);
    if let Some((s, line)) = &or {
        sys.or = match s.as_str() {
            "MAX" => SNorm::Maximum,
            "ASUM" => SNorm::ProbabilisticSum,
            "BSUM" => SNorm::BoundedSum,
            _ => return Err(FuzzyError::parse(*line, format!("OR `{s}`: expected MAX, ASUM or BSUM"))),
        };
    }
    sys.implication = TNorm::Minimum;
    if let Some((s, line)) = &act {
        sys.implication = match s.as_str() {
            "MIN" => TNorm::Minimum,
            "PROD" => TNorm::Product,
            _ => return Err(FuzzyError::parse(*line, format!("ACT `{s}`: expected MIN or PROD"))),
        };
    }
    sys.aggregation = SNorm::Maximum;
    if let Some((s, line)) = &accu {
        sys.aggregation = match s.as_str() {
            "MAX" => SNorm::Maximum,
            "BSUM" => SNorm::BoundedSum,
            "ASUM" => SNorm::ProbabilisticSum,
            "SUM" => SNorm::UnboundedSum,
            _ => return Err(FuzzyError::parse(*line, format!("ACCU `{s}`: expected MAX, BSUM, ASUM or SUM"))),
        };
    }
    sys.no_rule = match default {
        Some(v) => NoRuleFired::Value(v),
        None => NoRuleFired::Value(0.0), // IEC 61131-7: DEFAULT is 0 when absent
    };
    sys.out_of_range = OutOfRange::Clamp;
    sys.resolution = Resolution::default();
    directive.apply(&mut sys);
    for (line, r) in rules {
        sys.add_rule_text(&r).map_err(|e| FuzzyError::parse(line, e.to_string()))?;
    }
    Ok(sys)
}

fn unsupported(what: impl Into<String>) -> FuzzyError {
    FuzzyError::Unsupported { format: "IEC 61131-7 FCL", what: what.into() }
}

fn term_text(t: &Term) -> Result<String, FuzzyError> {
    let pts = |p: &[(f64, f64)]| {
        p.iter().map(|(x, y)| format!("({}, {})", fmt_num(*x), fmt_num(*y))).collect::<Vec<_>>().join(" ")
    };
    Ok(match t {
        // Strict triangles and trapezoids are point lists, the standard's own form.
        Term::Triangle { a, b, c } if a < b && b < c => pts(&[(*a, 0.0), (*b, 1.0), (*c, 0.0)]),
        Term::Triangle { a, b, c } => format!("trian {} {} {}", fmt_num(*a), fmt_num(*b), fmt_num(*c)),
        Term::Trapezoid { a, b, c, d } if a < b && c < d => pts(&[(*a, 0.0), (*b, 1.0), (*c, 1.0), (*d, 0.0)]),
        Term::Trapezoid { a, b, c, d } => {
            format!("trape {} {} {} {}", fmt_num(*a), fmt_num(*b), fmt_num(*c), fmt_num(*d))
        }
        Term::Points(p) => pts(p),
        Term::Singleton { at } | Term::Constant(at) => fmt_num(*at),
        Term::Gaussian { mean, sigma } => format!("gauss {} {}", fmt_num(*mean), fmt_num(*sigma)),
        Term::Bell { width, slope, center } => {
            format!("gbell {} {} {}", fmt_num(*width), fmt_num(*slope), fmt_num(*center))
        }
        Term::Sigmoid { slope, center } => format!("sigm {} {}", fmt_num(*slope), fmt_num(*center)),
        other => return Err(unsupported(format!("{} terms", other.kind()))),
    })
}

/// Writes an .fcl file.
pub fn write(sys: &FuzzySystem) -> Result<String, FuzzyError> {
    let method = match (sys.kind, sys.defuzzifier) {
        (Kind::Sugeno, Defuzzifier::WeightedAverage) => "COGS",
        (Kind::Sugeno, _) => return Err(unsupported("the weighted-sum defuzzifier")),
        (_, Defuzzifier::Centroid) => "COG",
        (_, Defuzzifier::Bisector) => "COA",
        (_, Defuzzifier::SmallestOfMaximum) => "LM",
        (_, Defuzzifier::LargestOfMaximum) => "RM",
        (_, Defuzzifier::MeanOfMaximum) => "MM",
        (_, d) => return Err(unsupported(format!("{d:?} on a Mamdani system"))),
    };
    let and = match sys.and {
        TNorm::Minimum => "MIN",
        TNorm::Product => "PROD",
        TNorm::BoundedDifference => "BDIF",
        o => return Err(unsupported(format!("AND by {o:?}"))),
    };
    let or = match sys.or {
        SNorm::Maximum => "MAX",
        SNorm::ProbabilisticSum => "ASUM",
        SNorm::BoundedSum => "BSUM",
        o => return Err(unsupported(format!("OR by {o:?}"))),
    };
    let act = match sys.implication {
        TNorm::Minimum => "MIN",
        TNorm::Product => "PROD",
        o => return Err(unsupported(format!("implication by {o:?}"))),
    };
    let accu = match sys.aggregation {
        SNorm::Maximum => "MAX",
        SNorm::BoundedSum => "BSUM",
        SNorm::ProbabilisticSum => "ASUM",
        SNorm::UnboundedSum => "SUM",
        o => return Err(unsupported(format!("aggregation by {o:?}"))),
    };
    for o in &sys.outputs {
        for t in &o.terms {
            if matches!(t.term, Term::Linear(_)) {
                return Err(unsupported("linear Takagi-Sugeno outputs"));
            }
        }
    }
    let native_nr = match sys.no_rule {
        NoRuleFired::Value(v) if v.is_finite() => Some(NoRuleFired::Value(v)),
        _ => None,
    };
    let mut s = String::new();
    if let Some(d) =
        Directive::text(sys, Some(Resolution { points: 101, grid: Grid::Inclusive }), OutOfRange::Clamp, native_nr)
    {
        s.push_str(&format!("(* {d} *)\n"));
    }
    s.push_str(&format!("FUNCTION_BLOCK {}\n\nVAR_INPUT\n", sys.name));
    for v in &sys.inputs {
        s.push_str(&format!("    {} : REAL;\n", v.name));
    }
    s.push_str("END_VAR\n\nVAR_OUTPUT\n");
    for v in &sys.outputs {
        s.push_str(&format!("    {} : REAL;\n", v.name));
    }
    s.push_str("END_VAR\n");
    for v in &sys.inputs {
        s.push_str(&format!("\nFUZZIFY {}\n    RANGE := ({} .. {});\n", v.name, fmt_num(v.min), fmt_num(v.max)));
        for t in &v.terms {
            s.push_str(&format!("    TERM {} := {};\n", t.name, term_text(&t.term)?));
        }
        s.push_str("END_FUZZIFY\n");
    }
    for v in &sys.outputs {
        s.push_str(&format!("\nDEFUZZIFY {}\n    RANGE := ({} .. {});\n", v.name, fmt_num(v.min), fmt_num(v.max)));
        for t in &v.terms {
            s.push_str(&format!("    TERM {} := {};\n", t.name, term_text(&t.term)?));
        }
        let default = match sys.no_rule {
            NoRuleFired::Value(x) if x.is_finite() => fmt_num(x),
            _ => fmt_num(0.5 * (v.min + v.max)),
        };
        s.push_str(&format!("    METHOD : {method};\n    DEFAULT := {default};\nEND_DEFUZZIFY\n"));
    }
    s.push_str(&format!("\nRULEBLOCK rules\n    AND : {and};\n    OR : {or};\n    ACT : {act};\n    ACCU : {accu};\n"));
    for (k, r) in sys.rules.iter().enumerate() {
        let t = sys.rule_text(r);
        let upper = t
            .split(' ')
            .map(|w| match w {
                "if" | "then" | "and" | "or" | "is" | "not" | "with" => w.to_ascii_uppercase(),
                _ => w.to_string(),
            })
            .collect::<Vec<_>>()
            .join(" ");
        s.push_str(&format!("    RULE {} : {};\n", k + 1, upper));
    }
    s.push_str("END_RULEBLOCK\n\nEND_FUNCTION_BLOCK\n");
    Ok(s)
}
