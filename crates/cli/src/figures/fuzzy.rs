//! Figures of a fuzzy system: the control surface over two inputs (as MATLAB's gensurf) and the
//! membership functions of every variable.

use super::plot::{contours, Body, Figure, Panel, Series, PALETTE};
use anyhow::{anyhow, Result};
use rotorlab_fuzzy::{Engine, FuzzySystem, Term};

/// Surface of output 0 over inputs 0 and 1 (others at their range midpoints), n x n cells.
pub fn surface(sys: &FuzzySystem, n: usize) -> Result<Figure> {
    if sys.inputs.len() < 2 {
        return Err(anyhow!("a control surface needs two inputs; `{}` has {}", sys.name, sys.inputs.len()));
    }
    let mut e = Engine::new(sys.clone())?;
    let (a, b) = (&sys.inputs[0], &sys.inputs[1]);
    let mut x = sys.inputs.iter().map(|v| 0.5 * (v.min + v.max)).collect::<Vec<_>>();
    let mut out = vec![0.0; sys.outputs.len()];
    let mut values = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            x[0] = a.min + (a.max - a.min) * (i as f64 + 0.5) / n as f64;
            x[1] = b.min + (b.max - b.min) * (j as f64 + 0.5) / n as f64;
            e.evaluate(&x, &mut out)?;
            values.push(out[0]);
        }
    }
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
    let levels: Vec<f64> = (1..10).map(|k| lo + (hi - lo) * k as f64 / 10.0).collect();
    let segs = contours((a.min, a.max), (b.min, b.max), n, n, &values, &levels);
    let o = &sys.outputs[0];
    Ok(Figure {
        title: format!("{}: control surface of {} (contours every tenth of its span)", sys.name, o.name),
        cols: 1,
        panels: vec![Panel {
            title: format!("{} over ({}, {})", o.name, a.name, b.name),
            xlabel: a.name.clone(),
            ylabel: b.name.clone(),
            body: Body::Heat {
                x: (a.min, a.max),
                y: (b.min, b.max),
                nx: n,
                ny: n,
                values,
                contours: segs,
                value_label: o.name.clone(),
            },
            equal_aspect: false,
            events: Vec::new(),
            tight_x: false,
            log_y: false,
            zoom: None,
        }],
        width: 760,
        height: 680,
    })
}

/// Membership functions of every variable (Takagi-Sugeno outputs as spikes at their values).
pub fn memberships(sys: &FuzzySystem) -> Figure {
    let mut panels = Vec::new();
    for (what, vars) in [("input", &sys.inputs), ("output", &sys.outputs)] {
        for v in vars.iter() {
            let series = v
                .terms
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    let pts = match &t.term {
                        Term::Constant(c) | Term::Singleton { at: c } => vec![(*c, 0.0), (*c, 1.0)],
                        Term::Linear(_) => vec![],
                        term => (0..=400)
                            .map(|i| v.min + (v.max - v.min) * i as f64 / 400.0)
                            .map(|x| (x, term.membership(x)))
                            .collect(),
                    };
                    Series::new(t.name.clone(), PALETTE[k % PALETTE.len()], pts)
                })
                .filter(|s| !s.points.is_empty())
                .collect();
            panels.push(Panel::lines(format!("{what} {}", v.name), v.name.clone(), "membership degree", series));
        }
    }
    Figure::new(format!("{}: membership functions", sys.name), 2, panels)
}
