// dmpcsim replay viewer (plain JS, no libraries). Data: the JSON in #replay-data, written
// by analysis/dmpc_analysis/replay.py; encoding and modes in docs/VIEWER.md.
(function () {
  'use strict';
  const D = JSON.parse(document.getElementById('replay-data').textContent);
  const M = D.meta;

  function dec(e) {
    const s = atob(e.b);
    const u8 = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u8[i] = s.charCodeAt(i);
    const buf = u8.buffer;
    switch (e.t) {
      case 'f8': return new Float64Array(buf);
      case 'f4': return new Float32Array(buf);
      case 'i4': return new Int32Array(buf);
      case 'u4': return new Uint32Array(buf);
      case 'u2': return new Uint16Array(buf);
      case 'u1': return u8;
      case 'q2': {
        const q = new Uint16Array(buf), out = new Float64Array(q.length);
        for (let i = 0; i < q.length; i++) out[i] = q[i] === 65535 ? NaN : e.o + e.s * q[i];
        return out;
      }
    }
    throw new Error('unknown array type ' + e.t);
  }

  // ---- the model -------------------------------------------------------------------
  const N = M.robots, R = M.radius_m, NMAX = M.n_max, FATES = M.fates;
  const DETAIL = M.mode === 'detail';
  const T = dec(D.times), X = dec(D.x), Y = dec(D.y), TH1 = dec(D.th1), TH2 = dec(D.th2);
  const PHI = D.phi ? dec(D.phi) : null;
  const S = T.length;
  const CYC = dec(D.cycles), CT = dec(D.cycle_t), C = CYC.length;
  const NB = dec(D.nb), ITERS = dec(D.iters);
  // messages thrown away as stale per (kept) cycle: shown beside the losses
  const STALE_C = D.stale_per_cycle ? dec(D.stale_per_cycle) : new Uint32Array(C);
  const PRIMAL = dec(D.primal), DUAL = dec(D.dual);
  const PROX = { k: dec(D.prox.k), i: dec(D.prox.i), j: dec(D.prox.j), d: dec(D.prox.d) };
  const proxOff = new Uint32Array(S + 1);  // proximity rows per sample
  for (let r = 0; r < PROX.k.length; r++) proxOff[PROX.k[r] + 1]++;
  for (let k = 0; k < S; k++) proxOff[k + 1] += proxOff[k];

  let MSG = null, bcOff = null, decOff = null, AGG = null, STALE = null;
  if (DETAIL) {
    MSG = {};
    for (const k in D.msg) MSG[k] = dec(D.msg[k]);
    const nb = MSG.cycle.length;
    decOff = new Uint32Array(nb + 1);
    for (let b = 0; b < nb; b++) decOff[b + 1] = decOff[b] + MSG.ndec[b];
    bcOff = new Uint32Array(C + 1);
    for (let b = 0; b < nb; b++) bcOff[MSG.cycle[b] + 1]++;
    for (let c = 0; c < C; c++) bcOff[c + 1] += bcOff[c];
    STALE = {};
    for (const k in D.stale) STALE[k] = dec(D.stale[k]);
  } else {
    AGG = {};
    for (const k in D.agg) AGG[k] = dec(D.agg[k]);
  }

  function upper(arr, t) {  // the largest index k with arr[k] <= t (-1 if none)
    let lo = 0, hi = arr.length - 1, ans = -1;
    while (lo <= hi) {
      const m = (lo + hi) >> 1;
      if (arr[m] <= t + 1e-9) { ans = m; lo = m + 1; } else hi = m - 1;
    }
    return ans;
  }
  const sampleAt = t => Math.max(0, upper(T, t));
  const cycleAt = t => Math.max(0, upper(CT, t));
  const num = v => (Number.isFinite(v) ? v : null);
  // Fates by code, from the log's fates table (M.fates): every one but delivered and
  // out_of_range is a loss, also one added to the simulator after this page was written.
  const fateName = f => FATES[f] || 'unknown';
  const isLossName = name => name !== 'delivered' && name !== 'out_of_range';
  const isLoss = f => isLossName(fateName(f));
  // A phase of a cycle: -1 the beacons, k >= 0 the update and consensus messages of ADMM iteration k.
  const phaseOf = b => (MSG.kind[b] === 1 ? -1 : MSG.iter[b]);

  // Directed edges of cycle index c, with decision counts per fate; phase null: the whole cycle.
  function edgesOf(c, phase) {
    const map = new Map();
    const add = (s, d, f, n) => {
      const key = s * 65536 + d;
      let e = map.get(key);
      if (!e) { e = { src: s, dst: d, fates: {} }; map.set(key, e); }
      const name = fateName(f);
      e.fates[name] = (e.fates[name] || 0) + n;
    };
    if (DETAIL) {
      for (let b = bcOff[c]; b < bcOff[c + 1]; b++) {
        if (phase !== null && phase !== undefined && phaseOf(b) !== phase) continue;
        for (let q = decOff[b]; q < decOff[b + 1]; q++) add(MSG.src[b], MSG.dst[q], MSG.fate[q], 1);
      }
    } else {
      for (let r = AGG.off[c]; r < AGG.off[c + 1]; r++)
        for (let f = 0; f < FATES.length; f++) {
          const n = AGG.counts[r * FATES.length + f];
          if (n) add(AGG.src[r], AGG.dst[r], f, n);
        }
    }
    return Array.from(map.values()).sort((a, b) => a.src - b.src || a.dst - b.dst);
  }

  const DOWN = D.down || [];  // [robot, crashed at, restarted at or null]
  const isDown = (i, t) => DOWN.some(d => d[0] === i && d[1] <= t + 1e-9 && (d[2] === null || t + 1e-9 < d[2]));

  function state(t, opts) {
    opts = opts || {};
    const k = sampleAt(t), c = cycleAt(t);
    const phase = opts.iteration === undefined ? null : opts.iteration;
    const positions = [];
    for (let i = 0; i < N; i++) {
      const o = k * N + i;
      positions.push({ robot: i, x: num(X[o]), y: num(Y[o]), theta1: num(TH1[o]), theta2: num(TH2[o]),
                       phi: PHI ? num(PHI[o]) : null, down: isDown(i, t) });
    }
    const collisions = [], near_misses = [];
    for (let r = proxOff[k]; r < proxOff[k + 1]; r++) {
      const p = [PROX.i[r], PROX.j[r], PROX.d[r]];
      (PROX.d[r] < 2 * R ? collisions : near_misses).push(p);
    }
    return { t: t, sample_t: T[k], cycle: C ? CYC[c] : null, cycle_t: C ? CT[c] : null, iteration: phase,
             mode: M.mode, cycle_stride: M.cycle_stride, positions: positions, edges: C ? edgesOf(c, phase) : [],
             out_of_range_total: AGG ? AGG.oor[c] : undefined, collisions: collisions, near_misses: near_misses,
             stale: C ? STALE_C[c] : 0 };
  }

  // ---- colours -----------------------------------------------------------------------
  // One colour per fate of the log's table, chosen by replay.py (logdata.fate_color).
  const FATE_COLOR = Object.assign({ unknown: '#000000' }, M.fate_colors);
  const PALETTE = ['#1f5fbf', '#e08a00', '#138d90', '#6a3fb5', '#a0522d', '#c2185b', '#37474f', '#7cb342',
                   '#0097a7', '#5d4037'];
  function robotColor(i) {
    if (N <= PALETTE.length) return PALETTE[i];
    const h = (i * 137.508) % 360;
    return hsl(h, 65, 42);
  }
  function hsl(h, s, l) {  // as #rrggbb, so that tests can compare pixels
    s /= 100; l /= 100;
    const f = n => { const k = (n + h / 30) % 12; const a = s * Math.min(l, 1 - l);
                     return Math.round(255 * (l - a * Math.max(-1, Math.min(k - 3, 9 - k, 1)))); };
    return '#' + [f(0), f(8), f(4)].map(v => v.toString(16).padStart(2, '0')).join('');
  }

  // ---- view geometry -----------------------------------------------------------------
  const view = document.getElementById('view');
  const ctx = view.getContext('2d');
  const dpr = window.devicePixelRatio || 1;
  const CSS_W = view.width, CSS_H = view.height;
  view.style.width = CSS_W + 'px'; view.style.height = CSS_H + 'px';
  view.width = CSS_W * dpr; view.height = CSS_H * dpr;
  const [bx0, by0, bx1, by1] = M.bbox;
  const PAD = 24;
  const scale = Math.min((CSS_W - 2 * PAD) / (bx1 - bx0), (CSS_H - 2 * PAD) / (by1 - by0));
  const ox = PAD + ((CSS_W - 2 * PAD) - scale * (bx1 - bx0)) / 2;
  const oy = PAD + ((CSS_H - 2 * PAD) - scale * (by1 - by0)) / 2;
  // Zoom (wheel, about the cursor) and pan (drag) on top of the fitted view.
  const zoom = { z: 1, x: 0, y: 0 };
  const px = x => (ox + (x - bx0) * scale - CSS_W / 2) * zoom.z + CSS_W / 2 + zoom.x;
  const py = y => (CSS_H - (oy + (y - by0) * scale) - CSS_H / 2) * zoom.z + CSS_H / 2 + zoom.y;
  const wx = sx => bx0 + (((sx - CSS_W / 2 - zoom.x) / zoom.z + CSS_W / 2) - ox) / scale;  // inverse of px
  const wy = sy => by0 + (CSS_H - ((sy - CSS_H / 2 - zoom.y) / zoom.z + CSS_H / 2) - oy) / scale;
  const S_ = () => scale * zoom.z;  // pixels per metre
  const discRadius = () => Math.max(3, Math.min(9, 0.4 * R * S_()));

  // The field phi as a faint background (sign and size), from the logged grid.
  let fieldImg = null;
  if (D.field) {
    const F = D.field, P = dec(F.phi), c = document.createElement('canvas');
    c.width = F.nx; c.height = F.ny;
    const g = c.getContext('2d'), img = g.createImageData(F.nx, F.ny);
    let m = 0;
    for (let i = 0; i < P.length; i++) if (Number.isFinite(P[i])) m = Math.max(m, Math.abs(P[i]));
    for (let iy = 0; iy < F.ny; iy++)
      for (let ix = 0; ix < F.nx; ix++) {
        const v = P[iy * F.nx + ix], o = ((F.ny - 1 - iy) * F.nx + ix) * 4;
        const a = Number.isFinite(v) ? Math.tanh(4 * Math.abs(v) / (m || 1)) : 0;
        const col = v > 0 ? [70, 130, 200] : [220, 150, 60];
        img.data[o] = col[0]; img.data[o + 1] = col[1]; img.data[o + 2] = col[2]; img.data[o + 3] = Math.round(46 * a);
      }
    g.putImageData(img, 0, 0);
    const dx = (F.x1 - F.x0) / Math.max(1, F.nx - 1), dy = (F.y1 - F.y0) / Math.max(1, F.ny - 1);
    fieldImg = { c: c, x0: F.x0 - dx / 2, y0: F.y0 - dy / 2, x1: F.x1 + dx / 2, y1: F.y1 + dy / 2 };
  }

  // ---- the current position ------------------------------------------------------------
  const cur = { t: C ? CT[0] : (S ? T[0] : 0), c: 0, phase: null, selected: 0, playing: false, speed: 1 };
  const TRAIL_S = 10;
  const SHOW_OOR = N <= 60;

  // A half-edge's look: the share of the decisions delivered (out_of_range aside), the colour
  // of the most frequent loss cause, and whether it is only out of range.
  function edgeStyle(f) {
    let lost = 0, best = null, bestN = 0;
    for (const name in f) {
      if (name === 'delivered' || name === 'out_of_range') continue;
      lost += f[name];
      if (f[name] > bestN) { best = name; bestN = f[name]; }
    }
    const del = f.delivered || 0;
    if (!lost && !del) return { kind: 'out_of_range', share: 0 };
    return { kind: lost ? best : 'delivered', share: del / (del + lost), loss: FATE_COLOR[best] || '#000' };
  }

  function draw() {
    const st = state(cur.t, cur.phase === null ? {} : { iteration: cur.phase });
    const g = ctx;
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = '#ffffff';
    g.fillRect(0, 0, CSS_W, CSS_H);
    if (fieldImg) {
      g.imageSmoothingEnabled = true;
      g.drawImage(fieldImg.c, px(fieldImg.x0), py(fieldImg.y1), (fieldImg.x1 - fieldImg.x0) * S_(),
                  (fieldImg.y1 - fieldImg.y0) * S_());
    }
    drawAxes(g);
    // trails
    const k = sampleAt(cur.t);
    const k0 = Math.max(0, sampleAt(cur.t - TRAIL_S));
    for (let i = 0; i < N; i++) {
      g.strokeStyle = robotColor(i); g.globalAlpha = 0.12; g.lineWidth = 1;
      if (N <= 200) { pathOf(g, i, 0, k); g.stroke(); }
      g.globalAlpha = 0.75; g.lineWidth = 1.6;
      pathOf(g, i, k0, k); g.stroke();
    }
    g.globalAlpha = 1;
    const pos = st.positions;
    const discR = discRadius();
    // the curve over the field and the paths (only the current graph and the robots go over it)
    for (const w of [[4, 'rgba(255,255,255,0.85)'], [2, '#111']]) {
      g.lineWidth = w[0]; g.strokeStyle = w[1];
      for (const seg of D.curve) {
        g.beginPath();
        for (let q = 0; q < seg.length; q += 2) (q ? g.lineTo : g.moveTo).call(g, px(seg[q]), py(seg[q + 1]));
        g.stroke();
      }
    }
    // edges, as half-lines from the sender: the fates of sender -> receiver
    for (const e of st.edges) {
      const s = edgeStyle(e.fates);
      if (s.kind === 'out_of_range' && !SHOW_OOR) continue;
      const a = pos[e.src], b = pos[e.dst];
      if (a.x === null || b.x === null) continue;
      const x0 = px(a.x), y0 = py(a.y), xm = px((a.x + b.x) / 2), ym = py((a.y + b.y) / 2);
      if (s.kind === 'out_of_range') {
        g.strokeStyle = FATE_COLOR.out_of_range; g.lineWidth = 1; g.setLineDash([2, 4]);
        g.beginPath(); g.moveTo(x0, y0); g.lineTo(xm, ym); g.stroke();
        continue;
      }
      // from the sender: the delivered share in green, then the lost share in its cause's colour
      g.setLineDash([]);
      const xs = x0 + (xm - x0) * s.share, ys = y0 + (ym - y0) * s.share;
      if (s.share > 0) {
        g.strokeStyle = FATE_COLOR.delivered; g.lineWidth = 2;
        g.beginPath(); g.moveTo(x0, y0); g.lineTo(xs, ys); g.stroke();
      }
      if (s.share < 1) {
        g.strokeStyle = s.loss; g.lineWidth = 3;
        g.beginPath(); g.moveTo(xs, ys); g.lineTo(xm, ym); g.stroke();
      }
    }
    g.setLineDash([]);
    // collisions and near misses
    for (const [list, col, dash] of [[st.collisions, '#c00000', []]])
      for (const [i, j] of list) {
        const a = pos[i], b = pos[j];
        g.strokeStyle = col; g.lineWidth = 3; g.setLineDash(dash);
        g.beginPath(); g.moveTo(px(a.x), py(a.y)); g.lineTo(px(b.x), py(b.y)); g.stroke();
      }
    g.setLineDash([]);
    const hit = new Uint8Array(N);  // 2 collision, 1 near miss
    for (const [i, j] of st.near_misses) { hit[i] = Math.max(hit[i], 1); hit[j] = Math.max(hit[j], 1); }
    for (const [i, j] of st.collisions) { hit[i] = 2; hit[j] = 2; }
    // safety circles and robots
    for (let i = 0; i < N; i++) {
      const p = pos[i];
      if (p.x === null) continue;
      const cx = px(p.x), cy = py(p.y);
      g.beginPath(); g.arc(cx, cy, R * S_(), 0, 2 * Math.PI);
      if (hit[i] === 2) { g.fillStyle = 'rgba(200,0,0,0.22)'; g.fill(); }
      g.strokeStyle = hit[i] === 2 ? '#c00000' : hit[i] === 1 ? '#ff9800' : robotColor(i);
      g.lineWidth = hit[i] ? 2.5 : 1;
      g.stroke();
    }
    for (let i = 0; i < N; i++) {
      const p = pos[i];
      if (p.x === null) continue;
      const cx = px(p.x), cy = py(p.y);
      if (i === cur.selected) {
        g.beginPath(); g.arc(cx, cy, discR + 3.5, 0, 2 * Math.PI);
        g.strokeStyle = '#000'; g.lineWidth = 2; g.stroke();
      }
      g.beginPath(); g.arc(cx, cy, discR, 0, 2 * Math.PI);
      g.fillStyle = p.down ? '#bdbdbd' : robotColor(i); g.fill();
      if (p.down) {  // a crashed robot: grey, crossed
        g.strokeStyle = '#000'; g.lineWidth = 1.5; g.beginPath();
        g.moveTo(cx - discR, cy - discR); g.lineTo(cx + discR, cy + discR);
        g.moveTo(cx + discR, cy - discR); g.lineTo(cx - discR, cy + discR); g.stroke();
      }
      if (N <= 50) {
        g.fillStyle = '#000'; g.font = '11px sans-serif';
        g.fillText(String(i), cx + discR + 2, cy - discR - 1);
      }
    }
    drawScaleBar(g);
    updateClock(st);
    drawStrip();
    updatePanel(st);
    return st;
  }

  function pathOf(g, i, k0, k1) {
    g.beginPath();
    let started = false;
    for (let k = k0; k <= k1; k++) {
      const x = X[k * N + i], y = Y[k * N + i];
      if (!Number.isFinite(x)) continue;
      if (started) g.lineTo(px(x), py(y)); else { g.moveTo(px(x), py(y)); started = true; }
    }
  }

  function niceStep(span) {
    const raw = span / 6, p = Math.pow(10, Math.floor(Math.log10(raw))), m = raw / p;
    return p * (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10);
  }
  function drawAxes(g) {
    const X0 = wx(0), X1 = wx(CSS_W), Y0 = wy(CSS_H), Y1 = wy(0);
    const st = niceStep(Math.max(X1 - X0, Y1 - Y0));
    g.strokeStyle = 'rgba(0,0,0,0.07)'; g.lineWidth = 1; g.fillStyle = '#888'; g.font = '10px sans-serif';
    for (let x = Math.ceil(X0 / st) * st; x <= X1; x += st) {
      g.beginPath(); g.moveTo(px(x), 0); g.lineTo(px(x), CSS_H); g.stroke();
      g.fillText(+x.toFixed(6) + ' m', px(x) + 2, CSS_H - 4);
    }
    for (let y = Math.ceil(Y0 / st) * st; y <= Y1; y += st) {
      g.beginPath(); g.moveTo(0, py(y)); g.lineTo(CSS_W, py(y)); g.stroke();
      g.fillText(+y.toFixed(6) + ' m', 3, py(y) - 2);
    }
  }
  function drawScaleBar(g) {
    const len = niceStep(wx(CSS_W) - wx(0)) / 2, x = CSS_W - 20 - len * S_(), y = 18;
    g.strokeStyle = '#333'; g.lineWidth = 2;
    g.beginPath(); g.moveTo(x, y); g.lineTo(x + len * S_(), y); g.stroke();
    g.fillStyle = '#333'; g.font = '11px sans-serif';
    g.fillText(+len.toFixed(6) + ' m', x, y - 4);
  }

  // ---- timeline --------------------------------------------------------------------------
  const slider = document.getElementById('slider');
  slider.max = Math.max(0, C - 1);
  const strip = document.getElementById('strip');
  const sctx = strip.getContext('2d');
  // Per cycle: share of non-out-of-range decisions lost; collisions and near misses per cycle.
  const lossShare = new Float32Array(C), proxMark = new Uint8Array(C);
  for (let c = 0; c < C; c++) {
    let lost = 0, all = 0;
    if (DETAIL) {
      for (let q = decOff[bcOff[c]]; q < decOff[bcOff[c + 1]]; q++) {
        const f = MSG.fate[q];
        if (f === 1) continue;
        all++; if (isLoss(f)) lost++;
      }
    } else {
      for (let r = AGG.off[c]; r < AGG.off[c + 1]; r++)
        for (let f = 0; f < FATES.length; f++) {
          if (f === 1) continue;
          const n = AGG.counts[r * FATES.length + f];
          all += n; if (isLoss(f)) lost += n;
        }
    }
    lossShare[c] = all ? lost / all : 0;
  }
  for (let r = 0; r < PROX.k.length; r++) {
    const c = cycleAt(T[PROX.k[r]]);
    proxMark[c] = Math.max(proxMark[c], PROX.d[r] < 2 * R ? 2 : 1);
  }
  const stripBase = document.createElement('canvas');
  (function () {
    const W = strip.width, H = strip.height;
    stripBase.width = W; stripBase.height = H;
    const g = stripBase.getContext('2d');
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    let maxShare = 0, maxStale = 0;
    for (let c = 0; c < C; c++) { maxShare = Math.max(maxShare, lossShare[c]); maxStale = Math.max(maxStale, STALE_C[c]); }
    for (let c = 0; c < C; c++) {
      const x0 = Math.floor(c * W / C), w = Math.max(1, Math.floor((c + 1) * W / C) - x0);
      const h = maxShare ? Math.round((H - 12) * lossShare[c] / maxShare) : 0;
      g.fillStyle = 'rgba(224,32,27,0.65)'; g.fillRect(x0, H - h, w, h);
      if (proxMark[c]) { g.fillStyle = proxMark[c] === 2 ? '#8b0000' : '#ff9800'; g.fillRect(x0, 0, w, 8); }
      if (STALE_C[c]) {  // stale messages: a blue tick under the axis, its height their count
        const hs = Math.max(1, Math.round(6 * STALE_C[c] / maxStale));
        g.fillStyle = '#1f5fbf'; g.fillRect(x0, H - hs, w, hs);
      }
    }
    g.font = '10px sans-serif';
    const label = 'share of decisions lost per cycle, out of range aside (max ' + (100 * maxShare).toFixed(0) + '%)' +
      (M.stale_total ? '; blue: stale messages thrown away (' + M.stale_total + ' in all)' : '');
    g.fillStyle = 'rgba(255,255,255,0.8)'; g.fillRect(2, 10, g.measureText(label).width + 4, 12);
    g.fillStyle = '#333'; g.fillText(label, 4, 20);
  })();
  function drawStrip() {
    sctx.drawImage(stripBase, 0, 0);
    if (!C) return;
    const x = (cur.c + 0.5) * strip.width / C;
    sctx.strokeStyle = '#000'; sctx.lineWidth = 1.5;
    sctx.beginPath(); sctx.moveTo(x, 0); sctx.lineTo(x, strip.height); sctx.stroke();
  }
  strip.addEventListener('click', ev => {
    const r = strip.getBoundingClientRect();
    seekCycleIndex(Math.min(C - 1, Math.max(0, Math.floor((ev.clientX - r.left) / r.width * C))), null);
  });

  function phaseLabel(p) { return p === null ? 'whole cycle' : p === -1 ? 'beacons' : 'ADMM iteration ' + p; }
  function updateClock(st) {
    document.getElementById('clock').textContent =
      't = ' + st.t.toFixed(2) + ' s  cycle ' + st.cycle + '/' + (C ? CYC[C - 1] : 0) +
      (M.cycle_stride > 1 ? ' (+' + (M.cycle_stride - 1) + ' aggregated)' : '') + '  ' + phaseLabel(cur.phase) +
      '  lost ' + (C ? (100 * lossShare[cur.c]).toFixed(0) : 0) + '%, stale ' + st.stale +
      (cur.playing ? '  (playing ' + cur.speed + '\u00d7)' : '');
    slider.value = cur.c;
  }

  function seekCycleIndex(c, phase) {
    if (!C) return draw();  // a log without MPC cycles (stopped at once): positions only
    cur.c = Math.max(0, Math.min(C - 1, c));
    cur.t = CT[cur.c];
    cur.phase = phase;
    return draw();
  }
  function seek(t) {
    cur.t = t;
    cur.c = cycleAt(t);
    cur.phase = null;
    return draw();
  }
  // Steps through the phases of a cycle (whole cycle, beacons, iteration 0 .. n-1) and on
  // into the next or previous cycle.
  function stepIteration(delta) {
    if (!DETAIL) return seekCycleIndex(cur.c + delta, null);  // aggregates have no phases
    const last = Math.max(0, NMAX - 1);
    let c = cur.c, p = cur.phase === null ? -2 : cur.phase;
    p += delta;
    if (p > last) { c++; p = -2; }
    if (p < -2) { c--; p = last; }
    if (c < 0) { c = 0; p = -2; }
    if (c > C - 1) { c = C - 1; p = last; }
    return seekCycleIndex(c, p === -2 ? null : p);
  }
  slider.addEventListener('input', () => seekCycleIndex(+slider.value, null));
  document.getElementById('b-cprev').onclick = () => seekCycleIndex(cur.c - 1, null);
  document.getElementById('b-cnext').onclick = () => seekCycleIndex(cur.c + 1, null);
  document.getElementById('b-focus').onclick = () => focus(cur.selected, Math.max(8 * R, 6));
  document.getElementById('b-iprev').onclick = () => stepIteration(-1);
  document.getElementById('b-inext').onclick = () => stepIteration(1);
  const playBtn = document.getElementById('b-play');
  playBtn.onclick = () => (cur.playing ? pause() : play());
  document.getElementById('speed').onchange = ev => { cur.speed = +ev.target.value; };
  document.addEventListener('keydown', ev => {
    if (ev.target.tagName === 'INPUT' && ev.target.type === 'number') return;
    if (ev.key === ' ') { ev.preventDefault(); playBtn.onclick(); }
    else if (ev.key === 'ArrowRight') { ev.preventDefault(); stepIteration(1); }
    else if (ev.key === 'ArrowLeft') { ev.preventDefault(); stepIteration(-1); }
    else if (ev.key === 'PageDown') { ev.preventDefault(); seekCycleIndex(cur.c + 1, null); }
    else if (ev.key === 'PageUp') { ev.preventDefault(); seekCycleIndex(cur.c - 1, null); }
  });
  let lastFrame = null;
  function frame(now) {
    if (!cur.playing) return;
    if (lastFrame !== null) {
      const tEnd = C ? CT[C - 1] : T[S - 1];
      cur.t = Math.min(tEnd, cur.t + (now - lastFrame) / 1000 * cur.speed);
      const c = cycleAt(cur.t);
      if (c !== cur.c || cur.t >= tEnd) { cur.c = c; cur.phase = null; draw(); }
      if (cur.t >= tEnd) { pause(); return; }
    }
    lastFrame = now;
    requestAnimationFrame(frame);
  }
  function play() { cur.playing = true; lastFrame = null; playBtn.textContent = 'pause'; requestAnimationFrame(frame); }
  function pause() { cur.playing = false; playBtn.textContent = 'play'; draw(); }

  // ---- selection and the robot panel -------------------------------------------------------
  let drag = null;
  view.addEventListener('mousedown', ev => { drag = { x: ev.clientX, y: ev.clientY, zx: zoom.x, zy: zoom.y, moved: false }; });
  window.addEventListener('mousemove', ev => {
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
    if (drag.moved) { zoom.x = drag.zx + dx; zoom.y = drag.zy + dy; draw(); }
  });
  window.addEventListener('mouseup', () => { setTimeout(() => { drag = null; }, 0); });
  view.addEventListener('wheel', ev => {
    ev.preventDefault();
    const r = view.getBoundingClientRect(), mx = ev.clientX - r.left, my = ev.clientY - r.top;
    const f = Math.exp(-ev.deltaY * 0.0015), z = Math.max(0.5, Math.min(2000, zoom.z * f)), g = z / zoom.z;
    zoom.x = mx - CSS_W / 2 - (mx - CSS_W / 2 - zoom.x) * g;
    zoom.y = my - CSS_H / 2 - (my - CSS_H / 2 - zoom.y) * g;
    zoom.z = z;
    draw();
  }, { passive: false });
  view.addEventListener('dblclick', () => { zoom.z = 1; zoom.x = 0; zoom.y = 0; draw(); });
  // Centres the view on robot i, `metres` across.
  function focus(i, metres) {
    const k = sampleAt(cur.t), x = X[k * N + i], y = Y[k * N + i];
    if (!Number.isFinite(x)) return;
    zoom.z = Math.max(1, Math.min(2000, (CSS_W - 2 * PAD) / (metres * scale)));
    zoom.x = 0; zoom.y = 0;
    zoom.x = CSS_W / 2 - px(x); zoom.y = CSS_H / 2 - py(y);
    draw();
  }
  view.addEventListener('click', ev => {
    if (drag && drag.moved) return;
    const r = view.getBoundingClientRect();
    const mx = ev.clientX - r.left, my = ev.clientY - r.top;
    const k = sampleAt(cur.t);
    let best = -1, bestD = 14;
    for (let i = 0; i < N; i++) {
      const x = X[k * N + i], y = Y[k * N + i];
      if (!Number.isFinite(x)) continue;
      const d = Math.hypot(px(x) - mx, py(y) - my);
      if (d < bestD) { best = i; bestD = d; }
    }
    if (best >= 0) select(best);
  });
  const pick = document.getElementById('robot-pick');
  pick.max = N - 1;
  pick.addEventListener('change', () => select(Math.max(0, Math.min(N - 1, +pick.value | 0))));
  function select(i) { cur.selected = i; draw(); return panel(); }

  // The selected robot's view of cycle index c: neighbours, inbox and expected messages.
  function inboxOf(i, c) {
    const rows = [];  // {src, kind, iteration, fate}
    const sent = [];  // broadcasts of i: {kind, iteration, decisions: [{dst, fate}]}
    const nbs = new Set();
    if (DETAIL) {
      for (let b = bcOff[c]; b < bcOff[c + 1]; b++) {
        const s = MSG.src[b];
        if (s === i) {
          const ds = [];
          for (let q = decOff[b]; q < decOff[b + 1]; q++) ds.push({ dst: MSG.dst[q], fate: fateName(MSG.fate[q]) });
          sent.push({ b: b, kind: M.kinds[MSG.kind[b]], iteration: MSG.iter[b], decisions: ds });
          continue;
        }
        for (let q = decOff[b]; q < decOff[b + 1]; q++) {
          if (MSG.dst[q] !== i) continue;
          rows.push({ b: b, src: s, kind: M.kinds[MSG.kind[b]], iteration: MSG.iter[b], fate: fateName(MSG.fate[q]),
                      t_sent: MSG.t[b], delay: MSG.delay ? num(MSG.delay[q]) : (MSG.fate[q] === 0 ? 0 : null) });
          if (MSG.kind[b] === 1 && MSG.fate[q] === 0) nbs.add(s);
        }
      }
    } else {
      for (let r = AGG.off[c]; r < AGG.off[c + 1]; r++) {
        if (AGG.dst[r] !== i) continue;
        const f = {};
        for (let q = 0; q < FATES.length; q++) { const n = AGG.counts[r * FATES.length + q]; if (n) f[FATES[q]] = n; }
        rows.push({ src: AGG.src[r], fates: f });
        if (f.delivered) nbs.add(AGG.src[r]);
      }
    }
    return { rows: rows, sent: sent, neighbours: Array.from(nbs).sort((a, b) => a - b) };
  }

  function panel() {
    const i = cur.selected, c = cur.c, k = sampleAt(cur.t);
    const ib = C ? inboxOf(i, c) : { rows: [], sent: [], neighbours: [] };
    const nbCount = C ? NB[c * N + i] : 65535;
    const iters = C ? ITERS[c * N + i] : 0;
    const res = [];
    if (DETAIL) {
      for (let it = 0; it < NMAX; it++) {
        const o = (c * N + i) * NMAX + it;
        if (Number.isFinite(PRIMAL[o])) res.push({ iteration: it, primal: PRIMAL[o], dual: DUAL[o] });
      }
    } else if (Number.isFinite(PRIMAL[c * N + i])) {
      res.push({ iteration: Math.max(1, iters) - 1, primal: PRIMAL[c * N + i], dual: DUAL[c * N + i] });
    }
    // Expected: from every neighbour, an update and a consensus message for each iteration that i ran.
    const expected = [], got = new Map();
    for (const r of ib.rows) if (DETAIL && r.kind !== 'beacon') got.set(r.src + ':' + r.kind + ':' + r.iteration, r.fate);
    if (DETAIL)
      for (const j of ib.neighbours)
        for (let it = 0; it < iters; it++)
          for (const kind of ['update', 'consensus'])
            expected.push({ src: j, kind: kind, iteration: it, fate: got.get(j + ':' + kind + ':' + it) || 'missing' });
    let stale = 0;
    if (STALE) for (let q = 0; q < STALE.c.length; q++) if (STALE.c[q] === c && STALE.dst[q] === i) stale++;
    return { robot: i, t: cur.t, cycle: C ? CYC[c] : null, sample_t: T[k],
             x: num(X[k * N + i]), y: num(Y[k * N + i]), theta1: num(TH1[k * N + i]), theta2: num(TH2[k * N + i]),
             phi: PHI ? num(PHI[k * N + i]) : null, neighbour_count: nbCount === 65535 ? null : nbCount,
             neighbours: ib.neighbours, iterations: iters, residuals: res, inbox: ib.rows, sent: ib.sent,
             expected: expected, stale: stale };
  }

  const fmt = (v, d) => (v === null || v === undefined ? '–' : (+v).toFixed(d));
  // A loss is shown as \u2717 and its name's initials (a random loss RL, a link down LD, ...),
  // for every fate of the log's table.
  const initials = f => f.split('_').map(w => w.charAt(0).toUpperCase()).join('');
  const SHORT = { delivered: '\u2713', out_of_range: '\u00b7', missing: '?', unknown: '\u2717?' };
  for (const f of FATES) if (isLossName(f)) SHORT[f] = '\u2717' + initials(f);
  const cellClass = f => (f === 'delivered' ? 'f-delivered' : f === 'out_of_range' ? 'f-oor' : f === 'missing' ? 'f-missing' : 'f-lost');
  function esc(s) { return String(s).replace(/[&<>"]/g, ch => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[ch])); }

  function updatePanel() {
    const p = panel(), i = p.robot;
    pick.value = i;
    document.getElementById('robot-title').innerHTML =
      '<span class="sw" style="background:' + robotColor(i) + '"></span> cycle ' + p.cycle;
    document.getElementById('robot-state').textContent =
      'x = ' + fmt(p.x, 3) + ' m, y = ' + fmt(p.y, 3) + ' m, \u03b81 = ' + fmt(p.theta1, 3) + ' m/s, \u03b82 = ' + fmt(p.theta2, 3) + ' m/s' +
      (PHI ? ', \u03c6 = ' + fmt(p.phi, 4) : '') + ' (sample at ' + fmt(p.sample_t, 2) + ' s)';
    plotTheta(i);
    plotResiduals(i);
    document.getElementById('robot-iters').textContent = 'ADMM iterations this cycle: ' + p.iterations +
      (p.residuals.length ? '; residuals (primal / dual): ' +
        p.residuals.map(r => 'it ' + r.iteration + ': ' + r.primal.toExponential(2) + ' / ' + r.dual.toExponential(2)).join(', ') : '');
    document.getElementById('nb-list').textContent =
      (p.neighbours.length ? p.neighbours.join(', ') : 'none') +
      (p.neighbour_count !== null ? ' (the robot counted ' + p.neighbour_count + ')' : '');
    const box = document.getElementById('inbox'), sum = document.getElementById('inbox-summary');
    if (DETAIL) {
      const arrived = p.expected.filter(e => e.fate === 'delivered').length;
      const lost = {};
      for (const e of p.expected) if (e.fate !== 'delivered') lost[e.fate] = (lost[e.fate] || 0) + 1;
      sum.innerHTML = '<b>Inbox</b>: expected ' + p.expected.length + ' ADMM messages from the neighbours, arrived <span id="inbox-arrived">' +
        arrived + '</span>' + (Object.keys(lost).length ? ', not arrived: ' + Object.entries(lost).map(([k, v]) => esc(k) + ' ' + v).join(', ') : '') +
        (p.stale ? '; ' + p.stale + ' stale message(s) discarded' : '');
      const senders = Array.from(new Set(p.inbox.filter(r => r.fate !== 'out_of_range' || p.neighbours.includes(r.src)).map(r => r.src)
        .concat(p.neighbours))).sort((a, b) => a - b);
      const cols = [['beacon', 0]];
      for (let it = 0; it < NMAX; it++) cols.push(['update', it], ['consensus', it]);
      let h = '<table class="inbox" id="inbox-table"><tr><th>from</th>' +
        cols.map(([k, it]) => '<th' + (cur.phase === (k === 'beacon' ? -1 : it) ? ' style="background:#ffe082"' : '') + '>' +
          (k === 'beacon' ? 'B' : k[0] + it) + '</th>').join('') + '</tr>';
      for (const j of senders) {
        h += '<tr data-src="' + j + '"><th><span class="sw" style="background:' + robotColor(j) + '"></span> ' + j + '</th>';
        for (const [k, it] of cols) {
          const r = p.inbox.find(q => q.src === j && q.kind === k && (k === 'beacon' || q.iteration === it));
          let f = r ? r.fate : null;
          if (!f && k !== 'beacon' && p.neighbours.includes(j) && it < p.iterations) f = 'missing';
          h += f ? '<td class="' + cellClass(f) + '" title="' + esc(f) + '">' + SHORT[f] + '</td>' : '<td></td>';
        }
        h += '</tr>';
      }
      if (!senders.length) h += '<tr><td colspan="' + (cols.length + 1) + '" class="muted">no robot within range this cycle: nothing expected, nothing received</td></tr>';
      box.innerHTML = h + '</table><div class="muted">\u2713 delivered, \u2717 lost (' +
        FATES.filter(isLossName).map(f => initials(f) + ' ' + f.replace(/_/g, ' ')).join(', ') +
        '), \u00b7 out of range, ? expected but not sent</div>';
    } else {
      sum.innerHTML = '<b>Inbox</b> (aggregated over ' + (M.cycle_stride > 1 ? M.cycle_stride + ' cycles' : 'the cycle') +
        ': decisions per sender and fate)';
      let h = '<table class="inbox" id="inbox-table"><tr><th>from</th>' + FATES.map(f => '<th>' + esc(f) + '</th>').join('') + '</tr>';
      for (const r of p.inbox)
        h += '<tr data-src="' + r.src + '"><th>' + r.src + '</th>' + FATES.map(f => '<td>' + (r.fates[f] || '') + '</td>').join('') + '</tr>';
      box.innerHTML = h + '</table>';
    }
    drawSequence(p);
  }

  function miniPlot(id, series, tCursor, opts) {
    const cv = document.getElementById(id), g = cv.getContext('2d'), W = cv.width, H = cv.height;
    const L = 44, Rm = 8, Tm = 14, B = 16;
    g.clearRect(0, 0, W, H); g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    let lo = Infinity, hi = -Infinity;
    const tr = v => (opts.log ? Math.log10(v) : v);
    for (const s of series) for (let q = 0; q < s.y.length; q++) {
      const v = s.y[q];
      if (!Number.isFinite(v) || (opts.log && v <= 0)) continue;
      lo = Math.min(lo, tr(v)); hi = Math.max(hi, tr(v));
    }
    if (!Number.isFinite(lo)) { lo = 0; hi = 1; }
    if (opts.log) { lo = Math.floor(lo); hi = Math.ceil(hi); }
    if (hi - lo < 1e-12) { lo -= 0.5; hi += 0.5; }
    const t0 = opts.t0, t1 = opts.t1 > t0 ? opts.t1 : t0 + 1;
    const X_ = t => L + (t - t0) / (t1 - t0) * (W - L - Rm), Y_ = v => Tm + (1 - (tr(v) - lo) / (hi - lo)) * (H - Tm - B);
    g.strokeStyle = '#bbb'; g.lineWidth = 1; g.strokeRect(L, Tm, W - L - Rm, H - Tm - B);
    g.fillStyle = '#555'; g.font = '10px sans-serif';
    g.fillText(opts.log ? '1e' + hi : hi.toPrecision(3), 2, Tm + 8);
    g.fillText(opts.log ? '1e' + lo : lo.toPrecision(3), 2, H - B);
    g.fillText(opts.title, L + 4, 10);
    g.fillText(t0.toFixed(0) + ' s', L, H - 4); g.fillText(t1.toFixed(0) + ' s', W - Rm - 28, H - 4);
    for (const s of series) {
      g.strokeStyle = s.color; g.lineWidth = 1.2; g.setLineDash(s.dash || []);
      g.beginPath();
      let on = false;
      for (let q = 0; q < s.y.length; q++) {
        const v = s.y[q];
        if (!Number.isFinite(v) || (opts.log && v <= 0)) { on = false; continue; }
        const xx = X_(s.t[q]), yy = Y_(v);
        if (on) { if (opts.step) g.lineTo(xx, Y_(s.y[q - 1])); g.lineTo(xx, yy); } else { g.moveTo(xx, yy); on = true; }
      }
      g.stroke();
    }
    g.setLineDash([]);
    g.strokeStyle = '#000'; g.beginPath(); g.moveTo(X_(tCursor), Tm); g.lineTo(X_(tCursor), H - B); g.stroke();
    let lx = W - Rm - 4;
    for (const s of series.slice().reverse()) {
      const w = g.measureText(s.label).width; lx -= w + 22;
      g.strokeStyle = s.color; g.setLineDash(s.dash || []); g.beginPath(); g.moveTo(lx, 7); g.lineTo(lx + 16, 7); g.stroke();
      g.setLineDash([]); g.fillStyle = '#333'; g.fillText(s.label, lx + 19, 10);
    }
  }
  function plotTheta(i) {
    const t = [], a = [], b = [];
    for (let k = 0; k < S; k++) { t.push(T[k]); a.push(TH1[k * N + i]); b.push(TH2[k * N + i]); }
    miniPlot('theta-plot', [{ t: t, y: a, color: robotColor(i), label: '\u03b81' },
                            { t: t, y: b, color: robotColor(i), dash: [4, 3], label: '\u03b82' }],
             cur.t, { t0: T[0], t1: T[S - 1], title: '\u03b8(t) [m/s], applied', step: true });
  }
  function plotResiduals(i) {
    const t = [], p = [], d = [];
    for (let c = 0; c < C; c++) {
      let last = -1;
      if (DETAIL) { for (let it = 0; it < NMAX; it++) if (Number.isFinite(PRIMAL[(c * N + i) * NMAX + it])) last = it; }
      const o = DETAIL ? (c * N + i) * NMAX + Math.max(0, last) : c * N + i;
      t.push(CT[c]); p.push(DETAIL && last < 0 ? NaN : PRIMAL[o]); d.push(DETAIL && last < 0 ? NaN : DUAL[o]);
    }
    miniPlot('res-plot', [{ t: t, y: p, color: '#1f5fbf', label: 'primal' }, { t: t, y: d, color: '#e08a00', dash: [4, 3], label: 'dual' }],
             cur.t, { t0: T[0], t1: T[S - 1], title: 'ADMM residuals [m/s] after the last iteration (log)', log: true });
  }

  // OMNeT++-style sequence chart of one cycle: one lane per robot (the selected one and its
  // neighbours), x the phase (beacons, ADMM iterations) and within it the order of the messages
  // in the log; an arrow per receiver decision.
  const SVGNS = 'http://www.w3.org/2000/svg';
  function el(name, attrs, parent, text) {
    const e = document.createElementNS(SVGNS, name);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }
  function drawSequence(p) {
    const host = document.getElementById('seq');
    host.innerHTML = '';
    const title = document.getElementById('seq-title');
    if (!DETAIL) {
      title.textContent = 'Sequence chart';
      host.textContent = 'Not available in the aggregated mode (message detail is kept per cycle and edge only; docs/VIEWER.md).';
      return;
    }
    const i = p.robot;
    const lanes = [i].concat(p.neighbours.filter(j => j !== i));
    for (const r of p.inbox) if (r.fate !== 'out_of_range' && !lanes.includes(r.src)) lanes.push(r.src);
    for (const s of p.sent) for (const d of s.decisions) if (d.fate !== 'out_of_range' && !lanes.includes(d.dst)) lanes.push(d.dst);
    const shown = lanes.slice(0, 12);
    const laneOf = new Map(shown.map((r, q) => [r, q]));
    // the messages: broadcasts of i (arrows to the lanes) and of the lanes to i, in log order
    const items = [];
    for (const s of p.sent) items.push({ b: s.b, src: i, dec: s.decisions.filter(d => laneOf.has(d.dst)) });
    const byB = new Map();
    for (const r of p.inbox) if (laneOf.has(r.src)) {
      if (!byB.has(r.b)) byB.set(r.b, { b: r.b, src: r.src, dec: [] });
      byB.get(r.b).dec.push({ dst: i, fate: r.fate });
    }
    for (const v of byB.values()) items.push(v);
    items.sort((a, b) => phaseOf(a.b) - phaseOf(b.b) || a.b - b.b);  // by phase, then as logged
    const W = 600, lh = 26, top = 26, left = 58, H = top + shown.length * lh + 22;
    const dx = items.length ? Math.min(22, (W - left - 16) / items.length) : 10;
    title.textContent = 'Sequence chart: cycle ' + p.cycle + ' (t = ' + (C ? CT[cur.c].toFixed(2) : '–') + ' s), robot ' + i +
      ' and its neighbours; x: phase, then order in the log';
    const svg = el('svg', { width: W, height: H, viewBox: '0 0 ' + W + ' ' + H, id: 'seq-svg' }, host);
    const defs = el('defs', {}, svg);
    for (const [name, col] of Object.entries(FATE_COLOR)) {
      const m = el('marker', { id: 'ah-' + name, viewBox: '0 0 10 10', refX: 9, refY: 5, markerWidth: 6, markerHeight: 6, orient: 'auto-start-reverse' }, defs);
      el('path', { d: 'M0,0 L10,5 L0,10 z', fill: col }, m);
    }
    const laneY = q => top + q * lh + lh / 2;
    shown.forEach((r, q) => {
      el('line', { x1: left, x2: W - 6, y1: laneY(q), y2: laneY(q), stroke: '#bbb', 'stroke-width': r === i ? 2 : 1 }, svg);
      el('circle', { cx: 10, cy: laneY(q), r: 4, fill: robotColor(r) }, svg);
      el('text', { x: 18, y: laneY(q) + 4, 'font-weight': r === i ? 'bold' : 'normal' }, svg, 'robot ' + r);
    });
    let lastPhase = null;
    items.forEach((it, q) => {
      const x = left + 8 + q * dx, ph = phaseOf(it.b);
      if (ph !== lastPhase) {
        el('line', { x1: x - dx / 2, x2: x - dx / 2, y1: 12, y2: H - 4, stroke: '#ddd', 'stroke-dasharray': '2,2' }, svg);
        el('text', { x: x - dx / 2 + 2, y: 20, fill: cur.phase === ph ? '#c77700' : '#666', 'font-weight': cur.phase === ph ? 'bold' : 'normal' },
           svg, ph === -1 ? 'B' : 'it ' + ph);
        lastPhase = ph;
      }
      const ys = laneY(laneOf.get(it.src));
      el('circle', { cx: x, cy: ys, r: 2.5, fill: '#333' }, svg);
      for (const d of it.dec) {
        const yd = laneY(laneOf.get(d.dst)), col = FATE_COLOR[d.fate] || '#000', x2 = x + dx * 0.8;
        if (d.fate === 'delivered') {
          el('line', { x1: x, y1: ys, x2: x2, y2: yd, stroke: col, 'stroke-width': 1.2, 'marker-end': 'url(#ah-delivered)',
                       'data-fate': d.fate }, svg);
        } else if (d.fate === 'out_of_range') {
          el('line', { x1: x, y1: ys, x2: x + (x2 - x) * 0.4, y2: ys + (yd - ys) * 0.4, stroke: col, 'stroke-dasharray': '2,2',
                       'data-fate': d.fate }, svg);
        } else {
          const xm = x + (x2 - x) * 0.6, ym = ys + (yd - ys) * 0.6;
          el('line', { x1: x, y1: ys, x2: xm, y2: ym, stroke: col, 'stroke-width': 1.4, 'data-fate': d.fate }, svg);
          el('text', { x: xm - 4, y: ym + 4, fill: col, 'font-weight': 'bold' }, svg, '\u00d7');
        }
      }
    });
    if (!items.length) el('text', { x: left, y: H - 2, fill: '#777' }, svg, 'no message to or from another robot this cycle');
    else if (shown.length === 1) el('text', { x: left, y: H - 2, fill: '#777' }, svg, 'its broadcasts reached no robot in range');
    if (lanes.length > shown.length) el('text', { x: left, y: H - 2, fill: '#777' }, svg, (lanes.length - shown.length) + ' more peers not shown');
  }

  // ---- header and legend -----------------------------------------------------------------------
  document.getElementById('mode').textContent = DETAIL ? 'message detail' :
    M.cycle_stride > 1 ? 'aggregated per ' + M.cycle_stride + ' MPC cycles and edge' : 'aggregated per cycle and edge';
  if (!DETAIL) document.getElementById('nb-what').textContent =
    '(any message delivered in ' + (M.cycle_stride > 1 ? 'these ' + M.cycle_stride + ' cycles' : 'this cycle') + ')';
  document.getElementById('runinfo').textContent = N + ' robots, ' +
    (M.cycle_stride > 1 ? C + ' blocks of ' + M.cycle_stride + ' MPC cycles' : C + ' MPC cycles') + ', r = ' + R + ' m, status ' + M.status +
    (DOWN.length ? ', crashed robots grey and crossed' : '') + (M.orphan_decisions ? ', ' + M.orphan_decisions + ' decisions without a logged broadcast not shown' : '');
  const legend = document.getElementById('legend');
  const li = (color, text, dash) => '<span><span class="k" style="border-top-color:' + color + ';' + (dash ? 'border-top-style:dashed' : '') + '"></span>' + esc(text) + '</span>';
  legend.innerHTML = li('#111', 'curve \u03c6 = 0') + li(FATE_COLOR.delivered, 'delivered (half-line from the sender)') +
    FATES.filter(isLossName).map(f => li(FATE_COLOR[f], f.replace(/_/g, ' '))).join('') +
    li(FATE_COLOR.out_of_range, 'out of range (not a loss)' + (SHOW_OOR ? '' : ': hidden above 60 robots'), true) +
    li('#c00000', 'collision (< 2r)') + li('#ff9800', 'near miss (safety circle; < ' + M.near_miss_factor + '\u00b72r)') +
    '<span class="muted">each robot draws the half of an edge next to it: its messages to the other robot, the delivered share in green from the sender, then the lost share in the colour of the most frequent cause; circles: safety radius r; trails: last ' + TRAIL_S + ' s; wheel zooms, drag pans, double-click resets</span>';

  // ---- the test and scripting API ------------------------------------------------------------
  window.replay = {
    meta: M,
    state: state,
    seek: seek,
    seekCycle: (cycle, iteration) => {
      const c = Array.prototype.indexOf.call(CYC, cycle);
      if (c < 0) throw new Error('no cycle ' + cycle);
      return seekCycleIndex(c, iteration === undefined ? null : iteration);
    },
    stepIteration: stepIteration,
    stepCycle: d => seekCycleIndex(cur.c + d, null),
    select: select,
    panel: panel,
    current: () => ({ t: cur.t, cycle: C ? CYC[cur.c] : null, iteration: cur.phase, selected: cur.selected, playing: cur.playing }),
    play: play, pause: pause,
    setSpeed: s => { cur.speed = s; },
    project: (x, y) => [px(x), py(y)],
    focus: focus,
    resetView: () => { zoom.z = 1; zoom.x = 0; zoom.y = 0; draw(); },
    robotColor: robotColor,
    cycles: () => Array.from(CYC),
    cycleTimes: () => Array.from(CT),
  };
  // replay.html#t=30 opens at t = 30 s (a link to a moment of the run); so does changing the hash.
  function seekHash() {
    const m = /^#t=([0-9]*\.?[0-9]+)$/.exec(location.hash);
    if (!m) return false;
    seek(Math.min(Math.max(parseFloat(m[1]), S ? T[0] : 0), S ? T[S - 1] : 0));
    return true;
  }
  window.addEventListener('hashchange', seekHash);
  if (!seekHash()) draw();
  window.replay.ready = true;
})();
