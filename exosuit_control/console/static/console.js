// exosuit console page: live plots (plotly.js, served from the installed plotly wheel), the
// nodes' safety state, and controls that go through the nodes' own parameter and lifecycle
// services. Written for this project; see docs/console.md.
'use strict';

const state = {
  token: null, session: null, console: null, seq: 0, stale: false,
  last: {}, tables: {}, excitationSeen: false, params: {},
  // Frames received and plot updates drawn, for the tests and the bench (a JavaScript object,
  // not the DOM: an attribute written at every frame would make the browser restyle the page).
  stats: { frames: 0, plots: 0 },
};
window.consoleStats = state.stats;

// -- the token: from ?token=... (then out of the address bar), kept for this tab only --------
(function takeToken() {
  const url = new URL(window.location.href);
  const given = url.searchParams.get('token');
  if (given) {
    sessionStorage.setItem('exosuit-console-token', given);
    url.searchParams.delete('token');
    window.history.replaceState(null, '', url.pathname + url.search);
  }
  state.token = sessionStorage.getItem('exosuit-console-token');
})();

const $ = (id) => document.getElementById(id);

function logLine(text, kind) {
  const li = document.createElement('li');
  li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  if (kind) li.className = kind;
  $('log').prepend(li);
  while ($('log').children.length > 200) $('log').lastChild.remove();
}

function showResult(what, result) {
  const ok = result.ok;
  const text = `${what}: ${ok ? 'done' : 'refused'}${result.reason ? ' — ' + result.reason : ''}`;
  $('result').textContent = text;
  $('result').className = ok ? 'ok' : 'refused';
  logLine(text, ok ? 'ok' : 'refused');
}

// -- controls -------------------------------------------------------------------------------
function setAccess() {
  const can = !!state.session && !state.stale;
  document.querySelectorAll('#controls button, #controls input, #controls select, #stop, #release, #stop-cancel')
    .forEach((el) => { el.disabled = !can; });
  $('access').textContent = state.stale ? 'stale page: reload' : (can ? 'control' : 'read-only');
  $('access').className = 'badge ' + (can ? 'control' : 'readonly');
}

async function post(path, body, what) {
  if (!state.session || state.stale) {
    showResult(what, { ok: false, reason: 'read-only page: open the URL with the token' });
    return null;
  }
  state.seq += 1;
  let response;
  try {
    response = await fetch(path, {
      method: 'POST',
      headers: {
        'Content-Type': 'application/json',
        'Authorization': `Bearer ${state.token}`,
        'X-Console-Id': state.console,
        'X-Console-Session': state.session,
        'X-Console-Seq': String(state.seq),
      },
      body: JSON.stringify(body || {}),
    });
  } catch (err) {
    // Never retried: a command that did not go out is not sent later.
    showResult(what, { ok: false, reason: `not sent: ${err}` });
    return null;
  }
  let result;
  try { result = await response.json(); } catch (err) {
    result = { ok: false, reason: `HTTP ${response.status}` };
  }
  if (response.status === 403 || response.status === 409) {
    state.stale = response.status === 409;
    if (response.status === 403) state.session = null;
    setAccess();
  }
  showResult(what, result);
  return result;
}

function parseValue(text) {
  const t = text.trim();
  if (t === 'true') return true;
  if (t === 'false') return false;
  if (t !== '' && !Number.isNaN(Number(t))) return Number(t);
  return t;  // the node refuses what it cannot take, and says why
}

async function setParam(node, name, value, input) {
  const result = await post('/api/param', { node, name, value },
    `set ${node} ${name} = ${JSON.stringify(value)}`);
  if (input && result && !result.ok) {
    // Refused: the field shows the node's value again, not the one it refused.
    const current = ((state.frame || {}).parameters || {})[node] || {};
    if (current[name] !== undefined) input.value = String(current[name]);
  }
  return result;
}

