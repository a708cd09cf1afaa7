//! One progress style for every campaign (`paper`, `robustness`, `sweep`, `fbsc-sweep`): on a
//! terminal a bar with the rate and the ETA; when stderr is not a terminal (a cluster log, a
//! redirect) one line every few seconds and a last one, so that a long run is never silent.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seconds between lines when not on a terminal.
const LINE_EVERY: Duration = Duration::from_secs(5);

pub struct Progress {
    label: String,
    total: u64,
    bar: Option<ProgressBar>,
    quiet: bool,
    start: Instant,
    pos: AtomicU64,
    /// Time of the last line when not on a terminal.
    last: Mutex<Instant>,
}

impl Progress {
    /// `total` units (flights) of `label` ("paper matrix", "sweep"); silent when `quiet`.
    pub fn new(label: &str, total: u64, quiet: bool) -> Self {
        let tty = std::io::stderr().is_terminal();
        let bar = (!quiet && tty).then(|| {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template(&format!(
                    "{label} {{bar:30}} {{pos}}/{{len}} flights, {{rate}}, ETA {{eta}} {{msg}}"
                ))
                .map(|s| {
                    s.with_key("rate", |st: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}/s", sig(st.per_sec(), 3));
                    })
                })
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        let now = Instant::now();
        Self { label: label.to_string(), total, bar, quiet, start: now, pos: AtomicU64::new(0), last: Mutex::new(now) }
    }

    /// Sets the position (units done) with a short note of the latest one.
    pub fn set(&self, pos: u64, note: &str) {
        self.pos.store(pos, Ordering::Relaxed);
        if self.quiet {
            return;
        }
        if let Some(b) = &self.bar {
            b.set_position(pos);
            b.set_message(note.to_string());
            return;
        }
        let Ok(mut last) = self.last.lock() else { return };
        if last.elapsed() >= LINE_EVERY || pos == self.total {
            *last = Instant::now();
            eprintln!("{}", self.line(pos, note));
        }
    }

    /// One unit more (any thread).
    pub fn inc(&self, note: &str) {
        let pos = self.pos.fetch_add(1, Ordering::Relaxed) + 1;
        self.set(pos, note);
    }

    /// A line for logs: "sweep: 370/1000 flights (37.0 %), 18.5/s, ETA 34 s; last: ...".
    fn line(&self, pos: u64, note: &str) -> String {
        self.line_after(pos, note, self.start.elapsed().as_secs_f64())
    }

    /// The log line `t` seconds after the start (the tests' clock, never the wall's).
    fn line_after(&self, pos: u64, note: &str, t: f64) -> String {
        let rate = if t > 0.0 { pos as f64 / t } else { 0.0 };
        let eta = if rate > 0.0 { (self.total.saturating_sub(pos)) as f64 / rate } else { f64::NAN };
        let pct = if self.total > 0 { 100.0 * pos as f64 / self.total as f64 } else { 100.0 };
        let mut s =
            format!("{}: {pos}/{} flights ({pct:.1} %), {}/s, ETA {eta:.0} s", self.label, self.total, sig(rate, 3));
        if !note.is_empty() {
            s.push_str("; last: ");
            s.push_str(note);
        }
        s
    }

    /// Says something once (a resume point), above the bar.
    pub fn say(&self, text: &str) {
        if self.quiet {
            return;
        }
        match &self.bar {
            Some(b) => b.println(text),
            None => eprintln!("{text}"),
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// `x` to `digits` significant digits, never in exponent form and never with more decimals than
/// they need: 6.4265 -> "6.43", 0.012345 -> "0.0123", 1234.5 -> "1234" (the digits before the
/// point are all kept).
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let magnitude = x.abs().log10().floor() as i64;
    let decimals = (digits as i64 - 1 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_have_significant_digits() {
        assert_eq!(sig(6.4265, 3), "6.43");
        assert_eq!(sig(0.012345, 3), "0.0123");
        assert_eq!(sig(1234.4, 3), "1234");
        assert_eq!(sig(0.0, 3), "0");
        let p = Progress::new("sweep", 1000, true);
        // 3 flights in 0.7 s: 4.29/s, not 4.285714/s (and no wall clock: 3 flights in the
        // microsecond since `new` would be millions a second).
        let l = p.line_after(3, "", 0.7);
        assert!(l.contains(", 4.29/s,"), "{l}");
    }

    #[test]
    fn the_log_line_says_rate_and_eta() {
        let p = Progress::new("sweep", 1000, true);
        let l = p.line_after(370, "k=369 flew", 20.0);
        assert!(
            l.starts_with("sweep: 370/1000 flights (37.0 %), 18.5/s, ETA 34 s") && l.ends_with("last: k=369 flew"),
            "{l}"
        );
    }
}
