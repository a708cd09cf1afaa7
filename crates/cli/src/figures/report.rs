//! report.html: one self-contained file (the font, uPlot and the flight data embedded; no network,
//! a strict CSP) with a table of contents, collapsible sections, the tables and verdicts, the
//! summary figures as SVG, and the interactive views of `explore` (zoomable time series, log |e|,
//! a 3-D path view with an attitude replay). Readable on a phone (420 px) and in print; the text
//! and tables need no script.

use super::plot::{svg_string, Figure};
use anyhow::Result;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Inline Markdown: **bold** and `code`.
fn inline(s: &str) -> String {
    let mut out = String::new();
    let e = esc(s);
    let mut bold = false;
    let mut code = false;
    let mut chars = e.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '*' && chars.peek() == Some(&'*') && !code {
            chars.next();
            out.push_str(if bold { "</strong>" } else { "<strong>" });
            bold = !bold;
        } else if c == '`' {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
        } else {
            out.push(c);
        }
    }
    if bold {
        out.push_str("</strong>");
    }
    if code {
        out.push_str("</code>");
    }
    out
}

/// The Markdown subset our summaries use: headings, paragraphs, lists, pipe tables.
pub fn markdown_to_html(md: &str) -> String {
    let mut html = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    let mut para: Vec<String> = Vec::new();
    let flush = |para: &mut Vec<String>, html: &mut String| {
        if !para.is_empty() {
            html.push_str(&format!("<p>{}</p>\n", para.join(" ")));
            para.clear();
        }
    };
    while i < lines.len() {
        let l = lines[i].trim_end();
        if l.trim().is_empty() {
            flush(&mut para, &mut html);
            i += 1;
        } else if let Some(h) = l.strip_prefix("### ") {
            flush(&mut para, &mut html);
            html.push_str(&format!("<h3>{}</h3>\n", inline(h)));
            i += 1;
        } else if let Some(h) = l.strip_prefix("## ") {
            flush(&mut para, &mut html);
            html.push_str(&format!("<h2>{}</h2>\n", inline(h)));
            i += 1;
        } else if let Some(h) = l.strip_prefix("# ") {
            flush(&mut para, &mut html);
            html.push_str(&format!("<h1>{}</h1>\n", inline(h)));
            i += 1;
        } else if l.starts_with('|') {
            flush(&mut para, &mut html);
            html.push_str("<div class=\"table\"><table>\n");
            let mut first = true;
            while i < lines.len() && lines[i].starts_with('|') {
                let row = lines[i].trim().trim_matches('|');
                i += 1;
                if row.chars().all(|c| c == '-' || c == '|' || c == ':' || c == ' ') {
                    continue;
                }
                let tag = if first { "th" } else { "td" };
                html.push_str("<tr>");
                for cell in row.split('|') {
                    html.push_str(&format!("<{tag}>{}</{tag}>", inline(cell.trim())));
                }
                html.push_str("</tr>\n");
                first = false;
            }
            html.push_str("</table></div>\n");
        } else if l.starts_with("- ") {
            flush(&mut para, &mut html);
            html.push_str("<ul>\n");
            while i < lines.len() && lines[i].starts_with("- ") {
                html.push_str(&format!("<li>{}</li>\n", inline(&lines[i][2..])));
                i += 1;
            }
            html.push_str("</ul>\n");
        } else {
            para.push(inline(l.trim()));
            i += 1;
        }
    }
    flush(&mut para, &mut html);
    html
}

/// Makes a plotters SVG scale with its container: adds a viewBox from its width and height.
fn responsive(svg: &str) -> String {
    let Some(start) = svg.find("<svg") else { return svg.to_string() };
    let Some(end) = svg[start..].find('>').map(|e| start + e) else { return svg.to_string() };
    let head = &svg[start..end];
    let num = |key: &str| -> Option<String> {
        let k = head.find(&format!("{key}=\""))? + key.len() + 2;
        Some(head[k..].split('"').next()?.to_string())
    };
    match (num("width"), num("height")) {
        (Some(w), Some(h)) if !head.contains("viewBox") => format!(
            "{}<svg viewBox=\"0 0 {w} {h}\" preserveAspectRatio=\"xMidYMid meet\" role=\"img\"{}",
            &svg[..start],
            &svg[start + 4..]
        )
        .replacen(&format!("width=\"{w}\""), "width=\"100%\"", 1)
        .replacen(&format!("height=\"{h}\""), "", 1),
        _ => svg.to_string(),
    }
}

