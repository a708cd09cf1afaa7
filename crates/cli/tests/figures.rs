//! Figures: every kind renders from a short flight as a valid PNG and SVG of the stated size with
//! real content; report.html opens in headless Chromium with every figure laid out and no request
//! leaving the file.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorlab"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-fig-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Decodes a PNG; returns (width, height, number of distinct colours).
fn png_info(p: &Path) -> (u32, u32, usize) {
    let dec = png::Decoder::new(std::fs::File::open(p).unwrap());
    let mut r = dec.read_info().unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let bpp = info.line_size / info.width as usize;
    let colours: HashSet<&[u8]> = buf[..info.buffer_size()].chunks(bpp).collect();
    (info.width, info.height, colours.len())
}

fn svg_size(text: &str) -> (u32, u32) {
    let head = &text[text.find("<svg").unwrap()..];
    let get = |k: &str| -> u32 {
        let i = head.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
        head[i..].split('"').next().unwrap().parse().unwrap()
    };
    (get("width"), get("height"))
}

fn check_figures(dir: &Path, expect: &[&str]) {
    for stem in expect {
        let png = dir.join(format!("{stem}.png"));
        let svg = dir.join(format!("{stem}.svg"));
        let (w, h, colours) = png_info(&png);
        assert!(w >= 400 && h >= 300, "{stem}: {w}x{h}");
        // White background, black text and axes, grey grid, and at least one data colour.
        assert!(colours >= 8, "{stem}.png has only {colours} colours: blank?");
        let text = std::fs::read_to_string(&svg).unwrap();
        assert_eq!(svg_size(&text), (w, h), "{stem}: PNG and SVG sizes differ");
        assert!(text.trim_end().ends_with("</svg>"), "{stem}.svg is cut short");
        assert!(text.matches("<text").count() >= 5, "{stem}.svg has no labels");
        assert!(text.contains("<polyline") || text.contains("<rect"), "{stem}.svg draws nothing");
    }
}

#[test]
fn every_flight_figure_renders_with_content() {
    let d = tmp("flight");
    let sc = ok(bin().arg("scenario"))
        .replace("model = \"paper\"", "model = \"rigid_body\"")
        .replace("duration_s = 100.0", "duration_s = 3.0")
        .replace("settle_time_s = 10.0", "settle_time_s = 1.0");
    let p = d.join("s.toml");
    std::fs::write(&p, sc).unwrap();
    let out = d.join("run");
    ok(bin().args(["run", p.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]));
    let kinds = ["path", "positions", "attitude", "errors", "inputs", "rotors"];
    check_figures(&out.join("figures"), &kinds);
    // `rotorlab plot` redraws the same files from the written run.
    let before = std::fs::read(out.join("figures/inputs.svg")).unwrap();
    std::fs::remove_dir_all(out.join("figures")).unwrap();
    ok(bin().args(["plot", out.to_str().unwrap()]));
    check_figures(&out.join("figures"), &kinds);
    assert_eq!(std::fs::read(out.join("figures/inputs.svg")).unwrap(), before, "redrawn from CSV = drawn from memory");
    // --no-figures draws none.
    let out2 = d.join("run2");
    ok(bin().args(["run", p.to_str().unwrap(), "--out", out2.to_str().unwrap(), "-q", "--no-figures"]));
    assert!(!out2.join("figures").exists());
}

#[test]
fn fuzzy_plot_draws_the_surface_and_memberships() {
    let d = tmp("fuzzy");
    let asset = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzzy/assets/abro2022_fbsc.fcl");
    ok(bin().args(["fuzzy", "plot", asset, "--out", d.to_str().unwrap()]));
    check_figures(&d, &["surface", "memberships"]);
    // The heat map has a gradient of colours.
    assert!(png_info(&d.join("surface.png")).2 > 50);
}

