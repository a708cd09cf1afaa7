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

/// Colours of overlaid series: BSC, BSC-sat, FBSC, then more; twelve, so that no colour repeats
/// within a figure of up to twelve series (the ten contenders beyond the paper, the reference
/// apart).
pub const PALETTE: [RGBColor; 12] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(128, 0, 38),
    RGBColor(0, 0, 128),
    RGBColor(0, 110, 90),
];
pub const REFERENCE: RGBColor = RGBColor(40, 40, 40);

#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub dashed: bool,
    pub points: Vec<(f64, f64)>,
    /// A run that ended early ("diverged 0.73 s"): an x at its last point, the note in the band
    /// above the plot at that time (never over the data).
    pub end_note: Option<String>,
    /// Mark the first point (a hollow circle) and, unless it diverged, the last (a hollow square).
    pub start_end: bool,
    /// Points only, no line (waypoints), each a marker of the series' shape.
    pub scatter: bool,
}

impl Series {
    pub fn new(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), color, dashed: false, points, end_note: None, start_end: false, scatter: false }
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

    /// Points without a line (waypoints).
    pub fn scatter(mut self) -> Self {
        self.scatter = true;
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

/// Tick labels of a log10 axis (values are log10 of the quantity): "1e-3" at whole decades, the
/// value itself with two digits between them.
fn log_format(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("1e{}", v.round() as i64)
    } else {
        format!("{:.1e}", 10f64.powf(*v))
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
    /// The x axis spans the data exactly (time axes: from the start to the flight's end).
    pub tight_x: bool,
    /// The y values are magnitudes drawn on a log10 axis (|e|; zeros at 1e-12).
    pub log_y: bool,
    /// A zoomed panel of this x window beside the whole (the first seconds where runs diverge).
    pub zoom: Option<(f64, f64)>,
}

impl Panel {
    pub fn lines(
        title: impl Into<String>,
        xlabel: impl Into<String>,
        ylabel: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        let xlabel = xlabel.into();
        Self {
            title: title.into(),
            tight_x: xlabel == "t (s)",
            xlabel,
            ylabel: ylabel.into(),
            body: Body::Lines(series),
            equal_aspect: false,
            events: Vec::new(),
            log_y: false,
            zoom: None,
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
            tight_x: false,
            log_y: false,
            zoom: None,
        }
    }

    /// The same panel with equal scales on both axes.
    pub fn equal(mut self) -> Self {
        self.equal_aspect = true;
        self
    }

    /// The same panel on a log10 axis of the magnitude of y.
    pub fn log(mut self) -> Self {
        self.log_y = true;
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

/// A finite, non-empty axis range for the finite values of `vals` (clamped to +-AXIS_LIMIT),
/// padded by `pad` of the span.
fn range_padded(vals: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        let v = v.clamp(-AXIS_LIMIT, AXIS_LIMIT);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    // A constant series (tau_psi identically zero) gets +-1 around it, or 10 % of its magnitude.
    if hi - lo < 1e-12 * hi.abs().max(1e-300) || hi == lo {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - half, hi + half);
    }
    let pad = ((hi - lo) * pad).max(1e-9 * hi.abs().max(1.0)).max(1e-12);
    (lo - pad, hi + pad)
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    range_padded(vals, 0.05)
}

/// A point as drawn: clamped to +-AXIS_LIMIT like the axis range, so that no pixel coordinate
/// lies so far off the chart that plotters' arithmetic on it overflows.
fn shown((x, y): (f64, f64)) -> (f64, f64) {
    (x.clamp(-AXIS_LIMIT, AXIS_LIMIT), y.clamp(-AXIS_LIMIT, AXIS_LIMIT))
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

/// A box in pixels of the canvas, x0 <= x1, y0 <= y1 (y down).
#[cfg_attr(not(test), allow(dead_code))] // read by the figure tests (figures/checks.rs)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

#[cfg_attr(not(test), allow(dead_code))]
impl Rect {
    pub fn new(x0: i32, y0: i32, x1: i32, y1: i32) -> Self {
        Self { x0: x0.min(x1), y0: y0.min(y1), x1: x0.max(x1), y1: y0.max(y1) }
    }
    /// Whether the interiors overlap (touching edges do not).
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    pub fn contains(&self, (x, y): (i32, i32)) -> bool {
        self.x0 <= x && x <= self.x1 && self.y0 <= y && y <= self.y1
    }
    pub fn within(&self, o: &Rect) -> bool {
        o.x0 <= self.x0 && self.x1 <= o.x1 && o.y0 <= self.y0 && self.y1 <= o.y1
    }
}

/// What one panel drew, in canvas pixels.
#[cfg_attr(not(test), allow(dead_code))] // read by the figure tests (figures/checks.rs)
#[derive(Debug, Clone, Default)]
pub struct PanelLayout {
    pub title: String,
    /// The plotting area (inside the axes).
    pub plot: Rect,
    /// Every plotted point inside the plotting area.
    pub points: Vec<(i32, i32)>,
    /// Every bar.
    pub bars: Vec<Rect>,
    /// The x axis' range and the x extent of the data, in data units; a time axis.
    pub x_axis: (f64, f64),
    pub x_data: (f64, f64),
    pub x_step: f64,
    pub time: bool,
    /// A zoomed panel (a window of the x axis, not the whole flight).
    pub zoomed: bool,
}

/// The geometry a figure drew (its "layout report"): what the figure tests check, from the
/// drawing itself.
#[cfg_attr(not(test), allow(dead_code))] // read by the figure tests (figures/checks.rs)
#[derive(Debug, Clone, Default)]
pub struct Layout {
    pub size: (u32, u32),
    pub panels: Vec<PanelLayout>,
    /// Every legend box.
    pub legends: Vec<Rect>,
    /// Every text: its string and box (titles, tick labels, axis labels, legends, notes).
    pub texts: Vec<(String, Rect)>,
    /// Every legend entry: label, colour, marker shape.
    pub keys: Vec<Key>,
}

/// A legend entry as drawn: label, colour, marker shape.
pub type Key = (String, (u8, u8, u8), Option<usize>);

/// A segment of a contour, in data units.
type Segment = ((f64, f64), (f64, f64));

/// One legend entry: a sample of the line (dashed or not) with the series' marker, or a bar.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    label: String,
    color: (u8, u8, u8),
    marker: Option<usize>,
    dashed: bool,
    bar: bool,
}

/// Marker shapes, one per overlaid run (twelve, never repeated within a figure of up to twelve):
/// filled circle, triangle, square, diamond, inverted triangle; an x; the same five hollow; a +.
const SHAPES: usize = 12;

/// The shape of marker k as a path about (0, 0) and whether it is filled.
fn shape(k: usize) -> (Vec<(i32, i32)>, bool) {
    let circle: Vec<(i32, i32)> = (0..10)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 10.0;
            ((4.5 * a.cos()).round() as i32, (4.5 * a.sin()).round() as i32)
        })
        .collect();
    let tri = vec![(0, -5), (5, 4), (-5, 4)];
    let square = vec![(-4, -4), (4, -4), (4, 4), (-4, 4)];
    let diamond = vec![(0, -5), (5, 0), (0, 5), (-5, 0)];
    let down = vec![(0, 5), (5, -4), (-5, -4)];
    let close = |mut v: Vec<(i32, i32)>| {
        v.push(v[0]);
        v
    };
    match k % SHAPES {
        0 => (circle, true),
        1 => (tri, true),
        2 => (square, true),
        3 => (diamond, true),
        4 => (down, true),
        5 => (vec![(-4, -4), (4, 4), (0, 0), (-4, 4), (4, -4)], false),
        6 => (close(circle), false),
        7 => (close(tri), false),
        8 => (close(square), false),
        9 => (close(diamond), false),
        10 => (close(down), false),
        _ => (vec![(-5, 0), (5, 0), (0, 0), (0, -5), (0, 5)], false),
    }
}

