//! The fuzzy system of Abro et al. (2022), section 2 / Table 2 as restored in spec section 3:
//! inputs `ls` (the last backstepping step's error) and `dls` (its rate), seven triangles
//! NB..PB with centres -0.6:0.2:0.6 and half-width 0.2 on [-0.6, 0.6] (the end triangles reach
//! past the range, so after clamping they act as shoulders); seven singleton outputs at the same
//! centres; rule (i, j) -> clamp(i + j) on the index scale -3..3; weighted average (centre of
//! gravity of singletons). AND is the product (MATLAB's Sugeno default; the paper is silent),
//! which makes the surface the bilinear interpolation of the table: F = clamp(ls + dls) away from
//! the corners.

use crate::system::{FuzzySystem, Kind, Variable};
use crate::term::Term;

/// Term names from negative big to positive big.
pub const LABELS: [&str; 7] = ["NB", "NM", "NS", "Z", "PS", "PM", "PB"];

/// The paper's printed table puts NB at (NB, PS), which breaks the odd symmetry; `printed = true`
/// builds that variant, `false` the clean diagonal table (the default).
pub fn paper_system_variant(printed: bool) -> FuzzySystem {
    let mut s = FuzzySystem::new("abro2022_fbsc", Kind::Sugeno);
    // Written out so that every parameter is the decimal the paper means.
    let p = [-0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8];
    for name in ["ls", "dls"] {
        let mut v = Variable::new(name, -0.6, 0.6);
        for k in 0..7 {
            v = v.with_term(LABELS[k], Term::Triangle { a: p[k], b: p[k + 1], c: p[k + 2] });
        }
        s.inputs.push(v);
    }
    let mut out = Variable::new("u", -0.6, 0.6);
    for k in 0..7 {
        out = out.with_term(LABELS[k], Term::Constant(p[k + 1]));
    }
    s.outputs.push(out);
    let table: Vec<Vec<&str>> = (0..7i32)
        .map(|i| {
            (0..7i32)
                .map(|j| {
                    if printed && i == 0 && j == 4 {
                        return "NB";
                    }
                    let k = (i - 3 + j - 3).clamp(-3, 3) + 3;
                    LABELS[k as usize]
                })
                .collect()
        })
        .collect();
    // The table's names are the output's own: this cannot fail.
    if let Err(e) = s.add_rule_table("ls", "dls", "u", &table) {
        unreachable!("paper table: {e}");
    }
    s
}

/// The paper's system with the clean diagonal table.
pub fn paper_system() -> FuzzySystem {
    paper_system_variant(false)
}

/// The same rule base as a Mamdani system (output triangles of half-width 0.2 at the singletons'
/// centres, min/max, centroid on `points` inclusive samples): the benchmark's general case.
pub fn paper_system_mamdani(points: usize) -> FuzzySystem {
    let mut s = paper_system();
    s.kind = Kind::Mamdani;
    s.and = crate::TNorm::Minimum;
    s.or = crate::SNorm::Maximum;
    s.implication = crate::TNorm::Minimum;
    s.aggregation = crate::SNorm::Maximum;
    s.defuzzifier = crate::Defuzzifier::Centroid;
    s.resolution = crate::Resolution { points, grid: crate::Grid::Inclusive };
    for t in &mut s.outputs[0].terms {
        if let Term::Constant(c) = t.term {
            t.term = Term::Triangle { a: c - 0.2, b: c, c: c + 0.2 };
        }
    }
    s
}
