// exosuit console page: live plots (plotly.js, served from the installed plotly wheel), the
// nodes' safety state, and controls that go through the nodes' own parameter and lifecycle
// services. Written for this project; see docs/console.md.
'use strict';

const WINDOW = 500;  // points kept per trace (20 s of updates at 25 Hz)
const state = {
  token: null, session: null, console: null, seq: 0, stale: false,
  last: {}, tables: {}, frames: 0, excitationSeen: false, params: {},
};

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
  document.querySelectorAll('#controls button, #controls input, #controls select, #stop, #release')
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
  $('release').addEventListener('click', () => {
    if (window.confirm('Release STOP? Torque resumes after the watchdog recovery.')) {
      post('/api/release', {}, 'release STOP');
    }
  });
  $('trial-start').addEventListener('click', () => post('/api/trial/start', {}, 'start trial'));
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
  rows.filter((row) => row.live && row.name !== 'estop').forEach((row) => {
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
const PLOTS = {
  'plot-angle': { title: 'elbow angle (rad)', traces: [['theta', 'θ'], ['theta_ref', 'θʳ']] },
  'plot-torque': { title: 'torque (N·m)', traces: [['tau_h', 'τ_h'], ['tau_a', 'τ_a applied'],
    ['tau_a_cmd', 'τ_a commanded'], ['tau_m_cmd', 'τ_m commanded (right axis)', 'y2'],
    ['tau_m', 'τ_m applied (right axis)', 'y2']] },
  'plot-sigma': { title: 'σ (kg·m)', traces: [['sigma_hat', 'σ̂'], ['sigma', 'σ (plant)']] },
  'plot-metabolic': { title: 'metabolic', traces: [['power', 'power (W)'],
    ['energy', 'energy (J, right axis)', 'y2']] },
  'plot-excitation': { title: 'excitation (smallest eigenvalue of R̄)', traces: [['excitation', 'excitation']] },
};

function makePlots() {
  for (const [id, spec] of Object.entries(PLOTS)) {
    const data = spec.traces.map(([, name, axis]) => ({
      x: [], y: [], name, mode: 'lines', type: 'scatter', yaxis: axis || 'y' }));
    const layout = {
      title: { text: spec.title, font: { size: 13 } }, height: 220,
      margin: { l: 50, r: 50, t: 30, b: 30 }, xaxis: { title: { text: 't (s)' } },
      legend: { orientation: 'h', y: -0.25 }, uirevision: id,
    };
    layout.yaxis = { automargin: true, exponentformat: 'SI' };
    if (spec.traces.some((t) => t[2] === 'y2')) {
      layout.yaxis2 = { overlaying: 'y', side: 'right', automargin: true, exponentformat: 'SI' };
    }
    Plotly.newPlot(id, data, layout, { displayModeBar: false, responsive: true });
  }
  $('plot-excitation').style.display = 'none';
}

// Samples are queued as frames come and drawn once per animation frame: a busy browser draws
// less often but never falls behind the data.
const pending = {};

function queueSamples(samples) {
  for (const [id, spec] of Object.entries(PLOTS)) {
    spec.traces.forEach(([key], i) => {
      const s = samples[key];
      if (!s || s[1] === null) return;
      const seen = state.last[key];
      if (seen && seen[0] === s[0] && seen[1] === s[1]) return;  // nothing new
      const queue = (pending[id] = pending[id] || {});
      (queue[i] = queue[i] || []).push(s);
    });
  }
  if (samples.excitation && !state.excitationSeen) {
    state.excitationSeen = true;
    $('plot-excitation').style.display = '';
  }
  for (const key of Object.keys(samples)) state.last[key] = samples[key];
}

function drawPlots() {
  for (const [id, queue] of Object.entries(pending)) {
    const which = Object.keys(queue).map(Number);
    if (!which.length) continue;
    Plotly.extendTraces(id, {
      x: which.map((i) => queue[i].map((s) => s[0])),
      y: which.map((i) => queue[i].map((s) => s[1])),
    }, which, WINDOW);
    delete pending[id];
  }
}

const VALUES = [
  ['theta', 'θ', 'rad'], ['theta_ref', 'θʳ', 'rad'], ['tau_h', 'τ_h', 'N·m'],
  ['tau_a', 'τ_a applied', 'N·m'], ['tau_a_cmd', 'τ_a commanded', 'N·m'],
  ['tau_m_cmd', 'τ_m commanded', 'N·m'], ['tau_m', 'τ_m applied', 'N·m'],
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
    if (!s || s[1] === null) { cell.textContent = '–'; cell.dataset.value = ''; continue; }
    cell.textContent = Number(s[1]).toPrecision(5);
    cell.dataset.value = String(s[1]);
    cell.dataset.stamp = String(s[0]);
    $(`t-${key}`).textContent = `t = ${Number(s[0]).toFixed(3)} s`;
  }
}

const SAFETY_KEYS = ['estop', 'lifecycle', 'watchdog_trips', 'extra_publishers', 'slack',
  'limited', 'rate_limited', 'missed_commands', 'refused_commands', 'stale', 'malformed',
  'internal_errors', 'adaptation'];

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
    tr.className = node.alive ? level : 'silent';
    tr.children[1].textContent = node.alive ? `yes (${node.age} s)` :
      (node.age === null ? 'never heard' : `silent ${node.age} s`);
    tr.children[2].textContent = node.message;
    const safety = SAFETY_KEYS.filter((k) => node.values[k] !== undefined && node.values[k] !== '0')
      .map((k) => `${k} ${node.values[k]}`);
    for (const [k, v] of Object.entries(node.values)) {
      if (k.startsWith('then ')) safety.push(`${k} ${v}`);
    }
    tr.children[3].textContent = safety.join(', ');
  }
}