function wireControls() {
  document.querySelectorAll('button[data-node]').forEach((button) => {
    button.addEventListener('click', () => {
      const input = $(button.dataset.input);
      setParam(button.dataset.node, button.dataset.name, parseValue(input.value), input);
    });
  });
  document.querySelectorAll('input[name=mode]').forEach((radio) => {
    radio.addEventListener('change', () => setParam('agc_controller', 'mode', radio.value));
  });
  $('set-any').addEventListener('click', () => {
    setParam($('any-node').value, $('any-name').value, parseValue($('any-value').value));
  });
  $('any-node').addEventListener('change', fillNames);
  $('stop').addEventListener('click', () => post('/api/stop', {}, 'STOP'));
  $('stop-cancel').addEventListener('click', () => post('/api/stop/cancel', {}, 'cancel STOP retries'));
  $('release').addEventListener('click', () => {
    if (window.confirm('Release STOP? Torque resumes after the watchdog recovery.')) {
      post('/api/release', {}, 'release STOP');
    }
  });
  $('trial-start').addEventListener('click', () => post('/api/trial/start', {}, 'start trial'));
  $('trial-stop').addEventListener('click', () => {
    if (window.confirm('Stop the trial? It ends at the current step and cannot be restarted.')) {
      post('/api/trial/stop', {}, 'stop trial');
    }
  });
  $('cable-deactivate').addEventListener('click', () => post(
    '/api/lifecycle', { node: 'cable_transmission', transition: 'deactivate' }, 'deactivate cable'));
  $('cable-activate').addEventListener('click', () => post(
    '/api/lifecycle', { node: 'cable_transmission', transition: 'activate' }, 'activate cable'));
  $('record-start').addEventListener('click', () => post(
    '/api/record/start', $('bag').value ? { path: $('bag').value } : {}, 'start recording'));
  $('record-stop').addEventListener('click', () => post('/api/record/stop', {}, 'stop recording'));
}

function fillNames() {
  const rows = state.tables[$('any-node').value] || [];
  const select = $('any-name');
  select.replaceChildren();
  rows.filter((row) => row.live && row.name !== 'estop' && row.name !== 'motor.stop').forEach((row) => {
    const option = document.createElement('option');
    option.value = row.name;
    option.textContent = row.name + (row.unit ? ` [${row.unit}]` : '');
    option.title = row.description;
    select.append(option);
  });
}

async function loadTables() {
  const response = await fetch('/api/tables');
  state.tables = await response.json();
  const select = $('any-node');
  Object.keys(state.tables).forEach((node) => {
    const option = document.createElement('option');
    option.value = option.textContent = node;
    select.append(option);
  });
  fillNames();
}

async function openSession() {
  if (!state.token) { setAccess(); return; }
  const response = await fetch('/api/session', {
    method: 'POST', headers: { 'Authorization': `Bearer ${state.token}` },
  });
  const result = await response.json();
  if (response.ok && result.ok) {
    state.session = result.session;
    state.console = result.console;
    logLine('control session opened', 'ok');
  } else {
    sessionStorage.removeItem('exosuit-console-token');
    logLine(`read-only: ${result.reason}`, 'refused');
  }
  setAccess();
}

// -- plots ----------------------------------------------------------------------------------
// One figure, one time axis. What a Plotly redraw costs is its axes (their ticks and labels
// laid out and measured again), not the lines: Plotly.extendTraces redraws everything, some
// 60 ms of the browser's CPU per call on the machine of docs/performance.md. So the axes stay
// put and only the lines move: the time axis shows a window of WINDOW_S s that jumps on by
// half its width when the newest sample reaches its right end (a sweep, as on a scope), and
// each y axis keeps its range until a line leaves it (then it grows, with a margin) or the
// window jumps (then it fits what it shows). Between those Plotly.animate draws the new lines
// without touching the axes (redraw: false).
const ROWS = [  // [y axis title, traces [key, name, axis]]
  ['angle (rad)', [['theta', 'θ', 'y'], ['theta_ref', 'θʳ', 'y']]],
  ['torque (N·m)', [['tau_h', 'τ_h', 'y2'], ['tau_a', 'τ_a', 'y2'],
    ['tau_m', 'τ_m (right)', 'y3']]],
  ['σ (kg·m)', [['sigma_hat', 'σ̂', 'y4'], ['sigma', 'σ (plant)', 'y4']]],
  ['power (W)', [['power', 'metabolic power', 'y5'], ['energy', 'metabolic energy (J, right)', 'y6']]],
  ['excitation', [['excitation', 'excitation', 'y7']]],
];
const TRACES = ROWS.flatMap(([, traces]) => traces);
const AXES = [...new Set(TRACES.map(([, , axis]) => axis))];
const WINDOW_S = 20;  // sim seconds the time axis spans
const MAX_POINTS = 2000;  // per trace, whatever the rate of samples

