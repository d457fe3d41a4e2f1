// gearsweep report page: draws the maps, readouts, worst-points table and input tables from
// the JSON in #gs-data. No network access of any kind (the page's CSP forbids it too).
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("gs-data").textContent);
  var SVGNS = "http://www.w3.org/2000/svg";
  var N = D.rows;

  function bytes(s) {
    var bin = atob(s), u = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
    return u;
  }
  // A number as Rust's `{}` prints an f64 (results.csv's cells): shortest round-trip digits,
  // never an exponent; NaN (an empty cell) as "".
  function fmt(v) {
    if (v === null || v === undefined) return "";
    if (typeof v !== "number") return String(v);
    if (v !== v) return "";
    if (v === Infinity) return "inf";
    if (v === -Infinity) return "-inf";
    if (v === 0) return Object.is(v, -0) ? "-0" : "0";
    var s = String(v);
    var m = /^(-?)(\d)(?:\.(\d+))?e([+-]\d+)$/.exec(s);
    if (!m) return s;
    var sign = m[1], d = m[2] + (m[3] || ""), p = 1 + parseInt(m[4], 10);
    if (p <= 0) return sign + "0." + "0".repeat(-p) + d;
    if (p >= d.length) return sign + d + "0".repeat(p - d.length);
    return sign + d.slice(0, p) + "." + d.slice(p);
  }
  function fmtTick(v) {
    if (v === 0) return "0";
    var a = Math.abs(v);
    if (a >= 1e5 || a < 1e-3) return v.toPrecision(3).replace(/\.?0+e/, "e");
    return String(Number(v.toPrecision(4)));
  }
  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    if (attrs) for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function sv(tag, attrs, text) {
    var e = document.createElementNS(SVGNS, tag);
    if (attrs) for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }

  // ---- the results columns -------------------------------------------------------------
  var cols = [], byName = {};
  D.columns.forEach(function (c) {
    var col = { name: c.n, label: c.l, doc: c.doc };
    if (c.e === "c") {
      col.kind = typeof c.v === "string" ? "text" : "num";
      col.at = function () { return c.v === null ? NaN : c.v; };
    } else if (c.e === "f") {
      var f = new Float64Array(bytes(c.d).buffer);
      col.kind = "num";
      col.at = function (r) { return f[r]; };
    } else {
      var u = bytes(c.d), codes = c.w === 1 ? u : c.w === 2 ? new Uint16Array(u.buffer) : new Uint32Array(u.buffer);
      col.kind = "text";
      col.at = function (r) { return c.dict[codes[r]]; };
    }
    col.text = function (r) { return fmt(col.at(r)); };
    cols.push(col);
    byName[c.n] = col;
  });
  var inputCols = [];
  (D.reproduce.axes || []).forEach(function (a) {
    (a.columns || []).forEach(function (c) { if (byName[c] && inputCols.indexOf(c) < 0) inputCols.push(c); });
  });

  // ---- the reproduce command -----------------------------------------------------------
  function shq(s) {
    s = String(s);
    return /^[A-Za-z0-9_.,\/=+:@%-]+$/.test(s) ? s : "'" + s.replace(/'/g, "'\\''") + "'";
  }
  function command(r) {
    var R = D.reproduce, axes = R.axes || [];
    var pid = byName.point_id ? byName.point_id.at(r) : NaN;
    var parts = ["gearsweep", "simulate", shq(R.file || "SWEEP.toml"), "--sweep-base"];
    (R.sets || []).forEach(function (s) { parts.push("--set", shq(s)); });
    var rem = pid, idx = [], note = "";
    for (var k = axes.length - 1; k >= 0; k--) {
      var n = axes[k].values.length;
      idx[k] = rem % n;
      rem = Math.floor(rem / n);
    }
    axes.forEach(function (a, k) {
      var v = a.values[idx[k]];
      parts.push("--set", shq(a.path + "=" + v));
      // Cross-check the decoded value against the row's own column.
      if (a.columns && a.columns.length === 1 && byName[a.columns[0]] && byName[a.columns[0]].kind === "num") {
        var got = byName[a.columns[0]].at(r);
        if (Number(v) !== got) note = "# note: " + a.columns[0] + " of this row is " + fmt(got) + ", not " + v + "\n";
      }
    });
    var s = R.schedule || {};
    ["steps_per_mesh", "transient_mesh_cycles", "record_mesh_cycles"].forEach(function (k) {
      if (s[k] !== undefined) parts.push("--set", "integration." + k + "=" + s[k]);
    });
    return note + parts.join(" ");
  }
  function copy(text) {
    function fallback() {
      var ta = el("textarea");
      ta.value = text;
      ta.style.position = "fixed";
      ta.style.opacity = "0";
      document.body.appendChild(ta);
      ta.select();
      try { document.execCommand("copy"); } catch (e) { /* no clipboard: the text is shown */ }
      ta.remove();
    }
    try {
      if (navigator.clipboard && window.isSecureContext) navigator.clipboard.writeText(text).catch(fallback);
      else fallback();
    } catch (e) { fallback(); }
  }
  function showCommand(pre, r) {
    var c = command(r);
    pre.hidden = false;
    pre.textContent = c;
    pre.dataset.row = r;
    copy(c.replace(/^#.*\n/, ""));
  }

  // ---- readout of one row --------------------------------------------------------------
  function readout(box, r, title) {
    box.textContent = "";
    box.appendChild(el("div", null, title));
    var t = el("table");
    var names = inputCols.concat(cols.map(function (c) { return c.name; }).filter(function (n) { return inputCols.indexOf(n) < 0; }));
    names.forEach(function (n) {
      var c = byName[n], tr = el("tr", { "data-col": n, title: c.doc || "" });
      if (inputCols.indexOf(n) >= 0) tr.className = "in";
      tr.appendChild(el("td", null, n));
      tr.appendChild(el("td", { "class": "num v" }, c.text(r)));
      t.appendChild(tr);
    });
    box.appendChild(t);
    box.dataset.row = r;
  }

  // ---- axes ----------------------------------------------------------------------------
  function axis(a) {
    var e = a.edges, n = a.values.length, lo = e[0], hi = e[e.length - 1];
    var ax = { a: a, n: n };
    if (a.scale === "log") {
      ax.pos = function (v) { return (Math.log(v) - Math.log(lo)) / (Math.log(hi) - Math.log(lo)); };
    } else if (a.scale === "categorical") {
      var vs = a.values;
      ax.pos = function (v) {
        if (n === 1) return 0.5;
        var i = 0;
        while (i < n - 2 && v > vs[i + 1]) i++;
        return (i + 0.5 + (v - vs[i]) / (vs[i + 1] - vs[i])) / n;
      };
    } else {
      ax.pos = function (v) { return (v - lo) / (hi - lo); };
    }
    ax.span = function (i) {
      if (a.scale === "categorical") return [i / n, (i + 1) / n];
      return [ax.pos(e[i]), ax.pos(e[i + 1])];
    };
    ax.ticks = function () {
      if (a.scale === "categorical") {
        var step = Math.ceil(n / 12), out = [];
        for (var i = 0; i < n; i += step) out.push(a.values[i]);
        return out;
      }
      if (a.scale === "log") {
        if (n <= 12) return a.values.slice();
        var t = [];
        for (var d = Math.floor(Math.log10(lo)); d <= Math.ceil(Math.log10(hi)); d++) {
          [1, 2, 5].forEach(function (m) { var v = m * Math.pow(10, d); if (v >= lo && v <= hi) t.push(Number(v.toPrecision(12))); });
        }
        return t;
      }
      return niceTicks(lo, hi, 7);
    };
    return ax;
  }
  function niceTicks(lo, hi, count) {
    var span = hi - lo;
    if (!(span > 0)) return [lo];
    var raw = span / count, mag = Math.pow(10, Math.floor(Math.log10(raw))), r = raw / mag;
    var step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag, out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) out.push(Number(v.toPrecision(12)));
    return out;
  }

  // ---- maps ----------------------------------------------------------------------------
  var M = D.maps || { grids: [], layers: [], maps: [] };
  var W = 880, H = 560, L = 80, T = 16, PW = 560, PH = 460;
  function drawMap(host, mi) {
    var m = M.maps[mi], g = M.grids[m.grid];
    var X = axis(g.x), Y = axis(g.y), nx = g.nx, ny = g.ny;
    var rows = new Int32Array(bytes(g.rows).buffer);
    var rowsDown = g.rows_down ? new Int32Array(bytes(g.rows_down).buffer) : null;
    var panel = el("div", { "class": "panel map", id: "map-" + mi, "data-stem": m.stem });
    var head = el("div", { "class": "head" });
    var title = el("b");
    var sel = el("select", { "class": "metric", "aria-label": "metric" });
    m.options.forEach(function (li) { sel.appendChild(el("option", { value: li }, M.layers[li].metric)); });
    var sub = el("span", { "class": "muted" });
    head.appendChild(title);
    head.appendChild(el("span", null, "metric: "));
    head.appendChild(sel);
    head.appendChild(sub);
    panel.appendChild(head);
    var svg = sv("svg", { width: W, height: H, viewBox: "0 0 " + W + " " + H, role: "img" });
    var px = function (v) { return L + X.pos(v) * PW; };
    var py = function (v) { return T + (1 - Y.pos(v)) * PH; };
    var cells = sv("g", { "class": "cells" });
    var rects = new Array(nx * ny);
    for (var j = 0; j < ny; j++) {
      var ys = Y.span(j), y0 = T + (1 - ys[1]) * PH, y1 = T + (1 - ys[0]) * PH;
      for (var i = 0; i < nx; i++) {
        var xs = X.span(i), k = j * nx + i;
        var x0 = L + xs[0] * PW, x1 = L + xs[1] * PW;
        var r = sv("rect", { "class": "cell", x: x0.toFixed(2), y: y0.toFixed(2), width: Math.max(0.1, x1 - x0 + 0.3).toFixed(2), height: Math.max(0.1, y1 - y0 + 0.3).toFixed(2), "data-k": k, "data-i": i, "data-j": j });
        rects[k] = r;
        cells.appendChild(r);
      }
    }
    svg.appendChild(cells);
    svg.appendChild(sv("rect", { x: L, y: T, width: PW, height: PH, fill: "none", stroke: "#333" }));
    // Axes.
    X.ticks().forEach(function (v) {
      var x = px(v);
      svg.appendChild(sv("line", { x1: x, x2: x, y1: T + PH, y2: T + PH + 5, stroke: "#333" }));
      svg.appendChild(sv("text", { x: x, y: T + PH + 18, "text-anchor": "middle", "font-size": 11 }, fmtTick(v)));
    });
    Y.ticks().forEach(function (v) {
      var y = py(v);
      svg.appendChild(sv("line", { x1: L - 5, x2: L, y1: y, y2: y, stroke: "#333" }));
      svg.appendChild(sv("text", { x: L - 8, y: y + 4, "text-anchor": "end", "font-size": 11 }, fmtTick(v)));
    });
    svg.appendChild(sv("text", { x: L + PW / 2, y: T + PH + 38, "text-anchor": "middle", "font-size": 13 }, g.x.label));
    svg.appendChild(sv("text", { x: 16, y: T + PH / 2, "text-anchor": "middle", "font-size": 13, transform: "rotate(-90 16 " + (T + PH / 2) + ")" }, g.y.label));
    // Resonance lines, as on the PNG: dashed, labelled.
    var lines = sv("g", { "class": "lines", "pointer-events": "none" });
    var placed = []; // label anchors so far: a label near one moves a row down (as the PNG's)
    (g.lines || []).forEach(function (ln) {
      ln.segments.forEach(function (seg, si) {
        var pts = seg.map(function (p) { return px(p[0]).toFixed(1) + "," + py(p[1]).toFixed(1); }).join(" ");
        lines.appendChild(sv("polyline", { points: pts, fill: "none", stroke: "#000", "stroke-opacity": 0.45, "stroke-width": 3 }));
        lines.appendChild(sv("polyline", { points: pts, fill: "none", stroke: "#fff", "stroke-width": 1.4, "stroke-dasharray": "6 4" }));
        if (si === 0 && seg.length) {
          var end = ln.on_x ? seg.reduce(function (a, b) { return b[1] > a[1] ? b : a; }) : seg.reduce(function (a, b) { return b[0] > a[0] ? b : a; });
          var tx = ln.on_x ? px(end[0]) + 3 : px(end[0]) - 3, ty = ln.on_x ? T + 12 : py(end[1]) - 4;
          var w = 6.2 * ln.label.length;
          while (placed.some(function (p) { return Math.abs(p[1] - ty) < 13 && tx < p[0] + p[2] && p[0] < tx + w; })) ty += 14;
          placed.push([tx, ty, w]);
          lines.appendChild(sv("text", { x: tx, y: ty, "font-size": 11, "text-anchor": ln.on_x ? "start" : "end", fill: "#fff", stroke: "#000", "stroke-width": 2.5, "paint-order": "stroke" }, ln.label));
        }
      });
    });
    svg.appendChild(lines);
    var hl = sv("rect", { "class": "hl", visibility: "hidden" });
    svg.appendChild(hl);
    var legend = sv("g", { "class": "legend" });
    svg.appendChild(legend);
    panel.appendChild(svg);
    var side = el("div", { "class": "readout" });
    side.appendChild(el("div", { "class": "muted" }, "Hover a cell: its results.csv row. Click: the command that reproduces it."));
    var side2 = rowsDown ? el("div", { "class": "readout down" }) : null;
    panel.appendChild(side);
    if (side2) panel.appendChild(side2);
    var pre = el("pre", { "class": "cmd", hidden: "" });
    panel.appendChild(pre);
    host.appendChild(panel);

    function paint(li) {
      var layer = M.layers[li], c = bytes(layer.colors);
      for (var k = 0; k < rects.length; k++) {
        var o = 3 * k;
        rects[k].setAttribute("fill", "rgb(" + c[o] + "," + c[o + 1] + "," + c[o + 2] + ")");
      }
      title.textContent = layer.title;
      sub.textContent = layer.subtitle;
      drawLegend(legend, layer);
      panel.dataset.metric = layer.metric;
    }
    function at(k) {
      var r = rows[k];
      var r2 = rowsDown ? rowsDown[k] : -1;
      var rect = rects[k];
      hl.setAttribute("x", rect.getAttribute("x"));
      hl.setAttribute("y", rect.getAttribute("y"));
      hl.setAttribute("width", rect.getAttribute("width"));
      hl.setAttribute("height", rect.getAttribute("height"));
      hl.setAttribute("visibility", "visible");
      var i = k % nx, j = Math.floor(k / nx);
      var where = g.x.name + " = " + fmt(g.x.values[i]) + ", " + g.y.name + " = " + fmt(g.y.values[j]);
      if (r < 0) { side.textContent = "no data at " + where; }
      else readout(side, r, (rowsDown ? "up branch, " : "") + "row " + r + " (" + where + ")");
      if (side2) { if (r2 < 0) side2.textContent = "no down-branch row"; else readout(side2, r2, "down branch, row " + r2); }
      return r;
    }
    cells.addEventListener("mousemove", function (e) {
      var t = e.target;
      if (t && t.dataset && t.dataset.k !== undefined) at(+t.dataset.k);
    });
    cells.addEventListener("click", function (e) {
      var t = e.target;
      if (!t || !t.dataset || t.dataset.k === undefined) return;
      var r = at(+t.dataset.k);
      if (r >= 0) showCommand(pre, r);
    });
    sel.addEventListener("change", function () { paint(+sel.value); });
    sel.value = m.layer;
    paint(m.layer);
  }
  function drawLegend(gr, layer) {
    while (gr.firstChild) gr.removeChild(gr.firstChild);
    var x0 = L + PW + 26, y = T;
    if (layer.numeric) {
      var id = "grad-" + Math.random().toString(36).slice(2);
      var defs = sv("defs"), lg = sv("linearGradient", { id: id, x1: 0, y1: 1, x2: 0, y2: 0 });
      D.viridis.forEach(function (c, i) { lg.appendChild(sv("stop", { offset: (i / (D.viridis.length - 1)).toFixed(4), "stop-color": c })); });
      defs.appendChild(lg);
      gr.appendChild(defs);
      var bh = PH - 90;
      gr.appendChild(sv("rect", { x: x0, y: y, width: 18, height: bh, fill: "url(#" + id + ")", stroke: "#333" }));
      var lo = layer.range[0], hi = layer.range[1];
      niceTicks(lo, hi, 6).forEach(function (v) {
        var yy = y + (1 - (v - lo) / (hi - lo)) * bh;
        gr.appendChild(sv("line", { x1: x0 + 18, x2: x0 + 23, y1: yy, y2: yy, stroke: "#333" }));
        gr.appendChild(sv("text", { x: x0 + 26, y: yy + 4, "font-size": 11 }, fmtTick(v)));
      });
      gr.appendChild(sv("text", { x: x0 + 90, y: y + bh / 2, "font-size": 12, "text-anchor": "middle", transform: "rotate(90 " + (x0 + 90) + " " + (y + bh / 2) + ")" }, layer.label));
      y += bh + 16;
    } else {
      gr.appendChild(sv("text", { x: x0, y: y + 10, "font-size": 12, "font-weight": 600 }, layer.label));
      y += 22;
      layer.categories.forEach(function (c) {
        gr.appendChild(sv("rect", { x: x0, y: y, width: 14, height: 14, fill: c.color, stroke: "#333" }));
        gr.appendChild(sv("text", { x: x0 + 20, y: y + 11, "font-size": 11 }, c.label));
        y += 20;
      });
    }
    [[layer.has_no_data, D.no_data_color, "no data"], [layer.has_diverged, D.diverged_color, "diverged"]].forEach(function (e) {
      if (!e[0]) return;
      gr.appendChild(sv("rect", { x: x0, y: y, width: 14, height: 14, fill: e[1], stroke: "#333" }));
      gr.appendChild(sv("text", { x: x0 + 20, y: y + 11, "font-size": 11 }, e[2]));
      y += 20;
    });
  }

  // ---- worst points --------------------------------------------------------------------
  function worst() {
    var ctl = document.getElementById("worst-ctl"), host = document.getElementById("worst-table");
    var pre = document.getElementById("worst-cmd");
    if (!D.numeric_metrics.length) { host.textContent = "No numeric metric varies in this run."; return; }
    var ms = el("select", { id: "worst-metric" }), ns = el("select", { id: "worst-n" });
    D.numeric_metrics.forEach(function (m) { ms.appendChild(el("option", { value: m }, m)); });
    [10, 20, 50, 100].forEach(function (n) { ns.appendChild(el("option", { value: n }, n)); });
    ms.value = D.default_metric;
    ns.value = 20;
    ctl.appendChild(el("span", null, "The "));
    ctl.appendChild(ns);
    ctl.appendChild(el("span", null, " points with the largest "));
    ctl.appendChild(ms);
    ctl.appendChild(el("span", { "class": "muted" }, " (click a column to sort, a row for its reproduce command)"));
    var sortCol = null, asc = false;
    function render() {
      var metric = ms.value, mc = byName[metric], n = +ns.value, idx = [];
      for (var r = 0; r < N; r++) { var v = mc.at(r); if (v === v) idx.push(r); }
      idx.sort(function (a, b) { return mc.at(b) - mc.at(a); });
      idx = idx.slice(0, n);
      var show = ["point_id"].concat(inputCols, [metric], ["dynamic_factor", "dte_pp_um", "regime"].filter(function (c) { return c !== metric && byName[c]; }));
      show = show.filter(function (c, i) { return byName[c] && show.indexOf(c) === i; });
      if (sortCol !== null) {
        var sc = byName[sortCol];
        idx.sort(function (a, b) {
          var x = sc.at(a), y = sc.at(b);
          var d = typeof x === "number" ? x - y : String(x).localeCompare(String(y));
          return asc ? d : -d;
        });
      }
      var t = el("table"), hr = el("tr");
      hr.appendChild(el("th", null, "#"));
      show.forEach(function (c) {
        var th = el("th", { "data-col": c, title: byName[c].label }, c + (sortCol === c ? (asc ? " ▲" : " ▼") : ""));
        th.addEventListener("click", function () { if (sortCol === c) asc = !asc; else { sortCol = c; asc = false; } render(); });
        hr.appendChild(th);
      });
      t.appendChild(hr);
      idx.forEach(function (r, i) {
        var tr = el("tr", { "data-row": r });
        tr.appendChild(el("td", { "class": "num" }, i + 1));
        show.forEach(function (c) { tr.appendChild(el("td", { "class": byName[c].kind === "num" ? "num" : "" }, byName[c].text(r))); });
        tr.addEventListener("click", function () { showCommand(pre, r); });
        t.appendChild(tr);
      });
      host.textContent = "";
      host.appendChild(t);
    }
    ms.addEventListener("change", function () { sortCol = null; render(); });
    ns.addEventListener("change", render);
    render();
  }

  // ---- provenance, warnings, inputs ----------------------------------------------------
  function kv(rows) {
    var t = el("table", { "class": "kv" });
    rows.forEach(function (r) {
      if (r[1] === undefined || r[1] === null || r[1] === "") return;
      var tr = el("tr");
      tr.appendChild(el("td", null, r[0]));
      tr.appendChild(el("td", null, typeof r[1] === "number" ? fmt(r[1]) : String(r[1])));
      t.appendChild(tr);
    });
    return t;
  }
  function provenance() {
    var R = D.run, s = R.schedule || {}, t = R.timings_s || {};
    var engines = (R.engines || []).map(function (e) { return e.backend + ": " + e.engine + " (" + e.chunks + " chunks, " + e.rows + " rows)"; }).join("; ");
    var host = document.getElementById("prov");
    host.appendChild(kv([
      ["gearsweep", R.gearsweep_version],
      ["commit", R.commit || "(not recorded)"],
      ["host", R.host || "(not recorded)"],
      ["engine", R.backend + ": " + R.engine],
      ["engines per chunk", engines],
      ["sweep file", R.file],
      ["--set", (R.sets || []).join("  ")],
      ["input SHA-256", R.input_sha256],
      ["plan SHA-256", R.plan_sha256],
      ["points", R.points],
      ["rows", R.rows],
      ["diverged rows", R.diverged_rows],
      ["schedule", s.steps_per_mesh + " steps per mesh cycle, " + s.transient_mesh_cycles + " transient + " + s.record_mesh_cycles + " recorded mesh cycles (" + R.steps_per_lane + " steps per lane)"],
      ["lane-steps", R.lane_steps],
      ["chunks", R.chunks + (R.chunks_reused ? " (" + R.chunks_reused + " reused)" : "")],
      ["time", "total " + fmtTick(t.total || 0) + " s, integrating " + fmtTick(t.integrate || 0) + " s, planning " + fmtTick(t.plan || 0) + " s, maps " + fmtTick(t.maps || 0) + " s"],
      ["throughput", R.lane_steps_per_s ? R.lane_steps_per_s.toExponential(3) + " lane-steps/s" : ""],
      ["shard", R.shard ? R.shard[0] + " of " + R.shard[1] : ""],
      ["manifest", D.manifest.complete === undefined || D.manifest.complete === null ? "" : (D.manifest.complete ? "complete" : "incomplete") + ", " + D.manifest.chunks + " chunks"],
      ["axes", (R.sweep && R.sweep.axes || []).map(function (a) { return a.written + " (" + a.values.length + ")"; }).join(" × ")],
      ["continuation", R.sweep && R.sweep.continuation]
    ]));
    document.getElementById("subtitle").textContent = R.points + " points, " + (R.sweep && R.sweep.axes || []).map(function (a) { return a.written; }).join(" × ") + ", " + R.backend;
    document.getElementById("ver").textContent = D.report_version + (D.commit ? " (" + D.commit + ")" : "");
  }
  function warnList() {
    var ul = document.getElementById("warn-list");
    if (!D.warnings.length) { ul.appendChild(el("li", null, "None: every point converged and the plan raised no warning.")); return; }
    D.warnings.forEach(function (w) { ul.appendChild(el("li", { "class": w[0] }, w[1])); });
  }
  function pairs() {
    var host = document.getElementById("pairs"), P = D.run.pairs || [];
    host.appendChild(el("h3", null, "Pairs: stiffness summary"));
    var t = el("table"), hr = el("tr");
    ["pair", "inputs", "k_m [N/µm]", "m_e [kg]", "f_n [Hz]", "contact ratio", "backlash [µm]", "table"].forEach(function (h) { hr.appendChild(el("th", null, h)); });
    t.appendChild(hr);
    P.forEach(function (p, i) {
      var tr = el("tr");
      [i, (p.inputs || []).join(", ") || "(the file's pair)", p.mean_mesh_stiffness_n_per_um, p.equivalent_mass_kg, p.natural_frequency_hz, p.contact_ratio, p.geometric_backlash_um, p.table].forEach(function (v) {
        tr.appendChild(el("td", { "class": typeof v === "number" ? "num" : "" }, typeof v === "number" ? fmt(v) : v));
      });
      t.appendChild(tr);
    });
    host.appendChild(t);
    var withModes = P.filter(function (p) { return p.modes && p.modes.length; });
    if (withModes.length) {
      host.appendChild(el("h3", null, "[system] modes"));
      var mt = el("table", { id: "modes" }), mh = el("tr");
      ["pair", "mode", "f [Hz]", "mesh energy fraction"].forEach(function (h) { mh.appendChild(el("th", null, h)); });
      mt.appendChild(mh);
      P.forEach(function (p, i) {
        (p.modes || []).forEach(function (m, k) {
          var tr = el("tr");
          [i, k + 1, m.frequency_hz, m.mesh_energy_fraction].forEach(function (v) { tr.appendChild(el("td", { "class": "num" }, fmt(v))); });
          mt.appendChild(tr);
        });
      });
      host.appendChild(mt);
    }
    host.appendChild(el("h3", null, "Base case: pair geometry (stiffness --json)"));
    var g = D.pair || {};
    if (g.error) { host.appendChild(el("p", { "class": "muted" }, "Not resolved: " + g.error)); return; }
    host.appendChild(kv(Object.keys(g).map(function (k) {
      var v = g[k];
      return [k, Array.isArray(v) ? v.map(fmt).join(", ") : (v && typeof v === "object") ? Object.keys(v).map(function (q) { return q + " " + fmt(v[q]); }).join(", ") : v];
    })));
  }

  provenance();
  warnList();
  var host = document.getElementById("map-list");
  if (!M.maps.length) host.appendChild(el("p", { "class": "muted" }, "This run draws no maps."));
  M.maps.forEach(function (m, i) { drawMap(host, i); });
  worst();
  pairs();
  window.gearsweepReport = { rows: N, maps: M.maps.length, renderMs: performance.now() };
  document.body.dataset.ready = "1";
})();
