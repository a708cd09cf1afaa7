//! The text syntax of rules: `if e is NB and de is not PS then u is Z with 0.5`.

use crate::operator::Hedge;
use crate::system::{Antecedent, FuzzySystem, Proposition, Rule};
use crate::FuzzyError;

fn tokenize(s: &str) -> Vec<String> {
    let spaced = s.replace('(', " ( ").replace(')', " ) ");
    spaced.split_whitespace().map(|t| t.to_string()).collect()
}

struct P<'a> {
    sys: &'a FuzzySystem,
    toks: Vec<String>,
    pos: usize,
    text: &'a str,
    /// Depth of the tree being built: parentheses and and/or chains (bounded, so that neither
    /// this recursive parser nor the evaluator can overflow the stack).
    depth: usize,
}

impl P<'_> {
    fn err(&self, what: impl std::fmt::Display) -> FuzzyError {
        // Quote at most 80 characters of the rule: a hostile rule can be megabytes long.
        let t = self.text.trim();
        let quoted = match t.char_indices().nth(80) {
            Some((i, _)) => format!("{} ...", &t[..i]),
            None => t.to_string(),
        };
        FuzzyError::invalid(format!("rule `{quoted}`: {what}"))
    }
    fn peek(&self) -> Option<&str> {
        self.toks.get(self.pos).map(|s| s.as_str())
    }
    fn next(&mut self) -> Option<String> {
        let t = self.toks.get(self.pos).cloned();
        self.pos += 1;
        t
    }
    fn expect(&mut self, w: &str) -> Result<(), FuzzyError> {
        match self.next() {
            Some(t) if t == w => Ok(()),
            Some(t) => Err(self.err(format!("expected `{w}`, found `{t}`"))),
            None => Err(self.err(format!("expected `{w}` at the end"))),
        }
    }
    fn proposition(&mut self, output: bool) -> Result<Proposition, FuzzyError> {
        let var = self.next().ok_or_else(|| self.err("expected a variable"))?;
        let vars = if output { &self.sys.outputs } else { &self.sys.inputs };
        let what = if output { "output" } else { "input" };
        let vi =
            vars.iter().position(|v| v.name == var).ok_or_else(|| self.err(format!("no {what} variable `{var}`")))?;
        self.expect("is")?;
        let mut hedges = Vec::new();
        loop {
            let t = self.next().ok_or_else(|| self.err(format!("expected a term of `{var}`")))?;
            if let Some(h) = Hedge::from_name(&t) {
                if vars[vi].term_index(&t).is_none() {
                    hedges.push(h);
                    continue;
                }
            }
            let ti = vars[vi].term_index(&t).ok_or_else(|| {
                let names: Vec<&str> = vars[vi].terms.iter().map(|t| t.name.as_str()).collect();
                self.err(format!("`{var}` has no term `{t}` (it has {})", names.join(", ")))
            })?;
            return Ok(Proposition { variable: vi, term: ti, hedges });
        }
    }
    fn deeper(&mut self) -> Result<(), FuzzyError> {
        self.depth += 1;
        if self.depth > crate::system::MAX_ANTECEDENT_DEPTH {
            return Err(self.err(format!(
                "nests deeper than {} (parentheses and and/or terms): split the rule",
                crate::system::MAX_ANTECEDENT_DEPTH
            )));
        }
        Ok(())
    }
    fn atom(&mut self) -> Result<Antecedent, FuzzyError> {
        if self.peek() == Some("(") {
            self.next();
            self.deeper()?;
            let e = self.or_expr()?;
            self.depth -= 1;
            self.expect(")")?;
            return Ok(e);
        }
        Ok(Antecedent::Is(self.proposition(false)?))
    }
    fn and_expr(&mut self) -> Result<Antecedent, FuzzyError> {
        let mut a = self.atom()?;
        let base = self.depth;
        while self.peek() == Some("and") {
            self.next();
            self.deeper()?;
            let b = self.atom()?;
            a = Antecedent::And(Box::new(a), Box::new(b));
        }
        self.depth = base;
        Ok(a)
    }
    fn or_expr(&mut self) -> Result<Antecedent, FuzzyError> {
        let mut a = self.and_expr()?;
        let base = self.depth;
        while self.peek() == Some("or") {
            self.next();
            self.deeper()?;
            let b = self.and_expr()?;
            a = Antecedent::Or(Box::new(a), Box::new(b));
        }
        self.depth = base;
        Ok(a)
    }
}

