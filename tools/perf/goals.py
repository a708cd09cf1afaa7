#!/usr/bin/env python3
"""Every performance goal of issue 12, measured in one run on this machine, with a verdict each.

A benchmark script, never a test (docs/performance.md, "Now"). It runs the divan benchmarks that
define each goal's workload (their headers state it), times the CLI the way a user meets it, and
reads the *gauge* before and after: the same 100 s design-model BSC flight
(`examples/profile_flight paper bsc nolog 10 100`), which reads 32.5-33.4 ms when this shared host
is calm and 55-66 ms when other tenants load it. A verdict is taken on the measured figure as it
is; the gauge says how far the hour was from calm, it never rescales a figure.

    python3 tools/perf/goals.py                  # about 6.5 minutes here; Markdown on stdout
    python3 tools/perf/goals.py --rounds 3       # the CLI timings and the gauge, 3 rounds
    python3 tools/perf/goals.py --wait-calm 36   # first wait (up to --wait-max-s) for a gauge
                                                 # under 36 ms: a calm hour's verdicts
    PEERS_PYTHON=/tmp/peers/bin/python python3 tools/perf/goals.py
        # also the peers side by side (python/benchmarks/compare.py in an environment holding the
        # bindings, RotorPy, scipy, scikit-fuzzy and pyfuzzylite; without it the RotorPy goal
        # reads n/a). One that holds them all (numpy 1.x, for pyfuzzylite 8):
        #   python3 -m venv /tmp/peers && /tmp/peers/bin/pip install "numpy<2" pyfuzzylite \
        #       ./python rotorpy scikit-fuzzy packaging networkx

Needs cargo and python3 only (standard library). The Arrow writer is built with the
`rotorlab-experiment/arrow` feature for its benchmark only.
"""
import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
UNITS = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
TIME = r"([0-9.]+)\s*(ns|µs|us|ms|s)\b"


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def run(cmd, **kw):
    """Runs `cmd` in the workspace; its stdout, or an error naming the command and its stderr."""
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        sys.exit(f"goals.py: `{' '.join(cmd)}` failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return p.stdout


def seconds(value, unit):
    return float(value) * UNITS[unit]


def parse_divan(text):
    """{"group::arg": (fastest_s, median_s)} from divan's table (a group's arguments are the rows
    indented under it)."""
    out, parents = {}, {}
    for line in text.splitlines():
        m = re.match(r"^([\s│]*)[├╰]─ (\S.*?)(?:\s{2,}|\s*│)", line)
        if not m:
            continue
        depth = len(m.group(1)) // 3
        name = m.group(2).strip()
        parents[depth] = name
        cols = [c.strip() for c in line[m.end(2):].split("│")]
        times = [re.fullmatch(TIME, c) for c in cols[:3]]
        if len(cols) >= 3 and times[0] and times[2]:
            path = "::".join(parents[d] for d in range(depth + 1))
            out[path] = (seconds(*times[0].groups()), seconds(*times[2].groups()))
    return out


def bench(package, bench_name, filters, features=None):
    cmd = ["cargo", "bench", "-q", "-p", package, "--bench", bench_name]
    if features:
        cmd += ["--features", features]
    log(f"  {' '.join(cmd)} -- {' '.join(filters)}")
    return parse_divan(run(cmd + ["--", *filters]))


def gauge(binary):
    out = run([str(binary), "paper", "bsc", "nolog", "10", "100"])
    m = re.search(r"median ([0-9.]+) ms", out)
    return float(m.group(1)) * 1e-3


def wall(cmd, rounds):
    """(median, fastest) wall seconds of `cmd` run `rounds` times, each into a fresh folder, and
    the median CPU seconds (user + system) of a run."""
    times, cpu = [], []
    for _ in range(rounds):
        out = Path(tempfile.mkdtemp(prefix="rotorlab-goals-"))
        try:
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            run(cmd + ["--out", str(out)])
            times.append(time.perf_counter() - t0)
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime)
        finally:
            shutil.rmtree(out, ignore_errors=True)
    return statistics.median(times), min(times), statistics.median(cpu)


