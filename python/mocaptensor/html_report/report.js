// mocaptensor HTML report: the page's behaviour, with no library.
// The data is the JSON document of python/mocaptensor/html_report/report.py in #mct-data; its
// figures are encoded as python/mocaptensor/html_report/figures.py describes (int16 x y z per
// point and frame, little-endian, base64; value = int16 * scale; Y up; on the floor).
"use strict";

(function () {
  const doc = JSON.parse(document.getElementById("mct-data").textContent);
  const figures = doc.figures;
  const SIDE_COLOURS = { "-1": "#2563eb", "0": "#334155", "1": "#ea580c" };
  const DEFAULT_CAMERA = { yaw: -0.6, pitch: 0.28, zoom: 1.0 };

  // ------------------------------------------------------------------ small DOM helpers
  function el(tag, attrs, text) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "class") node.className = v;
      else node.setAttribute(k, v);
    }
    if (text !== undefined && text !== null) node.textContent = String(text);
    return node;
  }
  const $ = (id) => document.getElementById(id);
  const pct = (x) => (100 * x).toFixed(1) + "%";
  function num(x) {
    if (x === null || x === undefined) return "–";
    const a = Math.abs(x);
    return a !== 0 && (a < 1e-3 || a >= 1e4) ? x.toExponential(2) : x.toPrecision(3);
  }

  // ------------------------------------------------------------------ figures: decoding
  function decode(fig) {
    if (fig.pts) return fig;
    const bin = atob(fig.data);
    const view = new DataView(new ArrayBuffer(bin.length));
    for (let i = 0; i < bin.length; i++) view.setUint8(i, bin.charCodeAt(i));
    const n = bin.length / 2;
    const pts = new Float32Array(n);
    for (let i = 0; i < n; i++) pts[i] = view.getInt16(2 * i, true) * fig.scale;
    fig.pts = pts;
    fig.box = bounds(fig, false);
    fig.boxInPlace = bounds(fig, true);
    return fig;
  }

  // min/max of x and z and the largest y over the clip (optionally relative to the root)
  function bounds(fig, inPlace) {
    const b = { x0: Infinity, x1: -Infinity, z0: Infinity, z1: -Infinity, y1: 0 };
    const P = fig.points;
    for (let f = 0; f < fig.frames; f++) {
      const base = 3 * P * f;
      const rx = inPlace ? fig.pts[base + 3 * fig.root] : 0;
      const rz = inPlace ? fig.pts[base + 3 * fig.root + 2] : 0;
      for (let p = 0; p < P; p++) {
        const x = fig.pts[base + 3 * p] - rx, y = fig.pts[base + 3 * p + 1];
        const z = fig.pts[base + 3 * p + 2] - rz;
        if (x < b.x0) b.x0 = x;
        if (x > b.x1) b.x1 = x;
        if (z < b.z0) b.z0 = z;
        if (z > b.z1) b.z1 = z;
        if (y > b.y1) b.y1 = y;
      }
    }
    b.cx = (b.x0 + b.x1) / 2;
    b.cy = b.y1 / 2;
    b.cz = (b.z0 + b.z1) / 2;
    b.radius = 0.5 * Math.hypot(b.x1 - b.x0, b.y1, b.z1 - b.z0) || 1;
    return b;
  }

  // ------------------------------------------------------------------ the viewer
  const viewer = {
    panels: [],          // {fig, canvas, sub}
    camera: Object.assign({}, DEFAULT_CAMERA),
    phase: 0,            // 0..1 through every clip (time-normalized)
    playing: true,
    speed: 1,
    follow: true,        // the camera follows each figure's root (else it frames the whole clip)
    last: null,
  };

  function duration() {
    const first = viewer.panels.find((p) => p.fig);
    if (!first) return 1;
    return Math.max((first.fig.frames - 1) / first.fig.fps, 0.2);
  }

  function frameOf(fig) {
    return Math.min(fig.frames - 1, Math.round(viewer.phase * (fig.frames - 1)));
  }

  // camera: yaw about the vertical, pitch above the floor; perspective from 4 radii away
  function projector(canvas, centre, radius) {
    const w = canvas.width, h = canvas.height;
    const cy = Math.cos(viewer.camera.yaw), sy = Math.sin(viewer.camera.yaw);
    const cp = Math.cos(viewer.camera.pitch), sp = Math.sin(viewer.camera.pitch);
    const s = viewer.camera.zoom * Math.min(w, h) / (2.3 * radius);
    const dist = 4 * radius;
    return function (x, y, z) {
      x -= centre[0]; y -= centre[1]; z -= centre[2];
      const x1 = cy * x + sy * z, z1 = -sy * x + cy * z;
      const y2 = cp * y - sp * z1, z2 = sp * y + cp * z1;
      const k = dist / Math.max(dist - z2, 1e-6 * dist);
      return [w / 2 + s * k * x1, h / 2 - s * k * y2, z2];
    };
  }

  function niceStep(x) {
    const p = Math.pow(10, Math.floor(Math.log10(x)));
    const m = x / p;
    return (m < 2 ? 1 : m < 5 ? 2 : 5) * p;
  }

  function drawPanel(panel, radius) {
    const canvas = panel.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    const ctx = canvas.getContext("2d");
    ctx.clearRect(0, 0, w, h);
    const fig = panel.fig;
    const f = frameOf(fig);
    const P = fig.points, base = 3 * P * f;
    let centre, x0, x1, z0, z1;
    if (viewer.follow) {  // centred on the figure's own extent around its root in this frame
      const b = fig.boxInPlace;
      const rx = fig.pts[base + 3 * fig.root], rz = fig.pts[base + 3 * fig.root + 2];
      centre = [rx + b.cx, b.cy, rz + b.cz];
      [x0, x1] = [centre[0] - radius, centre[0] + radius];
      [z0, z1] = [centre[2] - radius, centre[2] + radius];
    } else {  // the whole clip's travel
      const b = fig.box;
      centre = [b.cx, b.cy, b.cz];
      [x0, x1, z0, z1] = [b.x0, b.x1, b.z0, b.z1];
    }
    const project = projector(canvas, centre, radius);

    // floor grid, fixed in the world (it slides under a figure that the camera follows)
    const step = niceStep(radius / 3);
    const gx0 = Math.floor((x0 - step) / step) * step, gx1 = Math.ceil((x1 + step) / step) * step;
    const gz0 = Math.floor((z0 - step) / step) * step, gz1 = Math.ceil((z1 + step) / step) * step;
    ctx.strokeStyle = "#e3e6ec";
    ctx.lineWidth = dpr;
    ctx.beginPath();
    for (let x = gx0; x <= gx1 + 1e-9; x += step) {
      const a = project(x, 0, gz0), b = project(x, 0, gz1);
      ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
    }
    for (let z = gz0; z <= gz1 + 1e-9; z += step) {
      const a = project(gx0, 0, z), b = project(gx1, 0, z);
      ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
    }
    ctx.stroke();

    const screen = [], shadow = [];
    for (let p = 0; p < P; p++) {
      const x = fig.pts[base + 3 * p], y = fig.pts[base + 3 * p + 1], z = fig.pts[base + 3 * p + 2];
      screen.push(project(x, y, z));
      shadow.push(project(x, 0, z));
    }
    const segs = fig.segments;
    ctx.lineCap = "round";
    ctx.strokeStyle = "rgba(60, 70, 90, 0.18)";
    ctx.lineWidth = 3 * dpr;
    ctx.beginPath();
    for (let k = 0; k < segs.length; k += 2) {
      ctx.moveTo(shadow[segs[k]][0], shadow[segs[k]][1]);
      ctx.lineTo(shadow[segs[k + 1]][0], shadow[segs[k + 1]][1]);
    }
    ctx.stroke();
    // bones, farthest first
    const order = [];
    for (let k = 0; k < segs.length; k += 2) order.push(k);
    order.sort((a, b) => (screen[segs[a]][2] + screen[segs[a + 1]][2]) -
                         (screen[segs[b]][2] + screen[segs[b + 1]][2]));
    ctx.lineWidth = 3 * dpr;
    for (const k of order) {
      const a = screen[segs[k]], b = screen[segs[k + 1]];
      ctx.strokeStyle = SIDE_COLOURS[String(fig.sides[k / 2])];
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
    }
    ctx.fillStyle = "#111827";
    for (const q of screen) {
      ctx.beginPath(); ctx.arc(q[0], q[1], 2 * dpr, 0, 2 * Math.PI); ctx.fill();
    }
    canvas.dataset.frame = String(f);
    const seconds = (f / fig.fps).toFixed(2);
    panel.sub.textContent = `frame ${f + 1}/${fig.frames} · ${seconds} s · ${fig.name}`;
  }

  function drawAll() {
    const shown = viewer.panels.filter((p) => p.fig);
    let radius = 0;
    for (const p of shown) {
      radius = Math.max(radius, (viewer.follow ? p.fig.boxInPlace : p.fig.box).radius);
    }
    for (const p of shown) drawPanel(p, radius || 1);
    $("frame").value = String(Math.round(1000 * viewer.phase));
  }

  function tick(now) {
    if (viewer.last === null) viewer.last = now;
    const dt = (now - viewer.last) / 1000;
    viewer.last = now;
    if (viewer.playing && viewer.panels.length) {
      viewer.phase = (viewer.phase + dt * viewer.speed / duration()) % 1;
      drawAll();
    }
    window.requestAnimationFrame(tick);
  }

  // panels: [{title, fig index or null, note}]
  function showPanels(specs) {
    const box = $("panels");
    box.textContent = "";
    viewer.panels = [];
    for (const spec of specs) {
      const div = el("div", { class: "panel" });
      div.appendChild(el("h3", { title: spec.title }, spec.title));
      const sub = el("p", { class: "sub" });
      div.appendChild(sub);
      if (spec.fig === null || spec.fig === undefined) {
        div.classList.add("empty");
        div.appendChild(el("div", { class: "note" }, spec.note || "nothing to show"));
        box.appendChild(div);
        continue;
      }
      const canvas = el("canvas", { "aria-label": spec.title });
      div.appendChild(canvas);
      box.appendChild(div);
      orbit(canvas);
      viewer.panels.push({ fig: decode(figures[spec.fig]), canvas: canvas, sub: sub });
    }
    drawAll();
  }

  function orbit(canvas) {
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      viewer.camera.yaw -= (e.clientX - drag.x) * 0.01;
      const pitch = viewer.camera.pitch + (e.clientY - drag.y) * 0.01;
      viewer.camera.pitch = Math.max(-0.2, Math.min(1.5, pitch));
      drag = { x: e.clientX, y: e.clientY };
      drawAll();
    });
    const stop = () => { drag = null; };
    canvas.addEventListener("pointerup", stop);
    canvas.addEventListener("pointercancel", stop);
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      const zoom = viewer.camera.zoom * Math.exp(-e.deltaY * 0.001);
      viewer.camera.zoom = Math.max(0.3, Math.min(6, zoom));
      drawAll();
    }, { passive: false });
  }

  function controls() {
    const play = $("play");
    play.addEventListener("click", () => {
      viewer.playing = !viewer.playing;
      play.textContent = viewer.playing ? "Pause" : "Play";
    });
    $("frame").addEventListener("input", (e) => {
      viewer.phase = Number(e.target.value) / 1000;
      drawAll();
    });
    $("speed").addEventListener("change", (e) => { viewer.speed = Number(e.target.value); });
    $("follow").addEventListener("change", (e) => { viewer.follow = e.target.checked; drawAll(); });
    $("reset-view").addEventListener("click", () => {
      viewer.camera = Object.assign({}, DEFAULT_CAMERA);
      drawAll();
    });
    window.addEventListener("resize", drawAll);
  }

  // ------------------------------------------------------------------ evaluation page
  const state = { selected: -1, filter: null, mistakesOnly: false, sortKey: null, sortUp: true };

  function summary() {
    const s = doc.summary;
    const shape = `${s.subjects} subjects × ${s.actions} actions, T = ${s.feature_length}`;
    const ci = `95% CI ${pct(s.interval[0])}–${pct(s.interval[1])}, Wilson`;
    const rows = [
      ["corpus", `${s.corpus || "(unnamed)"}: ${shape}`],
      ["method", s.method || "(not given)"],
      ["features", s.features],
      ["accuracy", `${pct(s.accuracy)} (${s.correct}/${s.queries} queries; ${ci})`],
      ["chance", pct(s.chance)],
      ["command", s.command || "(not given)"],
    ];
    const dl = $("summary");
    for (const [k, v] of rows) {
      dl.appendChild(el("dt", {}, k));
      dl.appendChild(el("dd", k === "accuracy" ? { class: "big" } : {}, v));
    }
    $("settings").textContent = JSON.stringify(doc.settings, null, 2);
    if (!doc.settings || !Object.keys(doc.settings).length) $("settings-box").hidden = true;
  }

  function confusion() {
    const table = $("confusion");
    const head = el("tr");
    head.appendChild(el("th", {}, "true \\ recognized"));
    for (const c of doc.classes) head.appendChild(el("th", { class: "col", title: c }, c));
    table.appendChild(el("thead")).appendChild(head);
    const body = table.appendChild(el("tbody"));
    doc.confusion.forEach((row, i) => {
      const tr = el("tr");
      tr.appendChild(el("th", {}, doc.classes[i]));
      const total = row.reduce((a, b) => a + b, 0) || 1;
      row.forEach((n, j) => {
        const td = el("td", { class: "cell" + (n ? "" : " zero"), "data-true": i, "data-pred": j,
          title: `${n} take(s) of ${doc.classes[i]} recognized as ${doc.classes[j]}` }, n);
        if (n) {
          const a = (0.15 + 0.85 * n / total).toFixed(3);
          td.style.background = i === j ? `rgba(21, 128, 61, ${a})` : `rgba(185, 28, 28, ${a})`;
          if (n / total > 0.55) td.style.color = "#fff";
          td.addEventListener("click", () => cellClicked(i, j));
        }
        tr.appendChild(td);
      });
      body.appendChild(tr);
    });
  }

  function recall() {
    const table = $("recall");
    table.appendChild(el("thead")).appendChild(el("tr")).append(
      el("th", {}, "action"), el("th", {}, "recall"), el("th", {}, ""));
    const body = table.appendChild(el("tbody"));
    doc.recall.forEach((r, i) => {
      const tr = el("tr");
      const bar = el("td", { class: "bar" });
      const fill = bar.appendChild(el("div", { class: "fill" }));
      fill.style.width = (100 * r).toFixed(1) + "%";
      tr.append(el("td", {}, doc.classes[i]), el("td", { class: "num" }, pct(r)), bar);
      body.appendChild(tr);
    });
  }

  const COLUMNS = [
    ["#", (t, k) => k], ["subject", (t) => t.subject], ["true", (t) => t.true],
    ["recognized", (t) => t.predicted], ["", (t) => (t.true === t.predicted ? 1 : 0)],
    ["matched person", (t) => t.nearest], ["margin", (t) => t.margin], ["file", (t) => t.file],
  ];

  function takesTable() {
    const table = $("takes");
    const head = el("tr");
    COLUMNS.forEach(([name], c) => {
      const th = el("th", { title: name === "margin"
        ? "best score of any other action minus the true action's score (smallest is best): " +
          "> 0 recognized, < 0 not"
        : "click to sort" }, name);
      th.addEventListener("click", () => {
        state.sortUp = state.sortKey === c ? !state.sortUp : true;
        state.sortKey = c;
        fillTakes();
      });
      head.appendChild(th);
    });
    table.appendChild(el("thead")).appendChild(head);
    table.appendChild(el("tbody"));
    fillTakes();
  }

  function visibleTakes() {
    const ci = (name) => doc.classes.indexOf(name);
    let ks = doc.takes.map((t, k) => k);
    if (state.filter) {
      ks = ks.filter((k) => ci(doc.takes[k].true) === state.filter[0] &&
                            ci(doc.takes[k].predicted) === state.filter[1]);
    }
    if (state.mistakesOnly) ks = ks.filter((k) => doc.takes[k].true !== doc.takes[k].predicted);
    if (state.sortKey !== null) {
      const key = COLUMNS[state.sortKey][1];
      const sign = state.sortUp ? 1 : -1;
      ks.sort((a, b) => {
        const x = key(doc.takes[a], a), y = key(doc.takes[b], b);
        if (x === y) return a - b;
        if (x === null || x === undefined) return 1;
        if (y === null || y === undefined) return -1;
        return (x < y ? -1 : 1) * sign;
      });
    }
    return ks;
  }

  function fillTakes() {
    const body = $("takes").tBodies[0];
    body.textContent = "";
    const ks = visibleTakes();
    for (const k of ks) {
      const t = doc.takes[k];
      const ok = t.true === t.predicted;
      const cls = (ok ? "right" : "wrong") + (k === state.selected ? " selected" : "");
      const tr = el("tr", { class: cls,
        "data-take": k, "data-true": t.true, "data-predicted": t.predicted });
      tr.append(el("td", { class: "num" }, k), el("td", {}, t.subject), el("td", {}, t.true),
        el("td", {}, t.predicted), el("td", { class: "verdict" }, ok ? "✓" : "✗"),
        el("td", {}, t.nearest === null ? "–" : t.nearest),
        el("td", { class: "num" }, num(t.margin)),
        el("td", {}, t.file));
      tr.addEventListener("click", () => select(k));
      body.appendChild(tr);
    }
    const f = state.filter;
    $("filter-text").textContent = f
      ? `${ks.length} take(s) of ${doc.classes[f[0]]} recognized as ${doc.classes[f[1]]}.`
      : `${ks.length} of ${doc.takes.length} takes. Click a take to see it.`;
    $("show-all").hidden = !f;
    for (const td of document.querySelectorAll("#confusion td.cell")) {
      const on = !!f && Number(td.dataset.true) === f[0] && Number(td.dataset.pred) === f[1];
      td.classList.toggle("on", on);
    }
  }

  function cellClicked(i, j) {
    const same = state.filter && state.filter[0] === i && state.filter[1] === j;
    state.filter = same ? null : [i, j];
    fillTakes();
    const ks = visibleTakes();
    if (!same && ks.length) select(ks[0]);
  }

  function select(k) {
    state.selected = k;
    const t = doc.takes[k];
    const ok = t.true === t.predicted;
    const verdict = ok ? "(right)" : "(wrong)";
    $("figures-title").textContent =
      `Take ${k}: ${t.subject} ${t.true}, recognized as ${t.predicted} ${verdict}`;
    const specs = [{ title: `query: ${t.subject} ${t.true} (held out)`, fig: t.query }];
    if (t.match === null) {
      const note = `method ${doc.summary.method} matches the class mean of ${t.predicted}: ` +
        "no one person's cell to show";
      specs.push({ title: `matched: ${t.predicted}`, fig: null, note: note });
      specs.push({ title: `true action: ${t.true}`, fig: null, note: note });
    } else {
      const mark = ok ? "✓" : "✗", same = ok ? " (the matched one)" : "";
      specs.push({ title: `matched cell: ${t.nearest} ${t.predicted} ${mark}`, fig: t.match });
      specs.push({ title: `true action's cell: ${t.nearest} ${t.true}${same}`, fig: t.truecell });
    }
    showPanels(specs);
    for (const tr of $("takes").tBodies[0].rows) {
      tr.classList.toggle("selected", Number(tr.dataset.take) === k);
    }
  }

  function evaluationPage() {
    summary();
    confusion();
    recall();
    takesTable();
    $("show-all").addEventListener("click", () => { state.filter = null; fillTakes(); });
    $("mistakes").addEventListener("change", (e) => {
      state.mistakesOnly = e.target.checked;
      fillTakes();
    });
    const wanted = /take=(\d+)/.exec(window.location.hash);
    let k = wanted ? Number(wanted[1]) : doc.takes.findIndex((t) => t.true !== t.predicted);
    if (!(k >= 0 && k < doc.takes.length)) k = 0;
    if (doc.takes.length) select(k);
  }

  // ------------------------------------------------------------------ view page
  function viewPage() {
    document.body.classList.add("view");
    $("takes-title").textContent = "Motions";
    const checked = figures.map((f, k) => k < 3);
    const order = [0, 1, 2].filter((k) => k < figures.length);  // checked, oldest first
    const table = $("takes");
    table.appendChild(el("thead")).appendChild(el("tr")).append(
      el("th", {}, "show"), el("th", {}, "#"), el("th", {}, "file"), el("th", {}, "frames"),
      el("th", {}, "fps"), el("th", {}, "seconds"));
    const body = table.appendChild(el("tbody"));
    const boxes = [];
    function update() {
      boxes.forEach((b, k) => { b.checked = checked[k]; });
      showPanels(order.map((k) => ({ title: figures[k].name, fig: k })));
    }
    figures.forEach((f, k) => {
      const box = el("input", { type: "checkbox", "aria-label": "show " + f.name });
      boxes.push(box);
      const tr = el("tr", { "data-take": k });
      const cell = el("td");
      cell.appendChild(box);
      const seconds = ((f.frames - 1) / f.fps).toFixed(2);
      tr.append(cell, el("td", { class: "num" }, k), el("td", {}, f.name),
        el("td", { class: "num" }, f.frames), el("td", { class: "num" }, f.fps.toFixed(1)),
        el("td", { class: "num" }, seconds));
      tr.addEventListener("click", () => {
        checked[k] = !checked[k];
        const at = order.indexOf(k);
        if (at >= 0) order.splice(at, 1);
        if (checked[k]) order.push(k);
        while (order.length > 3) checked[order.shift()] = false;
        update();
      });
      body.appendChild(tr);
    });
    $("filter-text").textContent = "Click a motion to show or hide it (three at most).";
    $("figures-title").textContent = "Stick figures";
    update();
  }

  // ------------------------------------------------------------------ start
  $("command").textContent = doc.summary.command || "";
  $("footer").textContent = `${figures.length} motion(s); joint positions by forward kinematics, ` +
    "heading-aligned, downsampled, int16-quantized. Written by mocaptensor.";
  controls();
  if (doc.kind === "view") viewPage(); else evaluationPage();
  document.body.dataset.ready = "1";
  window.requestAnimationFrame(tick);
})();
