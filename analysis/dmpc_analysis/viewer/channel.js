// replay.html, channel.js: The shared radio channel: the frames on the air at t (rings on their senders), the
// busy fraction per cycle and a window of the frames around t (the air strip), stepping from frame to frame.
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.
// A log of the ideal channel has no D.channel: nothing here shows, and the page is as without it.

  const CH = D.channel || null, CHM = M.channel || null;
  const CHS = M.summary && typeof M.summary.channel === 'object' ? M.summary.channel : null;  // the summary's channel figures
  let AIR = null, BUSY = null;
  if (CH) {
    BUSY = { mean: dec(CH.busy_mean), min: dec(CH.busy_min), max: dec(CH.busy_max) };
    if (CH.frames) {  // level full: every frame kept (M.channel says which), by start; times in ns
      const F = CH.frames, dt0 = dec(F.dt0), dur = dec(F.dur), n = dt0.length;
      const t0 = new Float64Array(n), t1 = new Float64Array(n);
      let ns = 0, longest = 0;
      for (let q = 0; q < n; q++) {
        ns += dt0[q];
        t0[q] = ns / 1e9; t1[q] = (ns + dur[q]) / 1e9;  // as the log's t_ns / 1e9
        longest = Math.max(longest, dur[q] / 1e9);
      }
      AIR = { n: n, t0: t0, t1: t1, longest: longest, src: dec(F.src), kind: dec(F.kind), iter: dec(F.iter),
              lost: dec(F.lost) };
    }
  }
  // A frame's label, as the inbox names messages: B the beacon, uk and ck ADMM iteration k's update and z.
  function frameLabel(q) {
    const k = M.kinds[AIR.kind[q]];
    return k === 'beacon' ? 'B' : k === 'update' ? 'u' + AIR.iter[q] : k === 'consensus' ? 'c' + AIR.iter[q] : String(k);
  }
  function lastStartAtOrBefore(t) {  // the largest q with t0[q] <= t (-1 if none); exact, no tolerance
    let lo = 0, hi = AIR.n - 1, ans = -1;
    while (lo <= hi) { const m = (lo + hi) >> 1; if (AIR.t0[m] <= t) { ans = m; lo = m + 1; } else hi = m - 1; }
    return ans;
  }
  // The frames on the air at t: t_start <= t < t_end, in start order.
  function airAt(t) {
    if (!AIR) return [];
    const out = [];
    for (let q = lastStartAtOrBefore(t); q >= 0 && AIR.t0[q] >= t - AIR.longest; q--) if (t < AIR.t1[q]) out.push(q);
    return out.reverse();
  }
  function airState(t) {
    return airAt(t).map(q => ({ src: AIR.src[q], kind: M.kinds[AIR.kind[q]], iteration: AIR.iter[q], label: frameLabel(q),
                                t_start: AIR.t0[q], t_end: AIR.t1[q], lost_to_traffic: AIR.lost[q] }));
  }
  const busyOf = c => (BUSY && c < BUSY.mean.length ? { mean: num(BUSY.mean[c]), min: num(BUSY.min[c]), max: num(BUSY.max[c]) } : null);
  // The next (+1) or previous (-1) frame start from t.
  function frameStart(t, d) {
    if (!AIR || !AIR.n) return null;
    const q = lastStartAtOrBefore(t);
    const r = d > 0 ? q + 1 : (q >= 0 && AIR.t0[q] === t ? q - 1 : q);
    return r >= 0 && r < AIR.n ? AIR.t0[r] : null;
  }
  function stepFrame(d) {
    const t = frameStart(cur.t, d);
    return t === null ? draw() : seek(t);
  }

  // ---- drawing: rings on the senders (view.js calls drawAir) and the air strip -----------------
  const AIR_OK = '#00b8d4', AIR_LOST = '#d500f9', AIR_WIN_S = 0.01;  // ring colours (none of a fate or robot); the strip's window: t +- 5 ms
  function drawAir(g, pos, air, discR) {
    g.font = 'bold 11px sans-serif';
    for (const a of air) {
      const p = pos[a.src];
      if (!p || p.x === null) continue;
      const cx = px(p.x), cy = py(p.y), col = a.lost_to_traffic ? AIR_LOST : AIR_OK;
      g.strokeStyle = col; g.lineWidth = 3; g.setLineDash([]);
      g.beginPath(); g.arc(cx, cy, discR + 7, 0, 2 * Math.PI); g.stroke();
      g.globalAlpha = 0.35; g.lineWidth = 1.5;
      g.beginPath(); g.arc(cx, cy, discR + 12, 0, 2 * Math.PI); g.stroke();
      g.globalAlpha = 1; g.fillStyle = col;
      g.fillText(a.label + (a.lost_to_traffic ? ' \u2717' + a.lost_to_traffic : ''), cx + discR + 9, cy + discR + 14);
    }
  }
  let airCanvas = null;
  const LANES = N <= 16 ? N : 1, LANE_H = N <= 16 ? Math.max(4, Math.min(8, Math.floor(72 / Math.max(1, N)))) : 14;
  const BUSY_H = 36, AIR_TOP = BUSY_H + 14;
  if (CH) {
    airCanvas = document.createElement('canvas');
    airCanvas.id = 'air';
    airCanvas.width = 720; airCanvas.height = AIR_TOP + (AIR ? LANES * LANE_H + 14 : 0);
    airCanvas.style.cssText = 'display:block;border:1px solid #ccc;background:#fff;margin-top:4px;cursor:pointer';
    airCanvas.title = 'the shared radio channel: busy fraction per MPC cycle (click to seek the cycle)' +
      (AIR ? '; below, the frames on the air from t - 5 ms to t + 5 ms, a lane per sender (click to seek that time)' : '');
    const strip0 = document.getElementById('strip');
    strip0.parentNode.insertBefore(airCanvas, strip0.nextSibling);
    airCanvas.addEventListener('click', ev => {
      const r = airCanvas.getBoundingClientRect(), x = (ev.clientX - r.left) / r.width, y = ev.clientY - r.top;
      if (y < AIR_TOP || !AIR) seekCycleIndex(Math.min(C - 1, Math.max(0, Math.floor(x * C))), null);
      else seek(Math.max(0, cur.t + (x - 0.5) * AIR_WIN_S));
    });
    if (AIR) {  // frame steps and slow speeds, for a channel whose frames last a fraction of a millisecond
      const ctl = document.getElementById('b-cnext');
      for (const [id, text, d, title] of [['b-fprev', 'frame \u2039', -1, 'previous frame start (,)'],
                                          ['b-fnext', 'frame \u203a', 1, 'next frame start (.)']]) {
        const b = document.createElement('button');
        b.id = id; b.textContent = text; b.title = title; b.onclick = () => stepFrame(d);
        ctl.parentNode.insertBefore(b, id === 'b-fprev' ? ctl.nextSibling : document.getElementById('b-fprev').nextSibling);
      }
      const sp = document.getElementById('speed');
      for (const v of ['0.05', '0.01']) sp.insertBefore(new Option(v + '\u00d7', v), sp.firstChild);
      document.addEventListener('keydown', ev => {
        if (ev.target.tagName === 'INPUT' && ev.target.type === 'number') return;
        if (ev.key === '.') { ev.preventDefault(); stepFrame(1); } else if (ev.key === ',') { ev.preventDefault(); stepFrame(-1); }
      });
    }
  }
  function channelNote() {
    if (!CHM) return '';
    if (!AIR) return 'frames on the air: not in this log (level ' + CHM.level + ': the busy fraction per cycle only)';
    if (CHM.frames_kept === CHM.frames_total) return CHM.frames_total + ' frames on the air, all shown';
    return 'frames shown: ' + CHM.frames_kept + ' of ' + CHM.frames_total +
      (CHM.frame_stride > 1 ? ', those of 1 MPC cycle in ' + CHM.frame_stride + ' (cycles 0, ' + CHM.frame_stride + ', \u2026)' : '') +
      (CHM.frames_until_s !== null ? ', until t = ' + CHM.frames_until_s.toFixed(2) + ' s' : '') + ': the page\u2019s size budget';
  }
  function drawAirStrip(st) {
    if (!airCanvas) return;
    const g = airCanvas.getContext('2d'), W = airCanvas.width;
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, airCanvas.height);
    let top = 0;
    for (let c = 0; c < C; c++) if (Number.isFinite(BUSY.max[c])) top = Math.max(top, BUSY.max[c]);
    const y = v => BUSY_H - Math.round((BUSY_H - 15) * v / (top || 1));  // 0 at the bottom, the largest under the label
    for (let c = 0; c < C; c++) {
      if (!Number.isFinite(BUSY.mean[c])) continue;
      const x0 = Math.floor(c * W / C), w = Math.max(1, Math.floor((c + 1) * W / C) - x0);
      g.fillStyle = 'rgba(19,141,144,0.25)'; g.fillRect(x0, y(BUSY.max[c]), w, Math.max(1, y(BUSY.min[c]) - y(BUSY.max[c])));
      g.fillStyle = '#0b5d5f'; g.fillRect(x0, y(BUSY.mean[c]) - 1, w, 2);
    }
    if (C) { const x = (cur.c + 0.5) * W / C; g.fillStyle = '#000'; g.fillRect(x - 0.75, 0, 1.5, BUSY_H); }
    g.font = '10px sans-serif'; g.fillStyle = '#333';
    const b = busyOf(cur.c);
    g.fillText('channel busy per cycle (mean over robots, band min\u2013max; max ' + (100 * top).toFixed(1) + '%)' +
               (b && b.mean !== null ? ', this cycle ' + (100 * b.mean).toFixed(1) + '%' : '') + '   ' + channelNote(), 4, 10);
    if (!AIR) return;
    const tl = st.t - AIR_WIN_S / 2, xs = t => (t - tl) / AIR_WIN_S * W;
    g.fillStyle = '#333';
    g.fillText('frames on the air, t \u2212 5 ms \u2026 t + 5 ms' + (LANES > 1 ? ', a lane per sender' : '') + ': ' +
               st.air.length + ' at t = ' + st.t.toFixed(6) + ' s' +
               (st.air.length ? ' (' + st.air.map(a => a.src + ' ' + a.label).join(', ') + ')' : ''), 4, AIR_TOP - 3);
    for (let q = Math.max(0, lastStartAtOrBefore(tl - AIR.longest)); q < AIR.n && AIR.t0[q] < tl + AIR_WIN_S; q++) {
      if (AIR.t1[q] < tl) continue;
      const lane = LANES > 1 ? AIR.src[q] : 0, x0 = xs(AIR.t0[q]), w = Math.max(1, xs(AIR.t1[q]) - x0);
      g.globalAlpha = LANES > 1 ? 1 : 0.5;
      g.fillStyle = robotColor(AIR.src[q]); g.fillRect(x0, AIR_TOP + lane * LANE_H + 1, w, LANE_H - 2);
      if (AIR.lost[q]) { g.globalAlpha = 1; g.fillStyle = AIR_LOST; g.fillRect(x0, AIR_TOP + lane * LANE_H, w, 2); }
    }
    g.globalAlpha = 1;
    const yb = AIR_TOP + LANES * LANE_H;
    g.fillStyle = '#000'; g.fillRect(W / 2 - 0.75, AIR_TOP, 1.5, LANES * LANE_H);
    g.fillStyle = '#666';
    for (const [f, text] of [[0, '\u22125 ms'], [0.5, 't'], [1, '+5 ms']])
      g.fillText(text, Math.min(W - g.measureText(text).width - 2, Math.max(2, f * W - g.measureText(text).width / 2)), yb + 11);
  }

  // ---- the selected robot's own channel figures (the robot panel; panel.js calls plotRobotChannel) -----
  // Per kept cycle (a block of M.cycle_stride cycles when strided; replay.py budgets them with
  // the rest of the page): from its channel.sample, the busy fraction it sensed (NaN: no sample;
  // then its counts are null too), the frames it sent and those that collided, and the
  // receptions it lost to the traffic; from the receiver decisions (D.msg, or the aggregates),
  // those it lost per fate, by the message's cycle.
  const RCH = CH && CH.robot_busy ? { busy: dec(CH.robot_busy), sent: dec(CH.robot_sent), collided: dec(CH.robot_collided),
                                      rx_lost: dec(CH.robot_rx_lost) } : null;
  const TRAFFIC_FATES = ['collision', 'preamble_missed', 'half_duplex'].filter(f => FATES.includes(f));
  let rchCache = null;  // robotChannel of the last robot asked for: the series do not depend on t
  function robotChannel(i) {
    if (!RCH) return null;
    if (rchCache && rchCache.robot === i) return rchCache;
    const busy = [], sent = [], collided = [], rx = [], lost = {};
    for (const f of TRAFFIC_FATES) lost[f] = new Array(C).fill(0);
    for (let c = 0; c < C; c++) {
      const o = c * N + i, ok = Number.isFinite(RCH.busy[o]);
      busy.push(ok ? RCH.busy[o] : null);
      sent.push(ok ? RCH.sent[o] : null); collided.push(ok ? RCH.collided[o] : null); rx.push(ok ? RCH.rx_lost[o] : null);
    }
    const codes = TRAFFIC_FATES.map(f => FATES.indexOf(f));
    if (DETAIL) {
      for (let b = 0; b < MSG.cycle.length; b++)
        for (let q = decOff[b]; q < decOff[b + 1]; q++) {
          if (MSG.dst[q] !== i) continue;
          const k = codes.indexOf(MSG.fate[q]);
          if (k >= 0) lost[TRAFFIC_FATES[k]][MSG.cycle[b]]++;
        }
    } else {
      for (let c = 0; c < C; c++)
        for (let r = AGG.off[c]; r < AGG.off[c + 1]; r++)
          if (AGG.dst[r] === i) codes.forEach((f, k) => { lost[TRAFFIC_FATES[k]][c] += AGG.counts[r * FATES.length + f]; });
    }
    rchCache = { robot: i, cycles: Array.from(CYC), t: Array.from(CT), busy_fraction: busy, frames_sent: sent,
                 frames_collided: collided, rx_lost_to_traffic: rx, lost: lost };
    return rchCache;
  }
  // The robot's figures in kept cycle c (panel()'s `channel`).
  function robotChannelAt(i, c) {
    const r = robotChannel(i);
    if (!r || !C) return null;
    const lost = {};
    for (const f of TRAFFIC_FATES) lost[f] = r.lost[f][c];
    return { busy_fraction: r.busy_fraction[c], frames_sent: r.frames_sent[c], frames_collided: r.frames_collided[c],
             rx_lost_to_traffic: r.rx_lost_to_traffic[c], lost: lost };
  }
  if (RCH) {
    const box = document.createElement('div');
    box.id = 'robot-channel';
    box.innerHTML = '<div><b>Channel</b> <span class="muted">(this robot, per ' +
      (M.cycle_stride > 1 ? 'block of ' + M.cycle_stride + ' MPC cycles' : 'MPC cycle') + ')</span>: <span id="ch-now"></span></div>' +
      ['ch-busy-plot', 'ch-frames-plot', 'ch-lost-plot'].map(id => '<canvas id="' + id + '" width="420" height="90"></canvas>').join('');
    const after = document.getElementById('robot-iters');
    after.parentNode.insertBefore(box, after.nextSibling);
  }
  const nice = f => f.replace(/_/g, ' ');
  const TRAFFIC_DASH = { collision: [], preamble_missed: [4, 3], half_duplex: [1, 2] };
  function plotRobotChannel(i, c) {
    if (!RCH) return;
    const r = robotChannel(i), y = a => a.map(v => (v === null ? NaN : v)), t = r.t;
    const opts = title => ({ t0: T[0], t1: T[S - 1], title: title, step: true, zero: true });
    miniPlot('ch-busy-plot', [{ t: t, y: y(r.busy_fraction), color: robotColor(i), label: 'robot ' + i },
                              { t: t, y: Array.from(BUSY.mean), color: '#999', dash: [4, 3], label: 'mean of all' }],
             cur.t, opts('busy fraction sensed' + (M.cycle_stride > 1 ? ' (block mean)' : '')));
    miniPlot('ch-frames-plot', [{ t: t, y: y(r.frames_sent), color: robotColor(i), label: 'sent' },
                                { t: t, y: y(r.frames_collided), color: AIR_LOST, dash: [4, 3], label: 'collided' }],
             cur.t, Object.assign(opts('frames'), { int: true }));
    miniPlot('ch-lost-plot', TRAFFIC_FATES.map(f => ({ t: t, y: r.lost[f], color: FATE_COLOR[f], dash: TRAFFIC_DASH[f], label: nice(f) })),
             cur.t, Object.assign(opts('receptions lost'), { int: true }));
    const a = robotChannelAt(i, c), pct = v => (v === null ? '\u2013' : (100 * v).toFixed(1) + '%');
    document.getElementById('ch-now').textContent = !a ? '' : 'busy ' + pct(a.busy_fraction) + ' sensed, ' +
      (a.frames_sent === null ? 'no sample' : a.frames_sent + ' frames sent, ' + a.frames_collided + ' collided') +
      '; receptions lost: ' + (TRAFFIC_FATES.map(f => nice(f) + ' ' + a.lost[f]).join(', ') || 'none') +
      (a.rx_lost_to_traffic === null ? '' : ' (the robot counted ' + a.rx_lost_to_traffic + ' lost to the traffic)');
  }