const plot = {
  series: TRACES.map(() => ({ x: [], y: [] })),
  start: null,  // the time axis shows [start, start + WINDOW_S]
  ranges: {},  // y axis id -> [low, high] as drawn
  busy: false,  // a Plotly call in flight: the next waits (its samples stay queued)
  credit: 1,  // plot updates due (see draw)
  seen: null,  // when draw last ran (ms)
};

function layoutName(axis) { return axis === 'y' ? 'yaxis' : `yaxis${axis.slice(1)}`; }

// One colour per trace (Plotly's default ones, in its order), named in a legend of the page's
// own: Plotly's legend is laid out again at every update, a tenth of what one costs.
const COLOURS = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2',
  '#7f7f7f', '#bcbd22', '#17becf'];

function makeLegend() {
  const legend = $('legend');
  TRACES.forEach(([key, name], i) => {
    const item = document.createElement('span');
    item.className = 'item';
    item.dataset.key = key;
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = COLOURS[i % COLOURS.length];
    item.append(swatch, name);
    legend.append(item);
  });
}

function makePlots() {
  makeLegend();
  const data = TRACES.map(([, name, axis], i) => ({
    x: [], y: [], name, mode: 'lines', type: 'scatter', yaxis: axis, xaxis: 'x',
    line: { color: COLOURS[i % COLOURS.length] } }));
  const n = ROWS.length, gap = 0.035, h = (1 - gap * (n - 1)) / n;
  const domain = (row) => [1 - (row + 1) * h - row * gap, 1 - row * h - row * gap];
  // Tick labels may overflow (they never do here): otherwise Plotly measures every label of
  // every axis at every redraw to hide those that would.
  const axis = (title, row, extra) => ({ title: { text: title, font: { size: 11 } }, domain: domain(row),
    anchor: 'x', autorange: false, range: [-1, 1], ticklabeloverflow: 'allow', ...extra });
  const layout = {
    height: 1000, margin: { l: 80, r: 70, t: 10, b: 40 }, uirevision: 'plots', hovermode: false,
    showlegend: false,
    xaxis: { title: { text: 't (s, the samples’ stamps)' }, anchor: 'y7', autorange: false,
      range: [0, WINDOW_S], ticklabeloverflow: 'allow' },
    yaxis: axis('θ (rad)', 0), yaxis2: axis('τ (N·m)', 1),
    yaxis3: axis('τ_m (N·m)', 1, { overlaying: 'y2', side: 'right', zeroline: false }),
    yaxis4: axis('σ (kg·m)', 2), yaxis5: axis('power (W)', 3),
    yaxis6: axis('energy (J)', 3, { overlaying: 'y5', side: 'right', zeroline: false }),
    yaxis7: axis('excitation', 4),
  };
  for (const a of AXES) plot.ranges[a] = [-1, 1];
  Plotly.newPlot('plots', data, layout, { displayModeBar: false, responsive: true, staticPlot: true });
}

// Samples are queued as frames come and drawn at most PLOT_PERIOD apart: a busy browser draws
// less often but never falls behind the data.
const pending = {};

function queueSamples(samples) {
  TRACES.forEach(([key], i) => {
    const s = samples[key];
    if (!s || s[1] === null) return;
    const seen = state.last[key];
    if (seen && seen[0] === s[0] && seen[1] === s[1]) return;  // nothing new
    (pending[i] = pending[i] || []).push(s);
  });
  for (const key of Object.keys(samples)) state.last[key] = samples[key];
}

// The range a y axis needs for [low, high]: a quarter of the span more on either side (so
// that a growing line does not make it change at every frame).
function padded(low, high) {
  const span = high - low;
  const pad = span > 0 ? 0.25 * span : Math.max(1e-3, 0.1 * Math.abs(high));
  return [low - pad, high + pad];
}