pub fn parse_rule(sys: &FuzzySystem, text: &str) -> Result<Rule, FuzzyError> {
    let mut p = P { sys, toks: tokenize(text), pos: 0, text, depth: 0 };
    p.expect("if")?;
    let antecedent = p.or_expr()?;
    p.expect("then")?;
    let mut consequents = vec![p.proposition(true)?];
    let mut weight = 1.0;
    while let Some(t) = p.next() {
        match t.as_str() {
            "and" => consequents.push(p.proposition(true)?),
            "with" => {
                let w = p.next().ok_or_else(|| p.err("expected a weight after `with`"))?;
                weight = w.parse::<f64>().map_err(|_| p.err(format!("weight `{w}` is not a number")))?;
                if !(0.0..=1.0).contains(&weight) {
                    return Err(p.err(format!("weight {weight} must lie in [0, 1]")));
                }
                if let Some(extra) = p.next() {
                    return Err(p.err(format!("unexpected `{extra}` after the weight")));
                }
            }
            other => return Err(p.err(format!("expected `and` or `with`, found `{other}`"))),
        }
    }
    Ok(Rule { antecedent, consequents, weight })
}

fn write_prop(out: &mut String, sys: &FuzzySystem, p: &Proposition, output: bool) {
    let v = if output { &sys.outputs[p.variable] } else { &sys.inputs[p.variable] };
    out.push_str(&v.name);
    out.push_str(" is ");
    for h in &p.hedges {
        out.push_str(h.name());
        out.push(' ');
    }
    out.push_str(&v.terms[p.term].name);
}

/// Writes an antecedent, parenthesising every child whose connective differs from its parent's,
/// so the text means the same whatever precedence a reader gives `and` and `or`.
fn write_ante(out: &mut String, sys: &FuzzySystem, a: &Antecedent, parent: Option<bool>) {
    let (x, y, is_and) = match a {
        Antecedent::Is(p) => return write_prop(out, sys, p, false),
        Antecedent::And(x, y) => (x, y, true),
        Antecedent::Or(x, y) => (x, y, false),
    };
    let paren = parent.is_some_and(|p| p != is_and);
    if paren {
        out.push('(');
    }
    write_ante(out, sys, x, Some(is_and));
    out.push_str(if is_and { " and " } else { " or " });
    write_ante(out, sys, y, Some(is_and));
    if paren {
        out.push(')');
    }
}

pub fn write_rule(sys: &FuzzySystem, r: &Rule) -> String {
    let mut s = String::from("if ");
    write_ante(&mut s, sys, &r.antecedent, None);
    s.push_str(" then ");
    for (i, c) in r.consequents.iter().enumerate() {
        if i > 0 {
            s.push_str(" and ");
        }
        write_prop(&mut s, sys, c, true);
    }
    if r.weight != 1.0 {
        s.push_str(&format!(" with {}", r.weight));
    }
    s
}

impl FuzzySystem {
    /// Parses a rule in text form and appends it:
    /// `if e is NB and de is not PS then u is Z with 0.5`. `and` binds tighter than `or`;
    /// parentheses group.
    pub fn add_rule_text(&mut self, text: &str) -> Result<(), FuzzyError> {
        let r = parse_rule(self, text)?;
        self.rules.push(r);
        Ok(())
    }

    /// The rule in text form.
    pub fn rule_text(&self, r: &Rule) -> String {
        write_rule(self, r)
    }
}