def peers(python):
    """compare.py's rotorlab / RotorPy ratio per control step (or None) and its whole report."""
    p = subprocess.run([python, "python/benchmarks/compare.py"], cwd=ROOT, capture_output=True, text=True)
    m = re.search(r"rotorlab / RotorPy per control step: ([0-9,]+)x", p.stdout)
    report = p.stdout if p.returncode == 0 else f"compare.py failed ({p.returncode}):\n{p.stderr[-2000:]}"
    return (float(m.group(1).replace(",", "")) if m else None), report


def fmt(s):
    if s is None:
        return "n/a"
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.2f} ms"
    return f"{s * 1e6:.1f} us"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="CLI runs per command (default 5)")
    ap.add_argument("--wait-calm", type=float, metavar="MS",
                    help="before measuring, read the gauge once a minute until it is under MS ms")
    ap.add_argument("--wait-max-s", type=float, default=3600.0,
                    help="give up waiting for a calm host after this many seconds and measure anyway (default 3600)")
    a = ap.parse_args()
    if a.rounds < 1:
        sys.exit("goals.py: --rounds must be at least 1")
    if a.wait_calm is not None and not a.wait_calm > 0:
        sys.exit("goals.py: --wait-calm takes the gauge's threshold in ms, a positive number (e.g. 36)")

    log("building (release)")
    run(["cargo", "build", "-q", "--release", "-p", "rotorlab-cli"])
    run(["cargo", "build", "-q", "--release", "-p", "rotorlab", "--example", "profile_flight"])
    cli = ROOT / "target/release/rotorlab"
    gauge_bin = ROOT / "target/release/examples/profile_flight"
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load = lambda: open("/proc/loadavg").read().split()[0]  # noqa: E731

    if a.wait_calm is not None:
        deadline = time.monotonic() + a.wait_max_s
        while True:
            g = gauge(gauge_bin)
            log(f"gauge {g * 1e3:.1f} ms (waiting for < {a.wait_calm} ms)")
            if g * 1e3 < a.wait_calm or time.monotonic() > deadline:
                break
            time.sleep(60)
        started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    log("gauge")
    g0, l0 = gauge(gauge_bin), load()
    log("benchmarks")
    b = {}
    b.update(bench("rotorlab", "flight", ["fly_helix_100s", "metrics_compute_100001_samples"]))
    b.update(bench("rotorlab-experiment", "write", ["timeseries_"], features="arrow"))
    b.update(bench("rotorlab-experiment", "campaign", ["sweep_1000_flights_30s_in_lanes"]))
    log("CLI")
    run_t = wall([str(cli), "run", "-q"], a.rounds)
    paper_t = wall([str(cli), "paper", "--no-figures", "-q"], a.rounds)
    # The job the goal was written against (2026-12-13: the paper's 48-flight matrix alone; the
    # sections beyond it joined the job later).
    matrix_t = wall([str(cli), "paper", "--no-figures", "--skip", "beyond,tuned", "-q"], a.rounds)
    ratio, peers_report = None, None
    peers_python = os.environ.get("PEERS_PYTHON")
    if peers_python:
        log("the peers side by side (python/benchmarks/compare.py)")
        ratio, peers_report = peers(peers_python)
    g1, l1 = gauge(gauge_bin), load()

    def med(k):
        v = b.get(k)
        return v[1] if v else None

    def fast(k):
        v = b.get(k)
        return v[0] if v else None

    rows = []

    def goal(name, limit, median, fastest, workload, lower_is_better=True, unit=fmt):
        def ok(v):
            if v is None:
                return "n/a"
            return "met" if (v <= limit if lower_is_better else v >= limit) else "not met"

        rows.append((name, unit(limit), unit(median), unit(fastest), ok(median), ok(fastest), workload))

    for plant, ctl, limit in [("paper", "bsc", 20e-3), ("paper", "fbsc", 25e-3), ("rigid", "fbsc", 30e-3)]:
        for logged in ("log", "nolog"):
            k = f"fly_helix_100s::{plant} {ctl} {logged}"
            goal(f"100 s helix, {plant}, {ctl.upper()}, {logged}", limit, med(k), fast(k), f"`{k}`")
    ratio_fmt = lambda v: "n/a" if v is None else f"{v:.2f}x"  # noqa: E731
    for plant, twin in [("Paper", "paper bsc log"), ("RigidBody", "rigid bsc log")]:
        d, r = f"fly_helix_100s_dopri5::{plant}", f"fly_helix_100s::{twin}"
        rm = med(d) / med(r) if med(d) and med(r) else None
        rf = fast(d) / fast(r) if fast(d) and fast(r) else None
        goal(f"Dormand-Prince / RK4, {plant}", 1.5, rm, rf, f"`{d}` / `{r}`", unit=ratio_fmt)
    k = "metrics_compute_100001_samples"
    goal("`metrics::compute`, 100,001 samples", 5e-3, med(k), fast(k), f"`{k}`")
    k = "timeseries_csv_100001_samples"
    goal("write that flight, CSV", 80e-3, med(k), fast(k), f"`{k}` (rigid body, 38 columns)")
    k = "timeseries_arrow_100001_samples"
    goal("write that flight, Arrow IPC", 30e-3, med(k), fast(k), f"`{k}`")
    goal("`rotorlab run` (default, figures)", 0.2, *run_t[:2], f"wall, {a.rounds} runs; CPU {run_t[2]:.2f} s a run")
    goal("`rotorlab paper --no-figures`", 1.0, *paper_t[:2], f"wall, {a.rounds} runs; CPU {paper_t[2]:.2f} s a run")
    goal("... the matrix alone (`--skip beyond,tuned`)", 1.0, *matrix_t[:2],
         f"wall, {a.rounds} runs; CPU {matrix_t[2]:.2f} s a run; the goal's workload when it was set")
    k1, k2 = "sweep_1000_flights_30s_in_lanes::1", "sweep_1000_flights_30s_in_lanes::2"
    goal("1,000 rigid flights of 30 s, 2 cores", 5.0, med(k2), fast(k2), f"`{k2}`")
    sm = med(k1) / med(k2) if med(k1) and med(k2) else None
    sf = fast(k1) / fast(k2) if fast(k1) and fast(k2) else None
    goal("... scaling 1 -> 2 threads", 1.8, sm, sf, f"`{k1}` / `{k2}`", lower_is_better=False, unit=ratio_fmt)
    count_fmt = lambda v: "n/a" if v is None else f"{v:,.0f}x"  # noqa: E731
    goal("per-step throughput / RotorPy's", 5000, ratio, None, "`python/benchmarks/compare.py` (median of its runs)",
         lower_is_better=False, unit=count_fmt)

    rev = run(["git", "rev-parse", "--short", "HEAD"]).strip()
    dirty = "+dirty" if run(["git", "status", "--porcelain"]).strip() else ""
    print(f"Goals of issue 12 at {rev}{dirty}, {started} (`python3 tools/perf/goals.py`).")
    print(f"Gauge before {g0 * 1e3:.1f} ms (load {l0}), after {g1 * 1e3:.1f} ms (load {l1}); "
          "32.5-33.4 ms is a calm host.\n")
    print("| goal | limit | median | fastest | median verdict | fastest verdict | workload |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    if peers_report is not None:
        print("\nThe peers, `python/benchmarks/compare.py` in the same run:\n")
        print("\n".join("    " + line for line in peers_report.rstrip().splitlines()))
    elif not peers_python:
        print("\nThe peers were not run: set PEERS_PYTHON to a Python holding the bindings and RotorPy.")


if __name__ == "__main__":
    main()
