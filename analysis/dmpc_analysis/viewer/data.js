// replay.html, data.js: The data (the JSON that replay.py wrote, typed arrays decoded) and the model: state(t).
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.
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
    const out = { t: t, sample_t: T[k], cycle: C ? CYC[c] : null, cycle_t: C ? CT[c] : null, iteration: phase,
                  mode: M.mode, cycle_stride: M.cycle_stride, positions: positions, edges: C ? edgesOf(c, phase) : [],
                  out_of_range_total: AGG ? AGG.oor[c] : undefined, collisions: collisions, near_misses: near_misses,
                  stale: C ? STALE_C[c] : 0 };
    if (CH) { out.busy = busyOf(c); if (AIR) out.air = airState(t); }  // a shared radio channel (channel.js)
    return out;
  }
