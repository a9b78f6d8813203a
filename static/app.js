// fraglam results page: submit an MTCT sweep, watch it run, and look at its results.
// Plain JS against the REST API (notes/api-contract.md): stress-strain curves per
// (cracks, adhesion) case like the paper's Fig. 6, initial modulus against N50 like Fig. 7,
// and a specimen snapshot like Fig. 5. Plots are uPlot (static/vendor/uplot, vendored).
'use strict';

(() => {
  const $ = (id) => document.getElementById(id);

  // Fixed order of the four (cracks, adhesion) combinations, so plots do not move around.
  const COMBOS = [
    ['aligned', 'calibrated'],
    ['aligned', 'shared_nodes'],
    ['offset', 'calibrated'],
    ['offset', 'shared_nodes'],
  ];
  // Okabe-Ito palette (safe for the common colour-vision deficiencies).
  const OKABE_ITO = ['#0072B2', '#E69F00', '#009E73', '#CC79A7', '#56B4E9', '#D55E00', '#F0E442', '#000000'];
  // Fig. 7 lines: every combination its own colour; shared nodes also dashed with hollow markers,
  // and the legend shows the dash (so the series differ without colour too).
  const COMBO_STYLE = {
    'aligned|calibrated': { stroke: OKABE_ITO[0], dash: null },
    'aligned|shared_nodes': { stroke: OKABE_ITO[4], dash: [7, 4] },
    'offset|calibrated': { stroke: OKABE_ITO[5], dash: null },
    'offset|shared_nodes': { stroke: OKABE_ITO[1], dash: [7, 4] },
  };
  const ADHESION_STYLE = { calibrated: { stroke: OKABE_ITO[2], dash: null }, shared_nodes: { stroke: OKABE_ITO[3], dash: [7, 4] } };
  // Snapshot colours (legend in style.css uses the same values).
  const C = {
    bg: '#ffffff',
    fragFill: '#d5dfea',
    fragEdge: '#4f6275',
    glass: '#8fa6bf',
    pvb: '#f28e2b',
    debond: '#e3001b', // broken glass-PVB bond
    tear: '#5a0a3c', // torn PVB-PVB bond
    window: '#1b1f24',
  };
  const FAILURE_LABEL = { delamination: 'delamination', interlayer_tearing: 'tearing', none: 'none' };
  const POLL_MS = 1000;
  const LIST_MS = 3000;

  const state = {
    sweepId: null,
    sweep: null,
    doneKey: '', // done job ids; curves are refetched when it changes
    modulusKey: '',
    pollTimer: null,
    listTimer: null,
    jobs: new Map(), // job id -> job JSON with result (snapshots)
    snapJobId: null,
    snapIndex: 0,
    snapCentreMm: null, // detail window centre, mm
    snapCentreAuto: true, // true: the centre follows the damage of the frame shown
    overviewView: null,
  };
  const plots = { curves: [], modulus: null, ratio: null, windows: [] };
  const effectsRegistry = [];
  let lastCurves = [];
  // Hook for the browser test and for poking around in the console.
  window.fraglam = { state, plots, colours: C, okabeIto: OKABE_ITO };

  // ---------- API ----------

  class ApiError extends Error {
    constructor(code, message, field, status) {
      super(message);
      this.code = code;
      this.field = field || null;
      this.status = status || 0;
    }
  }

  // ---------- API token (servers started with --token / FRAGLAM_TOKEN) ----------
  // Kept in sessionStorage (this tab only); sent as `Authorization: Bearer` by every request of
  // this page and of validation.js (window.fraglamAuthHeaders), and by the download links, which
  // are fetched with the header when a token is set (a plain link cannot carry it).
  const TOKEN_KEY = 'fraglam.token';
  function token() {
    try {
      return sessionStorage.getItem(TOKEN_KEY) || '';
    } catch (_) {
      return '';
    }
  }
  function authHeaders() {
    const t = token();
    return t ? { Authorization: `Bearer ${t}` } : {};
  }
  window.fraglamAuthHeaders = authHeaders;
  function initToken() {
    const input = $('api-token');
    if (!input) return;
    input.value = token();
    input.addEventListener('change', () => {
      try {
        if (input.value.trim()) sessionStorage.setItem(TOKEN_KEY, input.value.trim());
        else sessionStorage.removeItem(TOKEN_KEY);
      } catch (_) {
        /* storage disabled: the token lasts until reload */
      }
      input.closest('.token').classList.remove('needed');
      setStatus('token set');
      refreshList();
    });
    document.addEventListener('click', async (ev) => {
      const a = ev.target.closest && ev.target.closest('a[download]');
      if (!a || !token() || !a.getAttribute('href') || !a.getAttribute('href').startsWith('/api/')) return;
      ev.preventDefault();
      try {
        const res = await fetch(a.getAttribute('href'), { headers: authHeaders() });
        if (!res.ok) throw new Error(`${res.status} ${res.statusText}`);
        const cd = res.headers.get('content-disposition') || '';
        const m = /filename="([^"]+)"/.exec(cd);
        saveBlob(await res.blob(), m ? m[1] : 'download');
      } catch (e) {
        setStatus(`download failed: ${e.message}`, true);
      }
    });
  }

  async function api(method, path, body) {
    const opt = { method, headers: Object.assign({ Accept: 'application/json' }, authHeaders()) };
    if (body !== undefined) {
      opt.headers['Content-Type'] = 'application/json';
      opt.body = JSON.stringify(body);
    }
    let res;
    try {
      res = await fetch(path, opt);
    } catch (e) {
      throw new ApiError('network', `cannot reach the server (${e.message})`);
    }
    const text = await res.text();
    let data = null;
    try {
      data = text ? JSON.parse(text) : null;
    } catch (_) {
      data = null;
    }
    if (res.status === 401 && $('api-token')) $('api-token').closest('.token').classList.add('needed');
    if (!res.ok) {
      const e = data && data.error ? data.error : { code: `http_${res.status}`, message: text.slice(0, 300) || res.statusText };
      throw new ApiError(e.code, e.message, e.field, res.status);
    }
    if (data === null) throw new ApiError('bad_response', `${method} ${path} did not return JSON`);
    return data;
  }

  function setStatus(msg, isError) {
    const el = $('status');
    el.textContent = msg || '';
    el.classList.toggle('bad', !!isError);
  }

  // ---------- tabs ----------

  function initTabs() {
    const tabs = [$('tab-sweeps'), $('tab-validation')];
    for (const t of tabs) {
      t.addEventListener('click', () => {
        for (const u of tabs) {
          const on = u === t;
          u.setAttribute('aria-selected', String(on));
          $(u.getAttribute('aria-controls')).hidden = !on;
        }
        if (t.id === 'tab-sweeps') resizeAll();
      });
    }
  }

  // ---------- form ----------

  // Form field -> element to mark when the API names that field.
  function fieldElement(field) {
    if (!field) return null;
    const f = String(field);
    if (f.startsWith('n50') || f === 'base.n50') return $('f-n50');
    if (f.startsWith('cracks') || f === 'base.cracks') return $('f-cracks');
    if (f.startsWith('adhesion') || f === 'base.adhesion') return $('f-adhesion');
    if (f === 'base.resolution') return $('f-resolution');
    if (f === 'base.displacement_mm') return $('f-displacement');
    if (f === 'name') return $('f-name');
    const m = /^base\.effects\[(\d+)\](?:\.(\w+))?/.exec(f);
    if (m) {
      const row = document.querySelectorAll('#f-effect-list .effect-row')[Number(m[1])];
      if (!row) return $('f-effects');
      return (m[2] && row.querySelector(`input[data-param="${m[2]}"]`)) || row;
    }
    return null;
  }

  function clearFormError() {
    const box = $('form-error');
    box.hidden = true;
    box.textContent = '';
    for (const el of document.querySelectorAll('#sweep-form .invalid')) el.classList.remove('invalid');
  }

  function showFormError(err) {
    clearFormError();
    const box = $('form-error');
    if (err.field) {
      const f = document.createElement('code');
      f.className = 'field';
      f.textContent = err.field;
      box.append(f, ' ');
    }
    box.append(document.createTextNode(err.message || 'request failed'));
    if (err.code) {
      const c = document.createElement('span');
      c.className = 'code';
      c.textContent = err.status ? `${err.code} · ${err.status}` : err.code;
      box.append(' ', c);
    }
    box.hidden = false;
    const el = fieldElement(err.field);
    if (el) el.classList.add('invalid');
  }

  function checked(name) {
    return [...document.querySelectorAll(`#sweep-form input[name="${name}"]:checked`)].map((i) => i.value);
  }

  // Parse the N50 list; an entry that is not a number is reported with its index like the API does.
  function parseN50(text) {
    const parts = text.split(/[,;\s]+/).filter((s) => s.length > 0);
    if (parts.length === 0) throw new ApiError('invalid_input', 'give at least one N50 value', 'n50');
    return parts.map((s, i) => {
      const v = Number(s);
      if (!Number.isFinite(v)) throw new ApiError('invalid_input', `"${s}" is not a number`, `n50[${i}]`);
      return v;
    });
  }

  function buildSweepRequest() {
    const n50 = parseN50($('f-n50').value);
    const cracks = checked('cracks');
    const adhesion = checked('adhesion');
    if (cracks.length === 0) throw new ApiError('invalid_input', 'choose at least one crack layout', 'cracks');
    if (adhesion.length === 0) throw new ApiError('invalid_input', 'choose at least one adhesion model', 'adhesion');
    const base = { test: 'mtct', resolution: $('f-resolution').value };
    const d = $('f-displacement').value.trim();
    if (d !== '') {
      const v = Number(d);
      if (!Number.isFinite(v)) throw new ApiError('invalid_input', 'displacement is not a number', 'base.displacement_mm');
      base.displacement_mm = v;
    }
    const effects = readEffects();
    if (effects.length) base.effects = effects;
    const req = { n50, cracks, adhesion, base };
    const name = $('f-name').value.trim();
    if (name) req.name = name;
    return req;
  }

  // ---------- effects from the registry (GET /api/effects) ----------

  async function loadEffects() {
    const pick = $('f-effect-pick');
    try {
      const r = await api('GET', '/api/effects');
      effectsRegistry.splice(0, effectsRegistry.length, ...(r.effects || []));
      pick.textContent = '';
      for (const e of effectsRegistry) {
        const o = document.createElement('option');
        o.value = e.name;
        o.textContent = e.name;
        o.title = e.description || '';
        pick.append(o);
      }
    } catch (e) {
      pick.innerHTML = '<option value="">effects unavailable</option>';
      setStatus(`effects: ${e.message}`, true);
    }
  }

  // One row per added effect: a number input per parameter, default and bounds from the registry.
  function addEffect(name) {
    const def = effectsRegistry.find((e) => e.name === name);
    if (!def) return;
    const row = document.createElement('div');
    row.className = 'effect-row';
    row.dataset.effect = name;
    const b = document.createElement('b');
    b.textContent = name;
    b.title = def.description || '';
    row.append(b);
    for (const p of def.params || []) {
      const l = document.createElement('label');
      l.title = `${p.description || ''} (${p.min} to ${p.max})`;
      l.append(`${p.name}${p.unit && p.unit !== '1' ? ` [${p.unit}]` : ''} `);
      const i = document.createElement('input');
      Object.assign(i, { type: 'number', step: 'any', value: String(p.default) });
      i.min = String(p.min);
      i.max = String(p.max);
      i.dataset.param = p.name;
      l.append(i);
      row.append(l);
    }
    const rm = document.createElement('button');
    rm.type = 'button';
    rm.className = 'small';
    rm.textContent = 'remove';
    rm.addEventListener('click', () => row.remove());
    row.append(rm);
    $('f-effect-list').append(row);
  }

  function readEffects() {
    return [...document.querySelectorAll('#f-effect-list .effect-row')].map((row, k) => {
      const e = { name: row.dataset.effect };
      for (const i of row.querySelectorAll('input[data-param]')) {
        const v = Number(i.value);
        if (i.value.trim() === '' || !Number.isFinite(v)) throw new ApiError('invalid_input', `must be a number, got "${i.value}"`, `base.effects[${k}].${i.dataset.param}`);
        e[i.dataset.param] = v;
      }
      return e;
    });
  }

  function updateCaseCount() {
    let n = 0;
    try {
      n = parseN50($('f-n50').value).length;
    } catch (_) {
      n = 0;
    }
    const cases = n * checked('cracks').length * checked('adhesion').length;
    $('f-count').textContent = `${cases} case${cases === 1 ? '' : 's'}`;
  }

  async function onSubmit(ev) {
    ev.preventDefault();
    clearFormError();
    let req;
    try {
      req = buildSweepRequest();
    } catch (e) {
      showFormError(e);
      return;
    }
    const btn = $('f-submit');
    btn.disabled = true;
    try {
      const r = await api('POST', '/api/sweeps', req);
      setStatus(`sweep ${r.id} submitted: ${r.cases} cases`);
      await refreshList();
      selectSweep(r.id);
    } catch (e) {
      showFormError(e);
    } finally {
      btn.disabled = false;
    }
  }

  function initForm() {
    const form = $('sweep-form');
    form.addEventListener('submit', onSubmit);
    form.addEventListener('input', (ev) => {
      updateCaseCount();
      const el = ev.target.closest('.invalid');
      if (el) el.classList.remove('invalid');
    });
    updateCaseCount();
    $('f-effect-add').addEventListener('click', () => addEffect($('f-effect-pick').value));
    loadEffects();
    window.fraglam.buildSweepRequest = buildSweepRequest;
  }

  // ---------- sweep list ----------

  function countsText(counts, cases) {
    const c = counts || {};
    const done = c.done || 0;
    const parts = [`${done}/${cases} done`];
    if (c.running) parts.push(`${c.running} running`);
    if (c.failed) parts.push(`${c.failed} failed`);
    if (c.cancelled) parts.push(`${c.cancelled} cancelled`);
    return parts.join(' · ');
  }

  async function refreshList() {
    let data;
    try {
      data = await api('GET', '/api/sweeps');
    } catch (e) {
      setStatus(`sweep list: ${e.message}`, true);
      return;
    }
    const ul = $('sweep-list');
    ul.textContent = '';
    const sweeps = (data.sweeps || []).slice().sort((a, b) => b.id - a.id);
    if (sweeps.length === 0) {
      const li = document.createElement('li');
      li.className = 'muted';
      li.textContent = 'none yet';
      ul.append(li);
    }
    for (const s of sweeps) {
      const li = document.createElement('li');
      li.dataset.id = s.id;
      if (s.id === state.sweepId) li.classList.add('sel');
      const title = document.createElement('span');
      title.className = 'name';
      title.textContent = `#${s.id} ${s.name || ''}`.trim();
      const sub = document.createElement('span');
      sub.className = 'muted';
      sub.textContent = countsText(s.counts, s.cases);
      li.append(title, sub);
      li.addEventListener('click', () => selectSweep(s.id));
      ul.append(li);
    }
  }

  function scheduleList() {
    clearTimeout(state.listTimer);
    state.listTimer = setTimeout(async () => {
      await refreshList();
      scheduleList();
    }, LIST_MS);
  }

  // ---------- selected sweep ----------

  function selectSweep(id) {
    id = Number(id);
    if (state.sweepId !== id) {
      state.sweepId = id;
      state.sweep = null;
      state.doneKey = '';
      state.modulusKey = '';
      state.snapJobId = null;
      state.snapCentreMm = null;
      destroyPlots();
    }
    for (const li of document.querySelectorAll('#sweep-list li')) li.classList.toggle('sel', Number(li.dataset.id) === id);
    history.replaceState(null, '', `#sweep=${id}`);
    $('sweep-empty').hidden = true;
    $('sweep-view').hidden = false;
    clearTimeout(state.pollTimer);
    pollSweep();
  }

  function finished(sweep) {
    const c = sweep.counts || {};
    return (c.queued || 0) + (c.running || 0) === 0;
  }

  async function pollSweep() {
    const id = state.sweepId;
    let sweep;
    try {
      sweep = await api('GET', `/api/sweeps/${id}`);
    } catch (e) {
      if (id !== state.sweepId) return;
      setStatus(`sweep ${id}: ${e.message}`, true);
      if (e.status !== 404) state.pollTimer = setTimeout(pollSweep, POLL_MS * 3);
      return;
    }
    if (id !== state.sweepId) return;
    state.sweep = sweep;
    let renderError = null;
    try {
      renderHead(sweep);
      renderCases(sweep);
      const done = sweep.cases.filter((c) => c.status === 'done').map((c) => c.job_id).sort((a, b) => a - b);
      const key = done.join(',');
      if (key !== state.doneKey) {
        state.doneKey = key;
        await refreshCurves(id);
        if (id !== state.sweepId) return;
      }
      renderModulus(sweep);
      renderSnapJobs(sweep);
    } catch (e) {
      // A drawing bug must not stop the live progress: say so and keep polling.
      console.error(e);
      renderError = e;
      setStatus(`page error: ${e.message}`, true);
    }
    if (finished(sweep)) {
      if (!renderError) setStatus(`sweep ${id} finished`);
      $('sweep-view').dataset.state = 'finished';
      refreshList();
    } else {
      $('sweep-view').dataset.state = 'running';
      state.pollTimer = setTimeout(pollSweep, POLL_MS);
    }
  }

  function renderHead(sweep) {
    const n = sweep.cases.length;
    $('sweep-title').textContent = `Sweep #${sweep.id}${sweep.name ? ' — ' + sweep.name : ''}`;
    const p = typeof sweep.progress === 'number' ? sweep.progress : 0;
    $('sweep-bar').style.width = `${(100 * Math.min(1, Math.max(0, p))).toFixed(1)}%`;
    $('sweep-counts').textContent = countsText(sweep.counts, n);
    $('sweep-cancel').hidden = finished(sweep);
    $('dl-metrics').href = `/api/sweeps/${sweep.id}/export/metrics?format=csv`;
    $('dl-curves').href = `/api/sweeps/${sweep.id}/export/curves?format=csv`;
    $('dl-archive').href = `/api/sweeps/${sweep.id}/export/archive`;
  }

  // Resolution, displacement and engine version of the sweep, from one finished case.
  function renderSub(job) {
    const sp = job.spec || {};
    const base = sp.base || sp;
    const parts = [`${(sp.test || 'mtct').toUpperCase()}`, `resolution ${base.resolution || sp.resolution || 'paper'}`];
    const d = base.displacement_mm !== undefined ? base.displacement_mm : sp.displacement_mm;
    if (d !== undefined) parts.push(`to ${d} mm`);
    if (job.result && job.result.engine_version) parts.push(`engine ${job.result.engine_version}`);
    if (Array.isArray(sp.effects) && sp.effects.length) parts.push(`effects ${sp.effects.map((e) => e.name).join(', ')}`);
    $('sweep-sub').textContent = parts.join(' · ');
  }

  const fmt = (v, d) => (typeof v === 'number' && Number.isFinite(v) ? v.toFixed(d) : '–');

  function renderCases(sweep) {
    const tb = document.querySelector('#case-table tbody');
    tb.textContent = '';
    const cases = sweep.cases.slice().sort((a, b) => comboIndex(a) - comboIndex(b) || a.n50 - b.n50);
    for (const c of cases) {
      const tr = document.createElement('tr');
      tr.dataset.job = c.job_id;
      if (c.job_id === state.snapJobId) tr.classList.add('sel');
      const m = c.metrics || {};
      const cells = [fmt(c.n50, 0), c.cracks, c.adhesion.replace('_', ' ')];
      for (const t of cells) {
        const td = document.createElement('td');
        td.textContent = t;
        tr.append(td);
      }
      const st = document.createElement('td');
      st.className = `st ${c.status}`;
      if (c.status === 'running') {
        const bar = document.createElement('span');
        bar.className = 'mini';
        const fill = document.createElement('span');
        fill.style.width = `${(100 * (c.progress || 0)).toFixed(0)}%`;
        bar.append(fill);
        st.append(bar);
      } else {
        st.textContent = c.status;
      }
      if (c.error) st.title = c.error;
      tr.append(st);
      for (const t of [fmt(m.initial_modulus_mpa, 1), fmt(m.peak_stress_mpa, 2), FAILURE_LABEL[m.failure_mode] || m.failure_mode || '–']) {
        const td = document.createElement('td');
        td.textContent = t;
        tr.append(td);
      }
      if (c.status === 'done') tr.addEventListener('click', () => selectSnapJob(c.job_id));
      else tr.classList.add('inactive');
      tb.append(tr);
    }
  }

  // The service cancels a whole sweep in one call; per-job cancel is the contract's fallback.
  async function cancelUnfinished() {
    const sweep = state.sweep;
    if (!sweep) return;
    try {
      await api('POST', `/api/sweeps/${sweep.id}/cancel`);
    } catch (e) {
      if (e.status !== 404 && e.status !== 405) {
        setStatus(`cancel sweep ${sweep.id}: ${e.message}`, true);
        return;
      }
      const open = sweep.cases.filter((c) => c.status === 'queued' || c.status === 'running');
      for (const c of open) {
        try {
          await api('POST', `/api/jobs/${c.job_id}/cancel`);
        } catch (e2) {
          if (e2.status !== 409) setStatus(`cancel job ${c.job_id}: ${e2.message}`, true);
        }
      }
    }
    clearTimeout(state.pollTimer);
    pollSweep();
  }

  // ---------- plots ----------

  function comboIndex(c) {
    const i = COMBOS.findIndex(([k, a]) => k === c.cracks && a === c.adhesion);
    return i < 0 ? COMBOS.length : i;
  }

  function destroyPlots() {
    lastCurves = [];
    for (const p of plots.curves) p.u.destroy();
    plots.curves = [];
    if (plots.modulus) plots.modulus.destroy();
    plots.modulus = null;
    if (plots.ratio) plots.ratio.destroy();
    plots.ratio = null;
    for (const u of plots.windows) u.destroy();
    plots.windows = [];
    state.windowKey = '';
    $('sweep-sub').textContent = '';
    $('curve-plots').textContent = '';
    $('modulus-plot').textContent = '';
  }

  // Strictly increasing x (uPlot needs sorted x; a run may repeat a strain at the end).
  function monotone(xs, ys) {
    const x = [];
    const y = [];
    let last = -Infinity;
    for (let i = 0; i < xs.length; i++) {
      if (Number.isFinite(xs[i]) && xs[i] > last) {
        x.push(xs[i]);
        y.push(Number.isFinite(ys[i]) ? ys[i] : null);
        last = xs[i];
      }
    }
    return [x, y];
  }

  function plotWidth(el) {
    return Math.max(260, Math.floor(el.getBoundingClientRect().width));
  }

  async function refreshCurves(id) {
    let data;
    try {
      data = await api('GET', `/api/sweeps/${id}/curves`);
    } catch (e) {
      setStatus(`curves: ${e.message}`, true);
      return;
    }
    if (id !== state.sweepId) return;
    renderCurves(data.curves || []);
  }

  function renderCurves(curves) {
    lastCurves = curves;
    for (const p of plots.curves) p.u.destroy();
    plots.curves = [];
    const box = $('curve-plots');
    box.textContent = '';
    const allN50 = [...new Set((state.sweep ? state.sweep.cases : curves).map((c) => c.n50))].sort((a, b) => a - b);
    // One shared scale for all four plots, so they compare at a glance.
    let xmax = 0;
    let ymax = 0;
    let ymin = 0;
    for (const c of curves) {
      for (const v of c.strain) if (Number.isFinite(v)) xmax = Math.max(xmax, v);
      for (const v of c.stress_mpa) {
        if (Number.isFinite(v)) {
          ymax = Math.max(ymax, v);
          ymin = Math.min(ymin, v);
        }
      }
    }
    if (xmax <= 0) xmax = 1;
    if (ymax <= ymin) ymax = ymin + 1;
    // Per-plot stress axes by default (shared-node cases can peak 30x higher than calibrated ones).
    const yRange = $('curves-common').checked ? [Math.min(0, ymin), ymax * 1.05] : (u, lo, hi) => [Math.min(0, lo), hi > lo ? hi * 1.05 : lo + 1];
    const present = COMBOS.filter(([k, a]) => (state.sweep ? state.sweep.cases : curves).some((c) => c.cracks === k && c.adhesion === a));
    if (present.length === 0) {
      box.innerHTML = '<p class="placeholder">No finished cases yet.</p>';
      return;
    }
    for (const [k, a] of present) {
      const cell = document.createElement('div');
      cell.className = 'plot-cell';
      box.append(cell);
      const mine = curves.filter((c) => c.cracks === k && c.adhesion === a).sort((p, q) => p.n50 - q.n50);
      const title = `${k} cracks · ${a.replace('_', ' ')}`;
      if (mine.length === 0) {
        const p = document.createElement('p');
        p.className = 'placeholder plot-wait';
        p.textContent = `${title}: waiting for results`;
        cell.append(p);
        continue;
      }
      const tables = mine.map((c) => monotone(c.strain, c.stress_mpa));
      const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
      const series = [{ label: 'strain' }].concat(
        mine.map((c) => ({
          label: `N50 = ${fmt(c.n50, 0)}${curveEndLabel(c.curve_end)}`,
          stroke: OKABE_ITO[allN50.indexOf(c.n50) % OKABE_ITO.length],
          width: 2,
          spanGaps: true,
          points: { show: false },
        })),
      );
      const u = new uPlot(
        {
          title,
          width: plotWidth(cell),
          height: 260,
          scales: { x: { time: false, range: [0, xmax] }, y: { range: yRange } },
          axes: [
            { label: 'strain [-]', size: 40 },
            { label: 'equivalent stress [MPa]', size: 55 },
          ],
          series,
          legend: { live: false },
          cursor: { sync: { key: 'stress-strain' } },
          hooks: { draw: [drawSnapMarker, drawCurveEnds] },
        },
        data,
        cell,
      );
      const ends = mine.map((c, i) => curveEndAt(c.curve_end, tables[i]));
      plots.curves.push({ key: `${k}|${a}`, u, jobs: mine.map((c) => c.job_id), ends });
      curveEndNote(cell, mine, ends);
      u.redraw(false);
      addSaveButtons(cell, u, `sweep-${state.sweepId}-${k}-${a}`);
    }
  }

  // Where a curve ends (the result's curve_end): at failure a cross, at the displacement limit a
  // vertical bar, in the series colour with a dark outline, on the curve's last drawn point. The
  // reason is in the legend label, in the note under the plot and in the plot's title tooltip.
  const CURVE_END_WORDS = { failure: 'ends at failure', displacement_limit: 'ends at the displacement limit' };

  const CURVE_END_LABELS = { failure: '× ends at failure', displacement_limit: '| to the displacement limit' };

  function curveEndLabel(end) {
    if (!end || !end.reason) return '';
    return ` (${CURVE_END_LABELS[end.reason] || `ends: ${end.reason}`})`;
  }

  // The marker's position: the last point of the drawn (monotone) curve, which is the curve_end
  // point; null without curve_end.
  function curveEndAt(end, table) {
    if (!end || !end.reason) return null;
    const [x, y] = table;
    for (let i = x.length - 1; i >= 0; i--) {
      if (Number.isFinite(x[i]) && Number.isFinite(y[i])) return { reason: end.reason, strain: x[i], stress: y[i], end };
    }
    return null;
  }

  function curveEndNote(cell, mine, ends) {
    const lines = [];
    ends.forEach((e, i) => {
      if (!e) return;
      const c = mine[i];
      let t = `N50 ${fmt(c.n50, 0)}: ${CURVE_END_WORDS[e.reason] || e.reason} (strain ${fmt(e.strain, 4)}, ${fmt(e.end.displacement_mm, 2)} mm)`;
      if (e.end.dropped_points > 0) t += `; ${e.end.dropped_points} recorded points after it left out (lowest force ${fmt(e.end.dropped_min_force_n, 1)} N: the recoil)`;
      lines.push(t);
    });
    if (!lines.length) return;
    const p = document.createElement('p');
    p.className = 'curve-end-note';
    p.textContent = `× failure, | displacement limit. ${lines.join('. ')}.`;
    cell.append(p);
    const plot = cell.querySelector('.uplot');
    if (plot) plot.title = lines.join('\n');
  }

  function drawCurveEnds(u) {
    const p = plots.curves.find((q) => q.u === u);
    if (!p || !p.ends) return;
    const dpr = devicePixelRatio;
    const ctx = u.ctx;
    const drawn = [];
    p.ends.forEach((e, k) => {
      if (!e) return;
      const s = u.series[k + 1];
      const x = u.valToPos(e.strain, 'x', true);
      const y = u.valToPos(e.stress, 'y', true);
      const r = 7 * dpr;
      ctx.save();
      ctx.lineCap = 'round';
      const path = () => {
        ctx.beginPath();
        if (e.reason === 'failure') {
          ctx.moveTo(x - r, y - r);
          ctx.lineTo(x + r, y + r);
          ctx.moveTo(x - r, y + r);
          ctx.lineTo(x + r, y - r);
        } else {
          ctx.moveTo(x, y - r * 1.4);
          ctx.lineTo(x, y + r * 1.4);
        }
      };
      ctx.strokeStyle = '#222';
      ctx.lineWidth = 8 * dpr;
      path();
      ctx.stroke();
      ctx.strokeStyle = typeof s.stroke === 'function' ? s.stroke(u, k + 1) : s.stroke;
      ctx.lineWidth = 3 * dpr;
      path();
      ctx.stroke();
      ctx.restore();
      drawn.push(`${p.jobs[k]}:${e.reason}`);
    });
    u.root.dataset.curveEnds = drawn.join(' ');
  }

  // SVG of the curve-end markers of a stress-strain plot (none on other plots).
  function curveEndsSvg(u, bx, by) {
    const p = plots.curves.find((q) => q.u === u);
    if (!p || !p.ends) return '';
    let out = '';
    p.ends.forEach((e, k) => {
      if (!e) return;
      const s = u.series[k + 1];
      const stroke = typeof s.stroke === 'function' ? s.stroke(u, k + 1) : s.stroke;
      const x = bx + u.valToPos(e.strain, 'x');
      const y = by + u.valToPos(e.stress, 'y');
      const d = e.reason === 'failure' ? `M${x - 6} ${y - 6}L${x + 6} ${y + 6}M${x - 6} ${y + 6}L${x + 6} ${y - 6}` : `M${x} ${y - 8}L${x} ${y + 8}`;
      out += `<path d="${d}" stroke="#222" stroke-width="8" stroke-linecap="round"/><path d="${d}" stroke="${stroke}" stroke-width="3" stroke-linecap="round"><title>${e.reason}</title></path>`;
    });
    return out;
  }

  // Dash patterns (CSS px) of the reference lines: dotted the first-order shear lag, dash-dot
  // the plane-stress continuum reference.
  const SHEAR_LAG_DASH = [2, 4];
  const CONTINUUM_DASH = [9, 3, 2, 3];

  // Reference lines of Fig. 7 from the curves' `field` (`shear_lag_mpa`, `continuum_mpa`): one
  // per (cracks, series), in the calibrated colour of the layout, drawn on the canvas (not a
  // series: the legend note names them).
  function modulusRefs(curves, field, name, dash) {
    const refs = [];
    for (const m of curves) {
      if (!Array.isArray(m[field]) || !m[field].some(Number.isFinite)) continue;
      const key = `${m.cracks}|${m.series || ''}`;
      if (refs.some((r) => r.key === key)) continue;
      const st = COMBO_STYLE[`${m.cracks}|calibrated`] || { stroke: '#555' };
      refs.push({ key, stroke: st.stroke, dash, x: m.n50, y: m[field], label: `${name} · ${m.cracks}` });
    }
    return refs;
  }

  // Reference polylines (`u._refs`, dotted unless `dash`) and single marked points (`u._marks`).
  function drawRefs(u) {
    const ctx = u.ctx;
    ctx.save();
    ctx.lineWidth = 1.5 * devicePixelRatio;
    for (const r of u._refs || []) {
      ctx.setLineDash((r.dash || SHEAR_LAG_DASH).map((d) => d * devicePixelRatio));
      ctx.strokeStyle = r.stroke;
      ctx.beginPath();
      let started = false;
      r.x.forEach((x, i) => {
        const y = r.y[i];
        if (!Number.isFinite(x) || !Number.isFinite(y) || (u.scales.y.distr === 3 && y <= 0)) return;
        const px = u.valToPos(x, 'x', true);
        const py = u.valToPos(y, 'y', true);
        if (started) ctx.lineTo(px, py);
        else ctx.moveTo(px, py);
        started = true;
      });
      ctx.stroke();
    }
    ctx.setLineDash([]);
    for (const m of u._marks || []) {
      const px = u.valToPos(m.x, 'x', true);
      const py = u.valToPos(m.y, 'y', true);
      const d = 6 * devicePixelRatio;
      ctx.fillStyle = m.fill;
      ctx.beginPath();
      ctx.moveTo(px, py - d);
      ctx.lineTo(px + d, py);
      ctx.lineTo(px, py + d);
      ctx.lineTo(px - d, py);
      ctx.closePath();
      ctx.fill();
    }
    ctx.restore();
  }

  // The references in SVG (for plotSvg): the same lines and marks in CSS pixels.
  function refsSvg(u, bx, by) {
    let out = '';
    for (const r of u._refs || []) {
      const pts = [];
      r.x.forEach((x, i) => {
        const y = r.y[i];
        if (Number.isFinite(x) && Number.isFinite(y) && !(u.scales.y.distr === 3 && y <= 0)) pts.push(`${(bx + u.valToPos(x, 'x')).toFixed(1)},${(by + u.valToPos(y, 'y')).toFixed(1)}`);
      });
      // a path, not a polyline: polylines are the plot's series (the browser test counts them)
      if (pts.length) out += `<path fill="none" stroke="${r.stroke}" stroke-width="1.5" stroke-dasharray="${(r.dash || SHEAR_LAG_DASH).join(' ')}" d="M${pts.join(' L')}"/>`;
    }
    for (const m of u._marks || []) {
      const x = bx + u.valToPos(m.x, 'x');
      const y = by + u.valToPos(m.y, 'y');
      out += `<polygon fill="${m.fill}" points="${x},${y - 6} ${x + 6},${y} ${x},${y + 6} ${x - 6},${y}"/>`;
    }
    return out;
  }

  // A one-line legend for the canvas-drawn references, below a plot.
  function refNote(box, text) {
    if (!text) return;
    const p = document.createElement('p');
    p.className = 'plot-note';
    p.textContent = text;
    box.appendChild(p);
  }

  function renderModulus(sweep) {
    const curves = (sweep.modulus_curves || []).map(meanSd).filter((m) => m.n50 && m.n50.length > 0);
    renderRatio(curves, sweep.modulus_ratios);
    renderWindows(sweep);
    const log = $('modulus-log').checked;
    const key = JSON.stringify(curves) + log;
    if (key === state.modulusKey && plots.modulus) return;
    state.modulusKey = key;
    if (plots.modulus) plots.modulus.destroy();
    plots.modulus = null;
    const box = $('modulus-plot');
    box.textContent = '';
    if (curves.length === 0) {
      box.innerHTML = '<p class="placeholder">No finished cases yet.</p>';
      return;
    }
    curves.sort((p, q) => comboIndex(p) - comboIndex(q));
    // A log axis cannot show moduli <= 0; those points are left out rather than faked.
    const tables = curves.map((m) => monotone(m.n50, log ? m.initial_modulus_mpa.map((v) => (v > 0 ? v : null)) : m.initial_modulus_mpa));
    const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
    let xmax = 0;
    for (const m of curves) for (const v of m.n50) xmax = Math.max(xmax, v);
    const shearLag = modulusRefs(curves, 'shear_lag_mpa', 'shear-lag', SHEAR_LAG_DASH);
    const continuum = modulusRefs(curves, 'continuum_mpa', 'continuum', CONTINUUM_DASH);
    const refs = shearLag.concat(continuum);
    let refMax = 0;
    for (const r of refs) for (const v of r.y) if (Number.isFinite(v)) refMax = Math.max(refMax, v);
    const series = [{ label: 'N50' }].concat(
      curves.map((m) => {
        const st = COMBO_STYLE[`${m.cracks}|${m.adhesion}`] || { stroke: '#555', dash: null };
        const s = {
          label: `${m.cracks} · ${m.adhesion.replace('_', ' ')}`,
          stroke: st.stroke,
          width: 2,
          spanGaps: true,
          points: { show: true, size: 7, fill: st.dash ? '#fff' : st.stroke },
          _sd: m.sd,
          _n50: m.n50,
          _mean: m.initial_modulus_mpa,
        };
        if (st.dash) s.dash = st.dash;
        return s;
      }),
    );
    plots.modulus = new uPlot(
      {
        width: plotWidth(box),
        height: 300,
        scales: {
          x: { time: false, range: [0, xmax * 1.05 || 1] },
          y: log ? { distr: 3 } : { range: (u, lo, hi) => [Math.min(0, lo), Math.max(hi, refMax) * 1.08 || 1] },
        },
        axes: [
          { label: 'N50 [-]', size: 40 },
          { label: 'initial modulus [MPa]', size: 60 },
        ],
        series,
        legend: { live: false, markers: { dash: (u, i) => (u.series[i].dash ? 'dashed' : 'solid'), fill: (u, i) => (u.series[i].dash ? '#fff' : u.series[i].stroke) } },
        hooks: { draw: [drawErrorBars, drawRefs] },
      },
      data,
      box,
    );
    plots.modulus._refs = refs;
    plots.modulus.redraw();
    addSaveButtons(box, plots.modulus, `sweep-${sweep.id}-modulus`);
    const notes = [];
    if (shearLag.length) notes.push(`dotted: first-order shear-lag reference (${shearLag.map((r) => r.label.replace('shear-lag · ', '')).join(', ')}; measured packing E, G; docs/fidelity.md section 3)`);
    if (continuum.length) notes.push(`dash-dot: plane-stress continuum reference, the limit the DEM converges to under PVB refinement (${continuum.map((r) => r.label.replace('continuum · ', '')).join(', ')}; calibrated adhesion; docs/fidelity.md section 7)`);
    if (notes.length) notes.push('error bars: ± 1 sd over seeds');
    refNote(box, notes.join('; '));
    box.dataset.refs = refs.map((r) => r.label).join(', ');
  }

  // A modulus curve with `mean`/`sd` per point (seed ensembles) or plain values; sd may be absent.
  function meanSd(m) {
    if (Array.isArray(m.points)) {
      const pts = m.points.filter((p) => Number.isFinite(p.n50));
      return Object.assign({}, m, {
        n50: pts.map((p) => p.n50),
        initial_modulus_mpa: pts.map((p) => (p.mean !== undefined ? p.mean : p.initial_modulus_mpa)),
        sd: pts.some((p) => Number.isFinite(p.sd)) ? pts.map((p) => p.sd) : null,
      });
    }
    const mean = Array.isArray(m.mean) ? m.mean : m.initial_modulus_mpa;
    const sd = Array.isArray(m.sd) ? m.sd : Array.isArray(m.initial_modulus_sd_mpa) ? m.initial_modulus_sd_mpa : null;
    return Object.assign({}, m, { initial_modulus_mpa: mean || [], sd });
  }

  // Error bars (mean +- sd) for series that carry `_sd`, drawn on the plot canvas.
  function drawErrorBars(u) {
    const ctx = u.ctx;
    ctx.save();
    for (const s of u.series.slice(1)) {
      if (!s._sd || !s.show) continue;
      ctx.strokeStyle = s.stroke;
      ctx.lineWidth = 1.5 * devicePixelRatio;
      s._n50.forEach((n, i) => {
        const m = s._mean[i];
        const sd = s._sd[i];
        if (!Number.isFinite(m) || !Number.isFinite(sd) || sd <= 0) return;
        const x = u.valToPos(n, 'x', true);
        const lo = u.valToPos(Math.max(m - sd, u.scales.y.distr === 3 ? m * 0.01 : -Infinity), 'y', true);
        const hi = u.valToPos(m + sd, 'y', true);
        const cap = 4 * devicePixelRatio;
        ctx.beginPath();
        ctx.moveTo(x, lo);
        ctx.lineTo(x, hi);
        ctx.moveTo(x - cap, lo);
        ctx.lineTo(x + cap, lo);
        ctx.moveTo(x - cap, hi);
        ctx.lineTo(x + cap, hi);
        ctx.stroke();
      });
    }
    ctx.restore();
  }

  // The paper's headline: offset over aligned initial modulus, per adhesion model, against N50:
  // the sweep's `modulus_ratios` (ratio of the ensemble means, error bars the sd of the per-seed
  // ratios), the shear-lag ratio (dotted), the continuum ratio (dash-dot) and the paper's ~3.6 at N50 10 (diamond). Without
  // `modulus_ratios` (older servers) the ratio of the curves' means.
  const PAPER_RATIO = { n50: 10, ratio: 3.6 };
  function renderRatio(curves, ratios) {
    if (plots.ratio) plots.ratio.destroy();
    plots.ratio = null;
    const box = $('ratio-plot');
    box.textContent = '';
    const tables = [];
    const series = [{ label: 'N50' }];
    let analytic = null;
    let continuum = null;
    for (const adh of ['calibrated', 'shared_nodes']) {
      let xs = [];
      let ys = [];
      let sd = null;
      const r = (ratios || []).find((q) => q.adhesion === adh && !q.series);
      if (r) {
        xs = r.n50.slice();
        ys = r.ratio_of_means.slice();
        sd = r.ratio_sd;
        if (!analytic && r.shear_lag_ratio && r.shear_lag_ratio.some(Number.isFinite)) analytic = { x: r.n50, y: r.shear_lag_ratio };
        if (!continuum && Array.isArray(r.continuum_ratio) && r.continuum_ratio.some(Number.isFinite)) continuum = { x: r.n50, y: r.continuum_ratio };
      } else {
        const al = curves.find((m) => m.cracks === 'aligned' && m.adhesion === adh);
        const of = curves.find((m) => m.cracks === 'offset' && m.adhesion === adh);
        if (!al || !of) continue;
        al.n50.forEach((n, i) => {
          const j = of.n50.indexOf(n);
          if (j >= 0 && al.initial_modulus_mpa[i] > 0) {
            xs.push(n);
            ys.push(of.initial_modulus_mpa[j] / al.initial_modulus_mpa[i]);
          }
        });
      }
      if (!xs.length) continue;
      tables.push([xs, ys]);
      const st = ADHESION_STYLE[adh];
      const s = { label: `${adh.replace('_', ' ')}: offset / aligned`, stroke: st.stroke, width: 2, spanGaps: true, points: { show: true, size: 7, fill: st.dash ? '#fff' : st.stroke }, _sd: sd, _n50: xs, _mean: ys };
      if (st.dash) s.dash = st.dash;
      series.push(s);
    }
    if (!tables.length) {
      box.innerHTML = '<p class="placeholder">Needs aligned and offset cases at the same N50.</p>';
      return;
    }
    let top = PAPER_RATIO.ratio;
    for (const ref of [analytic, continuum]) if (ref) for (const v of ref.y) if (Number.isFinite(v)) top = Math.max(top, v);
    const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
    let xmax = PAPER_RATIO.n50;
    for (const [xs] of tables) for (const v of xs) xmax = Math.max(xmax, v);
    plots.ratio = new uPlot(
      {
        width: plotWidth(box),
        height: 260,
        // explicit x range: uPlot left the auto-ranged x scale unset here (no line was drawn)
        scales: { x: { time: false, range: [0, xmax * 1.05 || 1] }, y: { range: (u, lo, hi) => [Math.min(0, lo), Math.max(1.1, hi, top) * 1.08] } },
        axes: [
          { label: 'N50 [-]', size: 40 },
          { label: 'E₀ offset / E₀ aligned [-]', size: 60 },
        ],
        series,
        legend: { live: false, markers: { dash: (u, i) => (u.series[i].dash ? 'dashed' : 'solid') } },
        hooks: { draw: [drawErrorBars, drawRefs] },
      },
      data,
      box,
    );
    plots.ratio._refs = [];
    if (analytic) plots.ratio._refs.push({ stroke: '#000000', dash: SHEAR_LAG_DASH, x: analytic.x, y: analytic.y, label: 'shear-lag' });
    if (continuum) plots.ratio._refs.push({ stroke: '#000000', dash: CONTINUUM_DASH, x: continuum.x, y: continuum.y, label: 'continuum' });
    box.dataset.refs = plots.ratio._refs.map((r) => r.label).join(', ');
    plots.ratio._marks = [{ x: PAPER_RATIO.n50, y: PAPER_RATIO.ratio, fill: '#000000' }];
    plots.ratio.redraw();
    addSaveButtons(box, plots.ratio, `sweep-${state.sweepId}-ratio`);
    refNote(box, `${analytic ? 'dotted: shear-lag ratio; ' : ''}${continuum ? 'dash-dot: plane-stress continuum ratio (calibrated adhesion); ' : ''}diamond: the paper's ~3.6 at N50 10; error bars: ± 1 sd of the per-seed ratios`);
  }

  // E0 and the offset/aligned ratio against the fitting window (the definition study of
  // docs/fidelity.md section 4) at one N50 of the sweep: ratio per adhesion model with the
  // default criterion's ratio as a flat dashed line, and E0 per (cracks, adhesion).
  function windowBox() {
    let box = $('window-plots');
    if (box) return box;
    const card = document.createElement('section');
    card.className = 'card';
    card.innerHTML = '<div class="card-head"><h3>Initial modulus against the fitting window</h3><label class="inline">N50 <select id="window-n50"></select></label></div><div id="window-plots"></div>';
    const ratioCard = $('ratio-plot').closest('section');
    ratioCard.parentNode.insertBefore(card, ratioCard.nextSibling);
    $('window-n50').addEventListener('change', () => {
      state.windowKey = '';
      if (state.sweep) renderWindows(state.sweep);
    });
    return $('window-plots');
  }

  function renderWindows(sweep) {
    const ratios = (sweep.modulus_ratios || []).filter((r) => !r.series && r.n50.length);
    const curves = (sweep.modulus_curves || []).filter((m) => !m.series && m.by_window && m.n50.length);
    if (!ratios.length && !curves.length) {
      for (const u of plots.windows) u.destroy();
      plots.windows = [];
      const old = $('window-plots');
      if (old) old.closest('section').remove();
      return;
    }
    const box = windowBox();
    const sel = $('window-n50');
    const n50s = [...new Set(curves.flatMap((m) => m.n50))].sort((a, b) => a - b);
    const keep = sel.value;
    sel.innerHTML = n50s.map((n) => `<option value="${n}">${n}</option>`).join('');
    sel.value = n50s.map(String).includes(keep) ? keep : String(n50s[0]);
    const n50 = Number(sel.value);
    const key = JSON.stringify([ratios, curves, n50]);
    if (key === state.windowKey && plots.windows.length) return;
    state.windowKey = key;
    for (const u of plots.windows) u.destroy();
    plots.windows = [];
    box.textContent = '';
    const xScale = { time: false, distr: 3 };
    // ratio against the window
    const rs = [{ label: 'window [strain]' }];
    const rt = [];
    for (const r of ratios) {
      const i = r.n50.indexOf(n50);
      if (i < 0) continue;
      const xs = r.by_window.map((w) => w.window_strain);
      const ys = r.by_window.map((w) => w.ratio_of_means[i]);
      if (!ys.some(Number.isFinite)) continue;
      const st = ADHESION_STYLE[r.adhesion] || { stroke: '#555', dash: null };
      rt.push([xs, ys]);
      rs.push({ label: `${r.adhesion.replace('_', ' ')}: offset / aligned`, stroke: st.stroke, width: 2, spanGaps: true, points: { show: true, size: 7 }, _sd: r.by_window.map((w) => w.ratio_sd[i]), _n50: xs, _mean: ys });
      rt.push([xs, xs.map(() => r.ratio_of_means[i])]);
      rs.push({ label: `${r.adhesion.replace('_', ' ')}: default criterion`, stroke: st.stroke, width: 1, dash: [7, 4], points: { show: false } });
      if (Number.isFinite(r.shear_lag_ratio[i])) {
        rt.push([xs, xs.map(() => r.shear_lag_ratio[i])]);
        rs.push({ label: 'shear-lag', stroke: '#000000', width: 1, dash: [2, 4], points: { show: false } });
      }
      if (Array.isArray(r.continuum_ratio) && Number.isFinite(r.continuum_ratio[i])) {
        rt.push([xs, xs.map(() => r.continuum_ratio[i])]);
        rs.push({ label: 'continuum', stroke: '#000000', width: 1, dash: CONTINUUM_DASH, points: { show: false } });
      }
    }
    // E0 against the window
    const es = [{ label: 'window [strain]' }];
    const et = [];
    for (const m of curves.slice().sort((p, q) => comboIndex(p) - comboIndex(q))) {
      const i = m.n50.indexOf(n50);
      if (i < 0) continue;
      const xs = m.by_window.map((w) => w.window_strain);
      const ys = m.by_window.map((w) => w.initial_modulus_mpa[i]);
      if (!ys.some(Number.isFinite)) continue;
      const st = COMBO_STYLE[`${m.cracks}|${m.adhesion}`] || { stroke: '#555', dash: null };
      et.push([xs, ys]);
      const s = { label: `${m.cracks} · ${m.adhesion.replace('_', ' ')}`, stroke: st.stroke, width: 2, spanGaps: true, points: { show: true, size: 7, fill: st.dash ? '#fff' : st.stroke }, _sd: m.by_window.map((w) => w.initial_modulus_sd_mpa[i]), _n50: xs, _mean: ys };
      if (st.dash) s.dash = st.dash;
      es.push(s);
    }
    for (const [tables, series, ylabel, stem] of [
      [rt, rs, 'E₀ offset / E₀ aligned [-]', 'window-ratio'],
      [et, es, 'initial modulus [MPa]', 'window-modulus'],
    ]) {
      if (!tables.length) continue;
      const cell = document.createElement('div');
      box.appendChild(cell);
      const u = new uPlot(
        {
          width: plotWidth(box),
          height: 240,
          title: `N50 ${n50}`,
          scales: { x: xScale, y: { range: (uu, lo, hi) => [Math.min(0, lo), hi * 1.08 || 1] } },
          axes: [
            { label: 'fitting window [strain]', size: 40 },
            { label: ylabel, size: 60 },
          ],
          series,
          legend: { live: false, markers: { dash: (uu, i) => (uu.series[i].dash ? 'dashed' : 'solid') } },
          hooks: { draw: [drawErrorBars] },
        },
        tables.length === 1 ? tables[0] : uPlot.join(tables),
        cell,
      );
      plots.windows.push(u);
      addSaveButtons(cell, u, `sweep-${sweep.id}-${stem}-n50-${n50}`);
    }
  }

  // The snapshot shown below, marked on its case's stress-strain curve (a ring at the recorded
  // point nearest the snapshot's displacement, and a thin vertical line).
  function snapMarker() {
    const job = state.jobs.get(state.snapJobId);
    const snap = job && job.result && (job.result.snapshots || [])[state.snapIndex];
    const curve = job && job.result && job.result.curve;
    if (!snap || !curve || !curve.displacement_mm) return null;
    const d = curve.displacement_mm;
    let k = 0;
    for (let i = 0; i < d.length; i++) if (Math.abs(d[i] - snap.displacement_mm) < Math.abs(d[k] - snap.displacement_mm)) k = i;
    return { jobId: state.snapJobId, strain: curve.strain[k], stress: curve.stress_mpa[k] };
  }

  function drawSnapMarker(u) {
    const m = snapMarker();
    const p = plots.curves.find((q) => q.u === u);
    if (!m || !p || !p.jobs.includes(m.jobId) || !Number.isFinite(m.strain) || !Number.isFinite(m.stress)) {
      delete u.root.dataset.marker;
      return;
    }
    const x = u.valToPos(m.strain, 'x', true);
    const y = u.valToPos(m.stress, 'y', true);
    const dpr = devicePixelRatio;
    const ctx = u.ctx;
    ctx.save();
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 1 * dpr;
    ctx.setLineDash([2 * dpr, 3 * dpr]);
    ctx.beginPath();
    ctx.moveTo(x, u.bbox.top);
    ctx.lineTo(x, u.bbox.top + u.bbox.height);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.lineWidth = 2 * dpr;
    ctx.beginPath();
    ctx.arc(x, y, 6 * dpr, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.restore();
    u.root.dataset.marker = `${m.jobId}:${state.snapIndex}`;
  }

  // A scale bar of a round length (1, 2 or 5 x 10^k mm) about a fifth of the view, bottom left.
  function drawScaleBar(ctx, pxPerMm, w, h) {
    const target = w / 5 / pxPerMm;
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    const mm = [5, 2, 1].map((f) => f * p).find((v) => v <= target) || p;
    const len = mm * pxPerMm;
    ctx.save();
    ctx.fillStyle = 'rgba(255,255,255,0.8)';
    ctx.fillRect(6, h - 24, len + 60, 20);
    ctx.strokeStyle = '#000';
    ctx.fillStyle = '#000';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(10, h - 10);
    ctx.lineTo(10 + len, h - 10);
    ctx.moveTo(10, h - 14);
    ctx.lineTo(10, h - 6);
    ctx.moveTo(10 + len, h - 14);
    ctx.lineTo(10 + len, h - 6);
    ctx.stroke();
    ctx.font = '11px sans-serif';
    ctx.fillText(`${Number(mm.toPrecision(3))} mm`, 16 + len, h - 7);
    ctx.restore();
    return mm;
  }

  // ---------- saving plots (PNG from the canvas, SVG rebuilt from the data) ----------

  function saveBlob(blob, name) {
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  function plotSvg(u) {
    const W = u.width;
    const H = u.height;
    const esc = (t) => String(t).replace(/&/g, '&amp;').replace(/</g, '&lt;');
    const bx = u.bbox.left / devicePixelRatio;
    const by = u.bbox.top / devicePixelRatio;
    const bw = u.bbox.width / devicePixelRatio;
    const bh = u.bbox.height / devicePixelRatio;
    const title = u.root.querySelector('.u-title');
    let out = `<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H + 40}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="#fff"/>`;
    if (title) out += `<text x="${W / 2}" y="14" text-anchor="middle" font-size="13">${esc(title.textContent)}</text>`;
    out += `<rect x="${bx}" y="${by}" width="${bw}" height="${bh}" fill="none" stroke="#888"/>`;
    for (const [i, ax] of u.axes.entries()) {
      const sc = i === 0 ? 'x' : 'y';
      const [lo, hi] = [u.scales[sc].min, u.scales[sc].max];
      for (const v of [lo, (lo + hi) / 2, hi]) {
        const t = Number(v.toPrecision(3));
        if (sc === 'x') out += `<text x="${bx + u.valToPos(v, 'x')}" y="${by + bh + 14}" text-anchor="middle">${t}</text>`;
        else out += `<text x="${bx - 4}" y="${by + u.valToPos(v, 'y') + 4}" text-anchor="end">${t}</text>`;
      }
      if (sc === 'x') out += `<text x="${bx + bw / 2}" y="${by + bh + 30}" text-anchor="middle">${esc(ax.label || '')}</text>`;
      else out += `<text transform="translate(14 ${by + bh / 2}) rotate(-90)" text-anchor="middle">${esc(ax.label || '')}</text>`;
    }
    u.series.slice(1).forEach((s, k) => {
      const i = k + 1;
      const pts = [];
      u.data[0].forEach((x, j) => {
        const y = u.data[i][j];
        if (Number.isFinite(x) && Number.isFinite(y)) pts.push(`${(bx + u.valToPos(x, 'x')).toFixed(1)},${(by + u.valToPos(y, 'y')).toFixed(1)}`);
      });
      const stroke = typeof s.stroke === 'function' ? s.stroke(u, i) : s.stroke;
      const dash = s.dash ? ` stroke-dasharray="${s.dash.join(' ')}"` : '';
      out += `<polyline fill="none" stroke="${stroke}" stroke-width="${s.width || 1.5}"${dash} points="${pts.join(' ')}"/>`;
      const ly = H + 14 + 0 * k;
      const lx = 10 + k * Math.max(120, W / Math.max(1, u.series.length - 1));
      out += `<line x1="${lx}" y1="${ly}" x2="${lx + 24}" y2="${ly}" stroke="${stroke}" stroke-width="2"${dash}/><text x="${lx + 28}" y="${ly + 4}">${esc(s.label)}</text>`;
    });
    return out + refsSvg(u, bx, by) + curveEndsSvg(u, bx, by) + '</svg>';
  }

  function addSaveButtons(parent, u, stem) {
    const row = document.createElement('div');
    row.className = 'save-row';
    const png = document.createElement('button');
    png.type = 'button';
    png.textContent = 'PNG';
    png.className = 'save-png';
    png.addEventListener('click', () => u.ctx.canvas.toBlob((b) => b && saveBlob(b, `${stem}.png`)));
    const svg = document.createElement('button');
    svg.type = 'button';
    svg.textContent = 'SVG';
    svg.className = 'save-svg';
    svg.addEventListener('click', () => saveBlob(new Blob([plotSvg(u)], { type: 'image/svg+xml' }), `${stem}.svg`));
    row.append('save ', png, svg);
    parent.append(row);
  }

  // ---------- snapshots (Fig. 5) ----------

  function renderSnapJobs(sweep) {
    const done = sweep.cases.filter((c) => c.status === 'done').sort((a, b) => comboIndex(a) - comboIndex(b) || a.n50 - b.n50);
    const sel = $('snap-job');
    const want = done.map((c) => String(c.job_id)).join(',');
    if (sel.dataset.jobs !== want) {
      sel.dataset.jobs = want;
      sel.textContent = '';
      for (const c of done) {
        const o = document.createElement('option');
        o.value = c.job_id;
        o.textContent = `N50 ${fmt(c.n50, 0)} · ${c.cracks} · ${c.adhesion.replace('_', ' ')}`;
        sel.append(o);
      }
    }
    if (state.snapJobId === null && done.length > 0) selectSnapJob(done[0].job_id);
    else if (state.snapJobId !== null) sel.value = String(state.snapJobId);
  }

  async function selectSnapJob(jobId) {
    jobId = Number(jobId);
    const changed = state.snapJobId !== jobId;
    state.snapJobId = jobId;
    if (changed) {
      state.snapCentreMm = null;
      state.snapCentreAuto = true;
      $('snap-follow').checked = true;
    }
    $('snap-job').value = String(jobId);
    for (const tr of document.querySelectorAll('#case-table tbody tr')) tr.classList.toggle('sel', Number(tr.dataset.job) === jobId);
    let job = state.jobs.get(jobId);
    if (!job) {
      try {
        job = await api('GET', `/api/jobs/${jobId}`);
      } catch (e) {
        setStatus(`job ${jobId}: ${e.message}`, true);
        return;
      }
      if (!job.result) return;
      state.jobs.set(jobId, job);
    }
    if (state.snapJobId !== jobId) return;
    renderSub(job);
    const snaps = job.result.snapshots || [];
    $('snap-placeholder').hidden = snaps.length > 0;
    // canvases only once there is something to draw (no blank boxes while the sweep runs)
    $('snap-overview').style.display = snaps.length ? '' : 'none';
    $('snap-detail').style.display = snaps.length ? '' : 'none';
    const slider = $('snap-slider');
    slider.max = String(Math.max(0, snaps.length - 1));
    // Start at the most deformed state, where the damage is.
    if (changed || state.snapIndex >= snaps.length) state.snapIndex = Math.max(0, snaps.length - 1);
    slider.value = String(state.snapIndex);
    drawSnapshot();
  }

  function setSnapIndex(i) {
    const job = state.jobs.get(state.snapJobId);
    if (!job) return;
    const n = (job.result.snapshots || []).length;
    state.snapIndex = Math.max(0, Math.min(n - 1, i));
    $('snap-slider').value = String(state.snapIndex);
    drawSnapshot();
  }

  // Bounds over all snapshots of a job, so the picture does not jump while the specimen stretches.
  function jobBounds(job) {
    if (job._bounds) return job._bounds;
    let x0 = Infinity;
    let x1 = -Infinity;
    let y0 = Infinity;
    let y1 = -Infinity;
    let p0 = Infinity;
    let p1 = -Infinity;
    const rSum = [0, 0];
    const rN = [0, 0];
    for (const s of job.result.snapshots || []) {
      for (let i = 0; i < s.x_mm.length; i++) {
        const r = s.r_mm[i];
        x0 = Math.min(x0, s.x_mm[i] - r);
        x1 = Math.max(x1, s.x_mm[i] + r);
        y0 = Math.min(y0, s.y_mm[i] - r);
        y1 = Math.max(y1, s.y_mm[i] + r);
        const mat = s.material[i] === 1 ? 1 : 0;
        rSum[mat] += r;
        rN[mat] += 1;
        if (mat === 1) {
          p0 = Math.min(p0, s.y_mm[i]);
          p1 = Math.max(p1, s.y_mm[i]);
        }
      }
      for (const f of s.fragments || []) {
        x0 = Math.min(x0, f[0]);
        y0 = Math.min(y0, f[1]);
        x1 = Math.max(x1, f[2]);
        y1 = Math.max(y1, f[3]);
      }
    }
    if (!Number.isFinite(x0)) [x0, x1, y0, y1] = [0, 1, 0, 1];
    const pvbMid = Number.isFinite(p0) ? (p0 + p1) / 2 : (y0 + y1) / 2;
    const meanR = (m) => (rN[m] > 0 ? rSum[m] / rN[m] : 0);
    const bondMm = meanR(0) + meanR(1) || 2 * Math.max(meanR(0), meanR(1)) || 0.5;
    job._bounds = { x0, x1, y0, y1, pvbMid, bondMm, glassR: meanR(0) || bondMm / 2 };
    return job._bounds;
  }

  // Where to look: the window of the chosen width holding the most broken bonds *in the frame
  // shown* (so the window follows the damage as the slider moves), centred on their mean; in a
  // frame without damage, the crack (gap between neighbouring fragments of one sheet) nearest
  // mid-length, where delamination starts. A click on the overview fixes the centre instead.
  function damageCentre(snap, b, winMm) {
    const broken = snap.broken || [];
    if (broken.length > 0) {
      const xs = broken
        .map((seg, i) => {
          const m = (snap.broken_kind || [])[i] === 1 ? interfaceMark(seg, b.glassR, b.pvbMid) : bondMark(seg, 0, b.bondMm, b.pvbMid);
          return (m[0] + m[2]) / 2;
        })
        .sort((p, q) => p - q);
      // sliding window over the sorted abscissae: most bonds within winMm
      let best = [0, 0];
      let sum = 0;
      let bestSum = xs[0];
      for (let lo = 0, hi = 0; hi < xs.length; hi++) {
        sum += xs[hi];
        while (xs[hi] - xs[lo] > winMm) sum -= xs[lo++];
        if (hi - lo > best[1] - best[0]) {
          best = [lo, hi];
          bestSum = sum;
        }
      }
      return bestSum / (best[1] - best[0] + 1);
    }
    return null;
  }

  function defaultCentre(snaps, b, winMm) {
    const mid = (b.x0 + b.x1) / 2;
    const frags = (snaps[0].fragments || []).slice().sort((p, q) => p[1] - q[1] || p[0] - q[0]);
    let best = mid;
    let bestD = Infinity;
    for (let i = 1; i < frags.length; i++) {
      const a = frags[i - 1];
      const c = frags[i];
      if (Math.abs(a[1] - c[1]) > 0.5 * (a[3] - a[1])) continue; // other sheet
      const x = (a[2] + c[0]) / 2;
      if (Math.abs(x - mid) < bestD) {
        bestD = Math.abs(x - mid);
        best = x;
      }
    }
    return best;
  }

  function sizeCanvas(cv, cssH) {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(200, Math.floor(cv.getBoundingClientRect().width));
    cv.style.height = `${cssH}px`;
    cv.width = Math.round(w * dpr);
    cv.height = Math.round(cssH * dpr);
    const ctx = cv.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { ctx, w, h: cssH };
  }

  // Draw one snapshot into ctx; view maps mm to css px with y up.
  function drawWorld(ctx, snap, v, w, h) {
    const X = (x) => (x - v.x0) * v.s;
    const Y = (y) => h - (y - v.y0) * v.s;
    ctx.fillStyle = C.bg;
    ctx.fillRect(0, 0, w, h);
    const inX = (x, pad) => x >= v.x0 - pad && x <= v.x0 + w / v.s + pad;
    ctx.lineWidth = 1;
    for (const f of snap.fragments || []) {
      if (f[2] < v.x0 || f[0] > v.x0 + w / v.s) continue;
      const x = X(f[0]);
      const y = Y(f[3]);
      const fw = (f[2] - f[0]) * v.s;
      const fh = (f[3] - f[1]) * v.s;
      ctx.fillStyle = C.fragFill;
      ctx.fillRect(x, y, fw, fh);
      ctx.strokeStyle = C.fragEdge;
      ctx.strokeRect(x + 0.5, y + 0.5, Math.max(0, fw - 1), Math.max(0, fh - 1));
    }
    const n = snap.x_mm.length;
    for (const mat of [0, 1]) {
      ctx.fillStyle = mat === 0 ? C.glass : C.pvb;
      ctx.beginPath();
      for (let i = 0; i < n; i++) {
        if (snap.material[i] !== mat) continue;
        const r = snap.r_mm[i];
        if (!inX(snap.x_mm[i], r)) continue;
        const rp = r * v.s;
        const cx = X(snap.x_mm[i]);
        const cy = Y(snap.y_mm[i]);
        if (rp < 1.2) {
          ctx.rect(cx - 0.75, cy - 0.75, 1.5, 1.5);
        } else {
          ctx.moveTo(cx + rp, cy);
          ctx.arc(cx, cy, rp, 0, 2 * Math.PI);
        }
      }
      ctx.fill();
      if (mat === 1 && v.s * 0.15 > 4) {
        ctx.strokeStyle = 'rgba(120,60,0,0.35)';
        ctx.lineWidth = 0.6;
        ctx.stroke();
      }
    }
    // Broken bonds last, on top. The engine gives each as the segment between the two particle
    // centres now, which stretches as the specimen opens; mark them where they broke instead:
    // glass-PVB as a short stroke along the interface at the glass disk's face (so a debonded
    // stretch reads as a red line on the interface, not as a fan of bonds from the glass
    // centres), PVB-PVB one bond length long at the middle.
    const kinds = snap.broken_kind || [];
    ctx.lineCap = 'round';
    ctx.lineWidth = Math.max(2, Math.min(4, v.s * 0.06));
    for (const kind of [1, 0]) {
      ctx.strokeStyle = kind === 1 ? C.debond : C.tear;
      ctx.beginPath();
      (snap.broken || []).forEach((b, i) => {
        if ((kinds[i] === 1 ? 1 : 0) !== kind) return;
        const m = kind === 1 ? interfaceMark(b, v.glassR, v.pvbMid) : bondMark(b, kind, v.bondMm, v.pvbMid);
        if (!inX(m[0], 1) && !inX(m[2], 1)) return;
        ctx.moveTo(X(m[0]), Y(m[1]));
        ctx.lineTo(X(m[2]), Y(m[3]));
      });
      ctx.stroke();
    }
  }

  // A broken glass-PVB bond b = [x1, y1, x2, y2] drawn on the interface: the glass end is the
  // one farther from the interlayer mid-plane; the mark is a horizontal stroke one glass radius
  // long, centred where the bond leaves the glass disk (glass centre + radius towards the PVB).
  function interfaceMark(b, glassR, pvbMid) {
    const glassFirst = Math.abs(b[1] - pvbMid) >= Math.abs(b[3] - pvbMid);
    const [gx, gy, px, py] = glassFirst ? b : [b[2], b[3], b[0], b[1]];
    const d = Math.hypot(px - gx, py - gy) || 1;
    const cx = gx + ((px - gx) / d) * glassR;
    const cy = gy + ((py - gy) / d) * glassR;
    return [cx - glassR / 2, cy, cx + glassR / 2, cy];
  }

  // Segment of at most len mm for a broken bond b = [x1, y1, x2, y2]: from the glass end (the end
  // farther from the interlayer mid-plane) for glass-PVB, centred for PVB-PVB.
  function bondMark(b, kind, len, pvbMid) {
    let [x1, y1, x2, y2] = b;
    const dx = x2 - x1;
    const dy = y2 - y1;
    const d = Math.hypot(dx, dy);
    if (!(d > len)) return b;
    const ux = dx / d;
    const uy = dy / d;
    if (kind === 1) {
      if (Math.abs(y2 - pvbMid) > Math.abs(y1 - pvbMid)) return [x2, y2, x2 - ux * len, y2 - uy * len];
      return [x1, y1, x1 + ux * len, y1 + uy * len];
    }
    const cx = (x1 + x2) / 2;
    const cy = (y1 + y2) / 2;
    return [cx - (ux * len) / 2, cy - (uy * len) / 2, cx + (ux * len) / 2, cy + (uy * len) / 2];
  }

  function drawSnapshot() {
    const job = state.jobs.get(state.snapJobId);
    const ov = $('snap-overview');
    const de = $('snap-detail');
    if (!job || !job.result || !(job.result.snapshots || []).length) {
      $('snap-label').textContent = job ? 'no snapshots in this result' : '';
      return;
    }
    const snaps = job.result.snapshots;
    const snap = snaps[state.snapIndex];
    const b = jobBounds(job);
    // Overview: whole specimen, true aspect ratio.
    const wCss = Math.max(200, Math.floor(ov.getBoundingClientRect().width));
    const sO = (wCss - 8) / (b.x1 - b.x0);
    const hO = Math.max(40, Math.ceil((b.y1 - b.y0) * sO + 8));
    const o = sizeCanvas(ov, hO);
    const vo = { x0: b.x0 - 4 / sO, y0: b.y0 - 4 / sO, s: sO, bondMm: b.bondMm, pvbMid: b.pvbMid, glassR: b.glassR };
    drawWorld(o.ctx, snap, vo, o.w, o.h);
    state.overviewView = vo;
    // Detail: a window of the chosen width around the centre, interlayer in the middle.
    const winMm = Number($('snap-window').value) || 10;
    if (state.snapCentreAuto !== false) {
      // follow the damage of this frame; before any damage, the crack nearest mid-length
      const c = damageCentre(snap, b, winMm);
      state.snapCentreMm = c !== null ? c : defaultCentre(snaps, b, winMm);
    }
    const d = sizeCanvas(de, 380);
    const sD = d.w / winMm;
    const vd = { x0: state.snapCentreMm - winMm / 2, y0: b.pvbMid - d.h / sD / 2, s: sD, bondMm: b.bondMm, pvbMid: b.pvbMid, glassR: b.glassR };
    drawWorld(d.ctx, snap, vd, d.w, d.h);
    de.dataset.scaleMm = String(drawScaleBar(d.ctx, sD, d.w, d.h));
    ov.dataset.scaleMm = String(drawScaleBar(o.ctx, sO, o.w, o.h));
    // the slider's snapshot, marked on its curve
    for (const p of plots.curves) if (p.jobs.includes(state.snapJobId)) p.u.redraw(false);
    // Where the detail window is, on the overview.
    const ctx = o.ctx;
    ctx.strokeStyle = C.window;
    ctx.lineWidth = 1.5;
    ctx.setLineDash([4, 3]);
    const rx = (vd.x0 - vo.x0) * sO;
    const ry = o.h - (vd.y0 + d.h / sD - vo.y0) * sO;
    ctx.strokeRect(rx, Math.max(1, ry), winMm * sO, Math.min(o.h - 2, (d.h / sD) * sO));
    ctx.setLineDash([]);
    let debond = 0;
    let tear = 0;
    for (const k of snap.broken_kind || []) k === 1 ? debond++ : tear++;
    $('snap-label').textContent = `u = ${fmt(snap.displacement_mm, 2)} mm (${state.snapIndex + 1}/${snaps.length}) · broken: ${debond} glass–PVB, ${tear} PVB · ${(snap.fragments || []).length} fragments`;
    de.dataset.drawn = `${state.snapJobId}:${state.snapIndex}`;
  }

  function initSnapshot() {
    $('snap-job').addEventListener('change', (e) => selectSnapJob(e.target.value));
    $('snap-slider').addEventListener('input', (e) => setSnapIndex(Number(e.target.value)));
    $('snap-prev').addEventListener('click', () => setSnapIndex(state.snapIndex - 1));
    $('snap-next').addEventListener('click', () => setSnapIndex(state.snapIndex + 1));
    $('snap-window').addEventListener('change', drawSnapshot);
    $('snap-follow').addEventListener('change', (e) => {
      state.snapCentreAuto = e.target.checked;
      drawSnapshot();
    });
    $('snap-overview').addEventListener('click', (e) => {
      const v = state.overviewView;
      if (!v) return;
      const r = e.currentTarget.getBoundingClientRect();
      state.snapCentreMm = v.x0 + (e.clientX - r.left) / v.s;
      state.snapCentreAuto = false;
      $('snap-follow').checked = false;
      drawSnapshot();
    });
  }

  // ---------- resize ----------

  function resizeAll() {
    for (const p of plots.curves) p.u.setSize({ width: plotWidth(p.u.root.parentElement), height: 260 });
    if (plots.ratio) plots.ratio.setSize({ width: plotWidth($('ratio-plot')), height: 260 });
    if (plots.modulus) plots.modulus.setSize({ width: plotWidth($('modulus-plot')), height: 300 });
    for (const u of plots.windows) u.setSize({ width: plotWidth($('window-plots')), height: 240 });
    if (state.snapJobId !== null) drawSnapshot();
  }

  let resizeTimer = null;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(resizeAll, 150);
  });

  // ---------- start ----------

  async function start() {
    initToken();
    initTabs();
    initForm();
    initSnapshot();
    $('sweep-cancel').addEventListener('click', cancelUnfinished);
    $('curves-common').addEventListener('change', () => renderCurves(lastCurves));
    $('modulus-log').addEventListener('change', () => state.sweep && renderModulus(state.sweep));
    await refreshList();
    scheduleList();
    const m = /sweep=(\d+)/.exec(location.hash);
    if (m) selectSweep(Number(m[1]));
  }

  start();
})();
