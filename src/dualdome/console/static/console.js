/* dualdome console: the page of the facility's control console (issue 13).
 *
 * Talks to the console's web server over the websocket /ws (docs/console.md, "The protocol"):
 * the server sends hello, the run's layout, frames (>= 30 Hz) and the facility's messages; the page
 * sends commands, configure, speed, claim/release, input and systest messages.
 *
 * Units: the frames carry SI values (m, rad, rad/s, s) under the log's channel paths; the page converts
 * for the screen only (ft, deg, deg/s, in on the sphere), each conversion named where it is made.
 * Plain browser JavaScript, no build step, no dependency but the vendored uPlot.
 */
(function () {
  'use strict';

  // ---------------------------------------------------------------- constants (units in the names)
  const DEG_PER_RAD = 180 / Math.PI;
  const FT_PER_M = 1 / 0.3048;
  const LB_PER_KG = 1 / 0.45359237;
  // The 40-ft sphere: 20 ft = 240 in radius, so an arc of 1 deg is 240 * pi / 180 = 4.19 in on the screen
  // (outputs/report.py INCH_PER_DEG). The layout's inch_per_deg wins where the facility sends it.
  const INCH_PER_DEG_SPHERE = 240 * Math.PI / 180;
  const CHART_SPAN_S = 20;            // the strip chart's window
  const CHART_REDRAW_MS = 200;        // 5 Hz: a chart redraw costs more than a frame's text
  // The numbers and meters 10 times a second: each redraw of the servo tables costs the browser about
  // 0.01 s of CPU (software raster in headless Chromium), and this page may share two cores with the
  // facility's real-time loop; a test engineer reads numbers at that rate anyway.
  const RENDER_PERIOD_MS = 100;
  const INPUT_PERIOD_MS = 25;         // stick messages at 40 Hz while this page holds an aircraft
  const STICK_RATE_PER_S = 5;         // keyboard stick: full throw in 0.2 s, back to centre as fast
  const THROTTLE_RATE_PER_S = 0.5;    // throttle keys: idle to full in 2 s
  const THROTTLE_DEFAULT = 0.7;       // when the frame does not tell the vehicle's present throttle
  // Sign of the "pitch" axis sent for stick aft (pull: nose up). The human pilot reads pitch > 0 as
  // stick aft, as a flight sim's ArrowDown/S does.
  const PITCH_AFT_SIGN = +1;
  const RECONNECT_MAX_MS = 4000;
  const EVENTS_MAX = 300;
  // ses/limit_flags codes (hardware/twin.py): 1 stall torque, 2 slew (torque-speed) curve, 3 both.
  const SES_FLAG_TEXT = { 1: 'stall torque', 2: 'slew curve', 3: 'stall torque + slew curve' };

  // ---------------------------------------------------------------- state
  const params = new URLSearchParams(window.location.search);
  const token = params.get('token');
  const S = {
    ws: null, connected: false, retryMs: 500, refused: false,
    clientId: null, scenarios: [], laws: [], holders: {},
    layout: null, frame: null, frameCount: 0, running: false, paused: false,
    events: [], systest: {}, pendingConfig: {}, activeVehicle: null,
    stick: { pitch: 0, roll: 0, yaw: 0, throttle: THROTTLE_DEFAULT },
    keys: new Set(), gamepadThrottleRef: null, lastInputMs: 0, inputsSent: 0,
    chart: {}, view: null, dirty: false, peaksDeg: {},
  };

  // ---------------------------------------------------------------- small helpers
  const $ = (id) => document.getElementById(id);

  function el(tag, attrs, ...children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined) continue;
      if (k === 'class') node.className = v;
      else if (k === 'text') node.textContent = v;
      else if (k.startsWith('on')) node.addEventListener(k.slice(2), v);
      else node.setAttribute(k, v);
    }
    for (const c of children) if (c !== null && c !== undefined) node.append(c);
    return node;
  }

  function setText(node, text) {
    if (node && node.textContent !== text) node.textContent = text;
  }

  function isNum(x) { return typeof x === 'number' && Number.isFinite(x); }

  function fmt(x, digits) { return isNum(x) ? x.toFixed(digits) : '—'; }

  /** Small numbers (tracking errors) with three significant digits, no exponent for the usual sizes. */
  function fmtSig(x) {
    if (!isNum(x)) return '—';
    const a = Math.abs(x);
    if (a === 0) return '0';
    if (a >= 100) return x.toFixed(1);
    if (a >= 1e-4) return x.toPrecision(3);
    return x.toExponential(2);
  }

  function withToken(path) {
    if (!token) return path;
    return path + (path.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token);
  }

  /** The value of [path, index|null] in the latest frame (a number, a string, or undefined). */
  function pick(ref) {
    if (!ref || !S.frame || !S.frame.values) return undefined;
    const v = S.frame.values[ref[0]];
    if (ref[1] === null || ref[1] === undefined) return Array.isArray(v) ? v[0] : v;
    return Array.isArray(v) ? v[ref[1]] : undefined;
  }

  function value(path, index) { return pick([path, index === undefined ? null : index]); }

  /** 3-2-1 Euler angles (roll, pitch, heading), rad, of the scalar-first passive quaternion
   *  q_body_from_ned (frames.py euler321_from_quat). */
  function euler321FromQuat(q) {
    const [w, x, y, z] = q;
    const roll = Math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
    const s = Math.max(-1, Math.min(1, 2 * (w * y - z * x)));
    const pitch = Math.asin(s);
    let heading = Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
    if (heading < 0) heading += 2 * Math.PI;
    return [roll, pitch, heading];
  }

  /** Screen scale and unit of an SI unit: rad -> deg, m -> mm; anything else as it is. */
  function displayUnit(unit) {
    if (unit === 'rad') return [DEG_PER_RAD, 'deg'];
    if (unit === 'rad/s') return [DEG_PER_RAD, 'deg/s'];
    if (unit === 'm') return [1000, 'mm'];
    return [1, unit || ''];
  }

  function inchPerDeg() {
    const l = S.layout;
    if (l && isNum(l.inch_per_deg)) return l.inch_per_deg;
    return (l && l.run && isNum(l.run.inch_per_deg)) ? l.run.inch_per_deg : INCH_PER_DEG_SPHERE;
  }

  // ---------------------------------------------------------------- websocket
  function wsUrl() {
    const scheme = window.location.protocol === 'https:' ? 'wss://' : 'ws://';
    return withToken(scheme + window.location.host + '/ws');
  }

  function connect() {
    setConn('connecting', 'connecting…');
    let ws;
    try {
      ws = new WebSocket(wsUrl());
    } catch (e) {
      scheduleReconnect();
      return;
    }
    S.ws = ws;
    ws.onopen = () => { S.connected = true; S.retryMs = 500; S.refused = false; setConn('ok', 'connected'); };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { return; }
      if (msg && typeof msg === 'object') handle(msg);
    };
    ws.onclose = (ev) => {
      S.ws = null;
      S.connected = false;
      S.clientId = null;
      S.holders = {};
      S.activeVehicle = null;
      S.keys.clear();
      S.refused = ev.code === 1008;
      setConn('bad', S.refused ? 'disconnected: token missing or wrong (open the URL printed at start)'
                               : 'disconnected — reconnecting');
      updateHolders();
      scheduleReconnect();
    };
    ws.onerror = () => { /* onclose follows and reconnects */ };
  }

  function scheduleReconnect() {
    const wait = S.refused ? RECONNECT_MAX_MS : S.retryMs;
    S.retryMs = Math.min(RECONNECT_MAX_MS, S.retryMs * 2);
    window.setTimeout(connect, wait);
  }

  function setConn(kind, text) {
    const c = $('conn');
    c.className = 'pill ' + kind;
    setText(c, text);
    document.body.classList.toggle('offline', kind !== 'ok');
  }

  function send(obj) {
    if (!S.ws || S.ws.readyState !== WebSocket.OPEN) return false;
    S.ws.send(JSON.stringify(obj));
    return true;
  }

  function command(name) {
    const msg = { type: 'command', command: name };
    if (name === 'start') {
      const sel = $('scenario').value;
      if (sel) msg.scenario = sel;
    }
    if (!send(msg)) addEvent({ kind: 'error', source: 'console', message: 'not connected: ' + name + ' not sent' });
  }

  // ---------------------------------------------------------------- messages from the server
  function handle(msg) {
    switch (msg.type) {
      case 'hello': onHello(msg); break;
      case 'layout': onLayout(msg); break;
      case 'frame': onFrame(msg); break;
      case 'state': onState(msg); break;
      case 'event': addEvent(msg); break;
      case 'run_ended': onRunEnded(msg); break;
      case 'systest': onSystest(msg); break;
      case 'holders': S.holders = msg.holders || {}; updateHolders(); break;
      case 'error': onError(msg); break;
      case 'configured': onConfigured(msg); break;
      default: break;
    }
  }

  function onHello(msg) {
    S.clientId = msg.client_id;
    S.scenarios = Array.isArray(msg.scenarios) ? msg.scenarios : [];
    S.laws = Array.isArray(msg.laws) ? msg.laws : [];
    S.holders = msg.holders || {};
    const sel = $('scenario');
    const before = sel.value;
    sel.replaceChildren(...S.scenarios.map((n) => el('option', { value: n, text: n })));
    if (S.scenarios.includes(before)) sel.value = before;
    else if (S.layout && S.scenarios.includes(S.layout.run.scenario)) sel.value = S.layout.run.scenario;
    if (S.view) fillLawSelects();
    updateHolders();
  }

  function onLayout(msg) {
    const same = S.layout && layoutShape(S.layout) === layoutShape(msg);
    S.layout = msg;
    S.pendingConfig = {};
    S.peaksDeg = {};
    for (const name of Object.keys(S.chart)) S.chart[name].data = [[], [], [], []];
    if (!same) buildStations();
    updateRunInfo();
    updateStationHeads();
    updateHolders();
    S.dirty = true;
  }

  /** What the station DOM is built from: rebuilt only when the stations, vehicles or servos change. */
  function layoutShape(l) {
    return JSON.stringify([l.stations.map((s) => s.name), l.vehicles.map((v) => [v.name, v.pilot]),
                           Object.entries(l.servos || {}).map(([k, v]) => [k, v.map((d) => d.name)])]);
  }

  function onFrame(msg) {
    const prev = S.frame;
    S.frame = msg;
    S.frameCount += 1;
    S.running = !!msg.running;
    S.paused = !!msg.paused;
    if (prev && isNum(prev.t_s) && isNum(msg.t_s) && msg.t_s < prev.t_s) {
      for (const name of Object.keys(S.chart)) S.chart[name].data = [[], [], [], []];  // a reset
      S.peaksDeg = {};
    }
    if (!prev || prev.frame !== msg.frame) recordChart();
    S.dirty = true;
  }

  function onState(msg) {
    S.running = !!msg.running;
    S.paused = !!msg.paused;
    if (S.frame) { S.frame.running = S.running; S.frame.paused = S.paused; }
    S.dirty = true;
  }

  function onRunEnded(msg) {
    S.running = false;
    S.paused = false;
    if (S.frame) { S.frame.running = false; S.frame.paused = false; }
    addEvent({ t_s: S.frame ? S.frame.t_s : null, source: 'run', kind: 'run_ended',
               message: 'run ended (' + msg.reason + ')' + (msg.message ? ': ' + msg.message : '') +
                        (msg.run_dir ? ' — ' + msg.run_dir : '') });
    S.dirty = true;
  }

  /** The facility's answer to configure / speed: what the next start will use. */
  function onConfigured(msg) {
    if (isNum(msg.speed)) setText($('speed-note'), 'next start at ×' + msg.speed);
    if (msg.station && S.view && S.view.stations[msg.station]) {
      const st = msg.settings || {};
      const gain = isNum(st.drive_gain_per_s) ? st.drive_gain_per_s : st.gain_rad_s;
      setText(S.view.stations[msg.station].gimbal.pending, 'next start: ' + (st.drive_law || '') +
              (isNum(gain) ? ', ' + gain + ' rad/s' : ''));
    }
  }

  function onError(msg) {
    addEvent({ t_s: null, source: 'server', kind: 'error', message: String(msg.error || 'error') });
    for (const st of Object.keys(S.systest)) {
      if (S.systest[st] && S.systest[st].running) {
        S.systest[st] = { running: false, error: String(msg.error || 'refused') };
        renderSystest(st);
      }
    }
  }

  // ---------------------------------------------------------------- events list
  function addEvent(ev) {
    S.events.unshift(ev);
    if (S.events.length > EVENTS_MAX) S.events.length = EVENTS_MAX;
    const li = el('li', { class: 'ev ' + eventClass(ev.kind) },
      el('span', { class: 't num', text: isNum(ev.t_s) ? ev.t_s.toFixed(2) + ' s' : new Date().toLocaleTimeString() }),
      el('span', { class: 'src', text: ev.source || '' }),
      el('span', { class: 'kind', text: ev.kind || '' }),
      el('span', { class: 'msg', text: ev.message || '' }));
    const list = $('events');
    list.prepend(li);
    while (list.children.length > EVENTS_MAX) list.lastChild.remove();
  }

  function eventClass(kind) {
    const k = String(kind || '').toLowerCase();
    if (k.includes('error') || k.includes('impact') || k.includes('fail')) return 'bad';
    if (k.includes('overrun') || k.includes('slip') || k.includes('table') || k.includes('exceed') || k.includes('limit') ||
        k.includes('fuel')) return 'warn';
    if (k.includes('run')) return 'run';
    return '';
  }

  // ---------------------------------------------------------------- building the stations
  function buildStations() {
    const main = $('stations');
    main.replaceChildren();
    S.view = { stations: {}, vehicles: {} };
    S.chart = {};
    const l = S.layout;
    const stationNames = new Set(l.stations.map((s) => s.name));
    for (const st of l.stations) main.append(buildStation(st));
    // An aircraft with no station of its own name still gets its panel.
    for (const v of l.vehicles) {
      if (!stationNames.has(v.name)) main.append(el('section', { class: 'station' }, buildVehicle(v)));
    }
    fillLawSelects();
    requestAnimationFrame(resizeCharts);
  }

  function buildStation(st) {
    const name = st.name;
    const view = { name, heads: {}, delta: {}, gimbal: {}, servos: [] };
    S.view.stations[name] = view;
    const sec = el('section', { class: 'station', 'data-station': name, 'data-testid': 'station-' + name });
    view.heads.title = el('span', { class: 'law' });
    sec.append(el('h2', {}, 'Station ' + name, el('span', { class: 'note', text: ' — sphere of aircraft ' + name +
                                                   ', target ' + (st.target || '—') }), view.heads.title));
    const vehicle = S.layout.vehicles.find((v) => v.name === name);
    if (vehicle) sec.append(buildVehicle(vehicle));
    sec.append(buildDelta(view), buildGimbal(view, st), buildServos(view, S.layout.servos[name] || []),
               buildSystest(name));
    return sec;
  }

  function cell(label, testid, unit) {
    const v = el('span', { class: 'num', 'data-testid': testid, text: '—' });
    return [el('div', { class: 'kv' }, el('span', { class: 'lbl', text: label }), v,
               unit ? el('span', { class: 'unit', text: unit }) : null), v];
  }

  function buildVehicle(v) {
    const name = v.name;
    const view = { name, cells: {} };
    S.view.vehicles[name] = view;
    const grid = el('div', { class: 'grid kvgrid' });
    const add = (key, label, unit) => {
      const [div, span] = cell(label, name + '-' + key, unit);
      grid.append(div);
      view.cells[key] = span;
    };
    add('alt', 'altitude', 'ft'); add('mach', 'Mach', ''); add('nz', 'load factor', 'g');
    add('roll', 'roll', 'deg'); add('pitch', 'pitch', 'deg'); add('heading', 'heading', 'deg');
    add('p', 'p', 'deg/s'); add('q', 'q', 'deg/s'); add('r', 'r', 'deg/s');
    add('range', 'range', 'ft'); add('fuel', 'fuel', 'lb'); add('phase', 'phase', '');
    view.claim = el('button', { class: 'claim', 'data-testid': 'claim-' + name,
                                onclick: () => toggleClaim(name) }, 'take controls of ' + name);
    view.holder = el('span', { class: 'note', 'data-testid': 'holder-' + name });
    view.stick = buildStick(name);
    const human = v.pilot === 'human';
    return el('div', { class: 'card vehicle', 'data-vehicle': name },
      el('h3', {}, 'Aircraft ' + name, el('span', { class: 'note', text: ' — pilot: ' + v.pilot +
                                                    (human ? ' (the console flies it)' : ' (flown by the scenario)') })),
      grid,
      el('div', { class: 'flyrow' }, view.claim, view.holder, view.stick.root));
  }

  function buildStick(name) {
    const dot = el('div', { class: 'dot' });
    const yaw = el('div', { class: 'fill' });
    const thr = el('div', { class: 'fill' });
    const root = el('div', { class: 'stick', 'data-testid': 'stick-' + name,
                             title: 'stick (forward up, right right), rudder, throttle: what this page sends' },
      el('div', { class: 'box' }, el('div', { class: 'cross' }), dot),
      el('div', { class: 'yaw' }, yaw), el('div', { class: 'thr' }, thr));
    return { root, dot, yaw, thr };
  }

  function buildDelta(view) {
    const name = view.name;
    const grid = el('div', { class: 'grid deltagrid' });
    grid.append(el('span', {}), el('span', { class: 'lbl', text: 'now deg' }), el('span', { class: 'lbl', text: 'now in' }),
                el('span', { class: 'lbl', text: 'peak deg' }), el('span', { class: 'lbl', text: 'peak in' }));
    for (const [i, c] of ['dX', 'dY', 'dZ'].entries()) {
      const cells = ['deg', 'in', 'pkdeg', 'pkin'].map((k) => el('span', { class: 'num', 'data-testid': name + '-' + c + '-' + k, text: '—' }));
      grid.append(el('span', { class: 'lbl c' + i, text: 'Δ' + c.slice(1) }), ...cells);
      view.delta[c] = cells;
    }
    const chartBox = el('div', { class: 'chart', 'data-testid': 'chart-' + name });
    S.chart[name] = { box: chartBox, plot: null, data: [[], [], [], []] };
    return el('div', { class: 'card delta' },
      el('h3', {}, 'Target image on the horizon: ΔX ΔY ΔZ',
         el('span', { class: 'note', text: ' — 1 deg = ' + inchPerDeg().toFixed(2) + ' in on the screen; last ' + CHART_SPAN_S + ' s' })),
      el('div', { class: 'deltarow' }, grid, chartBox));
  }

  function buildGimbal(view, st) {
    const name = view.name;
    const g = view.gimbal;
    const [a, aSpan] = cell('α (4th gimbal)', name + '-alpha', 'deg');
    const [r, rSpan] = cell('α rate', name + '-alpha-rate', 'deg/s');
    const [lw, lwSpan] = cell('drive law', name + '-law', '');
    const [gn, gnSpan] = cell('gain', name + '-gain', 'rad/s');
    Object.assign(g, { alpha: aSpan, rate: rSpan, law: lwSpan, gain: gnSpan });
    g.lawSel = el('select', { 'data-testid': 'law-' + name });
    g.gainIn = el('input', { type: 'number', min: '0.1', step: '1', 'data-testid': 'gain-' + name, placeholder: 'rad/s' });
    g.pending = el('span', { class: 'note', 'data-testid': 'pending-' + name });
    const apply = el('button', { 'data-testid': 'configure-' + name, onclick: () => configure(name) }, 'configure');
    return el('div', { class: 'card gimbal' },
      el('h3', {}, 'Fourth gimbal'),
      el('div', { class: 'grid kvgrid' }, a, r, lw, gn),
      el('div', { class: 'cfg' }, el('label', {}, 'law ', g.lawSel), el('label', {}, 'gain ', g.gainIn, ' rad/s'),
         apply, el('span', { class: 'note', text: 'applies at the next start' }), g.pending));
  }

  function buildServos(view, servos) {
    const body = el('tbody');
    let group = null;
    for (const d of servos) {
      if (d.group && d.group !== group) {
        group = d.group;
        body.append(el('tr', { class: 'grouprow' }, el('td', { colspan: '7', text: group })));
      }
      const [scale, unit] = displayUnit(d.unit);
      const r = { d, scale, unit, auto: 0 };
      r.cmdMark = el('div', { class: 'mark cmd', title: 'commanded' });
      r.actMark = el('div', { class: 'mark act', title: 'actual' });
      r.zero = el('div', { class: 'zero' });
      r.range = el('span', { class: 'range' });
      r.cmd = el('td', { class: 'num' });
      r.act = el('td', { class: 'num' });
      r.err = el('td', { class: 'num' });
      r.lim = el('span', { class: 'flag', text: 'LIM', title: 'at or beyond a position limit' });
      r.sat = el('span', { class: 'flag', text: 'SAT', title: 'saturated' });
      r.row = el('tr', { class: 'servo' + (d.actual ? '' : ' notmodelled'), 'data-servo': d.name,
                         'data-testid': 'servo-' + view.name + '-' + d.name },
        el('td', { class: 'name', title: (d.group ? d.group + ': ' : '') + d.name }, d.name),
        el('td', { class: 'meter' }, el('div', { class: 'track' }, r.zero, r.cmdMark, r.actMark), r.range, r.rateBar || null),
        r.cmd, r.act, r.err, el('td', { class: 'unitcol', text: unit }), el('td', { class: 'flags' }, r.lim, r.sat));
      if (!d.actual) { setText(r.act, 'not modelled'); r.act.title = d.note || 'not modelled: commanded = actual'; }
      if (d.rate) {
        // Rate against the drive's slew rate: the sky-Earth drives' real limits are torque and slew.
        r.rateFill = el('div', { class: 'fill' });
        r.rateBar = el('div', { class: 'ratebar', title: 'rate / slew rate' + (isNum(d.rate_limit) ? ' (' +
          fmt(d.rate_limit * DEG_PER_RAD, 0) + ' deg/s)' : '') }, r.rateFill);
      }
      body.append(r.row);
      view.servos.push(r);
    }
    return el('div', { class: 'card servos' },
      el('h3', {}, 'Servos', el('span', { class: 'note', text: ' — bar: limits; ▼ commanded, ▲ actual; error = commanded − actual' })),
      el('table', { class: 'servotable' },
        el('thead', {}, el('tr', {}, ...['drive', 'position', 'commanded', 'actual', 'error', '', 'flags'].map((h) => el('th', { text: h })))),
        body));
  }

  function buildSystest(name) {
    const btn = el('button', { 'data-testid': 'systest-' + name, onclick: () => runSystest(name) }, 'system test ' + name);
    const out = el('div', { class: 'systest-out', 'data-testid': 'systest-result-' + name });
    S.systest[name] = S.systest[name] || null;
    const card = el('div', { class: 'card systest' },
      el('h3', {}, 'System test', el('span', { class: 'note', text: ' — step and sine sweep of every drive on the hardware twin, against the design' })),
      el('div', {}, btn, el('span', { class: 'note', text: ' run while no run is going or the run is paused' })), out);
    card.dataset.station = name;
    window.setTimeout(() => renderSystest(name), 0);
    return card;
  }

  function fillLawSelects() {
    if (!S.view || !S.layout) return;
    for (const st of S.layout.stations) {
      const g = S.view.stations[st.name] && S.view.stations[st.name].gimbal;
      if (!g) continue;
      const laws = S.laws.length ? S.laws : [st.drive_law];
      const keep = g.lawSel.value || st.drive_law;
      g.lawSel.replaceChildren(...laws.map((n) => el('option', { value: n, text: n })));
      g.lawSel.value = laws.includes(keep) ? keep : st.drive_law;
      if (!g.gainIn.value && isNum(st.gain_rad_s)) g.gainIn.value = String(st.gain_rad_s);
    }
  }

  // ---------------------------------------------------------------- operator actions
  function configure(station) {
    const g = S.view.stations[station].gimbal;
    const msg = { type: 'configure', station };
    if (g.lawSel.value) msg.drive_law = g.lawSel.value;
    const gain = parseFloat(g.gainIn.value);
    if (g.gainIn.value !== '') {
      if (!(gain > 0) || !Number.isFinite(gain)) {
        setText(g.pending, 'gain must be a number > 0 rad/s');
        return;
      }
      msg.gain_rad_s = gain;
    }
    if (send(msg)) {
      S.pendingConfig[station] = msg;
      setText(g.pending, 'next start: ' + (msg.drive_law || '') + (msg.gain_rad_s ? ', ' + msg.gain_rad_s + ' rad/s' : ''));
    }
  }

  function setSpeed() {
    const x = parseFloat($('speed').value);
    if (!(x > 0 && x <= 100)) { setText($('speed-note'), 'speed must be in (0, 100]'); return; }
    if (send({ type: 'speed', speed: x })) setText($('speed-note'), 'next start at ×' + x);
  }

  function runSystest(station) {
    if (send({ type: 'systest', station })) {
      S.systest[station] = { running: true };
      renderSystest(station);
    }
  }

  function toggleClaim(vehicle) {
    if (S.holders[vehicle] && S.holders[vehicle] === S.clientId) {
      send({ type: 'release', vehicle });
    } else {
      if (send({ type: 'claim', vehicle })) S.activeVehicle = vehicle;   // confirmed by the holders message
      const st = S.frame && S.frame.values && S.frame.values[vehicle + '/vehicle/controls'];
      S.stick = { pitch: 0, roll: 0, yaw: 0,
                  throttle: Array.isArray(st) && isNum(st[3]) ? st[3] : THROTTLE_DEFAULT };
    }
  }

  // ---------------------------------------------------------------- holders and flying
  function myVehicles() {
    if (!S.clientId) return [];
    return Object.keys(S.holders).filter((v) => S.holders[v] === S.clientId);
  }

  function flownVehicle() {
    const mine = myVehicles();
    if (S.activeVehicle && mine.includes(S.activeVehicle)) return S.activeVehicle;
    return mine.length ? mine[0] : null;
  }

  function updateHolders() {
    const flying = flownVehicle();
    if (S.view) {
      for (const [name, v] of Object.entries(S.view.vehicles)) {
        const h = S.holders[name];
        const veh = S.layout.vehicles.find((x) => x.name === name);
        const human = veh && veh.pilot === 'human';
        const mine = !!h && h === S.clientId;
        setText(v.claim, mine ? 'release ' + name : 'take controls of ' + name);
        v.claim.disabled = !S.connected || !human || (!!h && !mine);
        v.claim.classList.toggle('held', mine);
        setText(v.holder, !human ? 'no human pilot in this scenario' : mine ? 'you fly ' + name
                        : h ? 'held by another console' : 'free');
        v.stick.root.classList.toggle('live', flying === name);
      }
    }
    setText($('flying'), flying ? 'flying ' + flying + ' — keys and gamepad active'
                                : 'not flying: take the controls of an aircraft flown by a human pilot');
    $('flying').classList.toggle('on', !!flying);
  }

  const KEYMAP = {
    ArrowUp: ['pitch', -1], KeyW: ['pitch', -1], ArrowDown: ['pitch', +1], KeyS: ['pitch', +1],
    ArrowLeft: ['roll', -1], KeyA: ['roll', -1], ArrowRight: ['roll', +1], KeyD: ['roll', +1],
    KeyQ: ['yaw', -1], KeyE: ['yaw', +1],
    ShiftLeft: ['throttle', +1], ShiftRight: ['throttle', +1], KeyR: ['throttle', +1], PageUp: ['throttle', +1],
    ControlLeft: ['throttle', -1], ControlRight: ['throttle', -1], KeyF: ['throttle', -1], PageDown: ['throttle', -1],
  };
  // e.key for browsers or synthetic events that leave e.code empty.
  const KEY_TO_CODE = { w: 'KeyW', s: 'KeyS', a: 'KeyA', d: 'KeyD', q: 'KeyQ', e: 'KeyE', r: 'KeyR', f: 'KeyF',
                        Shift: 'ShiftLeft', Control: 'ControlLeft' };

  function keyCode(e) {
    if (e.code && KEYMAP[e.code]) return e.code;
    const k = e.key && e.key.length === 1 ? e.key.toLowerCase() : e.key;
    return KEY_TO_CODE[k] || (KEYMAP[k] ? k : null);
  }

  function typing(e) {
    const t = e.target;
    return t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA' || t.isContentEditable);
  }

  function onKeyDown(e) {
    if (!flownVehicle() || typing(e)) return;
    const code = keyCode(e);
    if (!code) return;
    S.keys.add(code);
    e.preventDefault();   // arrows and PageUp/Down fly, not scroll
  }

  function onKeyUp(e) {
    const code = keyCode(e);
    if (code) S.keys.delete(code);
  }

  /** Axis targets from the held keys: -1, 0 or +1 per stick axis; throttle's direction of travel. */
  function keyTargets() {
    const t = { pitch: 0, roll: 0, yaw: 0, throttle: 0 };
    for (const code of S.keys) {
      const m = KEYMAP[code];
      if (m) t[m[0]] += m[1];
    }
    for (const k of Object.keys(t)) t[k] = Math.max(-1, Math.min(1, t[k]));
    return t;
  }

  function firstGamepad() {
    if (!navigator.getGamepads) return null;
    for (const g of navigator.getGamepads()) if (g && g.connected) return g;
    return null;
  }

  function ramp(x, target, step) {
    return x + Math.max(-step, Math.min(step, target - x));
  }

  /** One tick of the stick: keys ramp toward full throw and back to centre; a gamepad's axes are taken
   *  as they are (the human pilot applies the dead zone and expo). Axes: pitch + = stick aft. */
  function stickTick(dtS) {
    const k = keyTargets();
    const s = S.stick;
    const step = STICK_RATE_PER_S * dtS;
    s.pitch = ramp(s.pitch, k.pitch, step);
    s.roll = ramp(s.roll, k.roll, step);
    s.yaw = ramp(s.yaw, k.yaw, step);
    s.throttle = Math.max(0, Math.min(1, s.throttle + k.throttle * THROTTLE_RATE_PER_S * dtS));
    const gp = firstGamepad();
    if (!gp) return;
    const ax = (i) => (gp.axes.length > i && isNum(gp.axes[i]) ? Math.max(-1, Math.min(1, gp.axes[i])) : 0);
    // A gamepad's y axis is + toward the pilot (stick aft) in both the standard mapping and joysticks.
    if (!k.pitch && Math.abs(ax(1)) > 0.02) s.pitch = ax(1);
    if (!k.roll && Math.abs(ax(0)) > 0.02) s.roll = ax(0);
    if (!k.yaw && Math.abs(ax(2)) > 0.02) s.yaw = ax(2);
    if (gp.mapping === 'standard') {
      // Triggers: right (7) opens, left (6) closes the throttle.
      const b = (i) => (gp.buttons.length > i ? gp.buttons[i].value : 0);
      s.throttle = Math.max(0, Math.min(1, s.throttle + (b(7) - b(6)) * THROTTLE_RATE_PER_S * dtS));
    } else if (gp.axes.length > 3) {
      // A joystick's throttle lever (axis 3, -1 full forward): taken once it has moved, so a claim
      // does not jump the throttle to where the lever happened to rest.
      if (S.gamepadThrottleRef === null) S.gamepadThrottleRef = ax(3);
      else if (Math.abs(ax(3) - S.gamepadThrottleRef) > 0.02) {
        S.gamepadThrottleRef = 2;   // moved: follow it from now on
      }
      if (S.gamepadThrottleRef === 2) s.throttle = (1 - ax(3)) / 2;
    }
  }

  function inputTick() {
    const now = performance.now();
    const dtS = S.lastInputMs ? Math.min(0.2, (now - S.lastInputMs) / 1000) : INPUT_PERIOD_MS / 1000;
    S.lastInputMs = now;
    const v = flownVehicle();
    if (!v) return;
    stickTick(dtS);
    const s = S.stick;
    if (send({ type: 'input', vehicle: v, pitch: PITCH_AFT_SIGN * s.pitch, roll: s.roll, yaw: s.yaw, throttle: s.throttle })) {
      S.inputsSent += 1;
    }
    const view = S.view && S.view.vehicles[v];
    if (view) {
      // Top view of the stick: forward is up, so aft (pitch +) moves the dot down.
      view.stick.dot.style.left = (50 + 45 * s.roll) + '%';
      view.stick.dot.style.top = (50 + 45 * s.pitch) + '%';
      view.stick.yaw.style.left = (50 + 50 * Math.min(0, s.yaw)) + '%';
      view.stick.yaw.style.width = (50 * Math.abs(s.yaw)) + '%';
      view.stick.thr.style.height = (100 * s.throttle) + '%';
    }
  }

  // ---------------------------------------------------------------- rendering
  function recordChart() {
    if (!S.layout || !S.frame) return;
    const t = S.frame.t_s;
    for (const [name, c] of Object.entries(S.chart)) {
      const arr = S.frame.values[name + '/display/delta_components'];
      if (!isNum(t) || !Array.isArray(arr)) continue;
      const [ts, x, y, z] = c.data;
      // B - V0 of unit vectors: rad to first order, shown in deg. A value the frame does not have
      // (null: NaN in the log, no target image) is a gap, never a zero.
      const deg = (u) => (isNum(u) ? u * DEG_PER_RAD : null);
      ts.push(t);
      x.push(deg(arr[0]));
      y.push(deg(arr[1]));
      z.push(deg(arr[2]));
      let cut = 0;
      while (cut < ts.length && ts[cut] < t - CHART_SPAN_S) cut += 1;
      if (cut) for (const a of c.data) a.splice(0, cut);
    }
  }

  function makeChart(name) {
    const c = S.chart[name];
    const w = Math.max(200, c.box.clientWidth || 300);
    const axis = { stroke: '#9aa7b4', grid: { stroke: '#2a3440', width: 1 }, ticks: { stroke: '#2a3440' } };
    c.plot = new uPlot({
      width: w, height: 150, cursor: { show: false }, legend: { show: true, live: false },
      scales: { x: { time: false } },
      axes: [Object.assign({ label: 't, s', size: 34 }, axis), Object.assign({ label: 'deg', size: 50 }, axis)],
      series: [{ label: 't' },
               { label: 'ΔX', stroke: '#ff6b6b', width: 1.5, points: { show: false } },
               { label: 'ΔY', stroke: '#51cf66', width: 1.5, points: { show: false } },
               { label: 'ΔZ', stroke: '#4dabf7', width: 1.5, points: { show: false } }],
    }, c.data, c.box);
  }

  function resizeCharts() {
    for (const [name, c] of Object.entries(S.chart)) {
      if (typeof uPlot === 'undefined') return;
      if (!c.plot) makeChart(name);
      else c.plot.setSize({ width: Math.max(200, c.box.clientWidth), height: 150 });
    }
  }

  function redrawCharts() {
    if (typeof uPlot === 'undefined') return;
    for (const [name, c] of Object.entries(S.chart)) {
      if (!c.plot) makeChart(name);
      c.plot.setData(c.data);
    }
  }

  function updateRunInfo() {
    const l = S.layout;
    if (!l) return;
    setText($('run-title'), (l.run.title || l.run.scenario || '') + ' [' + l.run.scenario + ', ' + (l.run.mode || '') +
                            ', ' + fmt(l.run.frame_rate_hz, 0) + ' Hz, ×' + fmt(l.run.speed, 2) + ']');
    setText($('run-dir'), l.run.run_dir || '');
    setText($('duration-s'), fmt(l.run.duration_s, 1));
    const noRun = $('no-run');
    if (noRun) noRun.remove();
    if (S.scenarios.includes(l.run.scenario)) $('scenario').value = l.run.scenario;
  }

  function updateStationHeads() {
    if (!S.view || !S.layout) return;
    for (const st of S.layout.stations) {
      const v = S.view.stations[st.name];
      if (!v) continue;
      setText(v.heads.title, ' — ' + st.drive_law + (isNum(st.gain_rad_s) ? ', gain ' + st.gain_rad_s + ' rad/s' : '') +
                             (st.servos ? ', servos ' + st.servos : ''));
      setText(v.gimbal.law, st.drive_law || '—');
      setText(v.gimbal.gain, isNum(st.gain_rad_s) ? String(st.gain_rad_s) : '—');
      setText(v.gimbal.pending, '');
    }
  }

  function render() {
    S.dirty = false;
    const f = S.frame;
    const stateText = !f ? 'idle' : S.running ? (S.paused ? 'paused' : 'running') : 'stopped';
    const st = $('run-state');
    setText(st, stateText);
    st.className = 'state ' + stateText;
    updateButtons(stateText);
    if (!f) return;
    setText($('t-s'), fmt(f.t_s, 2));
    setText($('frame'), String(f.frame));
    const tm = f.timing || {};
    setText($('lat50'), fmt(tm.lateness_p50_ms, 2));
    setText($('lat99'), fmt(tm.lateness_p99_ms, 2));
    setText($('cmp50'), fmt(tm.compute_p50_ms, 2));
    setText($('cmp99'), fmt(tm.compute_p99_ms, 2));
    setText($('overruns'), isNum(tm.overruns) ? String(tm.overruns) : '—');
    $('overruns').classList.toggle('alarm', isNum(tm.overruns) && tm.overruns > 0);
    setText($('rtf'), fmt(tm.real_time_factor, 3));
    setText($('slips'), isNum(tm.slips) ? String(tm.slips) : '—');
    if (!S.view) return;
    for (const v of Object.values(S.view.vehicles)) renderVehicle(v);
    for (const v of Object.values(S.view.stations)) renderStation(v);
  }

  function updateButtons(stateText) {
    const on = S.connected;
    const set = (id, ok) => { $(id).disabled = !(on && ok); };
    set('btn-start', true);
    set('btn-pause', stateText === 'running');
    set('btn-resume', stateText === 'paused');
    set('btn-step', stateText === 'paused');
    set('btn-reset', stateText === 'running' || stateText === 'paused' || stateText === 'stopped');
    set('btn-stop', stateText === 'running' || stateText === 'paused');
    set('btn-speed', true);
  }

  function renderVehicle(v) {
    const n = v.name;
    const c = v.cells;
    const alt = value(n + '/vehicle/altitude');
    setText(c.alt, isNum(alt) ? Math.round(alt * FT_PER_M).toLocaleString('en-US') : '—');
    setText(c.mach, fmt(value(n + '/vehicle/mach'), 3));
    setText(c.nz, fmt(value(n + '/vehicle/load_factor_normal'), 2));
    const q = S.frame.values[n + '/vehicle/quat_body_from_ned'];
    if (Array.isArray(q) && q.length === 4) {
      const [r, p, h] = euler321FromQuat(q);
      setText(c.roll, fmt(r * DEG_PER_RAD, 1));
      setText(c.pitch, fmt(p * DEG_PER_RAD, 1));
      setText(c.heading, fmt(h * DEG_PER_RAD, 1));
    }
    const w = S.frame.values[n + '/vehicle/omega_body'];
    if (Array.isArray(w)) {
      setText(c.p, fmt(w[0] * DEG_PER_RAD, 1));
      setText(c.q, fmt(w[1] * DEG_PER_RAD, 1));
      setText(c.r, fmt(w[2] * DEG_PER_RAD, 1));
    }
    const rng = value(n + '/geometry/range');
    setText(c.range, isNum(rng) ? Math.round(rng * FT_PER_M).toLocaleString('en-US') : '—');
    const fuel = value(n + '/vehicle/fuel');
    setText(c.fuel, isNum(fuel) ? Math.round(fuel * LB_PER_KG).toLocaleString('en-US') : '—');
    const ph = value(n + '/vehicle/phase');
    setText(c.phase, typeof ph === 'string' && ph ? ph : '—');
  }

  function renderStation(v) {
    const n = v.name;
    const d = S.frame.values[n + '/display/delta_components'];
    const ipd = inchPerDeg();
    // Peaks since the run started: the facility's (every frame), else the frames this page saw.
    const peaks = S.peaksDeg[n] || (S.peaksDeg[n] = { dX: 0, dY: 0, dZ: 0 });
    const fp = S.frame.delta_peaks_deg && S.frame.delta_peaks_deg[n];
    ['dX', 'dY', 'dZ'].forEach((c, i) => {
      const cells = v.delta[c];
      if (!Array.isArray(d) || !isNum(d[i])) return;
      const deg = d[i] * DEG_PER_RAD;
      peaks[c] = fp && isNum(fp[c]) ? fp[c] : Math.max(peaks[c], Math.abs(deg));
      setText(cells[0], fmt(deg, 3));
      setText(cells[1], fmt(deg * ipd, 2));
      setText(cells[2], fmt(peaks[c], 3));
      setText(cells[3], fmt(peaks[c] * ipd, 2));
    });
    const alpha = v.servos.find((r) => r.d.name === 'alpha');
    const a = alpha ? pick(alpha.d.actual || alpha.d.commanded) : value(n + '/ses/angles', 0);
    setText(v.gimbal.alpha, fmt(isNum(a) ? a * DEG_PER_RAD : NaN, 2));
    setText(v.gimbal.rate, fmt(value(n + '/ses/rates', 0) * DEG_PER_RAD, 2));
    for (const r of v.servos) renderServo(r);
  }

  function renderServo(r) {
    const d = r.d;
    const cmd = pick(d.commanded);
    const act = d.actual ? pick(d.actual) : undefined;
    let err = d.error ? pick(d.error) : undefined;
    if (!isNum(err) && isNum(cmd) && isNum(act)) err = cmd - act;
    const flag = d.flag ? pick(d.flag) : undefined;
    setText(r.cmd, fmtVal(cmd, r));
    if (d.actual) setText(r.act, fmtVal(act, r));
    setText(r.err, isNum(err) ? fmtSig(err * r.scale) : '—');
    // Meter range: the drive's limits; a drive with none gets a symmetric range that grows to fit.
    let lo; let hi;
    if (Array.isArray(d.limits) && isNum(d.limits[0]) && isNum(d.limits[1]) && d.limits[1] > d.limits[0]) {
      [lo, hi] = d.limits;
      setText(r.range, fmtRange(lo, r) + ' … ' + fmtRange(hi, r));
    } else {
      const m = Math.max(isNum(cmd) ? Math.abs(cmd) : 0, isNum(act) ? Math.abs(act) : 0);
      r.auto = Math.max(r.auto, m * 1.25, autoFloor(d.unit));
      lo = -r.auto; hi = r.auto;
      setText(r.range, 'no limits, ±' + fmtRange(hi, r));
    }
    const place = (mark, x) => {
      if (!isNum(x)) { mark.style.display = 'none'; return false; }
      mark.style.display = '';
      const f = (x - lo) / (hi - lo);
      mark.style.left = (100 * Math.max(0, Math.min(1, f))) + '%';
      return f < 0 || f > 1;
    };
    const outCmd = place(r.cmdMark, cmd);
    const outAct = place(r.actMark, act);
    const zf = (0 - lo) / (hi - lo);
    r.zero.style.display = zf > 0 && zf < 1 ? '' : 'none';
    r.zero.style.left = (100 * zf) + '%';
    const pos = isNum(act) ? act : cmd;
    const margin = 0.005 * (hi - lo);
    const atLimit = Array.isArray(d.limits) && isNum(pos) && (pos <= lo + margin || pos >= hi - margin || outCmd || outAct);
    const sat = isNum(flag) && flag !== 0;
    r.lim.classList.toggle('on', !!atLimit);
    r.sat.classList.toggle('on', sat);
    r.sat.title = sat ? flagText(d, flag) : (d.flag_meaning ? 'flag: ' + d.flag_meaning : 'saturated');
    if (r.rateBar) {
      const rate = pick(d.rate);
      const frac = isNum(rate) && isNum(d.rate_limit) && d.rate_limit > 0 ? Math.abs(rate) / d.rate_limit : NaN;
      r.rateFill.style.width = (isNum(frac) ? 100 * Math.min(1, frac) : 0) + '%';
      r.rateFill.classList.toggle('high', frac > 0.9);
      setText(r.range, r.range.textContent.split(' · ')[0] + (isNum(rate) ? ' · ' + fmt(rate * DEG_PER_RAD, 1) + ' deg/s' : ''));
    }
    r.row.classList.toggle('alarm', !!atLimit || sat);
  }

  function flagText(d, flag) {
    if (d.flag[0].endsWith('ses/limit_flags')) return SES_FLAG_TEXT[flag] || 'flag ' + flag;
    const ch = S.layout.channels && S.layout.channels[d.flag[0]];
    const comp = ch && Array.isArray(ch.components) && d.flag[1] !== null ? ch.components[d.flag[1]] : null;
    return comp ? comp.replace(/_/g, ' ') : 'flag ' + flag;
  }

  /** The least half-span of a meter without limits, SI: 1 deg, 1 mm, else 0.001 of the unit. */
  function autoFloor(unit) {
    if (unit === 'rad') return 1 / DEG_PER_RAD;
    return 1e-3;
  }

  function fmtVal(x, r) {
    if (!isNum(x)) return '—';
    const y = x * r.scale;
    const a = Math.abs(y);
    return y.toFixed(a >= 1000 ? 0 : a >= 100 ? 1 : a >= 1 ? 2 : 3);
  }

  function fmtRange(x, r) {
    const y = x * r.scale;
    return Math.abs(y) >= 10 ? y.toFixed(0) : Math.abs(y) >= 1 ? y.toFixed(1) : y.toPrecision(2);
  }

  // ---------------------------------------------------------------- system test results
  function onSystest(msg) {
    S.systest[msg.station] = { running: false, result: msg.result || {}, path: msg.path };
    renderSystest(msg.station);
    const res = msg.result || {};
    const passed = systestPassed(res);
    addEvent({ t_s: null, source: msg.station, kind: 'systest',
               message: 'system test ' + (passed === null ? 'NOT TESTED' : passed ? 'PASS' : 'FAIL') + (msg.path ? ' — ' + msg.path : '') });
  }

  /** The station's verdict: true PASS, false FAIL, null not tested (no drive modelled). */
  function systestPassed(res) {
    return typeof res.passed === 'boolean' ? res.passed : null;
  }

  function renderSystest(station) {
    const card = document.querySelector('.systest[data-station="' + CSS.escape(station) + '"] .systest-out');
    if (!card) return;
    const s = S.systest[station];
    if (!s) { card.replaceChildren(); return; }
    if (s.running) { card.replaceChildren(el('p', { class: 'note', text: 'running the system test of ' + station + '…' })); return; }
    if (s.error) { card.replaceChildren(el('p', { class: 'verdict fail', text: 'refused: ' + s.error })); return; }
    const res = s.result;
    const passed = systestPassed(res);
    const out = [el('p', { class: 'verdict ' + (passed ? 'pass' : passed === false ? 'fail' : ''),
                           'data-testid': 'systest-verdict-' + station,
                           text: (passed === null ? 'NOT TESTED' : passed ? 'PASS' : 'FAIL') +
                                 (isNum(res.seconds) ? ' in ' + res.seconds.toFixed(2) + ' s' : '') +
                                 (s.path ? ' — saved ' + s.path : '') })];
    out.push(systestTable(res));
    card.replaceChildren(...out);
  }

  /** One row per drive, as `dualdome systest` prints it (hardware/system_test.py format_table): rise time
   *  and overshoot of the linear step, gain (dB) / phase (deg) at each sweep frequency, measured with the
   *  design's value in brackets, and the drive's verdict (every check: coupled and large step too). */
  function systestTable(res) {
    const drives = Array.isArray(res.drives) ? res.drives.filter((d) => d && typeof d === 'object') : [];
    if (!drives.length) return el('pre', { class: 'raw', text: JSON.stringify(res, null, 1).slice(0, 4000) });
    const freqs = (res.config && Array.isArray(res.config.freqs_hz)) ? res.config.freqs_hz : [];
    const head = ['drive', 'rise ms', 'overshoot %'].concat(freqs.map((f) => f + ' Hz dB / deg'), ['']);
    const ncol = head.length;
    const rows = drives.map((d) => {
      const name = String(d.drive || d.name || '?');
      if (d.status !== 'tested') {
        return el('tr', { class: 'notmodelled' }, el('td', { text: name }),
                  el('td', { colspan: String(ncol - 1), class: 'note', text: d.note || String(d.status || '') }));
      }
      const s = d.single_axis || {};
      const step = s.step || {};
      const dstep = s.design_step || {};
      const sw = s.sweep || {};
      const dsw = s.design_sweep || {};
      const both = (x, y, scale, digits) => (isNum(x) ? fmt(x * scale, digits) : '—') +
                                            (isNum(y) ? ' (' + fmt(y * scale, digits) + ')' : '');
      const cells = freqs.map((f, i) => {
        const g = sw.gain_db && sw.gain_db[i];
        const ph = sw.phase_deg && sw.phase_deg[i];
        const gd = dsw.gain_db && dsw.gain_db[i];
        const pd = dsw.phase_deg && dsw.phase_deg[i];
        return el('td', { class: 'num', title: 'design ' + fmt(gd, 2) + ' dB / ' + fmt(pd, 1) + ' deg' },
                  fmt(g, 2) + ' / ' + fmt(ph, 1));
      });
      const failed = (Array.isArray(d.checks) ? d.checks : []).filter((c) => c && c.passed === false)
        .map((c) => c.metric + ' (' + c.test + ')');
      const ok = d.passed === true ? true : d.passed === false ? false : null;
      return el('tr', { class: ok === false ? 'fail' : '', title: d.model || '' },
        el('td', { text: name }),
        el('td', { class: 'num' }, both(step.rise_time_s, dstep.rise_time_s, 1000, 1)),
        el('td', { class: 'num' }, both(step.overshoot_pct, dstep.overshoot_pct, 1, 1)),
        ...cells,
        el('td', { class: 'verdict ' + (ok ? 'pass' : ok === false ? 'fail' : ''), title: failed.join(', '),
                   text: ok === null ? '' : ok ? 'PASS' : 'FAIL' + (failed.length ? ': ' + failed.slice(0, 2).join(', ') +
                                                                   (failed.length > 2 ? ' …' : '') : '') }));
    });
    return el('table', { class: 'systable' }, el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h })))),
              el('tbody', {}, ...rows));
  }

  // ---------------------------------------------------------------- status poll (clients, refused messages)
  async function pollStatus() {
    if (!S.connected) return;
    try {
      const r = await fetch(withToken('/api/status'), { cache: 'no-store' });
      if (!r.ok) return;
      const s = await r.json();
      // The server outlives its facility process (a crash there): say so, the frames have stopped.
      if (s.alive === false && S.connected) setConn('bad', 'facility process ended: restart dualdome console');
      else if (S.connected) setConn('ok', 'connected');
      setText($('clients'), isNum(s.clients) ? String(s.clients) : '—');
      setText($('rejected'), isNum(s.rejected_messages) ? String(s.rejected_messages) : '—');
    } catch (e) { /* the socket's state says the rest */ }
  }

  // ---------------------------------------------------------------- start
  // A timer, not a requestAnimationFrame loop: a rAF loop has the browser composite 60 times a second
  // even when nothing changed, and this page shares two cores with the facility's real-time loop.
  function renderTick() {
    if (S.dirty && !document.hidden) render();
  }

  function init() {
    for (const b of document.querySelectorAll('button[data-cmd]')) b.addEventListener('click', () => command(b.dataset.cmd));
    $('btn-speed').addEventListener('click', setSpeed);
    $('btn-clear-events').addEventListener('click', () => { S.events = []; $('events').replaceChildren(); });
    window.addEventListener('keydown', onKeyDown);
    window.addEventListener('keyup', onKeyUp);
    window.addEventListener('blur', () => S.keys.clear());   // a key released in another window must not stay held
    window.addEventListener('resize', resizeCharts);
    window.addEventListener('gamepadconnected', (e) => addEvent({ source: 'console', kind: 'gamepad', message: 'gamepad: ' + e.gamepad.id }));
    window.setInterval(inputTick, INPUT_PERIOD_MS);
    window.setInterval(() => { if (S.frame) redrawCharts(); }, CHART_REDRAW_MS);
    window.setInterval(pollStatus, 2000);
    // A render when nothing changes keeps the buttons in step with the connection.
    window.setInterval(() => { S.dirty = true; }, 500);
    window.setInterval(renderTick, RENDER_PERIOD_MS);
    render();
    connect();
  }

  // For the browser tests and a curious operator's devtools: read-only use.
  window.dualdomeConsole = { state: S, euler321FromQuat, inchPerDeg };
  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', init);
  else init();
}());
