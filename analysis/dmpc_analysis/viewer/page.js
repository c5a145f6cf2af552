// replay.html, page.js: The header, the legend, the window.replay API and the #t= hash.
// One of the files of the viewer (plain JS, no libraries), concatenated in the order of
// replay.py's VIEWER_SCRIPTS into one strict function scope of the page: they share its names.

  // ---- header and legend -----------------------------------------------------------------------
  document.getElementById('mode').textContent = DETAIL ? 'message detail' :
    M.cycle_stride > 1 ? 'aggregated per ' + M.cycle_stride + ' MPC cycles and edge' : 'aggregated per cycle and edge';
  if (!DETAIL) document.getElementById('nb-what').textContent =
    '(any message delivered in ' + (M.cycle_stride > 1 ? 'these ' + M.cycle_stride + ' cycles' : 'this cycle') + ')';
  document.getElementById('runinfo').textContent = N + ' robots, ' +
    (M.cycle_stride > 1 ? C + ' blocks of ' + M.cycle_stride + ' MPC cycles' : C + ' MPC cycles') + ', r = ' + R + ' m, status ' + M.status +
    (DOWN.length ? ', crashed robots grey and crossed' : '') + (M.orphan_decisions ? ', ' + M.orphan_decisions + ' decisions without a logged broadcast not shown' : '') +
    (CHM ? ', shared radio channel' + (CHS && CHS.mac ? ' (' + CHS.mac + (CHS.phy ? ', ' + CHS.phy : '') + ')' : '') + ': ' + channelNote() : '');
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
    plotted: id => PLOTTED[id] || null,
  };
  if (CH) {  // a shared radio channel (channel.js)
    window.replay.stepFrame = stepFrame;
    window.replay.channel = () => ({
      frames_total: CHM.frames_total, frames_kept: CHM.frames_kept, frame_stride: CHM.frame_stride,
      frames_until_s: CHM.frames_until_s, note: channelNote(),
      busy: { mean: Array.from(BUSY.mean, num), min: Array.from(BUSY.min, num), max: Array.from(BUSY.max, num) },
      frames: AIR ? AIR.n : 0, colors: { on_air: AIR_OK, lost: AIR_LOST } });
    window.replay.robotChannel = robotChannel;  // the robot panel's channel figures of robot i, per kept cycle
  }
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