fn chromium() -> Option<PathBuf> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::var("PATH").unwrap_or_default().split(':') {
            let p = Path::new(dir).join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// The browser, or None after saying loudly that the browser half is skipped (never in CI:
/// .ci/run installs Debian's chromium).
fn chromium_in_ci() -> Option<PathBuf> {
    let chrome = chromium();
    if chrome.is_none() {
        assert!(std::env::var_os("CI").is_none(), "chromium is missing in CI: .ci/run must install it");
        eprintln!("SKIPPED the browser half: no chromium on PATH (apt-get install chromium)");
    }
    chrome
}

/// The number of summary figures report.html says it holds.
fn summary_figures(html: &str) -> usize {
    html.split("data-figures=\"").nth(1).and_then(|r| r.split('"').next()).and_then(|v| v.parse().ok()).unwrap()
}

/// Opens report.html and checks its own self-check laid out all `n` figures with content and
/// that the page asked for nothing outside itself; returns the browser-internal requests seen.
fn assert_laid_out(chrome: &Path, work: &Path, report: &Path, n: usize) -> usize {
    let (dom, page_requests, all_requests) = open_in_chromium(chrome, work, report, "");
    let laid_out: usize = dom
        .split("data-figures-ok=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("the report's self-check did not run; DOM starts {}", &dom[..dom.len().min(400)]));
    assert_eq!(laid_out, n, "only {laid_out} of {n} figures laid out with content");
    assert!(page_requests.is_empty(), "requests left report.html: {page_requests:?}");
    all_requests
}

#[test]
fn the_matrix_alone_draws_its_report_without_the_sections_it_skipped() {
    let d = tmp("paper-skip");
    let out = d.join("paper");
    ok(bin().args(["paper", "--duration", "3", "--skip", "beyond,tuned", "-q", "--out", out.to_str().unwrap()]));
    let figs = out.join("figures");
    check_figures(&figs, &["bars-iae", "bars-chattering", "cmp-paper-helix-1ms-path", "fuzzy-surface"]);
    let beyond_figs: Vec<_> = std::fs::read_dir(&figs)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.starts_with("beyond"))
        .collect();
    assert!(beyond_figs.is_empty(), "figures of a skipped section: {beyond_figs:?}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for gone in [
        "Figures: beyond the paper",
        "(e) Beyond the paper",
        "(f) Tuned on equal budget",
        "beyond the paper: rigid body",
    ] {
        assert!(!html.contains(gone), "report.html still has {gone:?}");
    }
    assert!(html.contains("Sections left out") && html.contains("id=\"explore-data\""));
    let n = summary_figures(&html);
    assert!(n >= 3, "{n} summary figures in the report");
    let Some(chrome) = chromium_in_ci() else { return };
    assert_laid_out(&chrome, &d.join("report"), &out.join("report.html"), n);
}

#[test]
fn paper_figures_and_report_open_in_headless_chromium() {
    let d = tmp("paper");
    let out = d.join("paper");
    ok(bin().args(["paper", "--duration", "3", "-q", "--out", out.to_str().unwrap()]));
    let figs = out.join("figures");
    check_figures(
        &figs,
        &[
            "bars-iae",
            "bars-chattering",
            "cmp-paper-helix-1ms-path",
            "cmp-rigid-circle-10ms-inputs",
            "cmp-paper-circle-1ms-errors",
            "fuzzy-surface",
            "fuzzy-memberships",
        ],
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // Self-contained: no reference to anything outside the file.
    for bad in ["src=\"http", "href=\"http", "url(http", "@import", "<link", "<img src=\"/", "<script src"] {
        assert!(!html.contains(bad), "report.html references outside: {bad}");
    }
    let n = summary_figures(&html);
    assert!(n >= 5, "{n} summary figures in the report");
    // The flights are embedded once, compactly, not as dozens of SVG copies.
    let mb = html.len() as f64 / 1e6;
    assert!(mb < 6.0, "report.html is {mb:.1} MB");
    assert!(html.contains("id=\"explore-data\"") && html.contains("<nav class=\"toc\">"));
    let Some(chrome) = chromium_in_ci() else { return };
    let all_requests = assert_laid_out(&chrome, &d.join("report"), &out.join("report.html"), n);
    eprintln!("report.html: {mb:.2} MB, {n} figures laid out; the page made no network request ({all_requests} browser-internal ones ignored)");
    // Act like a person (explore.js's #selftest): zoom by dragging across a chart, hide a flight
    // by its legend entry, move the time slider, rotate the 3-D view, the log |e| and t > t_s views.
    let (dom, requests, _) = open_in_chromium(&chrome, &d.join("person"), &out.join("report.html"), "#selftest");
    let st = selftest(&dom);
    for key in [
        "zoom",
        "zoom_synced",
        "toggle",
        "slider",
        "rotate",
        "log_view",
        "log_ticks_apart",
        "settled_view",
        "flat_range",
    ] {
        assert_eq!(st[key], serde_json::Value::Bool(true), "{key}: {st}");
    }
    assert_eq!(st["blank_charts"], 0, "{st}");
    assert_eq!(st["yaw_charts"], 2, "a yaw chart among the positions and the errors: {st}");
    assert!(
        st["flat_charts"].as_u64().unwrap_or(0) >= 1,
        "no constant series (tau_psi of the design model) to check the range of: {st}"
    );
    assert!(st["view3d_pixels"].as_u64().unwrap_or(0) > 200, "{st}");
    assert_eq!(st["hscroll"], false, "{st}");
    assert!(requests.is_empty(), "requests while driving the page: {requests:?}");
    eprintln!("report.html driven at 1280 px: ready after {} ms (headless, virtual time)", st["ready_ms"]);
    // 420 px: the report in a frame that wide (headless windows are at least 500 px).
    let frame = out.join("phone.html");
    std::fs::write(
        &frame,
        "<!doctype html><html><body style=\"margin:0\"><iframe id=\"f\" src=\"report.html#selftest\" style=\"width:420px;height:2400px;border:0\"></iframe>\
         <script>var polls=0;(function poll(){var d=document.getElementById('f').contentDocument,r=d&&d.body&&d.body.getAttribute('data-selftest');\
         if(r){document.body.setAttribute('data-selftest',r);return;}\
         if(++polls>=2000){document.body.setAttribute('data-selftest',JSON.stringify({error:'the 420 px frame wrote no self-test result in '+polls+' polls of 50 ms (virtual time)'}));return;}\
         setTimeout(poll,50);})();</script></body></html>",
    )
    .unwrap();
    let (dom, _, _) = open_in_chromium(&chrome, &d.join("phone"), &frame, "");
    let st = selftest(&dom);
    assert_eq!(st["width"], 420, "{st}");
    assert_eq!(st["hscroll"], false, "horizontal scroll at 420 px: {st}");
    assert_eq!(st["blank_charts"], 0, "{st}");
    for key in ["zoom", "toggle", "slider"] {
        assert_eq!(st[key], serde_json::Value::Bool(true), "{key} at 420 px: {st}");
    }
    // A screenshot of the explore section: its chart region is not blank.
    let shot = d.join("explore.png");
    screenshot(&chrome, &d.join("shot"), &out.join("report.html"), &shot);
    let (w, h, colours) = png_info(&shot);
    assert!(w == 1280 && h == 2400 && colours > 50, "screenshot {w}x{h} with {colours} colours");
    // The detector itself: a page with one outside image is caught.
    let probe = d.join("probe.html");
    std::fs::write(&probe, "<!doctype html><html><body><img src=\"http://127.0.0.1:9/x.png\"></body></html>").unwrap();
    let (_, caught, _) = open_in_chromium(&chrome, &d.join("probe"), &probe, "");
    assert!(
        caught.iter().any(|u| u.starts_with("http://127.0.0.1:9/")),
        "the net-log check missed a known request: {caught:?}"
    );
}

/// Opens a file headless; returns the DOM after load, the URLs the page itself requested (net-log
/// events with a real initiator origin), and the count of browser-internal requests.
fn open_in_chromium(chrome: &Path, work: &Path, file: &Path, hash: &str) -> (String, Vec<String>, usize) {
    std::fs::create_dir_all(work).unwrap();
    let netlog = work.join("netlog.json");
    let o = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-quic",
        ])
        .arg(format!("--user-data-dir={}", work.join("profile").display()))
        .arg(format!("--log-net-log={}", netlog.display()))
        // Virtual time: chromium fast-forwards it while the page is idle, so a generous budget costs
        // nothing on a page that is done; the page signals done (data-selftest), never a fixed wait.
        .arg("--virtual-time-budget=120000")
        .arg("--window-size=1280,2400")
        .arg("--allow-file-access-from-files")
        .arg("--dump-dom")
        .arg(format!("file://{}{hash}", file.display()))
        .output()
        .unwrap();
    assert!(o.status.success(), "chromium failed: {}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&netlog).unwrap_or_default();
    let log: serde_json::Value = serde_json::from_str(&text)
        .or_else(|_| serde_json::from_str(&format!("{}]}}", text.trim_end().trim_end_matches(','))))
        .unwrap_or_else(|e| panic!("net log unreadable: {e}"));
    let mut page = Vec::new();
    let mut internal = 0;
    for e in log["events"].as_array().cloned().unwrap_or_default() {
        let p = &e["params"];
        if let (Some(url), Some(init)) = (p["url"].as_str(), p["initiator"].as_str()) {
            if init == "not an origin" {
                internal += 1; // the browser's own update, time and account checks
            } else if !(url.starts_with("file:") || url.starts_with("data:")) {
                page.push(url.to_string());
            }
        }
    }
    (String::from_utf8_lossy(&o.stdout).into_owned(), page, internal)
}

/// The self-test's results from a dumped DOM.
fn selftest(dom: &str) -> serde_json::Value {
    let raw = dom.split("data-selftest=\"").nth(1).and_then(|r| r.split('"').next()).unwrap_or_else(|| {
        panic!(
            "no self-test result in the DOM after the 120 s virtual-time budget (the page never signalled done): {}",
            &dom[..dom.len().min(600)]
        )
    });
    let text = raw.replace("&quot;", "\"").replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    assert!(v.get("error").is_none(), "the self-test failed: {v}");
    v
}

/// A 1280 x 2400 screenshot after the self-test (it folds the other sections, so the charts are
/// on screen without scrolling).
fn screenshot(chrome: &Path, work: &Path, file: &Path, png: &Path) {
    std::fs::create_dir_all(work).unwrap();
    let o = Command::new(chrome)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--hide-scrollbars"])
        .arg(format!("--user-data-dir={}", work.join("profile").display()))
        .arg("--virtual-time-budget=120000")
        .arg("--window-size=1280,2400")
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}#selftest", file.display()))
        .output()
        .unwrap();
    assert!(o.status.success() && png.exists(), "screenshot failed: {}", String::from_utf8_lossy(&o.stderr));
}
