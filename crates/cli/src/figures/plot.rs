//! A small figure model (panels of lines, bars or a heat map) drawn with plotters onto PNG and
//! SVG, with the shipped DejaVu Sans so that figures render on a bare machine.

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// The shipped DejaVu Sans (licence: assets/fonts/DejaVu-LICENSE.txt).
pub fn font_bytes() -> &'static [u8] {
    FONT
}

/// Registers the shipped font once per process.
pub fn init_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType file shipped with the binary.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Colours of overlaid series: BSC, BSC-sat, FBSC, then more.
pub const PALETTE: [RGBColor; 9] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
];
pub const REFERENCE: RGBColor = RGBColor(40, 40, 40);

#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub dashed: bool,
    pub points: Vec<(f64, f64)>,
    /// Drawn at the last point with an x (a run that diverged there: "diverged 0.73 s").
    pub end_note: Option<String>,
    /// Mark the first point (a hollow circle) and, unless it diverged, the last (a hollow square).
    pub start_end: bool,
}

impl Series {
    pub fn new(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), color, dashed: false, points, end_note: None, start_end: false }
    }
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
    /// Marks where the series starts and ends (paths).
    pub fn start_end(mut self) -> Self {
        self.start_end = true;
        self
    }

    /// Marks the series' end (see `end_note`).
    pub fn ending(mut self, note: Option<String>) -> Self {
        self.end_note = note;
        self
    }
}

/// Markers per overlaid run.
const MARKS: usize = 10;

/// Tick labels for an axis over [lo, hi] with about `n` ticks that stay distinct however small
/// the range: enough decimals for the step, or scientific notation with enough digits where the
/// values are tiny, huge, or far from zero relative to the step.
pub fn tick_format(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    let step = ((hi - lo) / n.max(1) as f64).abs().max(1e-300);
    let big = lo.abs().max(hi.abs());
    let sci = big > 0.0 && (!(1e-3..1e5).contains(&big) || big / step > 1e6);
    let digits = if sci {
        ((big / step).log10().ceil().max(0.0) as usize + 1).min(12)
    } else {
        (-(step.log10().floor())).clamp(0.0, 12.0) as usize
    };
    move |v: &f64| {
        let v = if v.abs() < step * 1e-9 { 0.0 } else { *v };
        if sci {
            format!("{v:.*e}", digits.saturating_sub(1))
        } else {
            format!("{v:.digits$}")
        }
    }
}

#[derive(Debug, Clone)]
pub enum Body {
    Lines(Vec<Series>),
    /// Grouped bars: one group per label, one bar per (name, colour) in each.
    Bars {
        groups: Vec<String>,
        bars: Vec<(String, RGBColor, Vec<f64>)>,
    },
    /// A heat map of `values` (ny rows of nx, row 0 at y.0) with contour segments.
    Heat {
        x: (f64, f64),
        y: (f64, f64),
        nx: usize,
        ny: usize,
        values: Vec<f64>,
        contours: Vec<((f64, f64), (f64, f64))>,
        /// Label of the colour bar (the mapped quantity).
        value_label: String,
    },
}

#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub xlabel: String,
    pub ylabel: String,
    pub body: Body,
    /// Same metres per pixel on both axes (path views).
    pub equal_aspect: bool,
    /// Vertical marks at these x values with a label (events of a flight: a rotor loss, a gust).
    pub events: Vec<(f64, String)>,
}

impl Panel {
    pub fn lines(
        title: impl Into<String>,
        xlabel: impl Into<String>,
        ylabel: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Self {
            title: title.into(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            body: Body::Lines(series),
            equal_aspect: false,
            events: Vec::new(),
        }
    }

    /// Grouped bars: for each (label, group) the value `value(label index, group index)`, or a
    /// "div" mark where it is `None` (a flight that diverged), one colour per label.
    pub fn bars(
        title: impl Into<String>,
        xlabel: impl Into<String>,
        ylabel: impl Into<String>,
        groups: Vec<String>,
        labels: &[String],
        value: impl Fn(usize, usize) -> Option<f64>,
    ) -> Self {
        let bars = labels
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let vals = (0..groups.len()).map(|g| value(k, g).unwrap_or(f64::NAN)).collect();
                (l.clone(), PALETTE[k % PALETTE.len()], vals)
            })
            .collect();
        Self {
            title: title.into(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            body: Body::Bars { groups, bars },
            equal_aspect: false,
            events: Vec::new(),
        }
    }