/// Standard base64 (the font, the flight data).
pub fn base64(b: &[u8]) -> String {
    base64_lite::encode(b)
}

/// Decodes standard base64 (tests of the embedded data).
#[cfg(test)]
pub fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| *c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for c in bytes.chunks(4) {
        let n = c.iter().enumerate().fold(0u32, |n, (i, &x)| n | (val(x) as u32) << (18 - 6 * i));
        out.push((n >> 16) as u8);
        if c.len() > 2 {
            out.push((n >> 8) as u8);
        }
        if c.len() > 3 {
            out.push(n as u8);
        }
    }
    out
}

/// An id for a heading.
fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').chars().take(60).collect()
}

/// Wraps each `<h2>` section of `body` in an open `<details>` with an id, and returns the body
/// with a table of contents before it.
fn sectioned(body: &str) -> String {
    let mut toc = String::from("<nav class=\"toc\"><strong>Contents</strong><ol>\n");
    let mut out = String::new();
    let mut open = false;
    let mut seen = std::collections::HashSet::new();
    for (i, p) in body.split("<h2>").enumerate() {
        if i == 0 {
            out.push_str(p);
            continue;
        }
        let (head, rest) = p.split_once("</h2>").unwrap_or((p, ""));
        let mut id = slug(&head.replace("<strong>", "").replace("</strong>", ""));
        while !seen.insert(id.clone()) {
            id.push('x');
        }
        if open {
            out.push_str("</div></details>\n");
        }
        toc.push_str(&format!("<li><a href=\"#{id}\">{head}</a></li>\n"));
        out.push_str(&format!("<details open id=\"{id}\"><summary><h2>{head}</h2></summary><div class=\"sec\">{rest}"));
        open = true;
    }
    if open {
        out.push_str("</div></details>\n");
    }
    toc.push_str("</ol></nav>\n");
    // The title stays above the contents.
    match out.split_once("</h1>") {
        Some((a, b)) => format!("{a}</h1>\n{toc}{b}"),
        None => format!("{toc}{out}"),
    }
}

const UPLOT_JS: &str = include_str!("../../assets/vendor/uplot/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../../assets/vendor/uplot/uPlot.min.css");
const EXPLORE_JS: &str = include_str!("../../assets/report/explore.js");

/// The interactive section: controls, chart containers, the 3-D canvas, the data.
fn explore_section(json: &str) -> String {
    format!(
        r#"<h2>Explore the flights</h2>
<div id="explore">
<p class="hint">Choose a comparison; drag across a chart to zoom (all charts follow), double-click to zoom out, click a legend entry to hide or show that flight; the legend reads the values under the cursor. An x marks where a flight diverged. Drag the 3-D view to rotate it; the slider replays the vehicles' attitude along their paths. Inputs and errors keep each bin's minimum and maximum, so chattering stays visible.</p>
<div class="ex-controls">
<label>flights <select id="ex-group"></select></label>
<button type="button" id="ex-all">whole flight</button>
<button type="button" id="ex-settled">t &gt; t_s</button>
<label><input type="checkbox" id="ex-log"> log |e|</label>
</div>
<h3>Position, yaw and their references</h3><div class="ex-charts" id="ex-pos"></div>
<h3>Tracking error (position and yaw): difference to the reference</h3><div class="ex-charts" id="ex-err"></div>
<h3>Inputs</h3><div class="ex-charts" id="ex-in"></div>
<h3>3-D path (drag to rotate) and attitude replay</h3>
<div class="ex-3d"><canvas id="ex-3d"></canvas></div>
<label class="ex-slider">time <input type="range" id="ex-t" min="0" max="1000" value="0"> <span id="ex-tval"></span></label>
</div>
<script type="application/json" id="explore-data">{json}</script>
"#
    )
}

