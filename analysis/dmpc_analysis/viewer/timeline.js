// replay.html, timeline.js: The timeline: the loss/stale strip, the clock, seeking, stepping and playing.
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.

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
      't = ' + st.t.toFixed(AIR ? 6 : 2) + ' s  cycle ' + st.cycle + '/' + (C ? CYC[C - 1] : 0) +
      (M.cycle_stride > 1 ? ' (+' + (M.cycle_stride - 1) + ' aggregated)' : '') + '  ' + phaseLabel(cur.phase) +
      '  lost ' + (C ? (100 * lossShare[cur.c]).toFixed(0) : 0) + '%, stale ' + st.stale +
      (st.busy && st.busy.mean !== null ? ', channel busy ' + (100 * st.busy.mean).toFixed(0) + '%' : '') +
      (st.air ? ', ' + st.air.length + ' on the air' : '') +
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
      else if (AIR && N <= 200) draw();  // the frames on the air change within a cycle
      if (cur.t >= tEnd) { pause(); return; }
    }
    lastFrame = now;
    requestAnimationFrame(frame);
  }
  function play() { cur.playing = true; lastFrame = null; playBtn.textContent = 'pause'; requestAnimationFrame(frame); }
  function pause() { cur.playing = false; playBtn.textContent = 'play'; draw(); }