/// Draws marker k at a pixel of the canvas.
fn marker_at<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    k: usize,
    (x, y): (i32, i32),
    c: RGBColor,
) -> Result<()> {
    let (path, filled) = shape(k);
    let pts: Vec<(i32, i32)> = path.iter().map(|(a, b)| (x + a, y + b)).collect();
    if filled {
        root.draw(&Polygon::new(pts, c.filled())).map_err(err)
    } else {
        root.draw(&PathElement::new(pts, c.stroke_width(2))).map_err(err)
    }
}

/// The legend entries of a panel: every labelled series where there are two or more, every bar
/// series.
fn entries(p: &Panel) -> Vec<Entry> {
    match &p.body {
        Body::Lines(series) => {
            let ranks = marker_ranks(series);
            let v: Vec<Entry> = series
                .iter()
                .zip(&ranks)
                .filter(|(s, _)| !s.label.is_empty())
                .map(|(s, r)| Entry {
                    label: s.label.clone(),
                    color: (s.color.0, s.color.1, s.color.2),
                    marker: *r,
                    dashed: s.dashed,
                    bar: false,
                })
                .collect();
            if v.len() > 1 {
                v
            } else {
                Vec::new()
            }
        }
        Body::Bars { bars, .. } => bars
            .iter()
            .map(|(name, c, _)| Entry {
                label: name.clone(),
                color: (c.0, c.1, c.2),
                marker: None,
                dashed: false,
                bar: true,
            })
            .collect(),
        Body::Heat { .. } => Vec::new(),
    }
}

/// Each series' marker shape: the runs (labelled, not dashed, not the reference) get shapes
/// 0, 1, 2, ... where two or more are overlaid (FBSC over BSC-sat stay distinguishable), a
/// scatter series (waypoints) always.
fn marker_ranks(series: &[Series]) -> Vec<Option<usize>> {
    let runs: Vec<usize> = (0..series.len())
        .filter(|&i| {
            let s = &series[i];
            !s.scatter && !s.dashed && s.label != "reference" && !s.label.is_empty()
        })
        .collect();
    let marked = runs.len() > 1;
    (0..series.len())
        .map(|i| {
            if series[i].scatter {
                Some(SHAPES - 1)
            } else if marked {
                // Beyond twelve runs the colours come round again (PALETTE[k % 12]): the marker
                // shifts by one each round, so no two runs share both (up to 144).
                runs.iter().position(|&r| r == i).map(|k| (k + k / SHAPES) % SHAPES)
            } else {
                None
            }
        })
        .collect()
}

