// gearwatch web: the dashboard page. Plain JavaScript, no build step; charts with Debian's
// dygraphs (served under /js/). Everything comes from this server's JSON API and its
// /events stream (docs/dashboard.md); nothing is fetched from anywhere else.
'use strict';

const STATE_COLOUR = { ok: '#1b873f', alert: '#c77c02', danger: '#c62828' };
const FAMILY_COLOUR = { sun: '#d62728', planet: '#1f77b4', ring: '#2ca02c', planet_pass: '#9467bd' };
const MAX_TRENDS = 4;

const page = {
  status: null,
  features: [],
  range: 'all',
  alarms: [],
  token: null,
  trendCharts: [],
  spectrumChart: null,
  live: false,
};

const $ = (id) => document.getElementById(id);

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('data-')) e.setAttribute(k, v);
    else e[k] = v;
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function fmtTime(ms) {
  if (ms === null || ms === undefined) return '—';
  const d = new Date(ms);
  const pad = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())} ` +
    `${pad(d.getHours())}:${pad(d.getMinutes())}:${pad(d.getSeconds())}`;
}

function fmtNum(v, digits) {
  if (v === null || v === undefined || Number.isNaN(v)) return '—';
  return Number(v).toPrecision(digits || 4).replace(/\.?0+$/, (m) => (m.includes('.') ? '' : m));
}

function fmtBytes(n) {
  if (n >= 1e6) return (n / 1e6).toFixed(1) + ' MB';
  if (n >= 1e3) return (n / 1e3).toFixed(1) + ' kB';
  return n + ' B';
}

function loaded(what) {
  const set = new Set((document.body.dataset.loaded || '').split(' ').filter(Boolean));
  set.add(what);
  document.body.dataset.loaded = [...set].sort().join(' ');
}

async function api(path) {
  const r = await fetch(path, { headers: { Accept: 'application/json' } });
  const body = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) throw new Error(body.error || `HTTP ${r.status}`);
  return body;
}

function notice(msg) {
  const n = $('notice');
  n.hidden = !msg;
  n.textContent = msg || '';
}

// --- overview ------------------------------------------------------------------------

function renderLink() {
  const l = $('link');
  const s = page.status;
  if (!s) { l.className = 'link off'; l.textContent = 'no data'; return; }
  if (page.live || s.live) { l.className = 'link live'; l.textContent = 'live'; }
  else { l.className = 'link history'; l.textContent = 'history (gearwatchd not publishing)'; }
}

// severity in the seed's units with the interval where the fit's misfit is within 1 of its
// least; without a usable signature it is unknown and the rise over the baseline says how much
function severityText(f) {
  if (f.severity === null || f.severity === undefined)
    return f.rise_db !== null && f.rise_db !== undefined ? `unknown (+${fmtNum(f.rise_db, 3)} dB)` : 'unknown';
  const lo = f.severity_low, hi = f.severity_high;
  if (lo === undefined || lo === null) return fmtNum(f.severity, 3);
  return `${fmtNum(f.severity, 3)} [${fmtNum(lo, 2)}–${hi === null || hi === undefined ? '…' : fmtNum(hi, 2)}]`;
}

function faultTable(faults) {
  if (!faults || !faults.length) return el('p', { class: 'empty' }, 'No active fault.');
  const t = el('table', { class: 'faults' },
    el('thead', {}, el('tr', {}, el('th', {}, 'component'), el('th', {}, 'kind'),
      el('th', {}, 'severity'), el('th', {}, 'confidence'), el('th', {}, 'evidence'))));
  const body = el('tbody');
  for (const f of faults) {
    const comp = f.component + (f.planet !== undefined && f.planet !== null ? ' ' + f.planet : '');
    const ev = (f.evidence || []).slice(0, 3)
      .map((e) => `${e.feature} +${fmtNum(e.db_over_baseline, 3)} dB`).join(', ');
    body.append(el('tr', {}, el('td', {}, comp), el('td', {}, f.kind || '—'),
      el('td', { class: 'num' }, severityText(f)),
      el('td', { class: 'num' }, fmtNum(f.confidence, 2)), el('td', {}, ev || '—')));
  }
  t.append(body);
  return t;
}

function healthList(h) {
  if (!h) return el('p', { class: 'empty' }, 'No status message yet.');
  const dl = el('dl', { class: 'kv health' });
  const rows = [
    ['source', `${h.type || '?'} ${h.rate_hz ? fmtNum(h.rate_hz / 1000, 4) + ' kHz' : ''}`],
    ['frames', fmtNum(h.frames, 10)], ['gaps', fmtNum(h.gaps, 6)],
    ['lost frames', fmtNum(h.lost_frames, 8)], ['xruns', fmtNum(h.xruns, 6)],
    ['dropped blocks', fmtNum(h.dropped_blocks, 6)],
    ['latency', `${fmtNum(h.latency_ms, 3)} ms (max ${fmtNum(h.latency_max_ms, 3)})`],
  ];
  if (h.device_lost) rows.push(['device', 'LOST']);
  for (const [k, v] of rows) dl.append(el('dt', {}, k), el('dd', { 'data-key': k }, v));
  return dl;
}

function renderMachines() {
  const box = $('machines');
  const s = page.status;
  box.replaceChildren();
  if (!s || !s.machines.length) {
    box.append(el('p', { class: 'empty' }, s && s.history_error ?
      `No machine: ${s.history_error}` : 'No machine yet: the history is empty and gearwatchd has not published.'));
    return;
  }
  for (const m of s.machines) {
    const state = m.state || 'unknown';
    const card = el('div', { class: 'machine', 'data-machine': m.machine, 'data-state': state });
    card.append(el('h3', {}, m.machine, el('span', { class: `state ${state}` }, state),
      m.acknowledged ? el('span', { class: 'info' }, 'acknowledged') : ''));
    const dl = el('dl', { class: 'kv' });
    const rows = [
      ['speed', m.rpm !== null ? `${fmtNum(m.rpm, 5)} rpm` : '—', 'rpm'],
      ['operating state', m.operating_state || '—', 'operating_state'],
      ['speed from', m.speed_source || '—', 'speed_source'],
      ['state since', fmtTime(m.since_ms), 'since'],
      ['daemon', m.daemon_state || '—', 'daemon'],
      ['diagnosis', m.diagnosis_status || '—', 'diagnosis'],
      ['last status', fmtTime(m.status_time_ms), 'status_time'],
    ];
    for (const [k, v, key] of rows) dl.append(el('dt', {}, k), el('dd', { 'data-key': key }, v));
    card.append(dl);
    if (m.diagnosis_note) card.append(el('p', { class: 'info' }, m.diagnosis_note));
    card.append(el('h4', {}, 'Active faults'), faultTable(m.faults));
    if (m.rules && m.rules.length) {
      card.append(el('h4', {}, 'Threshold rules'), el('p', {}, m.rules.map((r) =>
        `${r.alarm}: ${r.feature} = ${fmtNum(r.value, 4)} (${r.level})`).join('; ')));
    }
    card.append(el('h4', {}, 'Source health'), healthList(m.source_health));
    box.append(card);
  }
}

async function loadStatus() {
  try {
    page.status = await api('/api/status');
    renderMachines();
    renderLink();
    const ack = $('ack');
    ack.disabled = page.status.read_only;
    ack.title = page.status.read_only ?
      'read-only: this server has no [web] token_file' : 'acknowledge the current alarm';
    loaded('status');
  } catch (e) {
    notice(`status: ${e.message}`);
  }
}

// --- trends --------------------------------------------------------------------------

function selectedFeatures() {
  return [...$('trend-features').selectedOptions].map((o) => JSON.parse(o.value)).slice(0, MAX_TRENDS);
}

async function loadFeatures() {
  try {
    const r = await api('/api/features');
    page.features = r.features;
  } catch (e) {
    notice(`features: ${e.message}`);
    page.features = [];
  }
  const sel = $('trend-features');
  sel.replaceChildren();
  const pick = [];
  for (const f of page.features) {
    const o = el('option', { value: JSON.stringify({ machine: f.machine, name: f.name }) },
      `${f.machine} · ${f.name}${f.unit ? ' [' + f.unit + ']' : ''} (${f.kind})`);
    sel.append(o);
  }
  // a first look: the broadband level and the kurtosis of the first sensor
  for (const want of [/\.rms$/, /\.kurtosis$/]) {
    const i = page.features.findIndex((f, k) => want.test(f.name) && !pick.includes(k) &&
      (f.kind === 'levels' || !page.features.some((g) => g.kind === 'levels' && want.test(g.name))));
    if (i >= 0) pick.push(i);
  }
  if (!pick.length && page.features.length) pick.push(0);
  for (const i of pick) sel.options[i].selected = true;
  // the sensors: the prefixes of the features' "<sensor>.rms"
  const sensors = new Set(page.features.filter((f) => f.kind === 'features' && /\.rms$/.test(f.name))
    .map((f) => f.name.split('.')[0]));
  const ss = $('spectrum-sensor');
  for (const s of sensors) if (![...ss.options].some((o) => o.value === s)) ss.append(el('option', { value: s }, s));
}

function rangeFor(feats) {
  const now = Date.now();
  if (page.range !== 'all') return [now - Number(page.range), now];
  const info = page.features.filter((f) => feats.some((g) => g.machine === f.machine && g.name === f.name));
  if (!info.length) return [now - 86400000, now];
  const from = Math.min(...info.map((f) => f.first_ms));
  const to = Math.max(...info.map((f) => f.last_ms)) + 1;
  const pad = Math.max(1000, (to - from) * 0.02);
  return [from - pad, to + pad];
}

function alarmLines(ctx, area, g) {
  for (const a of page.alarms) {
    if (!a.change || a.time_ms === undefined) continue;
    const x = g.toDomXCoord(new Date(a.time_ms));
    if (x < area.x || x > area.x + area.w) continue;
    ctx.strokeStyle = STATE_COLOUR[a.state] || '#777';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, area.y);
    ctx.lineTo(x, area.y + area.h);
    ctx.stroke();
  }
}

async function loadTrends() {
  const box = $('trend-charts');
  const feats = selectedFeatures();
  for (const c of page.trendCharts) c.destroy();
  page.trendCharts = [];
  box.replaceChildren();
  if (!feats.length) {
    box.append(el('p', { class: 'empty' }, 'No feature in the history yet.'));
    loaded('trends');
    return;
  }
  const [from, to] = rangeFor(feats);
  const width = Math.max(200, Math.min(2000, Math.round(box.clientWidth || 1000)));
  for (const f of feats) {
    const wrap = el('div', { class: 'trend', 'data-feature': f.name, 'data-machine': f.machine });
    const div = el('div', { class: 'chart' });
    const head = el('h4', {}, `${f.machine} · ${f.name}`);
    wrap.append(head, div);
    box.append(wrap);
    try {
      const q = new URLSearchParams({ feature: f.name, machine: f.machine, from: Math.floor(from),
        to: Math.ceil(to), points: width });
      const r = await api(`/api/trend?${q}`);
      wrap.dataset.points = r.points.length;
      head.textContent = `${f.machine} · ${f.name}${r.unit ? ' [' + r.unit + ']' : ''} · ${r.points.length} points`;
      if (!r.points.length) { div.append(el('p', { class: 'empty' }, 'No data in this range.')); continue; }
      const data = r.points.map((p) => [new Date(p[0]), [p[1], p[2], p[3]]]);
      if (typeof Dygraph === 'undefined') { div.append(el('p', { class: 'empty' }, 'dygraphs is missing (Debian package libjs-dygraphs).')); continue; }
      page.trendCharts.push(new Dygraph(div, data, {
        labels: ['time', f.name], customBars: true, ylabel: r.unit || '', colors: ['#1f5fbf'],
        dateWindow: [from, to], underlayCallback: alarmLines, legend: 'follow',
        axes: { x: { axisLabelWidth: 80 }, y: { axisLabelWidth: 60 } }, fillAlpha: 0.25, strokeWidth: 1.5,
      }));
    } catch (e) {
      div.append(el('p', { class: 'empty' }, e.message));
    }
  }
  loaded('trends');
}

// --- spectrum ------------------------------------------------------------------------

function spectrumMarkers(markers, showFamilies) {
  return (ctx, area, g) => {
    if (!markers) return;
    const [x0, x1] = g.xAxisRange();
    const line = (order, colour, width, dash) => {
      if (order < x0 || order > x1) return;
      const x = g.toDomXCoord(order);
      ctx.strokeStyle = colour;
      ctx.lineWidth = width;
      ctx.setLineDash(dash);
      ctx.beginPath();
      ctx.moveTo(x, area.y);
      ctx.lineTo(x, area.y + area.h);
      ctx.stroke();
    };
    for (const fam of markers.families) {
      if (!showFamilies) break;
      for (const o of fam.harmonics) line(o, FAMILY_COLOUR[fam.family] || '#999', 1, [4, 3]);
    }
    for (const h of markers.gmf) line(h.order, '#111', 1.5, []);
    ctx.setLineDash([]);
  };
}

async function loadSpectrum() {
  const div = $('spectrum-chart');
  const q = new URLSearchParams();
  if ($('spectrum-sensor').value) q.set('sensor', $('spectrum-sensor').value);
  if ($('spectrum-at').value) q.set('at', new Date($('spectrum-at').value).getTime());
  try {
    const r = await api(`/api/spectrum?${q}`);
    const data = r.amp.map((a, i) => [i * r.order_step, Math.max(a, 1e-7)]).slice(1);
    div.dataset.bins = r.amp.length;
    $('spectrum-info').textContent =
      `${r.machine} · ${r.sensor} · block ${r.block} · ${fmtNum(r.rpm, 5)} rpm · ${fmtTime(r.t_ms)}`;
    const legend = $('spectrum-legend');
    legend.replaceChildren(el('span', {}, el('i', { className: 'gmf' }), 'mesh harmonics'));
    legend.firstChild.firstChild.style.background = '#111';
    for (const fam of (r.markers && r.markers.families) || []) {
      const i = el('i');
      i.style.background = FAMILY_COLOUR[fam.family];
      legend.append(el('span', {}, i, `${fam.family.replace('_', ' ')} ×1–3 (${fmtNum(fam.order, 4)})`));
    }
    if (page.spectrumChart) page.spectrumChart.destroy();
    div.replaceChildren();
    if (typeof Dygraph === 'undefined') { div.append(el('p', { class: 'empty' }, 'dygraphs is missing (Debian package libjs-dygraphs).')); return; }
    const maxOrder = r.markers && r.markers.gmf.length ?
      Math.min(data.length * r.order_step, r.markers.gmf[r.markers.gmf.length - 1].order * 1.15) : undefined;
    page.spectrumChart = new Dygraph(div, data, {
      labels: ['order', 'amplitude'], logscale: true, xlabel: `order (${r.markers ? r.markers.reference : 'reference'})`,
      ylabel: 'm/s² peak', colors: ['#1f3f7f'], strokeWidth: 1, legend: 'follow',
      dateWindow: maxOrder ? [0, maxOrder] : undefined,
      underlayCallback: spectrumMarkers(r.markers, true), axes: { y: { axisLabelWidth: 60 } },
    });
  } catch (e) {
    div.replaceChildren(el('p', { class: 'empty' }, e.message));
    $('spectrum-info').textContent = '';
  }
  loaded('spectrum');
}

// --- order map -----------------------------------------------------------------------

function heat(v) {
  // dark blue -> cyan -> yellow -> red over 0..1
  const stops = [[0, [13, 8, 135]], [0.35, [32, 144, 140]], [0.7, [253, 231, 37]], [1, [200, 30, 30]]];
  for (let i = 1; i < stops.length; i++) {
    if (v <= stops[i][0]) {
      const [t0, c0] = stops[i - 1];
      const [t1, c1] = stops[i];
      const f = (v - t0) / (t1 - t0);
      return c0.map((c, k) => Math.round(c + f * (c1[k] - c)));
    }
  }
  return stops[stops.length - 1][1];
}

async function loadOrdermap() {
  const canvas = $('ordermap-canvas');
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  try {
    const r = await api('/api/ordermap');
    const rows = r.rows;
    canvas.dataset.rows = rows.length;
    const gmf = r.markers && r.markers.gmf.length ? r.markers.gmf[r.markers.gmf.length - 1].order * 1.1 : 0;
    const bins = Math.max(...rows.map((x) => x.amp.length));
    const step = rows[0].order_step;
    const nb = gmf ? Math.min(bins, Math.ceil(gmf / step)) : bins;
    let lo = Infinity, hi = -Infinity;
    for (const row of rows) for (let i = 1; i < nb && i < row.amp.length; i++) {
      const v = Math.log10(Math.max(row.amp[i], 1e-7));
      lo = Math.min(lo, v); hi = Math.max(hi, v);
    }
    lo = Math.max(lo, hi - 4);
    const left = 60, bottom = 30, w = canvas.width - left - 10, h = canvas.height - bottom - 10;
    const img = ctx.createImageData(w, h);
    for (let y = 0; y < h; y++) {
      const row = rows[Math.min(rows.length - 1, Math.floor((h - 1 - y) * rows.length / h))];
      for (let x = 0; x < w; x++) {
        const i = Math.floor(x * nb / w);
        const v = (Math.log10(Math.max(row.amp[i] || 0, 1e-7)) - lo) / (hi - lo || 1);
        const c = heat(Math.max(0, Math.min(1, v)));
        const p = (y * w + x) * 4;
        img.data[p] = c[0]; img.data[p + 1] = c[1]; img.data[p + 2] = c[2]; img.data[p + 3] = 255;
      }
    }
    ctx.putImageData(img, left, 10);
    ctx.fillStyle = '#222';
    ctx.font = '12px sans-serif';
    const maxOrder = nb * step;
    for (let k = 0; k <= 5; k++) {
      const o = maxOrder * k / 5;
      ctx.fillText(fmtNum(o, 3), left + w * k / 5 - 8, canvas.height - 12);
    }
    ctx.fillText('order', left + w / 2, canvas.height - 1);
    const rpm = rows.map((x) => x.rpm);
    ctx.fillText(`${fmtNum(rpm[0], 4)} rpm`, 2, 10 + h);
    ctx.fillText(`${fmtNum(rpm[rpm.length - 1], 4)} rpm`, 2, 20);
    if (r.markers) {
      ctx.strokeStyle = 'rgba(255,255,255,0.8)';
      ctx.setLineDash([3, 3]);
      for (const g of r.markers.gmf) {
        const x = left + g.order / maxOrder * w;
        ctx.beginPath(); ctx.moveTo(x, 10); ctx.lineTo(x, 10 + h); ctx.stroke();
      }
      ctx.setLineDash([]);
    }
    $('ordermap-info').textContent = `${rows.length} rows, ${fmtTime(rows[0].t_ms)} – ` +
      `${fmtTime(rows[rows.length - 1].t_ms)}, ${fmtNum(Math.min(...rpm), 4)}–${fmtNum(Math.max(...rpm), 4)} rpm`;
  } catch (e) {
    canvas.dataset.rows = 0;
    ctx.fillStyle = '#666';
    ctx.font = '14px sans-serif';
    ctx.fillText(e.message, 20, 40);
    $('ordermap-info').textContent = '';
  }
  loaded('ordermap');
}

// --- alarms, acknowledge, captures ---------------------------------------------------

async function loadAlarms() {
  const body = $('alarm-table').tBodies[0];
  try {
    const r = await api('/api/alarms?limit=200');
    page.alarms = r.alarms;
    body.replaceChildren();
    for (const a of r.alarms.filter((x) => x.change || x.acknowledged).slice(0, 50)) {
      const faults = (a.faults || []).map((f) => `${f.component} ${f.kind} (sev ${severityText(f)})`).join(', ');
      const rules = (a.rules || []).map((x) => `${x.alarm} ${x.level}`).join(', ');
      body.append(el('tr', { class: a.state }, el('td', {}, fmtTime(a.time_ms)), el('td', {}, a.machine),
        el('td', { class: 'st' }, a.state), el('td', {}, a.previous || ''), el('td', {}, faults || '—'),
        el('td', {}, rules || '—'), el('td', {}, a.acknowledged ? 'yes' : '')));
    }
    if (!body.rows.length) body.append(el('tr', {}, el('td', { colSpan: 7, class: 'empty' }, 'No alarm change in the history.')));
    for (const c of page.trendCharts) c.updateOptions({});
  } catch (e) {
    body.replaceChildren(el('tr', {}, el('td', { colSpan: 7, class: 'empty' }, e.message)));
  }
  loaded('alarms');
}

async function sendAck(token) {
  const out = $('ack-result');
  out.textContent = 'sending…';
  try {
    const r = await fetch('/api/ack', { method: 'POST', headers: { Authorization: `Bearer ${token}` } });
    const body = await r.json().catch(() => ({}));
    out.dataset.status = r.status;
    if (r.ok) {
      page.token = token;
      out.textContent = `acknowledged: state ${body.state || '?'}${body.logged ? ', logged' : ''}`;
      $('ack-form').hidden = true;
      loadStatus();
      loadAlarms();
    } else {
      if (r.status === 401) page.token = null;
      out.textContent = `refused (${r.status}): ${body.error || ''}`;
    }
  } catch (e) {
    out.textContent = e.message;
  }
}

function setupAck() {
  $('ack').addEventListener('click', () => {
    if (page.token) { sendAck(page.token); return; }
    $('ack-form').hidden = false;
    $('ack-token').focus();
  });
  $('ack-cancel').addEventListener('click', () => { $('ack-form').hidden = true; });
  $('ack-form').addEventListener('submit', (ev) => {
    ev.preventDefault();
    sendAck($('ack-token').value.trim());
    $('ack-token').value = '';
  });
}

async function loadCaptures() {
  const body = $('capture-table').tBodies[0];
  try {
    const r = await api('/api/captures');
    body.replaceChildren();
    for (const c of r.captures) {
      body.append(el('tr', {}, el('td', {}, el('a', { href: c.url, download: c.name }, c.name)),
        el('td', {}, c.kind), el('td', { class: 'num' }, fmtBytes(c.bytes)), el('td', {}, fmtTime(c.mtime_ms))));
    }
    if (!r.captures.length) body.append(el('tr', {}, el('td', { colSpan: 4, class: 'empty' }, 'No capture in the state directory.')));
  } catch (e) {
    body.replaceChildren(el('tr', {}, el('td', { colSpan: 4, class: 'empty' }, e.message)));
  }
  loaded('captures');
}

// --- live ----------------------------------------------------------------------------

function debounce(fn, ms) {
  let t = null;
  return () => { if (!t) t = setTimeout(() => { t = null; fn(); }, ms); };
}

function setupLive() {
  if (typeof EventSource === 'undefined') return;
  const refreshStatus = debounce(loadStatus, 1000);
  const refreshAlarms = debounce(() => { loadAlarms(); loadCaptures(); }, 1500);
  const refreshCharts = debounce(() => { loadTrends(); loadSpectrum(); }, 30000);
  const es = new EventSource('/events');
  // the stream of this server is open even when gearwatchd is stopped: live means that the
  // daemon's status messages arrive
  let lastStatus = 0;
  es.addEventListener('error', () => { page.live = false; renderLink(); });
  es.addEventListener('status', () => { lastStatus = Date.now(); page.live = true; renderLink(); refreshStatus(); });
  setInterval(() => { if (page.live && Date.now() - lastStatus > 10000) { page.live = false; renderLink(); } }, 2000);
  es.addEventListener('alarm', () => { refreshStatus(); refreshAlarms(); });
  es.addEventListener('features', refreshCharts);
  es.addEventListener('levels', (ev) => {
    const m = JSON.parse(ev.data);
    const card = document.querySelector(`.machine[data-machine="${CSS.escape(m.machine)}"]`);
    if (!card) { refreshStatus(); return; }
    const rpm = card.querySelector('[data-key="rpm"]');
    const op = card.querySelector('[data-key="operating_state"]');
    if (rpm && typeof m.rpm === 'number') rpm.textContent = `${fmtNum(m.rpm, 5)} rpm`;
    if (op && m.operating_state) op.textContent = m.operating_state;
    const src = card.querySelector('[data-key="speed_source"]');
    if (src && m.speed_source) src.textContent = m.speed_source;
  });
}

function tick() {
  $('clock').textContent = fmtTime(Date.now());
}

async function start() {
  setupAck();
  for (const b of $('trend-ranges').querySelectorAll('button')) {
    b.addEventListener('click', () => {
      page.range = b.dataset.range;
      for (const o of $('trend-ranges').querySelectorAll('button')) o.classList.toggle('on', o === b);
      loadTrends();
    });
  }
  $('trend-features').addEventListener('change', loadTrends);
  $('spectrum-sensor').addEventListener('change', loadSpectrum);
  $('spectrum-at').addEventListener('change', loadSpectrum);
  $('spectrum-latest').addEventListener('click', () => { $('spectrum-at').value = ''; loadSpectrum(); });
  tick();
  setInterval(tick, 1000);
  await loadStatus();
  await loadFeatures();
  await loadAlarms();
  await Promise.all([loadTrends(), loadSpectrum(), loadOrdermap(), loadCaptures()]);
  setupLive();
  setInterval(loadStatus, 30000);
  document.body.dataset.ready = 'yes';
}

document.addEventListener('DOMContentLoaded', start);