    /// The same panel with equal scales on both axes.
    pub fn equal(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
}

#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub cols: usize,
    pub panels: Vec<Panel>,
    pub width: u32,
    pub height: u32,
}

impl Figure {
    pub fn new(title: impl Into<String>, cols: usize, panels: Vec<Panel>) -> Self {
        let rows = panels.len().div_ceil(cols.max(1)) as u32;
        Self {
            title: title.into(),
            cols: cols.max(1),
            panels,
            width: 420 * cols.max(1) as u32,
            height: 60 + 300 * rows.max(1),
        }
    }
}

/// Keeps at most about `max` points, as a min/max envelope per bucket so that chattering stays
/// visible as a band instead of being aliased away.
pub fn envelope(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let per = points.len().div_ceil(max / 2);
    let mut out = Vec::with_capacity(max + 2);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for p in chunk {
            if p.1 < lo.1 {
                lo = *p;
            }
            if p.1 > hi.1 {
                hi = *p;
            }
        }
        if lo.0 <= hi.0 {
            out.push(lo);
            out.push(hi);
        } else {
            out.push(hi);
            out.push(lo);
        }
    }
    out
}

/// Largest magnitude an axis shows: beyond it a span or a pad would overflow to infinity, and
/// the axis would never finish placing its ticks.
const AXIS_LIMIT: f64 = 1e300;

/// A finite, non-empty axis range for the finite values of `vals` (clamped to +-AXIS_LIMIT).
fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        let v = v.clamp(-AXIS_LIMIT, AXIS_LIMIT);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * hi.abs().max(1.0)).max(1e-12);
    (lo - pad, hi + pad)
}