const LEGEND_FONT: u32 = 12;
const ROW: i32 = 18;

fn text_size(text: &str, size: u32) -> (i32, i32) {
    let (w, h) = (FAMILY, size).into_font().box_size(text).unwrap_or((7 * text.len() as u32, size));
    (w as i32, h as i32)
}

/// Entries flowed into rows of at most `width` px: (entry index, x offset) per row.
fn flow(entries: &[Entry], width: i32) -> Vec<Vec<(usize, i32)>> {
    let mut rows: Vec<Vec<(usize, i32)>> = Vec::new();
    let mut x = 0;
    for (i, e) in entries.iter().enumerate() {
        let w = 30 + text_size(&e.label, LEGEND_FONT).0 + 16;
        if rows.is_empty() || (x + w > width - 16 && x > 0) {
            rows.push(Vec::new());
            x = 0;
        }
        if let Some(r) = rows.last_mut() {
            r.push((i, x));
        }
        x += w;
    }
    rows
}

fn legend_height(entries: &[Entry], width: i32) -> i32 {
    if entries.is_empty() {
        0
    } else {
        flow(entries, width).len() as i32 * ROW + 14
    }
}

/// Everything drawn on the canvas, recorded as it is drawn.
struct Canvas<'a, DB: DrawingBackend> {
    root: &'a DrawingArea<DB, Shift>,
    layout: Layout,
}

impl<'a, DB: DrawingBackend> Canvas<'a, DB> {
    /// Draws `text` anchored at (x, y) of the canvas and records its box.
    fn text(&mut self, text: &str, (x, y): (i32, i32), size: u32, color: RGBColor, h: HPos, v: VPos) -> Result<Rect> {
        let (w, ht) = text_size(text, size);
        let x0 = match h {
            HPos::Left => x,
            HPos::Center => x - w / 2,
            HPos::Right => x - w,
        };
        let y0 = match v {
            VPos::Top => y,
            VPos::Center => y - ht / 2,
            VPos::Bottom => y - ht,
        };
        let style = (FAMILY, size).into_font().color(&color).pos(Pos::new(h, v));
        self.root.draw_text(text, &style, (x, y)).map_err(err)?;
        let r = Rect::new(x0, y0, x0 + w, y0 + ht);
        self.layout.texts.push((text.to_string(), r));
        Ok(r)
    }

    /// A panel's caption centred over `r`, in a smaller font where it is wider than the panel
    /// (down to 10 px) and cut with an ellipsis beyond that: never over its neighbour's.
    fn caption(&mut self, text: &str, r: Rect) -> Result<Rect> {
        let avail = r.x1 - r.x0 - 8;
        let mut size = CAPTION;
        while size > 10 && text_size(text, size).0 > avail {
            size -= 1;
        }
        let mut t = text.to_string();
        if text_size(&t, size).0 > avail {
            while t.chars().count() > 1 && text_size(&format!("{t}\u{2026}"), size).0 > avail {
                t.pop();
            }
            t = format!("{}\u{2026}", t.trim_end());
        }
        self.text(&t, ((r.x0 + r.x1) / 2, r.y0 + 4), size, RGBColor(0, 0, 0), HPos::Center, VPos::Top)
    }

    /// A legend of `entries` flowed into the box from (x, y), `width` wide.
    fn legend(&mut self, entries: &[Entry], (x, y): (i32, i32), width: i32) -> Result<()> {
        if entries.is_empty() {
            return Ok(());
        }
        let rows = flow(entries, width);
        let right = rows
            .iter()
            .filter_map(|r| r.last().map(|&(i, dx)| dx + 30 + text_size(&entries[i].label, LEGEND_FONT).0))
            .max()
            .unwrap_or(0);
        let bx = Rect::new(x + 2, y + 4, x + 2 + right + 14, y + 4 + rows.len() as i32 * ROW + 6);
        self.root
            .draw(&Rectangle::new([(bx.x0, bx.y0), (bx.x1, bx.y1)], RGBColor(150, 150, 150).stroke_width(1)))
            .map_err(err)?;
        self.layout.legends.push(bx);
        for (r, row) in rows.iter().enumerate() {
            let cy = bx.y0 + 3 + ROW * r as i32 + ROW / 2;
            for &(i, dx) in row {
                let e = &entries[i];
                self.layout.keys.push((e.label.clone(), e.color, e.marker));
                let c = RGBColor(e.color.0, e.color.1, e.color.2);
                let sx = bx.x0 + 8 + dx;
                if e.bar {
                    self.root.draw(&Rectangle::new([(sx + 3, cy - 5), (sx + 15, cy + 5)], c.filled())).map_err(err)?;
                } else if e.dashed {
                    for k in 0..3 {
                        let a = sx + k * 8;
                        self.root
                            .draw(&PathElement::new(vec![(a, cy), (a + 5, cy)], c.stroke_width(2)))
                            .map_err(err)?;
                    }
                } else {
                    self.root.draw(&PathElement::new(vec![(sx, cy), (sx + 22, cy)], c.stroke_width(2))).map_err(err)?;
                }
                if let Some(k) = e.marker {
                    marker_at(self.root, k, (sx + 11, cy), c)?;
                }
                self.text(&e.label, (sx + 28, cy), LEGEND_FONT, RGBColor(0, 0, 0), HPos::Left, VPos::Center)?;
            }
        }
        Ok(())
    }
}