function updateHeader(frame) {
  $('namespace').textContent = frame.namespace;
  const loop = frame.loop;
  const parts = [];
  if (loop.timing) parts.push(loop.timing);
  if (loop.step !== null && loop.step !== undefined) parts.push(`step ${loop.step}${loop.steps && loop.steps !== '0' ? '/' + loop.steps : ''}`);
  if (loop.finished === 'true') parts.push('finished');
  if (loop.missed_commands !== null && loop.missed_commands !== undefined) parts.push(`missed ${loop.missed_commands}`);
  if (loop.on_time_share !== undefined && loop.timing === 'realtime') parts.push(`on time ${(100 * loop.on_time_share).toFixed(2)} %`);
  if (loop.lockstep_steps_per_s) parts.push(`${loop.lockstep_steps_per_s} steps/s`);
  $('loop').textContent = parts.join(' · ');
  $('stop-state').textContent = frame.stop ? 'STOP LATCHED' : 'running';
  $('stop-state').className = 'badge ' + (frame.stop ? 'stopped' : 'running');
  document.body.classList.toggle('stopped', !!frame.stop);
  const rec = frame.recording;
  $('recording').textContent = rec.running ? `recording into ${rec.path}` : (rec.path ? `last bag ${rec.path}` : '');
  const params = frame.parameters;
  const mode = (params.agc_controller || {}).mode;
  document.querySelectorAll('input[name=mode]').forEach((r) => { r.checked = r.value === mode; });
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
  ws.onmessage = (event) => {
    const frame = JSON.parse(event.data);
    if (state.console && frame.console !== state.console && !state.stale) {
      state.stale = true;  // another console now: this page's session is not its
      setAccess();
      logLine('the console restarted: reload the page with its new token', 'refused');
    }
    state.frames += 1;
    document.body.dataset.frames = String(state.frames);
    queueSamples(frame.samples);
    state.frame = frame;
    if (!state.drawing) {
      state.drawing = true;
      window.requestAnimationFrame(draw);
    }
  };
}

function draw() {
  state.drawing = false;
  const frame = state.frame;
  drawPlots();
  updateValues(frame.samples);
  updateNodes(frame.nodes);
  updateHeader(frame);
}

window.addEventListener('DOMContentLoaded', async () => {
  makePlots();
  wireControls();
  setAccess();
  await loadTables();
  await openSession();
  connect();
});
