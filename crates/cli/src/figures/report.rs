//! report.html: one self-contained file (SVG inline, the font embedded, no network, no script
//! needed to read it) with the tables, the verdicts and every figure; readable on a phone and in
//! print.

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

/// Writes the report: `sections` are (heading, figures) after the Markdown body.
pub fn html(
    title: &str,
    markdown: &str,
    scenario_toml: &str,
    sections: &[(String, Vec<(String, Figure)>)],
) -> Result<String> {
    use base64_lite::encode;
    let font = encode(super::plot::font_bytes());
    let mut body = markdown_to_html(markdown);
    let mut n = 0;
    for (heading, figs) in sections {
        body.push_str(&format!("<h2>{}</h2>\n", esc(heading)));
        for (stem, f) in figs {
            let svg = responsive(&svg_string(f)?);
            body.push_str(&format!("<figure id=\"{stem}\">{svg}<figcaption>{}</figcaption></figure>\n", esc(&f.title)));
            n += 1;
        }
    }
    body.push_str(&format!(
        "<h2>Scenario (the embedded default each run starts from)</h2>\n<pre>{}</pre>\n",
        esc(scenario_toml)
    ));
    Ok(format!(
        r#"<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; style-src 'unsafe-inline'; font-src data:; img-src data:; script-src 'unsafe-inline'">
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
@media print {{ body {{ max-width: none; }} figure {{ break-inside: avoid; }} .table {{ overflow: visible; }} }}
</style>
</head>
<body data-figures="{n}">
{body}
<script>
// Optional self-check (the report reads the same without it): every figure laid out.
window.addEventListener("load", function () {{
  var ok = 0; var figs = document.querySelectorAll("figure svg");
  for (var i = 0; i < figs.length; i++) {{ var b = figs[i].getBoundingClientRect(); if (b.width > 0 && b.height > 0 && figs[i].querySelectorAll("*").length > 10) ok++; }}
  document.body.setAttribute("data-figures-ok", String(ok));
}});
</script>
</body>
</html>
"#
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
    fn markdown_tables_lists_and_escapes() {
        let h = markdown_to_html("# T\n\n| a | b |\n|---|---|\n| 1 | <2> |\n\n- **x** `y`\n");
        assert!(h.contains("<h1>T</h1>"));
        assert!(h.contains("<th>a</th>") && h.contains("<td>&lt;2&gt;</td>"));
        assert!(h.contains("<li><strong>x</strong> <code>y</code></li>"));
    }
}
