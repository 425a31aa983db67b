// drivesweep explore.html: parallel coordinates, brushes, a linked scatter plot and the
// selected rows of a sweep dataset, on two canvases and a table, with no library and no
// network. The data is the JSON of <script id="data">: every column a base64 little-endian
// Float64Array (point_id too), the status as one byte per row indexing `status_levels`.
//
// The page's one entry point for scripts and tests, which its own mouse brushes call too:
//   drivesweepExplore.brush(column, lo, hi)  keep the rows with lo <= value <= hi (AND with
//                                            the other brushes); lo/hi null clears it
//   drivesweepExplore.clear()                clears every brush
//   drivesweepExplore.setStatus(level, on)   shows or hides the rows of one status
//   drivesweepExplore.scatter(x, y)          the scatter plot's columns
//   drivesweepExplore.selectedIds()          point_id of every selected row, ascending
//   drivesweepExplore.brushes()              {column: [lo, hi]} of the brushes in force
//   drivesweepExplore.timings                {render_ms, brush_ms}: the last measured times
"use strict";
(function () {
  const T0 = performance.now();
  const D = JSON.parse(document.getElementById("data").textContent);
  const f64 = (b64) => {
    const s = atob(b64);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return new Float64Array(u.buffer);
  };
  const u8 = (b64) => {
    const s = atob(b64);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u;
  };
  const N = D.rows;
  const ids = f64(D.point_id);
  const status = u8(D.status);
  const levels = D.status_levels;
  const cols = D.columns.map((c) => {
    const v = f64(c.values);
    let lo = Infinity, hi = -Infinity;
    for (let i = 0; i < N; i++) {
      const x = v[i];
      if (x < lo) lo = x;
      if (x > hi) hi = x;
    }
    if (!(lo <= hi)) { lo = 0; hi = 1; }
    if (lo === hi) { lo -= 0.5; hi += 0.5; }
    return { name: c.name, unit: c.unit, kind: c.kind, label: c.label, v: v, lo: lo, hi: hi };
  });
  const byName = new Map(cols.map((c, k) => [c.name, k]));
  const best = new Uint8Array(N);
  const bestRank = new Map(D.best.map((id, r) => [id, r + 1]));
  for (let i = 0; i < N; i++) if (bestRank.has(ids[i])) best[i] = 1;
  const brushes = new Map(); // column index -> [lo, hi]
  const statusOn = new Uint8Array(levels.length).fill(1);
  const sel = new Uint8Array(N);
  let nSel = 0;
  let sortCol = -1, sortDir = 1; // -1: point_id; -2: status
  const TABLE_CAP = D.table_cap;

  // ------------------------------------------------------------------ selection
  function select() {
    const bs = [...brushes.entries()].map(([k, r]) => [cols[k].v, r[0], r[1]]);
    nSel = 0;
    for (let i = 0; i < N; i++) {
      let ok = statusOn[status[i]] === 1;
      for (let b = 0; ok && b < bs.length; b++) {
        const x = bs[b][0][i];
        ok = x >= bs[b][1] && x <= bs[b][2];
      }
      sel[i] = ok ? 1 : 0;
      nSel += sel[i];
    }
  }

  // ------------------------------------------------------------------ parallel coordinates
  const pc = document.getElementById("pc");
  const pctx = pc.getContext("2d");
  const PAD = { l: 70, r: 70, t: 58, b: 30 };
  const axisX = (k) => PAD.l + (k * (pc.width - PAD.l - PAD.r)) / Math.max(1, cols.length - 1);
  const axisY = (c, x) => PAD.t + (1 - (x - c.lo) / (c.hi - c.lo)) * (pc.height - PAD.t - PAD.b);
  const valueAt = (c, y) => c.lo + (1 - (y - PAD.t) / (pc.height - PAD.t - PAD.b)) * (c.hi - c.lo);
  let background = null; // every row in grey, drawn once

  function polylines(ctx, keep, style, width) {
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    ctx.beginPath();
    let n = 0;
    for (let i = 0; i < N; i++) {
      if (!keep(i)) continue;
      let pen = false;
      for (let k = 0; k < cols.length; k++) {
        const x = cols[k].v[i];
        if (!Number.isFinite(x)) { pen = false; continue; }
        const px = axisX(k), py = axisY(cols[k], x);
        if (pen) ctx.lineTo(px, py); else ctx.moveTo(px, py);
        pen = true;
      }
      if (++n % 2000 === 0) { ctx.stroke(); ctx.beginPath(); }
    }
    ctx.stroke();
  }

  function fmt(x) {
    if (!Number.isFinite(x)) return "—";
    const a = Math.abs(x);
    if (x === 0) return "0";
    if (a >= 1e5 || a < 1e-3) return x.toExponential(3).replace(/\.?0+e/, "e");
    return String(Number(x.toPrecision(4)));
  }

  function drawAxes(ctx) {
    ctx.fillStyle = "#000";
    ctx.strokeStyle = "#333";
    ctx.lineWidth = 1;
    ctx.font = "11px sans-serif";
    ctx.textAlign = "center";
    cols.forEach((c, k) => {
      const x = axisX(k);
      ctx.beginPath();
      ctx.moveTo(x, PAD.t);
      ctx.lineTo(x, pc.height - PAD.b);
      ctx.stroke();
      // name over unit, alternating rows so that neighbours do not overlap
      const y0 = k % 2 === 0 ? 14 : 32;
      ctx.fillText(c.name, x, y0);
      ctx.fillText(c.unit && c.unit !== "-" ? "[" + c.unit + "]" : "[-]", x, y0 + 12);
      ctx.fillText(fmt(c.hi), x, PAD.t - 4);
      ctx.fillText(fmt(c.lo), x, pc.height - PAD.b + 14);
      const b = brushes.get(k);
      if (b) {
        const ya = axisY(c, Math.min(b[1], c.hi)), yb = axisY(c, Math.max(b[0], c.lo));
        ctx.fillStyle = "rgba(255,165,0,0.35)";
        ctx.fillRect(x - 7, ya, 14, Math.max(2, yb - ya));
        ctx.strokeRect(x - 7, ya, 14, Math.max(2, yb - ya));
        ctx.fillStyle = "#000";
      }
    });
  }

  function drawPC() {
    if (!background) {
      background = document.createElement("canvas");
      background.width = pc.width;
      background.height = pc.height;
      const b = background.getContext("2d");
      b.fillStyle = "#fff";
      b.fillRect(0, 0, pc.width, pc.height);
      polylines(b, () => true, "rgba(160,160,160,0.12)", 1);
    }
    pctx.drawImage(background, 0, 0);
    const alpha = Math.min(0.8, Math.max(0.05, 400 / Math.max(1, nSel)));
    polylines(pctx, (i) => sel[i] === 1, "rgba(31,119,180," + alpha + ")", 1);
    // the best designs always, selected or not, on top
    polylines(pctx, (i) => best[i] === 1, "rgba(214,39,40,0.95)", 2.5);
    drawAxes(pctx);
  }

  let drag = null;
  pc.addEventListener("mousedown", (e) => {
    const r = pc.getBoundingClientRect();
    const mx = ((e.clientX - r.left) * pc.width) / r.width;
    const my = ((e.clientY - r.top) * pc.height) / r.height;
    let k = -1;
    cols.forEach((c, j) => { if (Math.abs(axisX(j) - mx) < 12) k = j; });
    if (k < 0) return;
    drag = { k: k, y0: my, moved: false };
  });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const r = pc.getBoundingClientRect();
    const my = ((e.clientY - r.top) * pc.height) / r.height;
    if (Math.abs(my - drag.y0) < 3) return;
    drag.moved = true;
    const c = cols[drag.k];
    const a = valueAt(c, drag.y0), b = valueAt(c, my);
    api.brush(c.name, Math.min(a, b), Math.max(a, b));
  });
  window.addEventListener("mouseup", () => {
    if (drag && !drag.moved) api.brush(cols[drag.k].name, null, null);
    drag = null;
  });

  // ------------------------------------------------------------------ scatter plot
  const sc = document.getElementById("sc");
  const sctx = sc.getContext("2d");
  const sx = document.getElementById("sx"), sy = document.getElementById("sy");
  cols.forEach((c, k) => {
    for (const s of [sx, sy]) {
      const o = document.createElement("option");
      o.value = c.name;
      o.textContent = c.label;
      s.appendChild(o);
    }
  });
  sx.value = cols[0].name;
  const firstMeasure = cols.find((c) => c.kind === "measure");
  sy.value = (firstMeasure || cols[cols.length - 1]).name;
  sx.onchange = sy.onchange = () => drawScatter();

  function drawScatter() {
    const cx = cols[byName.get(sx.value)], cy = cols[byName.get(sy.value)];
    const L = 70, R = 15, T = 15, B = 45;
    const W = sc.width - L - R, H = sc.height - T - B;
    const px = (x) => L + ((x - cx.lo) / (cx.hi - cx.lo)) * W;
    const py = (y) => T + (1 - (y - cy.lo) / (cy.hi - cy.lo)) * H;
    sctx.fillStyle = "#fff";
    sctx.fillRect(0, 0, sc.width, sc.height);
    const dots = (keep, style, s) => {
      sctx.fillStyle = style;
      for (let i = 0; i < N; i++) {
        if (!keep(i)) continue;
        const x = cx.v[i], y = cy.v[i];
        if (Number.isFinite(x) && Number.isFinite(y)) sctx.fillRect(px(x) - s / 2, py(y) - s / 2, s, s);
      }
    };
    dots((i) => sel[i] === 0, "rgba(170,170,170,0.5)", 2);
    dots((i) => sel[i] === 1, "rgba(31,119,180,0.8)", 3);
    dots((i) => best[i] === 1, "rgba(214,39,40,1)", 7);
    sctx.strokeStyle = "#333";
    sctx.strokeRect(L, T, W, H);
    sctx.fillStyle = "#000";
    sctx.font = "12px sans-serif";
    sctx.textAlign = "center";
    sctx.fillText(cx.label, L + W / 2, sc.height - 8);
    sctx.fillText(fmt(cx.lo), L, T + H + 14);
    sctx.fillText(fmt(cx.hi), L + W, T + H + 14);
    sctx.save();
    sctx.translate(14, T + H / 2);
    sctx.rotate(-Math.PI / 2);
    sctx.fillText(cy.label, 0, 0);
    sctx.restore();
    sctx.textAlign = "right";
    sctx.fillText(fmt(cy.hi), L - 4, T + 10);
    sctx.fillText(fmt(cy.lo), L - 4, T + H);
  }

  // ------------------------------------------------------------------ table of selected rows
  const table = document.getElementById("rows");
  const count = document.getElementById("count");
  function cellValue(i, k) {
    if (k === -1) return ids[i];
    if (k === -2) return status[i];
    return cols[k].v[i];
  }
  function drawTable() {
    const idx = [];
    for (let i = 0; i < N; i++) if (sel[i]) idx.push(i);
    if (sortCol !== null) {
      const k = sortCol;
      idx.sort((a, b) => {
        const x = cellValue(a, k), y = cellValue(b, k);
        const nx = Number.isNaN(x), ny = Number.isNaN(y);
        if (nx || ny) return nx - ny;
        return (x - y) * sortDir || ids[a] - ids[b];
      });
    }
    const shown = idx.slice(0, TABLE_CAP);
    count.textContent = nSel + " of " + N + " rows selected" +
      (nSel > TABLE_CAP ? " (the first " + TABLE_CAP + " shown)" : "");
    const head = [["point_id", -1], ["status", -2]].concat(cols.map((c, k) => [c.label, k]));
    let h = "<thead><tr>";
    for (const [name, k] of head) {
      const mark = k === sortCol ? (sortDir > 0 ? " ▲" : " ▼") : "";
      h += '<th data-k="' + k + '">' + esc(name) + mark + "</th>";
    }
    h += "</tr></thead><tbody>";
    for (const i of shown) {
      h += best[i] ? '<tr class="best" title="best design, rank ' + bestRank.get(ids[i]) + '">' : "<tr>";
      h += "<td>" + ids[i] + "</td><td>" + esc(levels[status[i]]) + "</td>";
      for (const c of cols) h += "<td>" + fmt(c.v[i]) + "</td>";
      h += "</tr>";
    }
    table.innerHTML = h + "</tbody>";
  }
  table.addEventListener("click", (e) => {
    const th = e.target.closest("th");
    if (!th) return;
    const k = Number(th.dataset.k);
    sortDir = k === sortCol ? -sortDir : 1;
    sortCol = k;
    drawTable();
  });
  function esc(s) {
    return String(s).replace(/[&<>"']/g, (c) => "&#" + c.charCodeAt(0) + ";");
  }

  // ------------------------------------------------------------------ status filters
  const filters = document.getElementById("status");
  const counts = new Array(levels.length).fill(0);
  for (let i = 0; i < N; i++) counts[status[i]]++;
  levels.forEach((s, j) => {
    const l = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.checked = true;
    box.dataset.status = s;
    box.onchange = () => api.setStatus(s, box.checked);
    l.appendChild(box);
    l.appendChild(document.createTextNode(" " + s + " (" + counts[j] + ") "));
    filters.appendChild(l);
  });

  function update() {
    select();
    drawPC();
    drawScatter();
    drawTable();
  }

  const api = {
    columns: cols.map((c) => c.name),
    rows: N,
    timings: {},
    brush(column, lo, hi) {
      const k = byName.get(column);
      if (k === undefined) throw new Error("no column " + column + "; columns: " + api.columns.join(", "));
      const t = performance.now();
      if (lo === null || hi === null || lo === undefined || hi === undefined) brushes.delete(k);
      else brushes.set(k, [Number(lo), Number(hi)]);
      update();
      api.timings.brush_ms = performance.now() - t;
      return nSel;
    },
    clear() {
      brushes.clear();
      update();
    },
    setStatus(level, on) {
      const j = levels.indexOf(level);
      if (j < 0) throw new Error("no status " + level);
      statusOn[j] = on ? 1 : 0;
      const box = filters.querySelector('input[data-status="' + level + '"]');
      if (box) box.checked = !!on;
      update();
      return nSel;
    },
    scatter(x, y) {
      if (!byName.has(x) || !byName.has(y)) throw new Error("no such column");
      sx.value = x;
      sy.value = y;
      drawScatter();
    },
    brushes() {
      const out = {};
      for (const [k, r] of brushes) out[cols[k].name] = r.slice();
      return out;
    },
    selectedIds() {
      const out = [];
      for (let i = 0; i < N; i++) if (sel[i]) out.push(ids[i]);
      return out.sort((a, b) => a - b);
    },
  };
  document.getElementById("clear").onclick = () => api.clear();
  sortCol = -1;
  update();
  api.timings.render_ms = performance.now() - T0;
  api.timings.since_navigation_ms = performance.now();
  window.drivesweepExplore = api;
})();