function axisExtents() {
  const extents = {};
  TRACES.forEach(([, , axis], i) => {
    const ys = plot.series[i].y;
    if (!ys.length) return;
    const e = extents[axis] || (extents[axis] = [Infinity, -Infinity]);
    for (const y of ys) {
      if (y < e[0]) e[0] = y;
      if (y > e[1]) e[1] = y;
    }
  });
  return extents;
}

function drawPlots() {
  const which = Object.keys(pending).map(Number);
  if (!which.length || plot.busy) return false;
  let newest = -Infinity;
  for (const i of which) {
    const last = pending[i][pending[i].length - 1][0];
    if (last > newest) newest = last;
  }
  const layout = {};
  if (plot.start === null || newest < plot.start) {  // the first samples, or a new trial
    plot.series.forEach((s) => { s.x.length = 0; s.y.length = 0; });
    plot.start = Math.max(0, newest - WINDOW_S / 2);
    layout['xaxis.range'] = [plot.start, plot.start + WINDOW_S];
  } else if (newest > plot.start + WINDOW_S) {  // the sweep reached the end: on by half
    plot.start = Math.max(plot.start + WINDOW_S / 2, newest - WINDOW_S / 2);
    layout['xaxis.range'] = [plot.start, plot.start + WINDOW_S];
  }
  const jumped = 'xaxis.range' in layout;
  for (const i of which) {
    const s = plot.series[i];
    for (const [x, y] of pending[i]) { s.x.push(x); s.y.push(y); }
    delete pending[i];
  }
  const all = jumped ? plot.series.map((_, i) => i) : which;
  for (const i of all) {  // drop what left the window
    const s = plot.series[i];
    let drop = 0;
    while (drop < s.x.length && s.x[drop] < plot.start) drop += 1;
    drop = Math.max(drop, s.x.length - MAX_POINTS);
    if (drop > 0) { s.x.splice(0, drop); s.y.splice(0, drop); }
  }
  for (const [axis, [low, high]] of Object.entries(axisExtents())) {
    const [a, b] = plot.ranges[axis];
    if (jumped || low < a || high > b) {
      const range = padded(low, high);
      plot.ranges[axis] = range;
      if (range[0] !== a || range[1] !== b) layout[`${layoutName(axis)}.range`] = range;
    }
  }
  plot.busy = true;
  const done = () => { plot.busy = false; state.stats.plots += 1; };
  const failed = () => { plot.busy = false; };
  if (Object.keys(layout).length) {
    // The axes change (rarely): one full redraw with the new lines.
    Plotly.update('plots', { x: all.map((i) => plot.series[i].x.slice()),
      y: all.map((i) => plot.series[i].y.slice()) }, layout, all).then(done, failed);
  } else {
    // Only the lines: drawn without laying the axes out again.
    Plotly.animate('plots', {
      data: which.map((i) => ({ x: plot.series[i].x.slice(), y: plot.series[i].y.slice() })),
      traces: which,
    }, { transition: { duration: 0 }, frame: { duration: 0, redraw: false }, mode: 'immediate' })
      .then(done, failed);
  }
  return true;
}

const VALUES = [
  ['theta', 'θ', 'rad'], ['theta_ref', 'θʳ', 'rad'], ['tau_h', 'τ_h', 'N·m'],
  ['tau_a', 'τ_a', 'N·m'], ['tau_m', 'τ_m', 'N·m'],
  ['sigma_hat', 'σ̂', 'kg·m'], ['sigma', 'σ (plant)', 'kg·m'],
  ['inertia_hat', 'Θ̂ I', 'kg·m²'], ['damping_hat', 'Θ̂ b', 'N·m·s/rad'],
  ['power', 'metabolic power', 'W'], ['energy', 'metabolic energy', 'J'],
  ['excitation', 'excitation', ''],
];

function updateValues(samples) {
  const body = $('values').tBodies[0];
  if (!body.children.length) {
    for (const [key, label, unit] of VALUES) {
      const tr = document.createElement('tr');
      tr.innerHTML = '<th></th><td class="num"></td><td class="unit"></td><td class="stamp"></td>';
      tr.children[0].textContent = label;
      tr.children[1].id = `v-${key}`;
      tr.children[2].textContent = unit;
      tr.children[3].id = `t-${key}`;
      body.append(tr);
    }
  }
  for (const [key] of VALUES) {
    const s = samples[key];
    const cell = $(`v-${key}`);
    if (!s || s[1] === null) { setText(cell, '–'); cell.dataset.value = ''; continue; }
    setText(cell, Number(s[1]).toPrecision(5));
    cell.dataset.value = String(s[1]);
    cell.dataset.stamp = String(s[0]);
    setText($(`t-${key}`), `t = ${Number(s[0]).toFixed(3)} s`);
  }
}