/// Where the sub-area `a` sits on the canvas.
fn rect_of<DB: DrawingBackend>(a: &DrawingArea<DB, Shift>) -> Rect {
    let (xs, ys) = a.get_pixel_range();
    Rect::new(xs.start, ys.start, xs.end, ys.end)
}

/// Tick values plotters places on an axis over `r` for a hint of `n`.
fn ticks(r: (f64, f64), n: usize) -> Vec<f64> {
    use plotters::coord::ranged1d::Ranged;
    plotters::coord::types::RangedCoordf64::from(r.0..r.1).key_points(n)
}

const CAPTION: u32 = 16;
const TICKS: u32 = 12;
const X_AREA: i32 = 44;

/// Notes in the band above a plot (events and divergences), each at its x pixel, placed in rows
/// so that none overlaps another: (text, colour, x pixel, row).
fn place_notes(
    notes: &[(f64, String, RGBColor)],
    px: &dyn Fn(f64) -> i32,
    span: (i32, i32),
) -> Vec<(String, RGBColor, i32, usize)> {
    let mut rows: Vec<Vec<(i32, i32)>> = Vec::new();
    let mut out = Vec::new();
    let mut sorted: Vec<&(f64, String, RGBColor)> = notes.iter().collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (x, text, c) in sorted {
        let w = text_size(text, 11).0;
        let x0 = px(*x).min(span.1 - w).max(span.0);
        let row = match rows.iter().position(|r| r.iter().all(|&(a, b)| x0 + w + 6 <= a || b + 6 <= x0)) {
            Some(k) => k,
            None => {
                rows.push(Vec::new());
                rows.len() - 1
            }
        };
        rows[row].push((x0, x0 + w));
        out.push((text.clone(), *c, x0, row));
    }
    out
}

const NOTE_ROW: i32 = 14;