/// A point as drawn: clamped to +-AXIS_LIMIT like the axis range, so that no pixel coordinate
/// lies so far off the chart that plotters' arithmetic on it overflows.
fn shown((x, y): (f64, f64)) -> (f64, f64) {
    (x.clamp(-AXIS_LIMIT, AXIS_LIMIT), y.clamp(-AXIS_LIMIT, AXIS_LIMIT))
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

type Chart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// The legend box every overlaid panel uses.
fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.7))
        .border_style(RGBColor(120, 120, 120))
        .label_font((FAMILY, 12))
        .draw()
        .map_err(err)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    match &p.body {
        Body::Lines(series) => {
            let mut xr = range(series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
            let mut yr = range(series.iter().flat_map(|s| s.points.iter().map(|q| q.1)));
            // Room to the right of the data for the legend (upper right): it never sits on a curve.
            if series.len() > 1 {
                let longest = series.iter().map(|s| s.label.chars().count()).max().unwrap_or(0) as f64;
                // The legend box in pixels (an 18 px sample line, the series' marker, about 7.5 px
                // a character at 12 px, padding) over the plotting area's width.
                let legend_px = 64.0 + 7.5 * longest;
                let plot_px = (area.dim_in_pixel().0 as f64 - 62.0 - 16.0).max(40.0);
                let frac = (legend_px / plot_px).min(0.6);
                xr.1 += (xr.1 - xr.0) * frac / (1.0 - frac);
            }
            if p.equal_aspect {
                // The plotting area is the panel less the label areas and margins below.
                let (w, h) = area.dim_in_pixel();
                let (pw, ph) = ((w as f64 - 62.0 - 16.0).max(10.0), (h as f64 - 38.0 - 16.0 - 24.0).max(10.0));
                let (sx, sy) = ((xr.1 - xr.0) / pw, (yr.1 - yr.0) / ph);
                if sx > sy {
                    let c = 0.5 * (yr.0 + yr.1);
                    let half = 0.5 * sx * ph;
                    yr = (c - half, c + half);
                } else {
                    let half = 0.5 * sy * pw;
                    let c = 0.5 * (xr.0 + xr.1);
                    xr = (c - half, c + half);
                }
            }
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, (FAMILY, 17))
                .margin(8)
                .x_label_area_size(38)
                .y_label_area_size(62)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(err)?;
            let (xf, yf) = (tick_format(xr.0, xr.1, 6), tick_format(yr.0, yr.1, 6));
            // A projection (no y label) has no meaningful ticks or grid: its box carries the scale.
            let projection = p.ylabel.is_empty() && p.equal_aspect;
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(&p.xlabel)
                .y_desc(&p.ylabel)
                .label_style((FAMILY, 12))
                .axis_desc_style((FAMILY, 13))
                .x_labels(if projection { 0 } else { 6 })
                .y_labels(if projection { 0 } else { 6 })
                .x_label_formatter(&xf)
                .y_label_formatter(&yf)
                .max_light_lines(2)
                .light_line_style(RGBColor(238, 238, 238));
            if projection {
                mesh.disable_mesh();
            }
            mesh.draw().map_err(err)?;
            // Overlaid runs that coincide (FBSC over BSC-sat) stay distinguishable: each run gets
            // a marker shape, placed at staggered points along it, and its shape in the legend.
            let runs: Vec<usize> = (0..series.len())
                .filter(|&i| !series[i].dashed && series[i].label != "reference" && !series[i].label.is_empty())
                .collect();
            let marked = runs.len() > 1;
            for (i, s) in series.iter().enumerate() {
                let rank = runs.iter().position(|&r| r == i);
                if let (true, Some(k)) = (marked, rank) {
                    let n = s.points.len();
                    let c = s.color;
                    let picks: Vec<(f64, f64)> = (0..MARKS)
                        .map(|m| {
                            ((m as f64 + (k as f64 + 1.0) / (runs.len() as f64 + 1.0)) / MARKS as f64 * n as f64)
                                as usize
                        })
                        .filter(|&j| j < n)
                        .map(|j| s.points[j])
                        .filter(|p| p.0.is_finite() && p.1.is_finite())
                        .map(shown)
                        .collect();
                    match k % 4 {
                        0 => chart.draw_series(picks.iter().map(|p| Circle::new(*p, 4, c.filled()))).map(|_| ()),
                        1 => {
                            chart.draw_series(picks.iter().map(|p| TriangleMarker::new(*p, 5, c.filled()))).map(|_| ())
                        }
                        2 => chart
                            .draw_series(
                                picks
                                    .iter()
                                    .map(|p| EmptyElement::at(*p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())),
                            )
                            .map(|_| ()),
                        _ => chart.draw_series(picks.iter().map(|p| Cross::new(*p, 5, c.stroke_width(2)))).map(|_| ()),
                    }
                    .map_err(err)?;
                }
                // Width 1: plotters joins wider polylines with miters, which spike far out of the chart at
                // the sharp reversals of a chattering signal.
                let style = ShapeStyle { color: s.color.to_rgba(), filled: false, stroke_width: 1 };
                // Dashes cost one SVG element each: long dashed series are drawn solid and thin.
                let anno = if s.dashed && s.points.len() <= 400 {
                    chart
                        .draw_series(DashedLineSeries::new(s.points.iter().copied().map(shown), 6, 4, style))
                        .map_err(err)?
                } else {
                    chart.draw_series(LineSeries::new(s.points.iter().copied().map(shown), style)).map_err(err)?
                };
                let c = s.color;
                let label = match rank {
                    Some(k) if marked => {
                        format!("{} {}", s.label, ["\u{25CF}", "\u{25B2}", "\u{25A0}", "\u{2715}"][k % 4])
                    }
                    _ => s.label.clone(),
                };
                if !label.is_empty() {
                    anno.label(label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
                }
                if s.start_end {
                    let fin = |q: &&(f64, f64)| q.0.is_finite() && q.1.is_finite();
                    if let Some(&first) = s.points.iter().find(fin) {
                        chart.draw_series(std::iter::once(Circle::new(first, 6, c.stroke_width(2)))).map_err(err)?;
                    }
                    if let (None, Some(&last)) = (&s.end_note, s.points.iter().rev().find(fin)) {
                        chart
                            .draw_series(std::iter::once(
                                EmptyElement::at(last) + Rectangle::new([(-6, -6), (6, 6)], c.stroke_width(2)),
                            ))
                            .map_err(err)?;
                    }
                }
                if let (Some(note), Some(&last)) = (&s.end_note, s.points.iter().rev().find(|q| q.1.is_finite())) {
                    chart.draw_series(std::iter::once(Cross::new(last, 6, c.stroke_width(2)))).map_err(err)?;
                    chart
                        .draw_series(std::iter::once(Text::new(
                            note.clone(),
                            last,
                            (FAMILY, 12).into_font().color(&c).pos(Pos::new(HPos::Left, VPos::Bottom)),
                        )))
                        .map_err(err)?;
                }
            }
            for (x, what) in &p.events {
                if *x < xr.0 || *x > xr.1 {
                    continue;
                }
                let grey = RGBColor(110, 110, 110);
                chart
                    .draw_series(DashedLineSeries::new([(*x, yr.0), (*x, yr.1)], 5, 4, grey.stroke_width(1)))
                    .map_err(err)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        what.clone(),
                        (*x, yr.1),
                        (FAMILY, 11).into_font().color(&grey).pos(Pos::new(HPos::Left, VPos::Top)),
                    )))
                    .map_err(err)?;
            }
            if series.iter().filter(|s| !s.label.is_empty()).count() > 1 {
                legend(&mut chart)?;
            }
        }
        Body::Bars { groups, bars } => {
            let n = groups.len().max(1);
            let finite = || {
                bars.iter()
                    .flat_map(|b| b.2.iter().copied())
                    .filter(|v| v.is_finite())
                    .map(|v| v.clamp(-AXIS_LIMIT, AXIS_LIMIT))
            };
            // Bars of values >= 0 start at zero, always: a truncated axis makes a 10 % difference
            // look 5x (issue 38). Only values of either sign (the log10 panels, whose y label says
            // so) start just below the smallest, and the title says where.
            let (vmin, vmax) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            let from_zero = vmin.is_finite() && vmin >= 0.0;
            let base = if from_zero || !vmin.is_finite() {
                0.0
            } else {
                vmin - 0.1 * (vmax - vmin).max(1e-9 * vmax.abs().max(1e-12))
            };
            let hi = if from_zero || !vmin.is_finite() {
                finite().fold(0.0, f64::max).max(1e-12) * 1.1
            } else {
                vmax + 0.1 * (vmax - base)
            };
            let lo = if from_zero || !vmin.is_finite() { finite().fold(0.0, f64::min) * 1.1 } else { base };
            // Headroom above the tallest bar for the legend (upper right): it never covers a bar.
            let (_, h_px) = area.dim_in_pixel();
            let legend_px = 12.0 + 17.0 * bars.len() as f64;
            let plot_px = (h_px as f64 - 70.0 - 8.0 - 30.0).max(40.0);
            let share = (legend_px / plot_px).min(0.6);
            let hi = hi + (hi - lo) * share / (1.0 - share);
            let caption = if base == 0.0 {
                p.title.clone()
            } else {
                format!("{} (bars from {})", p.title, tick_format(base, hi, 6)(&base))
            };
            let mut chart = ChartBuilder::on(area)
                .caption(&caption, (FAMILY, 17))
                .margin(8)
                .x_label_area_size(70)
                .y_label_area_size(62)
                .build_cartesian_2d(0.0..n as f64, lo..hi)
                .map_err(err)?;
            let labels = groups.clone();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .max_light_lines(2)
                .x_desc(&p.xlabel)
                .y_desc(&p.ylabel)
                .label_style((FAMILY, 11))
                .axis_desc_style((FAMILY, 13))
                .x_labels(n * 2 + 1)
                .x_label_formatter(&move |x| {
                    let k = x.floor() as usize;
                    if (x - k as f64 - 0.5).abs() < 0.26 && k < labels.len() {
                        labels[k].clone()
                    } else {
                        String::new()
                    }
                })
                .draw()
                .map_err(err)?;
            let nb = bars.len().max(1) as f64;
            for (bi, (name, color, vals)) in bars.iter().enumerate() {
                let w = 0.8 / nb;
                let rects = vals.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(g, v)| {
                    let x0 = g as f64 + 0.1 + w * bi as f64;
                    Rectangle::new([(x0, base), (x0 + w * 0.9, *v)], color.filled())
                });
                let c = *color;
                chart
                    .draw_series(rects)
                    .map_err(err)?
                    .label(name)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
                // A missing value is a flight that diverged: say so where its bar would be, so
                // that an empty slot does not read as zero.
                let marks = vals.iter().enumerate().filter(|(_, v)| !v.is_finite()).map(|(g, _)| {
                    let x0 = g as f64 + 0.1 + w * bi as f64 + w * 0.45;
                    Text::new(
                        "div".to_string(),
                        (x0, base + (hi - base) * 0.02),
                        (FAMILY, 10).into_font().color(&c).pos(Pos::new(HPos::Center, VPos::Bottom)),
                    )
                });
                chart.draw_series(marks).map_err(err)?;
            }
            legend(&mut chart)?;
        }
        Body::Heat { x, y, nx, ny, values, contours, value_label } => {
            let (main, bar) = area.split_horizontally((area.dim_in_pixel().0 as f64 * 0.84) as u32);
            let (lo, hi) = range(values.iter().copied());
            let mut chart = ChartBuilder::on(&main)
                .caption(&p.title, (FAMILY, 17))
                .margin(8)
                .x_label_area_size(38)
                .y_label_area_size(55)
                .build_cartesian_2d(x.0..x.1, y.0..y.1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(&p.xlabel)
                .y_desc(&p.ylabel)
                .label_style((FAMILY, 12))
                .axis_desc_style((FAMILY, 13))
                .disable_mesh()
                .draw()
                .map_err(err)?;
            let (dx, dy) = ((x.1 - x.0) / *nx as f64, (y.1 - y.0) / *ny as f64);
            chart
                .draw_series((0..*ny).flat_map(|j| {
                    (0..*nx).map(move |i| {
                        let v = values[j * nx + i];
                        let c = colormap((v - lo) / (hi - lo));
                        Rectangle::new(
                            [
                                (x.0 + dx * i as f64, y.0 + dy * j as f64),
                                (x.0 + dx * (i + 1) as f64, y.0 + dy * (j + 1) as f64),
                            ],
                            c.filled(),
                        )
                    })
                }))
                .map_err(err)?;
            chart
                .draw_series(contours.iter().map(|(a, b)| PathElement::new(vec![*a, *b], WHITE.stroke_width(1))))
                .map_err(err)?;
            // Colour bar with its value axis.
            let mut cb = ChartBuilder::on(&bar)
                .margin_top(40)
                .margin_bottom(46)
                .margin_right(4)
                .y_label_area_size(58)
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(err)?;
            cb.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .label_style((FAMILY, 11))
                .axis_desc_style((FAMILY, 13))
                .y_desc(value_label.as_str())
                .y_labels(6)
                .draw()
                .map_err(err)?;
            let steps = 64;
            cb.draw_series((0..steps).map(|k| {
                let (a, b) = (lo + (hi - lo) * k as f64 / steps as f64, lo + (hi - lo) * (k + 1) as f64 / steps as f64);
                Rectangle::new([(0.0, a), (1.0, b)], colormap((k as f64 + 0.5) / steps as f64).filled())
            }))
            .map_err(err)?;
        }
    }
    Ok(())
}