const SAFETY_KEYS = ['estop', 'lifecycle', 'watchdog_trips', 'extra_publishers', 'slack',
  'limited', 'rate_limited', 'missed_commands', 'refused_commands', 'stale', 'malformed',
  'internal_errors', 'adaptation', 'envelope trips', 'envelope no_reading', 'envelope speed',
  'envelope range_of_motion', 'envelope elbow_torque'];

function updateNodes(nodes) {
  const body = $('nodes').tBodies[0];
  const names = Object.keys(nodes);
  for (const name of names) {
    const node = nodes[name];
    let tr = $(`node-${name}`);
    if (!tr) {
      tr = document.createElement('tr');
      tr.id = `node-${name}`;
      tr.innerHTML = '<th></th><td class="alive"></td><td class="message"></td><td class="safety"></td>';
      tr.children[0].textContent = name;
      body.append(tr);
    }
    const level = ['ok', 'warn', 'error', 'stale'][node.level ?? 3] || 'stale';
    const kind = node.alive ? level : 'silent';
    if (tr.className !== kind) tr.className = kind;
    setText(tr.children[1], node.alive ? 'yes' :
      (node.age === null ? 'never heard' : `silent ${Math.round(node.age)} s`));
    setText(tr.children[2], node.message);
    const safety = SAFETY_KEYS.filter((k) => node.values[k] !== undefined && node.values[k] !== '0')
      .map((k) => `${k} ${node.values[k]}`);
    for (const [k, v] of Object.entries(node.values)) {
      if (k.startsWith('then ') || k.startsWith('envelope then ')) safety.push(`${k} ${v}`);
    }
    setText(tr.children[3], safety.join(', '));
  }
}

// The motor stage's envelope (arm_plant's report): a trip in red with its first reason, else
// clear with how many trips there were and the last one's reason.
function updateEnvelope(env) {
  const badge = $('envelope-state');
  if (!env) { setText(badge, ''); badge.className = 'badge'; return; }
  let text;
  if (env.tripped) {
    text = `ENVELOPE: ${env.message || env.reason}`;
  } else {
    text = `envelope clear${env.trips ? ` · ${env.trips} trips, last: ${env.last}` : ''}`;
  }
  setText(badge, text);
  badge.dataset.reason = env.reason;
  badge.className = 'badge ' + (env.tripped ? 'stopped' : 'running');
}

// STOP's two paths (the cable transmission's estop, the motor stage's motor.stop): each latched,
// not reached (the console retries it, attempt n, and why the last failed) or released.
function updateStopPaths(paths) {
  Object.entries(paths || {}).forEach(([node, path]) => {
    const badge = $(`stop-path-${node}`);
    if (!badge) return;
    const shown = path.state || 'unknown';
    let text = `${path.what}: ${shown}`;
    if (shown === 'not reached') {
      text += ` (${path.reason}${path.retrying ? `; retrying, attempt ${path.attempts}` : '; not retried'})`;
    }
    if (path.reported && path.reported !== shown) text += ` · node reports ${path.reported}`;
    setText(badge, text);
    badge.dataset.state = shown;
    badge.className = 'badge ' + ({ latched: 'stopped', released: 'running' }[shown] || 'warn');
  });
}

