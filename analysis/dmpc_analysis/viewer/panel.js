// replay.html, panel.js: Selection and the robot panel: state, θ and residual plots, neighbours, inbox.
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.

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
    const out = { robot: i, t: cur.t, cycle: C ? CYC[c] : null, sample_t: T[k],
             x: num(X[k * N + i]), y: num(Y[k * N + i]), theta1: num(TH1[k * N + i]), theta2: num(TH2[k * N + i]),
             phi: PHI ? num(PHI[k * N + i]) : null, neighbour_count: nbCount === 65535 ? null : nbCount,
             neighbours: ib.neighbours, iterations: iters, residuals: res, inbox: ib.rows, sent: ib.sent,
             expected: expected, stale: stale };
    if (RCH) out.channel = robotChannelAt(i, c);  // a shared radio channel: the robot's figures this cycle (channel.js)
    return out;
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
    if (RCH) plotRobotChannel(i, cur.c);  // a shared radio channel (channel.js)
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

  const PLOTTED = {};  // what each plot last drew (window.replay.plotted(id)): its series, range and cursor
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
    if (opts.zero) { lo = Math.min(lo, 0); if (hi <= 0) hi = 1; }  // counts and fractions: from 0
    if (opts.log) { lo = Math.floor(lo); hi = Math.ceil(hi); }
    if (hi - lo < 1e-12) { lo -= 0.5; hi += 0.5; }
    PLOTTED[id] = { title: opts.title, t_cursor: tCursor, lo: lo, hi: hi,
                    series: series.map(s => ({ label: s.label, t: Array.from(s.t), y: Array.from(s.y, num) })) };
    const t0 = opts.t0, t1 = opts.t1 > t0 ? opts.t1 : t0 + 1;
    const top = opts.zero ? hi + 0.12 * (hi - lo) : hi;  // from 0: the largest value below the frame, not on it
    const X_ = t => L + (t - t0) / (t1 - t0) * (W - L - Rm), Y_ = v => Tm + (1 - (tr(v) - lo) / (top - lo)) * (H - Tm - B);
    g.strokeStyle = '#bbb'; g.lineWidth = 1; g.strokeRect(L, Tm, W - L - Rm, H - Tm - B);
    g.fillStyle = '#555'; g.font = '10px sans-serif';
    const tick = v => (opts.log ? '1e' + v : opts.int ? String(Math.round(v)) : v.toPrecision(3));
    g.fillText(tick(hi), 2, opts.zero ? Y_(hi) + 4 : Tm + 8);
    g.fillText(tick(lo), 2, H - B);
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
