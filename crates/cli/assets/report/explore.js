// report.html's interactive views: uPlot time series (drag to zoom, double-click to reset, click a
// legend entry to hide it, synced cursors and zoom), log |e| and t > t_s views, and a 3-D path
// view (drag to rotate) with the vehicles' attitude replayed by a time slider. The data are the
// JSON in #explore-data (crates/cli/src/figures/explore.rs). `#selftest` in the URL drives the
// page as a person would and writes the results into body[data-selftest] (crates/cli/tests).
(function () {
  "use strict";
  var el = document.getElementById("explore-data");
  if (!el || typeof uPlot === "undefined") return;
  var DATA = JSON.parse(el.textContent);
  var COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
  var DASH = [[], [9, 3], [3, 2], [12, 3, 3, 3], [6, 2], [2, 4], [14, 5], [1, 2]];
  var SELFTEST = location.hash.indexOf("selftest") >= 0;

  function dec(s) {
    var b = atob(s), u = new Uint8Array(b.length);
    for (var i = 0; i < b.length; i++) u[i] = b.charCodeAt(i);
    var f = new Float32Array(u.buffer), out = new Array(f.length);
    for (var j = 0; j < f.length; j++) out[j] = isFinite(f[j]) ? f[j] : null;
    return out;
  }
  var cache = {};
  function group(i) {
    if (cache[i]) return cache[i];
    var g = DATA.groups[i];
    var d = {
      g: g, t: dec(g.t),
      ref: { x: dec(g.ref.x), y: dec(g.ref.y), z: dec(g.ref.z), psi: g.ref.psi ? dec(g.ref.psi) : null },
      runs: g.runs.map(function (r) {
        var ch = {};
        for (var k in r.ch) ch[k] = dec(r.ch[k]);
        return { label: r.label, div: r.div, ch: ch };
      })
    };
    cache[i] = d;
    return d;
  }

  var state = { gi: 0, log: false, charts: [], range: null, built: false };
  window.rotorlabExplore = state;
  var syncing = false;

  function fmt(v) {
    if (v == null) return "-";
    var a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e4) ? v.toExponential(3) : v.toFixed(4);
  }
  function runLabel(r) { return r.div == null ? r.label : r.label + " (diverged " + r.div.toFixed(2) + " s)"; }

  // An x at the last point of each diverged run, with its time.
  function markDiverged(u) {
    var ctx = u.ctx, dpr = window.devicePixelRatio || 1;
    ctx.save();
    for (var s = 1; s < u.series.length; s++) {
      var ser = u.series[s];
      if (!ser.show || ser.rlDiv == null) continue;
      var ys = u.data[s], last = -1;
      for (var i = ys.length - 1; i >= 0; i--) if (ys[i] != null) { last = i; break; }
      if (last < 0) continue;
      var x = u.valToPos(u.data[0][last], "x", true), y = u.valToPos(ys[last], "y", true);
      if (!isFinite(x) || !isFinite(y)) continue;
      var r = 6 * dpr;
      ctx.strokeStyle = ser.rlColor; ctx.fillStyle = ser.rlColor; ctx.lineWidth = 2 * dpr;
      ctx.beginPath(); ctx.moveTo(x - r, y - r); ctx.lineTo(x + r, y + r); ctx.moveTo(x - r, y + r); ctx.lineTo(x + r, y - r); ctx.stroke();
      ctx.font = (11 * dpr) + "px sans-serif";
      ctx.fillText("diverged " + ser.rlDiv.toFixed(2) + " s", x + r + 2 * dpr, y - r);
    }
    ctx.restore();
  }

  function syncX(u, key) {
    if (key !== "x" || syncing || !state.built) return;
    syncing = true;
    var mn = u.scales.x.min, mx = u.scales.x.max;
    state.charts.forEach(function (c) { if (c !== u) c.setScale("x", { min: mn, max: mx }); });
    syncing = false;
  }

  // A linear y range: uPlot's own, except that a constant series (tau_psi identically zero) gets
  // +-1 around zero or +-10 % around its value, not uPlot's 0..100.
  function yRange(u, mn, mx) {
    if (mn == null || mx == null || !isFinite(mn) || !isFinite(mx)) return [-1, 1];
    if (mx - mn <= 1e-12 * Math.max(1e-300, Math.abs(mx))) {
      var h = mn === 0 ? 1 : 0.1 * Math.abs(mn);
      return [mn - h, mx + h];
    }
    return uPlot.rangeNum(mn, mx, 0.1, true);
  }
  state.yRange = yRange;
  // Log-axis labels at whole decades only, every k-th where many decades share the height: the
  // labels of a log axis never overlap.
  function logTicks(u, vals) {
    var dec = [];
    vals.forEach(function (v, i) { if (v != null && v > 0) { var l = Math.log10(v); if (Math.abs(l - Math.round(l)) < 1e-6) dec.push(i); } });
    var h = u.bbox ? u.bbox.height / (window.devicePixelRatio || 1) : 150;
    var k = Math.max(1, Math.ceil(dec.length * 16 / Math.max(40, h)));
    var keep = {};
    dec.forEach(function (i, j) { if (j % k === 0) keep[i] = true; });
    if (!dec.length && vals.length) { keep[0] = true; keep[vals.length - 1] = true; }
    return vals.map(function (v, i) { return keep[i] && v != null ? v.toExponential(0) : ""; });
  }

  function chart(container, title, unit, series, data, logScale) {
    var div = document.createElement("div");
    div.className = "ex-chart";
    container.appendChild(div);
    // Two columns where there is room for two 320 px charts, else one; widths set to the cell.
    var W = container.clientWidth, cols = W >= 660 ? 2 : 1;
    container.style.gridTemplateColumns = "repeat(" + cols + ", minmax(0, 1fr))";
    var opts = {
      title: title,
      width: Math.max(200, Math.floor((W - (cols - 1) * 8) / cols) - 2),
      height: 190,
      cursor: { sync: { key: "rotorlab" }, drag: { x: true, y: false } },
      scales: { x: { time: false }, y: logScale ? { distr: 3 } : { range: yRange } },
      axes: [{ label: "t (s)", size: 40 }, { label: unit, size: 64, values: logScale ? logTicks : function (u, vals) { return vals.map(fmtTick(vals)); } }],
      series: [{ label: "t (s)", value: function (u, v) { return v == null ? "-" : v.toFixed(2); } }].concat(series),
      hooks: { draw: [markDiverged], setScale: [syncX] }
    };
    var u = new uPlot(opts, data, div);
    state.charts.push(u);
    return u;
  }

  // Tick labels that stay distinct on small ranges: enough decimals, or exponents.
  function fmtTick(vals) {
    var step = vals.length > 1 ? Math.abs(vals[1] - vals[0]) : 1;
    var big = Math.max.apply(null, vals.map(function (v) { return Math.abs(v == null ? 0 : v); }));
    return function (v) {
      if (v == null) return "";
      if (big !== 0 && (big < 1e-3 || big >= 1e5)) return v.toExponential(Math.max(0, Math.min(6, Math.ceil(Math.log10(big / step)))));
      var d = step > 0 ? Math.max(0, Math.min(8, -Math.floor(Math.log10(step)))) : 2;
      return v.toFixed(d);
    };
  }

  function runSeries(r, k) {
    var c = COLORS[k % COLORS.length];
    return { label: runLabel(r), stroke: c, dash: DASH[k % DASH.length], width: 1.6, value: function (u, v) { return fmt(v); }, rlDiv: r.div, rlColor: c };
  }

  function build() {
    state.built = false;
    state.charts.forEach(function (c) { c.destroy(); });
    state.charts = [];
    var d = group(state.gi);
    ["ex-pos", "ex-err", "ex-in"].forEach(function (id) { document.getElementById(id).innerHTML = ""; });
    var pos = document.getElementById("ex-pos");
    ["x", "y", "z"].forEach(function (a) {
      var ser = [{ label: "reference", stroke: "#000", dash: [6, 4], width: 1.2, value: function (u, v) { return fmt(v); } }];
      var data = [d.t, d.ref[a]];
      d.runs.forEach(function (r, k) { ser.push(runSeries(r, k)); data.push(r.ch[a]); });
      chart(pos, a + " and " + a + "_d (m)", a + " (m)", ser, data, false);
    });
    // Yaw, in degrees, against its reference (wrapped to [-180, 180)).
    (function () {
      var deg = function (v) { return v == null ? null : v * 180 / Math.PI; };
      var ser = [{ label: "reference", stroke: "#000", dash: [6, 4], width: 1.2, value: function (u, v) { return fmt(v); } }];
      var data = [d.t, d.ref.psi ? d.ref.psi.map(deg) : d.t.map(function () { return null; })];
      d.runs.forEach(function (r, k) { ser.push(runSeries(r, k)); data.push(r.ch.psi.map(deg)); });
      chart(pos, "yaw psi and psi_d (deg)", "psi (deg)", ser, data, false);
    })();
    var err = document.getElementById("ex-err");
    ["ex", "ey", "ez", "epsi"].forEach(function (a, i) {
      var axis = ["x", "y", "z", "psi"][i], unit = i < 3 ? "m" : "deg", ser = [], data = [d.t];
      d.runs.forEach(function (r, k) {
        ser.push(runSeries(r, k));
        var v = r.ch[a] || d.t.map(function () { return null; });
        data.push(state.log ? v.map(function (v) { return v == null ? null : Math.max(Math.abs(v), 1e-12); }) : v);
      });
      var t = state.log ? "|" + axis + " - " + axis + "_d| (" + unit + ", log)" : axis + " - " + axis + "_d (" + unit + ")";
      chart(err, t, unit, ser, data, state.log);
    });
    var inp = document.getElementById("ex-in");
    [["u", "u_s (N)"], ["tphi", "tau_phi (N)"], ["ttheta", "tau_theta (N)"], ["tpsi", "tau_psi (N m)"]].forEach(function (q) {
      var ser = [], data = [d.t];
      d.runs.forEach(function (r, k) { ser.push(runSeries(r, k)); data.push(r.ch[q[0]]); });
      chart(inp, q[1] + ", min/max per bin", q[1], ser, data, false);
    });
    state.built = true;
    if (state.range) setRange(state.range[0], state.range[1]);
    view3d.set(d);
  }

  function setRange(a, b) {
    state.range = a == null ? null : [a, b];
    var g = DATA.groups[state.gi];
    state.charts.forEach(function (c) { c.setScale("x", { min: a == null ? 0 : a, max: a == null ? g.T : b }); });
  }

  // ---- 3-D path view and the attitude replay ----
  var view3d = (function () {
    var cv = document.getElementById("ex-3d"), slider = document.getElementById("ex-t"), tval = document.getElementById("ex-tval");
    var st = { az: -0.8, el: 0.45, d: null, k: 0, markers: [] };
    function rot(p) {
      var ca = Math.cos(st.az), sa = Math.sin(st.az), ce = Math.cos(st.el), se = Math.sin(st.el);
      var x1 = ca * p[0] - sa * p[1], y1 = sa * p[0] + ca * p[1];
      return [x1, ce * p[2] - se * y1];
    }
    function pts(d, r) { return r ? [r.ch.x, r.ch.y, r.ch.z] : [d.ref.x, d.ref.y, d.ref.z]; }
    function bounds(d) {
      var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
      [null].concat(d.runs).forEach(function (r) {
        var p = pts(d, r);
        for (var i = 0; i < p[0].length; i++) for (var a = 0; a < 3; a++) {
          var v = p[a][i];
          if (v != null && Math.abs(v) < 1e3) { lo[a] = Math.min(lo[a], v); hi[a] = Math.max(hi[a], v); }
        }
      });
      var c = [0, 1, 2].map(function (a) { return (lo[a] + hi[a]) / 2; });
      var s = Math.max(1e-3, Math.max.apply(null, [0, 1, 2].map(function (a) { return (hi[a] - lo[a]) / 2; }))) * 1.05;
      return { c: c, s: s, lo: lo, hi: hi };
    }
    // The paper's Euler angles to the attitude: R = Rz(psi) Rx(-phi) Ry(-theta) (docs/conventions.md).
    function attitude(phi, theta, psi) {
      var a = -phi, b = -theta, ca = Math.cos(a), sa = Math.sin(a), cb = Math.cos(b), sb = Math.sin(b), cp = Math.cos(psi), sp = Math.sin(psi);
      var rx = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]], ry = [[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]], rz = [[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]];
      function mul(m, n) { return [0, 1, 2].map(function (i) { return [0, 1, 2].map(function (j) { return m[i][0] * n[0][j] + m[i][1] * n[1][j] + m[i][2] * n[2][j]; }); }); }
      return mul(rz, mul(rx, ry));
    }
    function resize() {
      var w = Math.max(240, cv.parentNode.clientWidth - 2), dpr = window.devicePixelRatio || 1;
      var h = Math.round(Math.min(w * 0.75, 520));
      cv.style.width = w + "px"; cv.style.height = h + "px";
      cv.width = Math.round(w * dpr); cv.height = Math.round(h * dpr);
    }
    function draw() {
      var d = st.d;
      if (!d) return;
      var ctx = cv.getContext("2d"), w = cv.width, h = cv.height, dpr = window.devicePixelRatio || 1, b = st.b;
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
      var scale = 0.45 * Math.min(w, h) / (b.s * Math.sqrt(2));
      function P(p) { var q = rot([p[0] - b.c[0], p[1] - b.c[1], p[2] - b.c[2]]); return [w / 2 + q[0] * scale, h / 2 - q[1] * scale]; }
      // The box (equal aspect: a cube) and its axes.
      ctx.strokeStyle = "#bbb"; ctx.lineWidth = dpr;
      var corners = [];
      for (var i = 0; i < 8; i++) corners.push([b.c[0] + (i & 1 ? b.s : -b.s), b.c[1] + (i & 2 ? b.s : -b.s), b.c[2] + (i & 4 ? b.s : -b.s)]);
      [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]].forEach(function (e) {
        var p = P(corners[e[0]]), q = P(corners[e[1]]);
        ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
      });
      ctx.fillStyle = "#444"; ctx.font = (11 * dpr) + "px sans-serif";
      ["x", "y", "z"].forEach(function (name, a) {
        var p0 = corners[0].slice(), p1 = corners[0].slice();
        p1[a] += 2 * b.s;
        var q = P(p1), q0 = P(p0);
        ctx.strokeStyle = ["#c00", "#080", "#00c"][a]; ctx.lineWidth = 2 * dpr;
        ctx.beginPath(); ctx.moveTo(q0[0], q0[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
        ctx.fillText(name + " " + (b.c[a] - b.s).toFixed(2) + " .. " + (b.c[a] + b.s).toFixed(2) + " m", q[0] + 4 * dpr, q[1]);
      });
      function path(p, color, dash) {
        ctx.strokeStyle = color; ctx.lineWidth = 1.5 * dpr; ctx.setLineDash(dash.map(function (x) { return x * dpr; }));
        ctx.beginPath();
        var pen = false;
        for (var i = 0; i < p[0].length; i++) {
          if (p[0][i] == null) { pen = false; continue; }
          var q = P([p[0][i], p[1][i], p[2][i]]);
          if (pen) ctx.lineTo(q[0], q[1]); else ctx.moveTo(q[0], q[1]);
          pen = true;
        }
        ctx.stroke(); ctx.setLineDash([]);
      }
      path(pts(d, null), "#000", [6, 4]);
      d.runs.forEach(function (r, k) { path(pts(d, r), COLORS[k % COLORS.length], DASH[k % DASH.length]); });
      // Start (circle) and end (square, or x where it diverged) of each run.
      st.markers = [];
      d.runs.forEach(function (r, k) {
        var p = pts(d, r), n = p[0].length, first = -1, last = -1;
        for (var i = 0; i < n; i++) if (p[0][i] != null) { if (first < 0) first = i; last = i; }
        if (first < 0) return;
        var c = COLORS[k % COLORS.length], s = P([p[0][first], p[1][first], p[2][first]]), e = P([p[0][last], p[1][last], p[2][last]]);
        ctx.fillStyle = c; ctx.strokeStyle = c;
        ctx.beginPath(); ctx.arc(s[0], s[1], 4 * dpr, 0, 2 * Math.PI); ctx.fill();
        if (r.div != null) {
          var q = 6 * dpr; ctx.lineWidth = 2 * dpr;
          ctx.beginPath(); ctx.moveTo(e[0] - q, e[1] - q); ctx.lineTo(e[0] + q, e[1] + q); ctx.moveTo(e[0] - q, e[1] + q); ctx.lineTo(e[0] + q, e[1] - q); ctx.stroke();
        } else ctx.fillRect(e[0] - 4 * dpr, e[1] - 4 * dpr, 8 * dpr, 8 * dpr);
        // The vehicle at the slider's time: arms along x_b, y_b (plus frame) and the thrust axis.
        var j = Math.min(st.k, last);
        if (p[0][j] == null) return;
        var m = attitude(r.ch.phi[j], r.ch.theta[j], r.ch.psi[j]), L = 0.12 * b.s, o = [p[0][j], p[1][j], p[2][j]];
        var at = function (col, f) { return P([o[0] + f * L * m[0][col], o[1] + f * L * m[1][col], o[2] + f * L * m[2][col]]); };
        ctx.lineWidth = 3 * dpr;
        [[0, -1, 1], [1, -1, 1]].forEach(function (arm) { var a = at(arm[0], arm[1]), bb = at(arm[0], arm[2]); ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(bb[0], bb[1]); ctx.stroke(); });
        var c0 = P(o), up = at(2, 1.2);
        ctx.lineWidth = 1.5 * dpr; ctx.beginPath(); ctx.moveTo(c0[0], c0[1]); ctx.lineTo(up[0], up[1]); ctx.stroke();
        st.markers.push([Math.round(c0[0]), Math.round(c0[1]), Math.round(up[0]), Math.round(up[1])]);
      });
      var t = d.t[Math.min(st.k, d.t.length - 1)];
      tval.textContent = "t = " + (t == null ? 0 : t).toFixed(2) + " s";
    }
    var drag = null;
    cv.addEventListener("pointerdown", function (e) { drag = [e.clientX, e.clientY]; if (cv.setPointerCapture && e.pointerId != null) { try { cv.setPointerCapture(e.pointerId); } catch (x) { /* synthetic */ } } });
    cv.addEventListener("pointermove", function (e) {
      if (!drag) return;
      st.az += (e.clientX - drag[0]) * 0.01;
      st.el = Math.max(-1.5, Math.min(1.5, st.el + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      draw();
    });
    cv.addEventListener("pointerup", function () { drag = null; });
    slider.addEventListener("input", function () {
      if (!st.d) return;
      st.k = Math.round(slider.value / 1000 * (st.d.t.length - 1));
      draw();
    });
    window.addEventListener("resize", function () { if (st.d) { resize(); draw(); } });
    return { set: function (d) { st.d = d; st.b = bounds(d); resize(); draw(); }, state: st, draw: draw };
  })();
  state.view3d = view3d.state;

  // ---- controls ----
  var sel = document.getElementById("ex-group");
  DATA.groups.forEach(function (g, i) { var o = document.createElement("option"); o.value = i; o.textContent = g.title; sel.appendChild(o); });
  sel.addEventListener("change", function () { state.gi = +sel.value; state.range = null; build(); });
  document.getElementById("ex-all").addEventListener("click", function () { setRange(null); });
  document.getElementById("ex-settled").addEventListener("click", function () { var g = DATA.groups[state.gi]; setRange(g.ts, g.T); });
  document.getElementById("ex-log").addEventListener("change", function (e) { state.log = e.target.checked; build(); });
  var resizeTimer = null;
  window.addEventListener("resize", function () {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(function () { if (state.built) build(); }, 200);
  });

  // Rendered when scrolled to (or at once for the self-test).
  var section = document.getElementById("explore");
  if (SELFTEST || !("IntersectionObserver" in window)) build();
  else {
    var io = new IntersectionObserver(function (es) { if (es.some(function (e) { return e.isIntersecting; })) { io.disconnect(); build(); } }, { rootMargin: "200px" });
    io.observe(section);
  }

  // ---- the self-test: act like a person, write what happened ----
  // uPlot draws in a microtask after each change, so each step is checked after a pause.
  function selftest() {
    var res = {}, c, x0, slider, m0, cv, az0;
    var steps = [
      function () {
        c = state.charts[0];
        x0 = [c.scales.x.min, c.scales.x.max];
        var over = c.root.querySelector(".u-over"), rect = over.getBoundingClientRect(), y = rect.top + rect.height / 2;
        // A real drag moves the pointer: uPlot ignores a mousemove without movement while dragging.
        var mouse = function (type, target, x) { target.dispatchEvent(new MouseEvent(type, { bubbles: true, cancelable: true, clientX: x, clientY: y, movementX: type === "mousemove" ? 5 : 0, button: 0, buttons: type === "mouseup" ? 0 : 1, view: window })); };
        mouse("mouseenter", over, rect.left + rect.width * 0.2);
        mouse("mousemove", over, rect.left + rect.width * 0.2);
        mouse("mousedown", over, rect.left + rect.width * 0.2);
        mouse("mousemove", over, rect.left + rect.width * 0.3);
        mouse("mousemove", over, rect.left + rect.width * 0.45);
        mouse("mouseup", over, rect.left + rect.width * 0.45);
      },
      function () {
        var x1 = [c.scales.x.min, c.scales.x.max];
        res.zoom_before = x0; res.zoom_after = x1;
        res.zoom = x1[1] - x1[0] < 0.5 * (x0[1] - x0[0]);
        res.zoom_synced = Math.abs(state.charts[state.charts.length - 1].scales.x.max - x1[1]) < 1e-6;
        // Toggle the first run off by clicking its legend entry.
        var rows = c.root.querySelectorAll(".u-legend .u-series");
        res.toggle_before = c.series[2].show;
        var target = rows[2].querySelector(".u-label") || rows[2];
        target.dispatchEvent(new MouseEvent("click", { bubbles: true, cancelable: true, view: window }));
      },
      function () {
        res.toggle = res.toggle_before === true && c.series[2].show === false;
        // The time slider moves the vehicles.
        slider = document.getElementById("ex-t");
        m0 = JSON.stringify(view3d.state.markers);
        slider.value = 600; slider.dispatchEvent(new Event("input", { bubbles: true }));
        res.slider = view3d.state.markers.length > 0 && JSON.stringify(view3d.state.markers) !== m0;
        // Dragging the 3-D view rotates it.
        cv = document.getElementById("ex-3d");
        var r3 = cv.getBoundingClientRect();
        az0 = view3d.state.az;
        var pe = function (type, x) { cv.dispatchEvent(new PointerEvent(type, { bubbles: true, clientX: x, clientY: r3.top + 20, pointerId: 1, buttons: 1 })); };
        pe("pointerdown", r3.left + 50); pe("pointermove", r3.left + 120); pe("pointerup", r3.left + 120);
        res.rotate = view3d.state.az !== az0;
        // The 3-D canvas drew paths.
        var im = cv.getContext("2d").getImageData(0, 0, cv.width, cv.height).data, n = 0;
        for (var i = 0; i < im.length; i += 16) if (im[i] < 200 || im[i + 1] < 200 || im[i + 2] < 200) n++;
        res.view3d_pixels = n;
        document.getElementById("ex-log").click();
      },
      function () {
        res.log_view = state.log === true && state.charts.length === 12 && state.charts[4].scales.y.distr === 3;
        // The log axes' labels: whole decades, none closer than 12 px to the next.
        res.log_ticks_apart = true;
        state.charts.slice(4, 8).forEach(function (u) {
          var ax = u.axes[1], vals = ax._values || [], sp = ax._splits || [], ys = [];
          if (!ax._values) res.log_ticks_apart = false;
          vals.forEach(function (v, i) { if (v !== "" && v != null) ys.push(u.valToPos(sp[i], "y")); });
          ys.sort(function (a, b) { return a - b; });
          for (var i = 1; i < ys.length; i++) if (ys[i] - ys[i - 1] < 12) res.log_ticks_apart = false;
        });
        document.getElementById("ex-settled").click();
      },
      function () {
        var g = DATA.groups[state.gi];
        var lastc = state.charts[state.charts.length - 1];
        res.settled_view = Math.abs(state.charts[0].scales.x.min - g.ts) < 1e-6 && Math.abs(lastc.scales.x.max - g.T) < 1e-6;
        // A yaw chart among the positions and among the errors.
        res.yaw_charts = state.charts.filter(function (u) { return /psi_d/.test(u.root.querySelector(".u-title").textContent); }).length;
        // A constant series gets a range about itself, not 0..100: the range function itself,
        // and every chart whose data are constant.
        var z = yRange(null, 0, 0), c5 = yRange(null, 5, 5);
        res.flat_range = z[0] === -1 && z[1] === 1 && Math.abs(c5[0] - 4.5) < 1e-9 && Math.abs(c5[1] - 5.5) < 1e-9;
        res.flat_charts = 0;
        state.charts.forEach(function (u) {
          if (u.scales.y.distr === 3) return;
          var lo = Infinity, hi = -Infinity;
          for (var s = 1; s < u.data.length; s++) u.data[s].forEach(function (v) { if (v != null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
          if (hi - lo <= 1e-12 * Math.max(1e-300, Math.abs(hi))) {
            res.flat_charts++;
            if (u.scales.y.max - u.scales.y.min > 2.000001 * Math.max(1, 0.1 * Math.abs(hi))) res.flat_range = false;
          }
        });
        // Every chart drew something.
        var blank = 0;
        state.charts.forEach(function (u) {
          var cx = u.ctx, cw = cx.canvas.width, ch = cx.canvas.height, im = cx.getImageData(0, 0, cw, ch).data, n = 0;
          for (var i = 0; i < im.length; i += 16) if (im[i + 3] > 0 && (im[i] < 200 || im[i + 1] < 200 || im[i + 2] < 200)) n++;
          if (n < 50) blank++;
        });
        res.charts = state.charts.length;
        res.blank_charts = blank;
        res.groups = DATA.groups.length;
        res.hscroll = document.documentElement.scrollWidth > window.innerWidth + 1;
        if (res.hscroll) {
          // Name what sticks out, for the test's message.
          res.overflow = [];
          document.querySelectorAll("body *").forEach(function (e) {
            var r = e.getBoundingClientRect();
            var clipped = false;
            for (var q = e.parentElement; q && !clipped; q = q.parentElement) clipped = getComputedStyle(q).overflowX !== "visible";
            if (!clipped && r.right > window.innerWidth + 1 && res.overflow.length < 3) {
              var chain = [], p = e;
              for (var i = 0; i < 5 && p; i++, p = p.parentElement) chain.push(p.tagName + (p.id ? "#" + p.id : "") + (p.className ? "." + p.className : ""));
              res.overflow.push(chain.join(" < ") + " " + Math.round(r.right));
            }
          });
        }
        res.width = window.innerWidth;
        res.ready_ms = Math.round(performance.now());
        // For a screenshot: fold every other section so this one is at the top, unscrolled.
        var mine = document.getElementById("explore").closest("details");
        document.querySelectorAll("details").forEach(function (d) { if (d !== mine) d.open = false; });
        window.scrollTo(0, 0);
      }
    ];
    var k = 0;
    (function next() {
      try {
        steps[k++]();
      } catch (e) {
        res.error = String((e && e.stack) || e);
        k = steps.length;
      }
      if (k < steps.length) setTimeout(next, 60);
      else document.body.setAttribute("data-selftest", JSON.stringify(res));
    })();
  }
  if (SELFTEST) setTimeout(selftest, 60);
})();
