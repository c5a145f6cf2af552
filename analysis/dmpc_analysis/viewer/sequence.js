// replay.html, sequence.js: The sequence chart of one cycle.
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.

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