/// A line panel on `area`: x over `window` where given (a zoomed panel), else the data's.
fn draw_lines<DB: DrawingBackend>(
    cv: &mut Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    series: &[Series],
    window: Option<(f64, f64)>,
) -> Result<()> {
    let ylog = |y: f64| if p.log_y { y.abs().max(1e-12).log10() } else { y };
    let pts = |s: &Series| -> Vec<(f64, f64)> { s.points.iter().map(|&(x, y)| (x, ylog(y))).collect() };
    let all: Vec<Vec<(f64, f64)>> = series.iter().map(pts).collect();
    let xs = || all.iter().flat_map(|s| s.iter().map(|q| q.0));
    let data_x = {
        let (lo, hi) =
            xs().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() {
            (lo, hi)
        } else {
            (-1.0, 1.0)
        }
    };
    let mut xr = match window {
        Some(w) => w,
        // A time axis from the start to the flight's end: from 0 where the data start within a
        // tick of it, to the end rounded up to a quarter tick (99.99 s ends at 100).
        None if p.tight_x && data_x.1 > data_x.0 => {
            let lo = if data_x.0 >= 0.0 && data_x.0 < 0.2 * (data_x.1 - data_x.0) { 0.0 } else { data_x.0 };
            let t = ticks((lo, data_x.1), 6);
            let q = if t.len() > 1 { 0.25 * (t[1] - t[0]).abs() } else { 0.0 };
            let hi = if q > 0.0 { ((data_x.1 / q) - 1e-9).ceil() * q } else { data_x.1 };
            (lo, hi.max(data_x.1))
        }
        None => range(xs()),
    };
    let inside = |q: &&(f64, f64)| q.0 >= xr.0 && q.0 <= xr.1;
    let mut yr = range(all.iter().flat_map(|s| s.iter().filter(inside).map(|q| q.1)));
    let projection = p.ylabel.is_empty() && p.equal_aspect;
    let r = rect_of(area);
    // The y tick labels' width sets the label area: nothing is clipped.
    let yf: Box<dyn Fn(&f64) -> String> =
        if p.log_y { Box::new(log_format) } else { Box::new(tick_format(yr.0, yr.1, 6)) };
    let y_area = if projection {
        16
    } else {
        ticks(yr, 6).iter().map(|v| text_size(&yf(v), TICKS).0).max().unwrap_or(20) + 12 + 22
    };
    let caption_h = 26;
    // The plotting area's pixels, known before it is drawn (the margins below).
    let (pl, pr) = (r.x0 + 8 + y_area, r.x1 - 14);
    let px = |x: f64| pl + ((x - xr.0) / (xr.1 - xr.0) * (pr - pl) as f64).round() as i32;
    let mut notes: Vec<(f64, String, RGBColor)> = Vec::new();
    for (x, what) in &p.events {
        if *x >= xr.0 && *x <= xr.1 {
            notes.push((*x, what.clone(), RGBColor(110, 110, 110)));
        }
    }
    for (s, q) in series.iter().zip(&all) {
        if let (Some(note), Some(last)) = (&s.end_note, q.iter().rev().find(|q| q.1.is_finite())) {
            if last.0 >= xr.0 && last.0 <= xr.1 {
                notes.push((last.0, note.clone(), s.color));
            }
        }
    }
    let placed = place_notes(&notes, &px, (r.x0 + 4, r.x1 - 4));
    let note_rows = placed.iter().map(|n| n.3 + 1).max().unwrap_or(0) as i32;
    let band = note_rows * NOTE_ROW + if note_rows > 0 { 4 } else { 0 };
    if p.equal_aspect {
        let (pw, ph) = ((pr - pl).max(10) as f64, (r.y1 - r.y0 - caption_h - band - 4 - X_AREA).max(10) as f64);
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
    cv.caption(&p.title, r)?;
    let mut chart = ChartBuilder::on(area)
        .margin_top(caption_h + band)
        .margin_left(8)
        .margin_right(14)
        .margin_bottom(4)
        .x_label_area_size(if projection { 24 } else { X_AREA })
        .y_label_area_size(y_area)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    let xf = tick_format(xr.0, xr.1, 6);
    // The tick labels are drawn below (plotters clips a label at the end of an axis to the plot's
    // width: "100" at the end of a 100 s axis would read "10").
    let none = |_: &f64| String::new();
    let mut mesh = chart.configure_mesh();
    mesh.label_style((FAMILY, TICKS))
        .x_labels(if projection { 0 } else { 6 })
        .y_labels(if projection { 0 } else { 6 })
        .x_label_formatter(&none)
        .y_label_formatter(&none)
        .max_light_lines(2)
        .light_line_style(RGBColor(238, 238, 238));
    if projection {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(err)?;
    let (pxr, pyr) = chart.plotting_area().get_pixel_range();
    let plot = Rect::new(pxr.start, pyr.start, pxr.end - 1, pyr.end - 1);
    // The labels plotters drew, recorded where it put them (draw_axis_and_labels: 10 px from the
    // axis; x centred below, y right-aligned at the left).
    let black = RGBColor(0, 0, 0);
    if !projection {
        for v in ticks(xr, 6) {
            let x = chart.backend_coord(&(v, yr.0)).0;
            cv.text(&xf(&v), (x, plot.y1 + 10), TICKS, black, HPos::Center, VPos::Top)?;
        }
        for v in ticks(yr, 6) {
            let y = chart.backend_coord(&(xr.0, v)).1;
            cv.text(&yf(&v), (plot.x0 - 10, y), TICKS, black, HPos::Right, VPos::Center)?;
        }
    }
    cv.text(&p.xlabel, ((plot.x0 + plot.x1) / 2, r.y1 - 4), 13, black, HPos::Center, VPos::Bottom)?;
    if !p.ylabel.is_empty() {
        // Rotated: drawn by a style turned 270 degrees, recorded as its turned box.
        let (w, h) = text_size(&p.ylabel, 13);
        let (x, y) = (r.x0 + 8, (plot.y0 + plot.y1) / 2);
        let style = (FAMILY, 13)
            .into_font()
            .color(&black)
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Top));
        cv.root.draw_text(&p.ylabel, &style, (x, y)).map_err(err)?;
        cv.layout.texts.push((p.ylabel.clone(), Rect::new(x, y - w / 2, x + h, y - w / 2 + w)));
    }
    let ranks = marker_ranks(series);
    let mut recorded = Vec::new();
    for ((s, q), rank) in series.iter().zip(&all).zip(&ranks) {
        let c = s.color;
        let visible: Vec<(f64, f64)> =
            q.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite()).map(shown).collect();
        for v in &visible {
            let b = chart.backend_coord(v);
            if plot.contains(b) {
                recorded.push(b);
            }
        }
        if let Some(k) = rank {
            let n = q.len();
            let picks: Vec<(f64, f64)> = if s.scatter {
                visible.clone()
            } else {
                let runs = ranks.iter().filter(|r| r.is_some()).count().max(1);
                (0..MARKS)
                    .map(|m| ((m as f64 + (*k as f64 + 1.0) / (runs as f64 + 1.0)) / MARKS as f64 * n as f64) as usize)
                    .filter(|&j| j < n)
                    .map(|j| q[j])
                    .filter(|p| p.0.is_finite() && p.1.is_finite() && p.0 >= xr.0 && p.0 <= xr.1)
                    .map(shown)
                    .collect()
            };
            let (path, filled) = shape(*k);
            if filled {
                chart
                    .draw_series(picks.iter().map(|p| EmptyElement::at(*p) + Polygon::new(path.clone(), c.filled())))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(
                        picks.iter().map(|p| EmptyElement::at(*p) + PathElement::new(path.clone(), c.stroke_width(2))),
                    )
                    .map_err(err)?;
            }
        }
        if s.scatter {
            continue;
        }
        // Width 1: plotters joins wider polylines with miters, which spike far out of the chart at
        // the sharp reversals of a chattering signal.
        let style = ShapeStyle { color: s.color.to_rgba(), filled: false, stroke_width: 1 };
        // Dashes cost one SVG element each: long dashed series are drawn solid and thin.
        if s.dashed && s.points.len() <= 400 {
            chart.draw_series(DashedLineSeries::new(q.iter().copied().map(shown), 6, 4, style)).map_err(err)?;
        } else {
            chart.draw_series(LineSeries::new(q.iter().copied().map(shown), style)).map_err(err)?;
        }
        if s.start_end {
            let fin = |q: &&(f64, f64)| q.0.is_finite() && q.1.is_finite();
            if let Some(&first) = q.iter().find(fin) {
                chart.draw_series(std::iter::once(Circle::new(first, 6, c.stroke_width(2)))).map_err(err)?;
            }
            if let (None, Some(&last)) = (&s.end_note, q.iter().rev().find(fin)) {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(last) + Rectangle::new([(-6, -6), (6, 6)], c.stroke_width(2)),
                    ))
                    .map_err(err)?;
            }
        }
        if let (Some(_), Some(&last)) = (&s.end_note, q.iter().rev().find(|q| q.1.is_finite())) {
            if last.0 >= xr.0 && last.0 <= xr.1 {
                chart.draw_series(std::iter::once(Cross::new(shown(last), 6, c.stroke_width(2)))).map_err(err)?;
            }
        }
    }
    let grey = RGBColor(110, 110, 110);
    for (x, _) in &p.events {
        if *x >= xr.0 && *x <= xr.1 {
            chart
                .draw_series(DashedLineSeries::new([(*x, yr.0), (*x, yr.1)], 5, 4, grey.stroke_width(1)))
                .map_err(err)?;
        }
    }
    // The notes, in the band between the caption and the plot: a divergence's in its run's colour
    // with a tick down to the plot at its time.
    for (text, c, x0, row) in &placed {
        let y = r.y0 + caption_h + NOTE_ROW * *row as i32 + 1;
        cv.text(text, (*x0, y), 11, *c, HPos::Left, VPos::Top)?;
    }
    let (x_step, time) = {
        let t = ticks(xr, 6);
        (if t.len() > 1 { (t[1] - t[0]).abs() } else { xr.1 - xr.0 }, p.tight_x)
    };
    cv.layout.panels.push(PanelLayout {
        title: p.title.clone(),
        plot,
        points: recorded,
        bars: Vec::new(),
        x_axis: xr,
        x_data: data_x,
        x_step,
        time,
        zoomed: window.is_some(),
    });
    Ok(())
}