/// Writes the report: `sections` are (heading, figures) after the Markdown body (one without
/// figures is left out); `explore` is
/// the interactive views' data (`explore::data_json`), `static_figures` the stems of the figure
/// files in figures/ (listed, not inlined); `(scenario_heading, scenario_toml)` the scenario shown
/// last, under a heading that says which it is.
pub fn html(
    title: &str,
    markdown: &str,
    (scenario_heading, scenario_toml): (&str, &str),
    sections: &[(String, Vec<(String, Figure)>)],
    explore: Option<&str>,
    static_figures: &[String],
) -> Result<String> {
    use base64_lite::encode;
    let font = encode(super::plot::font_bytes());
    let mut body = markdown_to_html(markdown);
    if let Some(json) = explore {
        body.push_str(&explore_section(json));
    }
    let mut n = 0;
    for (heading, figs) in sections.iter().filter(|(_, figs)| !figs.is_empty()) {
        body.push_str(&format!("<h2>{}</h2>\n", esc(heading)));
        for (stem, f) in figs {
            let svg = responsive(&svg_string(f)?);
            body.push_str(&format!("<figure id=\"{stem}\">{svg}<figcaption>{}</figcaption></figure>\n", esc(&f.title)));
            n += 1;
        }
    }
    if !static_figures.is_empty() {
        body.push_str("<h2>Figure files for papers</h2>\n<p>Beside this report, in <code>figures/</code>, each as PNG and SVG (the views above show the same data interactively):</p>\n<ul class=\"files\">\n");
        for stem in static_figures {
            body.push_str(&format!(
                "<li><a href=\"figures/{0}.svg\">{0}.svg</a>, <a href=\"figures/{0}.png\">.png</a></li>\n",
                esc(stem)
            ));
        }
        body.push_str("</ul>\n");
    }
    body.push_str(&format!("<h2>{}</h2>\n<pre>{}</pre>\n", esc(scenario_heading), esc(scenario_toml)));
    let body = sectioned(&body);
    let scripts = if explore.is_some() {
        format!("<script>{UPLOT_JS}</script>\n<script>{EXPLORE_JS}</script>\n")
    } else {
        String::new()
    };
    Ok(format!(
        r#"<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; style-src 'unsafe-inline'; font-src data:; img-src data:; script-src 'unsafe-inline'; connect-src 'none'">
<title>{title}</title>
<style>
@font-face {{ font-family: "DejaVu Sans"; src: url(data:font/ttf;base64,{font}) format("truetype"); }}
body {{ font-family: "DejaVu Sans", sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 12px; line-height: 1.45; color: #222; }}
h1 {{ font-size: 1.6em; }} h2 {{ font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }}
.table {{ overflow-x: auto; }} table {{ border-collapse: collapse; font-size: 0.85em; margin: 0.6em 0; }}
th, td {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; white-space: nowrap; }} th {{ background: #f3f3f3; }}
td:first-child, th:first-child {{ text-align: left; }}
figure {{ margin: 1em 0; }} figure svg {{ width: 100%; height: auto; display: block; }}
figcaption {{ font-size: 0.85em; color: #555; }}
pre {{ background: #f6f6f6; padding: 8px; overflow-x: auto; font-size: 0.8em; }}
svg text {{ font-family: "DejaVu Sans", sans-serif; }}
nav.toc {{ background: #f7f7f7; border: 1px solid #ddd; padding: 6px 12px; font-size: 0.9em; }} nav.toc ol {{ margin: 4px 0; padding-left: 1.4em; columns: 2; }}
details > summary {{ cursor: pointer; list-style: none; }} details > summary::-webkit-details-marker {{ display: none; }}
details > summary h2::before {{ content: "\25BE  "; color: #888; }} details:not([open]) > summary h2::before {{ content: "\25B8  "; }}
summary h2 {{ display: block; }}
.ex-controls {{ display: flex; flex-wrap: wrap; gap: 6px 12px; align-items: center; margin: 6px 0; }} .ex-controls label:first-child {{ flex: 1 1 100%; display: flex; gap: 6px; align-items: center; min-width: 0; }} .ex-controls select {{ flex: 1 1 auto; min-width: 0; max-width: 40em; }}
.ex-charts {{ display: grid; grid-template-columns: minmax(0, 1fr); gap: 8px; }}
.ex-chart {{ min-width: 0; overflow: hidden; }} .ex-chart .u-legend {{ font-size: 0.75em; }} .ex-chart .u-title {{ font-size: 0.85em; }}
.ex-3d canvas {{ display: block; border: 1px solid #ddd; touch-action: none; }} .ex-slider input {{ width: 60%; }}
.hint {{ font-size: 0.85em; color: #555; }} ul.files {{ columns: 2; font-size: 0.8em; }}
{uplot_css}
@media (max-width: 600px) {{ nav.toc ol, ul.files {{ columns: 1; }} body {{ padding: 0 6px; }} }}
@media print {{ body {{ max-width: none; }} figure {{ break-inside: avoid; }} .table {{ overflow: visible; }} .ex-controls, .ex-slider {{ display: none; }} }}
</style>
</head>
<body data-figures="{n}">
{body}
{scripts}<script>
// Optional self-check (the report reads the same without it): every figure laid out.
window.addEventListener("load", function () {{
  var ok = 0; var figs = document.querySelectorAll("figure svg");
  for (var i = 0; i < figs.length; i++) {{ var b = figs[i].getBoundingClientRect(); if (b.width > 0 && b.height > 0 && figs[i].querySelectorAll("*").length > 10) ok++; }}
  document.body.setAttribute("data-figures-ok", String(ok));
}});
</script>
</body>
</html>
"#,
        uplot_css = UPLOT_CSS
    ))
}

/// A dependency-free base64 encoder (for the embedded font).
mod base64_lite {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    pub fn encode(b: &[u8]) -> String {
        let mut s = String::with_capacity(b.len().div_ceil(3) * 4);
        for c in b.chunks(3) {
            let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            s.push(T[(n >> 18) as usize & 63] as char);
            s.push(T[(n >> 12) as usize & 63] as char);
            s.push(if c.len() > 1 { T[(n >> 6) as usize & 63] as char } else { '=' });
            s.push(if c.len() > 2 { T[n as usize & 63] as char } else { '=' });
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_known_vectors() {
        assert_eq!(base64_lite::encode(b""), "");
        assert_eq!(base64_lite::encode(b"f"), "Zg==");
        assert_eq!(base64_lite::encode(b"fo"), "Zm8=");
        assert_eq!(base64_lite::encode(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn base64_round_trips() {
        for n in 0..20u8 {
            let v: Vec<u8> = (0..n).map(|i| i.wrapping_mul(37)).collect();
            assert_eq!(base64_decode(&base64(&v)), v);
        }
    }

    #[test]
    fn sections_get_ids_a_table_of_contents_and_fold() {
        let h = sectioned("<h1>T</h1><p>a</p><h2>One <strong>b</strong></h2><p>x</p><h2>One b</h2><p>y</p>");
        assert!(h.contains("<nav class=\"toc\">") && h.find("<nav").unwrap() > h.find("</h1>").unwrap());
        assert!(h.contains("<details open id=\"one-b\">") && h.contains("<details open id=\"one-bx\">"));
        assert!(h.contains("href=\"#one-b\"") && h.matches("</details>").count() == 2);
    }

    #[test]
    fn markdown_tables_lists_and_escapes() {
        let h = markdown_to_html("# T\n\n| a | b |\n|---|---|\n| 1 | <2> |\n\n- **x** `y`\n");
        assert!(h.contains("<h1>T</h1>"));
        assert!(h.contains("<th>a</th>") && h.contains("<td>&lt;2&gt;</td>"));
        assert!(h.contains("<li><strong>x</strong> <code>y</code></li>"));
    }
}