/// A perceptually ordered blue-green-yellow map (viridis-like), t in [0, 1].
pub fn colormap(t: f64) -> RGBColor {
    let stops =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * (stops.len() - 1) as f64;
    let k = (t.floor() as usize).min(stops.len() - 2);
    let f = t - k as f64;
    let (a, b) = (stops[k], stops[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(&fig.title, (FAMILY, 22)).map_err(err)?;
    let rows = fig.panels.len().div_ceil(fig.cols);
    let areas = root.split_evenly((rows.max(1), fig.cols));
    for (a, p) in areas.iter().zip(&fig.panels) {
        draw_panel(a, p)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes `stem.png` and `stem.svg` into `dir` (each through a temporary name and a rename).
pub fn save(fig: &Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    init_font();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let png = dir.join(format!("{stem}.png"));
    let mut rgb = vec![0u8; fig.width as usize * fig.height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (fig.width, fig.height)).into_drawing_area();
        draw_figure(root, fig)?;
    }
    // Through `fs::write_atomic` as every other output: a killed run's temporary is its
    // `.NAME.tmpPID`, which the next run's write of the same figure removes.
    rotorlab_experiment::fs::write_atomic(&png, |f| encode_png(f, fig.width, fig.height, &rgb))
        .with_context(|| format!("writing {}", png.display()))?;
    let svg_text = svg_string(fig)?;
    let svg = dir.join(format!("{stem}.svg"));
    rotorlab_experiment::fs::write_text(&svg, &svg_text)?;
    Ok(vec![png, svg])
}

/// An 8-bit RGB image as PNG: fast deflate, as plotters' encoder (through `image`) does, with the
/// Paeth filter on every row instead of the best of five filters per row: half the encoding's
/// work for files about 5 % larger (the pixels are the same; docs/performance.md).
fn encode_png(file: &mut std::fs::File, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(file);
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    enc.set_filter(png::FilterType::Paeth);
    enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    w.write_image_data(rgb).map_err(std::io::Error::other)?;
    w.finish().map_err(std::io::Error::other)?;
    std::io::Write::flush(&mut out)
}

/// The figure as SVG text (for inlining into report.html).
pub fn svg_string(fig: &Figure) -> Result<String> {
    init_font();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (fig.width, fig.height)).into_drawing_area();
        draw_figure(root, fig)?;
    }
    Ok(s)
}

/// Contour segments of a grid by marching squares at the given levels.
pub fn contours(
    x: (f64, f64),
    y: (f64, f64),
    nx: usize,
    ny: usize,
    v: &[f64],
    levels: &[f64],
) -> Vec<((f64, f64), (f64, f64))> {
    let mut segs = Vec::new();
    if nx < 2 || ny < 2 {
        return segs;
    }
    // Values sit at cell centres.
    let (dx, dy) = ((x.1 - x.0) / nx as f64, (y.1 - y.0) / ny as f64);
    let px = |i: usize| x.0 + dx * (i as f64 + 0.5);
    let py = |j: usize| y.0 + dy * (j as f64 + 0.5);
    for &lv in levels {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let c = [v[j * nx + i], v[j * nx + i + 1], v[(j + 1) * nx + i + 1], v[(j + 1) * nx + i]];
                let p = [(px(i), py(j)), (px(i + 1), py(j)), (px(i + 1), py(j + 1)), (px(i), py(j + 1))];
                let mut cross = Vec::with_capacity(4);
                for e in 0..4 {
                    let (a, b) = (c[e], c[(e + 1) % 4]);
                    if (a < lv) != (b < lv) {
                        let t = (lv - a) / (b - a);
                        let (pa, pb) = (p[e], p[(e + 1) % 4]);
                        cross.push((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)));
                    }
                }
                if cross.len() >= 2 {
                    segs.push((cross[0], cross[1]));
                }
                if cross.len() == 4 {
                    segs.push((cross[2], cross[3]));
                }
            }
        }
    }
    segs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_range_ticks_are_distinct() {
        // A side view whose values are all 1.0 +- 1e-8, a range around zero, and ordinary ones.
        for (lo, hi) in
            [(1.0 - 1e-8, 1.0 + 1e-8), (-3e-7, 2e-7), (0.0, 1.0), (-1.2, 0.3), (99_990.0, 100_010.0), (1e-12, 5e-12)]
        {
            let f = tick_format(lo, hi, 6);
            let labels: Vec<String> = (0..=6).map(|k| f(&(lo + (hi - lo) * k as f64 / 6.0))).collect();
            let distinct: std::collections::HashSet<&String> = labels.iter().collect();
            assert_eq!(distinct.len(), labels.len(), "{lo}..{hi}: {labels:?}");
            assert!(labels.iter().all(|l| l.len() <= 16), "{labels:?}");
        }
        assert_eq!(tick_format(0.0, 1.0, 5)(&0.5), "0.5");
    }
}