fn draw_bars<DB: DrawingBackend>(
    cv: &mut Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    groups: &[String],
    bars: &[(String, RGBColor, Vec<f64>)],
) -> Result<()> {
    let n = groups.len().max(1);
    let finite = || {
        bars.iter()
            .flat_map(|b| b.2.iter().copied())
            .filter(|v| v.is_finite())
            .map(|v| v.clamp(-AXIS_LIMIT, AXIS_LIMIT))
    };
    // Bars of values >= 0 start at zero, always: a truncated axis makes a 10 % difference look 5x
    // (issue 38). Only values of either sign (the log10 panels, whose y label says so) start just
    // below the smallest, and the title says where.
    let (vmin, vmax) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let from_zero = vmin.is_finite() && vmin >= 0.0;
    let base =
        if from_zero || !vmin.is_finite() { 0.0 } else { vmin - 0.1 * (vmax - vmin).max(1e-9 * vmax.abs().max(1e-12)) };
    let hi = if from_zero || !vmin.is_finite() {
        finite().fold(0.0, f64::max).max(1e-12) * 1.1
    } else {
        vmax + 0.1 * (vmax - base)
    };
    let lo = if from_zero || !vmin.is_finite() { finite().fold(0.0, f64::min) * 1.1 } else { base };
    let caption = if base == 0.0 {
        p.title.clone()
    } else {
        format!("{} (bars from {})", p.title, tick_format(base, hi, 6)(&base))
    };
    let r = rect_of(area);
    let yf = tick_format(lo, hi, 6);
    let y_area = ticks((lo, hi), 6).iter().map(|v| text_size(&yf(v), 11).0).max().unwrap_or(20) + 12 + 22;
    cv.caption(&caption, r)?;
    let mut chart = ChartBuilder::on(area)
        .margin_top(26)
        .margin_left(8)
        .margin_right(14)
        .margin_bottom(4)
        .x_label_area_size(50)
        .y_label_area_size(y_area)
        .build_cartesian_2d(0.0..n as f64, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .max_light_lines(2)
        .y_labels(6)
        .y_label_formatter(&|_: &f64| String::new())
        .label_style((FAMILY, 11))
        .draw()
        .map_err(err)?;
    let (pxr, pyr) = chart.plotting_area().get_pixel_range();
    let plot = Rect::new(pxr.start, pyr.start, pxr.end - 1, pyr.end - 1);
    let black = RGBColor(0, 0, 0);
    for v in ticks((lo, hi), 6) {
        let y = chart.backend_coord(&(0.0, v)).1;
        cv.text(&yf(&v), (plot.x0 - 10, y), 11, black, HPos::Right, VPos::Center)?;
    }
    // Group labels under their groups, in two rows where neighbours would touch.
    let slot = (plot.x1 - plot.x0) as f64 / n as f64;
    let widest = groups.iter().map(|g| text_size(g, 11).0).max().unwrap_or(0);
    let stagger = widest as f64 + 6.0 > slot;
    for (k, g) in groups.iter().enumerate() {
        let x = chart.backend_coord(&(k as f64 + 0.5, lo)).0;
        let y = plot.y1 + 6 + if stagger && k % 2 == 1 { 14 } else { 0 };
        cv.text(g, (x, y), 11, black, HPos::Center, VPos::Top)?;
    }
    cv.text(&p.xlabel, ((plot.x0 + plot.x1) / 2, r.y1 - 4), 13, black, HPos::Center, VPos::Bottom)?;
    {
        let (w, h) = text_size(&p.ylabel, 13);
        let (x, y) = (r.x0 + 8, (plot.y0 + plot.y1) / 2);
        let style = (FAMILY, 13)
            .into_font()
            .color(&black)
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Top));
        cv.root.draw_text(&p.ylabel, &style, (x, y)).map_err(err)?;
        cv.layout.texts.push((p.ylabel.clone(), Rect::new(x, y - w / 2, x + h, y - w / 2 + w)));
    }
    let nb = bars.len().max(1) as f64;
    let mut rects = Vec::new();
    for (bi, (_, color, vals)) in bars.iter().enumerate() {
        let w = 0.8 / nb;
        for (g, v) in vals.iter().enumerate() {
            let x0 = g as f64 + 0.1 + w * bi as f64;
            if v.is_finite() {
                let v = v.clamp(-AXIS_LIMIT, AXIS_LIMIT);
                chart
                    .draw_series(std::iter::once(Rectangle::new([(x0, base), (x0 + w * 0.9, v)], color.filled())))
                    .map_err(err)?;
                let (a, b) = (chart.backend_coord(&(x0, base)), chart.backend_coord(&(x0 + w * 0.9, v)));
                rects.push(Rect::new(a.0, a.1, b.0, b.1));
            } else {
                // A missing value is a flight that diverged: say so where its bar would be, so that
                // an empty slot does not read as zero.
                let c = chart.backend_coord(&(x0 + w * 0.45, base + (hi - base) * 0.02));
                let style = (FAMILY, 10).into_font().color(color).pos(Pos::new(HPos::Center, VPos::Bottom));
                cv.root.draw_text("div", &style, c).map_err(err)?;
            }
        }
    }
    cv.layout.panels.push(PanelLayout {
        title: caption,
        plot,
        points: Vec::new(),
        bars: rects,
        x_axis: (0.0, n as f64),
        x_data: (0.0, n as f64),
        x_step: 1.0,
        time: false,
        zoomed: false,
    });
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn draw_heat<DB: DrawingBackend>(
    cv: &mut Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    (x, y): ((f64, f64), (f64, f64)),
    (nx, ny): (usize, usize),
    values: &[f64],
    contours: &[Segment],
    value_label: &str,
) -> Result<()> {
    let (main, bar) = area.split_horizontally((area.dim_in_pixel().0 as f64 * 0.84) as u32);
    let (lo, hi) = range(values.iter().copied());
    let r = rect_of(area);
    cv.caption(&p.title, r)?;
    let mut chart = ChartBuilder::on(&main)
        .margin(8)
        .margin_top(30)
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
    let (dx, dy) = ((x.1 - x.0) / nx as f64, (y.1 - y.0) / ny as f64);
    chart
        .draw_series((0..ny).flat_map(|j| {
            (0..nx).map(move |i| {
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
    let (pxr, pyr) = chart.plotting_area().get_pixel_range();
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
        .y_desc(value_label)
        .y_labels(6)
        .draw()
        .map_err(err)?;
    let steps = 64;
    cb.draw_series((0..steps).map(|k| {
        let (a, b) = (lo + (hi - lo) * k as f64 / steps as f64, lo + (hi - lo) * (k + 1) as f64 / steps as f64);
        Rectangle::new([(0.0, a), (1.0, b)], colormap((k as f64 + 0.5) / steps as f64).filled())
    }))
    .map_err(err)?;
    cv.layout.panels.push(PanelLayout {
        title: p.title.clone(),
        plot: Rect::new(pxr.start, pyr.start, pxr.end - 1, pyr.end - 1),
        x_axis: x,
        x_data: x,
        x_step: (x.1 - x.0) / 5.0,
        ..Default::default()
    });
    Ok(())
}

/// A panel on `area`; its own legend below it where the figure has none in common.
fn draw_panel<DB: DrawingBackend>(
    cv: &mut Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    own_legend: bool,
) -> Result<()> {
    let mut area = area.clone();
    if own_legend {
        let e = entries(p);
        let (w, h) = area.dim_in_pixel();
        let lh = legend_height(&e, w as i32);
        if lh > 0 && (lh as u32) < h / 2 {
            let (top, bottom) = area.split_vertically(h - lh as u32);
            let b = rect_of(&bottom);
            cv.legend(&e, (b.x0 + 8, b.y0), w as i32 - 8)?;
            area = top;
        }
    }
    match &p.body {
        Body::Lines(series) => match p.zoom {
            Some(win) => {
                let w = area.dim_in_pixel().0;
                let (left, right) = area.split_horizontally((w as f64 * 0.38) as u32);
                let mut z = p.clone();
                z.title = format!("first {} s", tick_format(win.0, win.1, 4)(&win.1));
                draw_lines(cv, &left, &z, series, Some(win))?;
                draw_lines(cv, &right, p, series, None)
            }
            None => draw_lines(cv, &area, p, series, None),
        },
        Body::Bars { groups, bars } => draw_bars(cv, &area, p, groups, bars),
        Body::Heat { x, y, nx, ny, values, contours, value_label } => {
            draw_heat(cv, &area, p, (*x, *y), (*nx, *ny), values, contours, value_label)
        }
    }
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

/// How a figure is laid out before it is drawn: its canvas size and the legend all its panels
/// share (drawn once, in a row below them), if they share one.
struct Plan {
    width: u32,
    height: u32,
    shared: Vec<Entry>,
    legend_h: i32,
}

const TITLE: u32 = 20;
const TITLE_H: i32 = 36;

fn plan(fig: &Figure) -> Plan {
    init_font();
    let width = fig.width.max(text_size(&fig.title, TITLE).0 as u32 + 40);
    let lists: Vec<Vec<Entry>> = fig.panels.iter().map(entries).filter(|e| !e.is_empty()).collect();
    let shared = match lists.first() {
        Some(first) if lists.iter().all(|l| l == first) => first.clone(),
        _ => Vec::new(),
    };
    let legend_h = legend_height(&shared, width as i32 - 16);
    // The figure's height already holds the old title row (60 px): the legend row adds to it.
    let height = fig.height + legend_h.max(0) as u32;
    Plan { width, height, shared, legend_h }
}

/// The canvas size of a figure as drawn (the legend row and a title wider than the panels
/// widen it).
pub fn canvas_size(fig: &Figure) -> (u32, u32) {
    let p = plan(fig);
    (p.width, p.height)
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<Layout> {
    let plan = plan(fig);
    root.fill(&WHITE).map_err(err)?;
    let mut cv = Canvas { root: &root, layout: Layout { size: (plan.width, plan.height), ..Default::default() } };
    if !fig.title.is_empty() {
        cv.text(&fig.title, (plan.width as i32 / 2, 8), TITLE, RGBColor(0, 0, 0), HPos::Center, VPos::Top)?;
    }
    let top = if fig.title.is_empty() { 8 } else { TITLE_H };
    let bottom = plan.height as i32 - plan.legend_h;
    let panels = root.clone().shrink((0, top), (plan.width, (bottom - top).max(10) as u32));
    let rows = fig.panels.len().div_ceil(fig.cols);
    let areas = panels.split_evenly((rows.max(1), fig.cols));
    for (a, p) in areas.iter().zip(&fig.panels) {
        draw_panel(&mut cv, a, p, plan.shared.is_empty())?;
    }
    if !plan.shared.is_empty() {
        cv.legend(&plan.shared, (8, bottom - 4), plan.width as i32 - 16)?;
    }
    root.present().map_err(err)?;
    Ok(cv.layout)
}

/// The figure drawn into an RGB buffer, with its layout report.
pub fn render(fig: &Figure) -> Result<(Vec<u8>, (u32, u32), Layout)> {
    init_font();
    let (w, h) = canvas_size(fig);
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    let layout = {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_figure(root, fig)?
    };
    Ok((rgb, (w, h), layout))
}

/// Writes `stem.png` and `stem.svg` into `dir` (each through a temporary name and a rename).
pub fn save(fig: &Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    init_font();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let png = dir.join(format!("{stem}.png"));
    let (rgb, (w, h), _) = render(fig)?;
    // Through `fs::write_atomic` as every other output: a killed run's temporary is its
    // `.NAME.tmpPID`, which the next run's write of the same figure removes.
    rotorlab_experiment::fs::write_atomic(&png, |f| encode_png(f, w, h, &rgb))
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
    let (w, h) = canvas_size(fig);
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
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
