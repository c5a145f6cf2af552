// replay.html, view.js: Colours, the view's geometry and the drawing of the scene.
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.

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
    if (AIR) drawAir(g, pos, st.air, discR);  // frames on the air: a ring on each sender (channel.js)
    drawScaleBar(g);
    updateClock(st);
    drawStrip();
    drawAirStrip(st);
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