function updateHeader(frame) {
  setText($('namespace'), frame.namespace);
  const loop = frame.loop;
  const parts = [];
  if (loop.timing) parts.push(loop.timing);
  if (loop.step !== null && loop.step !== undefined) parts.push(`step ${loop.step}${loop.steps && loop.steps !== '0' ? '/' + loop.steps : ''}`);
  if (loop.finished === 'true') parts.push('finished');
  if (loop.missed_commands !== null && loop.missed_commands !== undefined) parts.push(`missed ${loop.missed_commands}`);
  if (loop.on_time_share !== undefined && loop.timing === 'realtime') parts.push(`on time ${(100 * loop.on_time_share).toFixed(2)} %`);
  if (loop.lockstep_steps_per_s) parts.push(`${loop.lockstep_steps_per_s} steps/s`);
  setText($('loop'), parts.join(' · '));
  setText($('stop-state'), frame.stop ? 'STOP LATCHED' : 'running');
  $('stop-state').className = 'badge ' + (frame.stop ? 'stopped' : 'running');
  document.body.classList.toggle('stopped', !!frame.stop);
  updateEnvelope(frame.envelope);
  updateStopPaths(frame.stop_paths);
  const rec = frame.recording;
  setText($('recording'), rec.running ? `recording into ${rec.path}` : (rec.path ? `last bag ${rec.path}` : ''));
  const params = frame.parameters;
  const mode = (params.agc_controller || {}).mode;
  document.querySelectorAll('input[name=mode]').forEach((r) => {
    if (r.checked !== (r.value === mode)) r.checked = r.value === mode;
  });
  for (const [id, node, name] of [['payload', 'arm_plant', 'payload_mass'],
    ['gc-payload', 'agc_controller', 'gc.payload_mass'],
    ['max-motor', 'cable_transmission', 'max_motor_torque'],
    ['max-assist', 'agc_controller', 'max_assist_torque']]) {
    const value = (params[node] || {})[name];
    const input = $(id);
    const before = state.params[id];
    // Show the node's value, unless the operator is typing a new one.
    if (value !== undefined && value !== before && document.activeElement !== input) {
      input.value = String(value);
    }
    state.params[id] = value;
  }
}

// -- live data ------------------------------------------------------------------------------
function connect() {
  const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
  ws.onopen = () => { $('connection').textContent = 'live'; $('connection').className = 'badge live'; };
  ws.onclose = () => {
    $('connection').textContent = 'disconnected: retrying';
    $('connection').className = 'badge lost';
    setTimeout(connect, 1000);
  };
  let first = true;
  ws.onmessage = (event) => {
    // A socket's first frame is the whole state; the next ones leave out what did not change
    // (the nodes' reports, the parameters: once a second at most).
    const message = JSON.parse(event.data);
    const frame = first ? message : { ...state.frame, ...message };
    first = false;
    if (state.console && frame.console !== state.console && !state.stale) {
      state.stale = true;  // another console now: this page's session is not its
      setAccess();
      logLine('the console restarted: reload the page with its new token', 'refused');
    }
    state.stats.frames += 1;
    queueSamples(frame.samples);
    state.frame = frame;
    if (!state.drawing) {
      state.drawing = true;
      window.requestAnimationFrame(draw);
    }
  };
}

const TEXT_PERIOD = 200;  // ms: the numbers and the tables, 5 times a second (the plots: every frame)

// The plots are updated 20 times a second, or N (?plot_rate=N in the URL: fewer for a busy
// machine), every sample that came in between drawn at once.
const PLOT_PERIOD = 1000 / Math.max(1, Math.min(60,
  Number(new URL(window.location.href).searchParams.get('plot_rate')) || 20));

function draw(now) {
  state.drawing = false;
  const frame = state.frame;
  // A plot update is due every PLOT_PERIOD on average, whenever frames come (every 40 ms: 4 of
  // 5 frames are drawn at 20 updates/s); one put off (the last still in flight) is made up for
  // at the next frame, at most one.
  plot.credit = Math.min(2, plot.credit + (now - (plot.seen ?? now)) / PLOT_PERIOD);
  plot.seen = now;
  if (plot.credit >= 1 && drawPlots()) plot.credit -= 1;
  // The text changes the page's layout; a person reads it 5 times a second at most. A change
  // of STOP shows at once.
  if (now - (state.textDrawn || 0) >= TEXT_PERIOD || frame.stop !== state.stopShown) {
    state.textDrawn = now;
    state.stopShown = frame.stop;
    updateValues(frame.samples);
    updateNodes(frame.nodes);
    updateHeader(frame);
  }
}

function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

window.addEventListener('DOMContentLoaded', async () => {
  makePlots();
  wireControls();
  setAccess();
  await loadTables();
  await openSession();
  connect();
});
