// Validation loop view: fills <section id="validation">. Pick a study; see the error of every
// model version (falling, one hopes), the model curves of each version overlaid on the
// measurements, the residuals, what the last comparison says fails, and the diagnoses (ranked
// effects; "add" enables one as a new version). Data: GET /api/studies, GET /api/studies/{id},
// POST /api/diagnoses, POST /api/studies/{id}/versions. Plots are the vendored uPlot.
// Deep link: index.html#validation&study=<id>.
(function () {
  'use strict';
  const root = document.getElementById('validation');
  if (!root || typeof uPlot === 'undefined') return;
  const COLOURS = ['#7f7f7f', '#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b'];
  let plots = [];
  // hook for the browser test (tests/browser/drive.js)
  window.fraglamValidation = { plots: () => plots };
  let current = null;
  let timer = null;

  async function api(method, path, body, contentType) {
    // the page's API token, if one is set in the header (app.js)
    const opt = { method, headers: Object.assign({}, window.fraglamAuthHeaders ? window.fraglamAuthHeaders() : {}) };
    if (body !== undefined) {
      opt.headers['content-type'] = contentType || 'application/json';
      opt.body = contentType ? body : JSON.stringify(body);
    }
    const res = await fetch(path, opt);
    const v = await res.json().catch(() => ({}));
    if (!res.ok) throw new Error((v.error && (v.error.field ? v.error.field + ': ' : '') + v.error.message) || res.statusText);
    return v;
  }

  function el(tag, attrs, text) {
    const e = document.createElement(tag);
    Object.entries(attrs || {}).forEach(([k, v]) => e.setAttribute(k, v));
    if (text !== undefined) e.textContent = text;
    return e;
  }

  // `displacement_mm` -> `displacement [mm]`: axis labels with units.
  const UNITS = { mm: 'mm', n: 'N', mpa: 'MPa', s: 's', c: '°C', mm_s: 'mm/s' };
  function unitLabel(name) {
    const n = String(name || '');
    if (n === 'strain' || n === 'n50') return `${n === 'n50' ? 'N50' : 'strain'} [-]`;
    for (const [suf, u] of Object.entries(UNITS).sort((a, b) => b[0].length - a[0].length)) {
      if (n.endsWith('_' + suf)) return `${n.slice(0, -suf.length - 1).replace(/_/g, ' ')} [${u}]`;
    }
    return n.replace(/_/g, ' ');
  }

  const pct = (v) => (v === null || v === undefined ? '–' : (100 * v).toFixed(2) + ' %');

  // layout of this view only (the page's style.css stays the page helper's)
  const css = document.createElement('style');
  css.textContent = '#validation .v-row{display:flex;flex-wrap:wrap;gap:16px;align-items:flex-start;margin:12px 0}' +
    '#validation .v-table{border-collapse:collapse;font-size:12px}#validation .v-table td,#validation .v-table th{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left}' +
    '#validation .v-diag-box{margin:8px 0;padding:8px;border:1px solid #ddd;border-radius:6px}#validation .v-bar{display:flex;gap:8px;align-items:center}';
  document.head.append(css);
  root.innerHTML = '';
  const bar = el('div', { class: 'v-bar' });
  const pick = el('select', { id: 'v-study', 'aria-label': 'study' });
  const msg = el('span', { class: 'muted', id: 'v-msg' });
  bar.append(el('label', {}, 'Study '), pick, msg);
  const body = el('div', { id: 'v-body' });
  const forms = el('div', { class: 'v-row', id: 'v-forms' });
  root.append(forms, bar, body);
  let registry = [];

  function card(title) {
    const c = el('section', { class: 'card v-card' });
    c.append(el('h3', {}, title));
    forms.append(c);
    return c;
  }
  function field(parent, label, input) {
    const l = el('label', { class: 'row' }, label + ' ');
    l.append(input);
    parent.append(l);
    return input;
  }
  function errorBox(parent, id) {
    const b = el('div', { class: 'error', role: 'alert', id });
    b.hidden = true;
    parent.append(b);
    return b;
  }
  function showError(box, e) {
    box.textContent = e.message;
    box.hidden = false;
  }

  // 1. Measurement upload: the conditions form plus a CSV file (dropped or chosen), sent as the
  // API's CSV upload (text/csv body, conditions as query parameters), so its errors are the API's.
  const mc = card('Upload a measurement');
  const mName = field(mc, 'Name', el('input', { id: 'v-m-name', placeholder: 'e.g. lab MTCT 3' }));
  const mTest = field(mc, 'Test', el('select', { id: 'v-m-test' }));
  ['mtct', 'tct', 'ut'].forEach((t) => mTest.append(el('option', { value: t }, t.toUpperCase())));
  const mN50 = field(mc, 'N50', el('input', { id: 'v-m-n50', value: '45', size: 5 }));
  const mCracks = field(mc, 'Cracks', el('select', { id: 'v-m-cracks' }));
  ['aligned', 'offset'].forEach((t) => mCracks.append(el('option', { value: t }, t)));
  const mRes = field(mc, 'Resolution', el('select', { id: 'v-m-res' }));
  ['coarse', 'paper'].forEach((t) => mRes.append(el('option', { value: t }, t)));
  const mUnc = field(mc, 'Uncertainty (optional)', el('input', { id: 'v-m-unc', size: 6, placeholder: 'estimated' }));
  const drop = el('div', { class: 'drop-zone', id: 'v-m-drop' }, 'Drop a CSV file here (displacement_mm,force_n …) or ');
  const file = el('input', { type: 'file', id: 'v-m-file', accept: '.csv,text/csv,text/plain' });
  drop.append(file);
  mc.append(drop);
  const mGo = el('button', { type: 'button', id: 'v-m-upload' }, 'Upload');
  mc.append(mGo);
  const mOut = el('p', { class: 'muted', id: 'v-m-result' });
  mc.append(mOut);
  const mErr = errorBox(mc, 'v-m-error');
  let csvText = null;
  async function takeFile(f) {
    if (!f) return;
    csvText = await f.text();
    drop.firstChild.textContent = `${f.name} (${csvText.split('\n').length} lines) — `;
    if (!mName.value) mName.value = f.name.replace(/\.[^.]*$/, '');
  }
  file.addEventListener('change', () => takeFile(file.files[0]));
  drop.addEventListener('dragover', (ev) => {
    ev.preventDefault();
    drop.classList.add('over');
  });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (ev) => {
    ev.preventDefault();
    drop.classList.remove('over');
    takeFile(ev.dataTransfer.files[0]);
  });
  mGo.addEventListener('click', async () => {
    mErr.hidden = true;
    mOut.textContent = '';
    if (csvText === null) return showError(mErr, new Error('file: choose or drop a CSV file first'));
    const q = new URLSearchParams({ name: mName.value.trim(), test: mTest.value, resolution: mRes.value });
    if (mTest.value === 'mtct' || mTest.value === 'tct') q.set('n50', mN50.value.trim());
    if (mTest.value === 'mtct') q.set('cracks', mCracks.value);
    if (mUnc.value.trim()) q.set('uncertainty', mUnc.value.trim());
    try {
      const r = await api('POST', `/api/measurements?${q}`, csvText, 'text/csv');
      mOut.textContent = `measurement #${r.id}: ${r.points} points of ${r.y_name} against ${r.x_name} (uncertainty ${r.uncertainty_source})`;
      loadChoices();
    } catch (e) {
      showError(mErr, e);
    }
  });

  // 2. A model from the effects registry (GET /api/effects).
  const oc = card('Create a model');
  const oName = field(oc, 'Name', el('input', { id: 'v-o-name', placeholder: 'e.g. baseline' }));
  const oList = el('div', { id: 'v-o-effects' });
  oc.append(oList);
  const oPick = el('select', { id: 'v-o-pick', 'aria-label': 'effect' });
  const oAdd = el('button', { type: 'button', class: 'small', id: 'v-o-add' }, 'Add effect');
  oc.append(oPick, oAdd);
  const oGo = el('button', { type: 'button', id: 'v-o-create' }, 'Create model');
  oc.append(el('br'), oGo);
  const oOut = el('p', { class: 'muted', id: 'v-o-result' });
  oc.append(oOut);
  const oErr = errorBox(oc, 'v-o-error');
  oAdd.addEventListener('click', () => {
    const def = registry.find((e) => e.name === oPick.value);
    if (!def) return;
    const row = el('div', { class: 'effect-row' });
    row.dataset.effect = def.name;
    row.append(el('b', { title: def.description || '' }, def.name));
    (def.params || []).forEach((p) => {
      const i = el('input', { type: 'number', step: 'any', value: String(p.default), min: String(p.min), max: String(p.max) });
      i.dataset.param = p.name;
      field(row, `${p.name}${p.unit && p.unit !== '1' ? ` [${p.unit}]` : ''}`, i);
    });
    const rm = el('button', { type: 'button', class: 'small' }, 'remove');
    rm.onclick = () => row.remove();
    row.append(rm);
    oList.append(row);
  });
  oGo.addEventListener('click', async () => {
    oErr.hidden = true;
    const effects = [...oList.querySelectorAll('.effect-row')].map((row) => {
      const e = { name: row.dataset.effect };
      row.querySelectorAll('input[data-param]').forEach((i) => (e[i.dataset.param] = Number(i.value)));
      return e;
    });
    try {
      const r = await api('POST', '/api/models', { name: oName.value.trim(), effects });
      oOut.textContent = `model #${r.id} created`;
      loadChoices();
    } catch (e) {
      showError(oErr, e);
    }
  });

  // 3. A study: measurements and the models to compare (each model becomes a version).
  const sc = card('Create a study');
  const sName = field(sc, 'Name', el('input', { id: 'v-s-name' }));
  sc.append(el('div', { class: 'muted' }, 'Measurements'));
  const sMeas = el('div', { id: 'v-s-meas' });
  sc.append(sMeas, el('div', { class: 'muted' }, 'Models (versions, compared in this order)'));
  const sModels = el('div', { id: 'v-s-models' });
  sc.append(sModels);
  const sGo = el('button', { type: 'button', id: 'v-s-create' }, 'Create study and compare');
  sc.append(sGo);
  const sErr = errorBox(sc, 'v-s-error');
  let modelList = [];
  function checks(box, items, prefix) {
    box.innerHTML = '';
    if (!items.length) box.append(el('span', { class: 'muted' }, 'none yet'));
    items.forEach((it) => {
      const l = el('label', { class: 'inline' });
      l.append(el('input', { type: 'checkbox', value: it.id, name: prefix }), ` #${it.id} ${it.name || ''} `);
      box.append(l);
    });
  }
  async function loadChoices() {
    try {
      const [m, o] = await Promise.all([api('GET', '/api/measurements'), api('GET', '/api/models')]);
      checks(sMeas, m.measurements || [], 'v-s-m');
      modelList = o.models || [];
      checks(sModels, modelList, 'v-s-o');
      const vp = document.getElementById('v-version-model');
      if (vp) fillModelPick(vp);
    } catch (e) {
      msg.textContent = e.message;
    }
  }
  // the models a new version can use, newest first (kept current when a model is created)
  function fillModelPick(sel) {
    const keep = sel.value;
    sel.innerHTML = '';
    modelList.forEach((mo) => sel.append(el('option', { value: mo.id }, `#${mo.id} ${mo.name || ''}`)));
    if (keep && modelList.some((mo) => String(mo.id) === keep)) sel.value = keep;
  }
  const picked = (box) => [...box.querySelectorAll('input:checked')].map((i) => Number(i.value));
  sGo.addEventListener('click', async () => {
    sErr.hidden = true;
    try {
      const r = await api('POST', '/api/studies', { name: sName.value.trim(), measurements: picked(sMeas), models: picked(sModels) });
      current = String(r.id);
      await loadList();
      pick.value = current;
      refresh();
    } catch (e) {
      showError(sErr, e);
    }
  });

  async function loadRegistry() {
    try {
      registry = (await api('GET', '/api/effects')).effects || [];
      oPick.innerHTML = '';
      registry.forEach((e) => oPick.append(el('option', { value: e.name, title: e.description || '' }, e.name)));
    } catch (e) {
      msg.textContent = e.message;
    }
  }

  async function loadList() {
    try {
      const v = await api('GET', '/api/studies');
      pick.innerHTML = '';
      pick.append(el('option', { value: '' }, v.studies.length ? '— choose a study —' : 'no studies yet: create one above'));
      v.studies.forEach((s) => pick.append(el('option', { value: s.id }, `#${s.id} ${s.name || ''}`)));
      if (current) pick.value = current;
    } catch (e) {
      msg.textContent = e.message;
    }
  }

  function destroy() {
    plots.forEach((p) => p.destroy());
    plots = [];
  }

  function plot(parent, title, xLabel, yLabel, data, series, height, xIncrs, log) {
    const cell = el('div', { class: 'v-plot' });
    parent.append(cell);
    const u = new uPlot(
      {
        title,
        width: Math.max(320, Math.min(560, parent.clientWidth || 520)),
        height: height || 240,
        scales: log ? { x: { time: false }, y: { distr: 3 } } : { x: { time: false } },
        axes: [Object.assign({ label: xLabel, size: 40 }, xIncrs ? { incrs: xIncrs } : {}), { label: yLabel, size: 60 }],
        series: [{ label: xLabel }].concat(series),
        legend: { live: false },
      },
      data,
      cell,
    );
    plots.push(u);
  }


  // ---------- one diagnosis in full (GET /api/diagnoses/{id}): verdict kind, effects and inputs
  // in separate tables, per candidate the fitted values with their 95 % interval (or "not
  // identifiable") and bound hits, significance against the baseline and against the best
  // alternative, the confusable candidates and the measurement that would tell them apart.
  const diagFull = new Map(); // diagnosis id -> result (null while being fetched)
  const EQUAL_DELTA_BIC = 2; // src/analysis/verdict.rs: closer than this in dBIC = a tie

  // dBIC against the best other tested candidate, and significance against it: from the
  // diagnosis when it reports them (`delta_bic_vs_best_alternative`,
  // `significant_vs_best_alternative`), else computed here the same way.
  function versusBest(all) {
    const tested = all.filter((c) => c.refined !== false && c.sensitive !== false && Number.isFinite(c.delta_bic));
    for (const c of all) {
      if (c.significant_vs_best_alternative !== undefined && c.delta_bic_vs_best_alternative !== undefined) {
        c._vsBest = { name: c.best_alternative || null, diff: c.delta_bic_vs_best_alternative, sig: !!c.significant_vs_best_alternative, from: 'diagnosis' };
        continue;
      }
      if (!tested.includes(c)) {
        c._vsBest = null;
        continue;
      }
      let other = null;
      for (const o of tested) if (o !== c && (!other || o.delta_bic < other.delta_bic)) other = o;
      const diff = other ? c.delta_bic - other.delta_bic : NaN;
      c._vsBest = { name: other ? other.effect : null, diff, sig: !!c.significant && (!other || diff < -EQUAL_DELTA_BIC), from: 'page' };
    }
  }

  function fittedCell(c) {
    const td = el('td', {});
    (c.fitted || []).forEach((f, k) => {
      if (k) td.append(el('br'));
      const u = !f.unit || f.unit === '1' ? '' : ' ' + f.unit;
      const v = Number.isFinite(f.value) ? f.value.toPrecision(4) : '–';
      td.append(document.createTextNode(`${f.name} = ${v}${u}`));
      if (f.nominal !== undefined && f.nominal !== null) td.append(el('span', { class: 'muted' }, ` (nominal ${f.nominal})`));
      const iv = f.interval;
      if (iv && Array.isArray(iv) && iv.length === 2) td.append(document.createTextNode(` [${iv.map((x) => Number(x).toPrecision(3)).join(', ')}]`));
      else if (iv && typeof iv === 'object') {
        if (iv.identifiable === false) td.append(el('span', { class: 'v-ni', title: 'the misfit hardly changes across the window: the data do not fix this value' }, ' not identifiable'));
        else {
          const lo = iv.open_lo ? `≤ ${Number(f.min).toPrecision(3)}` : Number(iv.lo).toPrecision(3);
          const hi = iv.open_hi ? `≥ ${Number(f.max).toPrecision(3)}` : Number(iv.hi).toPrecision(3);
          td.append(document.createTextNode(` ${Math.round(100 * (iv.level || 0.95))} % [${lo}, ${hi}]`));
        }
      }
      if (f.at_bound) td.append(el('span', { class: 'v-flag', title: `search window [${f.min}, ${f.max}]: the optimum may lie beyond` }, ' ⚠ on a bound'));
    });
    return td;
  }

  function candidateTable(title, list) {
    const wrap = el('div', {});
    wrap.append(el('h4', {}, title));
    if (!list.length) {
      wrap.append(el('p', { class: 'muted' }, 'none tried'));
      return wrap;
    }
    if (list.some((c) => c._vsBest === undefined)) versusBest(list);
    const t = el('table', { class: 'v-table' });
    const h = el('tr', {});
    h.append(...['#', title === 'Effects' ? 'effect' : 'input', 'fitted (95 % interval)', 'error left', 'share of misfit', 'ΔBIC vs baseline', 'significant vs baseline', 'ΔBIC vs best alternative', 'significant vs best alternative'].map((x) => el('th', {}, x)));
    t.append(h);
    list.forEach((c) => {
      const tr = el('tr', {});
      const vb = c._vsBest;
      const vbText = vb && Number.isFinite(vb.diff) ? `${vb.diff.toFixed(1)} (vs ${vb.name})` : vb ? '– (no other)' : '–';
      const sigBest = vb ? (vb.sig ? 'yes' : 'no') : '–';
      tr.append(el('td', {}, c.rank === undefined ? '' : String(c.rank)), el('td', { title: c.description || '' }, c.effect), fittedCell(c), el('td', {}, pct(c.error_left)),
        el('td', {}, pct(c.share_of_misfit)), el('td', {}, Number.isFinite(c.delta_bic) ? c.delta_bic.toFixed(1) : '–'), el('td', {}, c.significant ? 'yes' : 'no'),
        el('td', { title: vb && vb.from === 'page' ? 'computed on the page from the candidates\' ΔBIC' : '' }, vbText), el('td', { class: vb && vb.sig ? 'v-sig' : '' }, sigBest));
      if (c.sensitive === false) tr.title = 'every trial gave the same misfit: the measurements do not see this';
      t.append(tr);
    });
    wrap.append(t);
    return wrap;
  }

  function renderDiagnosis(box, r) {
    const head = el('p', {});
    if (r.verdict_kind) head.append(el('span', { class: `v-kind ${r.verdict_kind}`, id: 'v-verdict-kind' }, r.verdict_kind.replace(/_/g, ' ')));
    head.append(document.createTextNode(r.verdict || ''));
    box.append(head);
    box.append(el('p', { class: 'muted' }, `baseline error ${pct(r.baseline_error)}, noise level ${pct(r.noise_level)}, ${r.simulations || 0} simulations`));
    const all = (r.candidates || []).concat(r.inputs || []);
    versusBest(all); // against the best of effects and inputs together
    const effects = (r.candidates || []).filter((c) => c.class !== 'input');
    const inputs = (r.inputs || []).concat((r.candidates || []).filter((c) => c.class === 'input'));
    const row = el('div', { class: 'v-row' });
    row.append(candidateTable('Effects', effects), candidateTable('Inputs (the measurement\'s conditions)', inputs));
    box.append(row);
    if ((r.equals || []).length) box.append(el('p', { id: 'v-confusable' }, `Confusable with ${r.best}: ${r.equals.join(', ')} (ΔBIC within ${EQUAL_DELTA_BIC}): these data cannot tell them apart.`));
    const ds = r.discrimination;
    if (ds) {
      const p = el('p', { id: 'v-discriminate' });
      p.append(el('b', {}, 'Discriminating measurement: '), document.createTextNode(ds.words || `${ds.between.join(' vs ')}: measure at ${ds.condition} (${Number(ds.separation_sigma).toFixed(1)} σ apart there, ${Number(ds.measured_separation_sigma).toFixed(1)} σ under the measured conditions)`));
      box.append(p);
    }
  }

  function render(s) {
    destroy();
    body.innerHTML = '';
    const versions = s.versions || [];
    // error per version
    const done = versions.filter((v) => v.error !== null && v.error !== undefined);
    const head = el('div', { class: 'v-row' });
    body.append(head);
    if (done.length) {
      const xs = done.map((v) => v.version);
      plot(head, 'Error per model version (log scale)', 'version', 'normalised error [%]',
        [xs, done.map((v) => 100 * v.error), done.map((v) => 100 * v.noise_level)],
        [
          { label: 'model error', stroke: '#1f77b4', width: 2, points: { show: true, size: 8 } },
          { label: 'noise level', stroke: '#999', dash: [4, 4], width: 1, points: { show: false } },
        ], 220, [1], true);
    }
    const table = el('table', { class: 'v-table' });
    table.append(el('tr', {}));
    table.firstChild.append(...['v', 'model', 'status', 'error', 'reduced chi²'].map((h) => el('th', {}, h)));
    versions.forEach((v) => {
      const tr = el('tr', {});
      tr.append(el('td', {}, v.version), el('td', {}, v.model_name || v.model_id), el('td', {}, v.status + (v.status === 'running' ? ` ${Math.round(100 * v.progress)} %` : '')),
        el('td', {}, pct(v.error)), el('td', {}, v.reduced_chi2 === null ? '–' : v.reduced_chi2.toFixed(2)));
      table.append(tr);
    });
    head.append(table);
    const last = done[done.length - 1];
    if (last) {
      const w = el('div', { class: 'v-words' });
      w.append(el('p', {}, `Version ${last.version}: ${last.verdict}`));
      const ul = el('ul', {});
      ((last.where_it_fails && last.where_it_fails.words) || []).slice(0, 6).forEach((t) => ul.append(el('li', {}, t)));
      w.append(ul);
      body.append(w);
    }
    // overlays and residuals per measurement
    (s.measurements || []).forEach((m) => {
      const row = el('div', { class: 'v-row' });
      body.append(row);
      const vs = m.versions || [];
      const data = [m.x, m.measured];
      const series = [{ label: 'measured', stroke: '#000', width: 0, points: { show: true, size: 4, fill: '#000' } }];
      vs.forEach((v) => {
        data.push(v.model);
        series.push({ label: `v${v.version}`, stroke: COLOURS[v.version % COLOURS.length], width: 2, points: { show: false } });
      });
      plot(row, `${m.name}: model vs measurement`, unitLabel(m.x_name), unitLabel(m.y_name), data, series);
      if (vs.length) {
        const rd = [m.x, m.sd, m.sd.map((x) => -x)];
        const rs = [
          { label: '+u', stroke: '#bbb', dash: [3, 3], points: { show: false } },
          { label: '−u', stroke: '#bbb', dash: [3, 3], points: { show: false } },
        ];
        vs.forEach((v) => {
          rd.push(v.residual);
          rs.push({ label: `v${v.version}`, stroke: COLOURS[v.version % COLOURS.length], width: 1.5, points: { show: true, size: 3 } });
        });
        plot(row, `${m.name}: residual (measured − model)`, unitLabel(m.x_name), unitLabel(m.y_name), rd, rs);
      }
    });
    // a new version from an existing model (runs its comparison)
    const vbar = el('div', { class: 'v-bar' });
    const vPick = el('select', { id: 'v-version-model', 'aria-label': 'model for the new version' });
    fillModelPick(vPick);
    const vGo = el('button', { type: 'button', id: 'v-version-add' }, 'Add as a new version');
    vGo.onclick = async () => {
      try {
        await api('POST', `/api/studies/${s.id}/versions`, { model_id: Number(vPick.value) });
        refresh();
      } catch (e) {
        msg.textContent = e.message;
      }
    };
    vbar.append(el('span', {}, 'Compare another model: '), vPick, vGo,
      el('a', { href: `/api/studies/${s.id}/export/errors?format=csv`, download: '' }, 'errors CSV'),
      el('a', { href: `/api/studies/${s.id}/export/curves?format=csv`, download: '' }, 'curves CSV'));
    body.append(vbar);
    // diagnoses
    const dsec = el('div', { class: 'v-diag' });
    body.append(dsec);
    const lastModel = versions.length ? versions[versions.length - 1].model_id : null;
    if (lastModel) {
      // search options (empty = the server's defaults); errors name the field like the API
      const opts = el('span', { class: 'v-bar' });
      const dCand = el('input', { id: 'v-d-candidates', placeholder: 'all effects', size: 16, title: 'comma-separated effect names' });
      const dInputs = el('input', { id: 'v-d-inputs', placeholder: 'all inputs', size: 12, title: 'comma-separated input names, or "none"' });
      const dGrid = el('input', { id: 'v-d-grid', type: 'number', min: '3', max: '50', placeholder: 'default', size: 4 });
      const dSeeds = el('input', { id: 'v-d-seeds', type: 'number', min: '1', placeholder: 'default', size: 4 });
      [['candidates', dCand], ['inputs', dInputs], ['grid points', dGrid], ['seeds', dSeeds]].forEach(([l, i]) => field(opts, l, i));
      const names = (t) => t.split(',').map((x) => x.trim()).filter(Boolean);
      const b = el('button', { type: 'button', id: 'v-diagnose' }, `Diagnose version ${versions.length}`);
      const dErr = el('div', { class: 'error', role: 'alert', id: 'v-d-error' });
      dErr.hidden = true;
      b.onclick = async () => {
        dErr.hidden = true;
        const req = { study_id: s.id, model_id: lastModel };
        if (dCand.value.trim()) req.candidates = names(dCand.value);
        if (dInputs.value.trim()) req.inputs = dInputs.value.trim() === 'none' ? [] : names(dInputs.value);
        if (dGrid.value.trim()) req.grid_points = Number(dGrid.value);
        if (dSeeds.value.trim()) {
          req.seeds = Number(dSeeds.value);
          req.screen_seeds = Math.min(req.seeds, Number(dSeeds.value));
        }
        try {
          await api('POST', '/api/diagnoses', req);
          refresh();
        } catch (e) {
          showError(dErr, e);
        }
      };
      dsec.append(opts, b, dErr);
    }
    (s.diagnoses || []).slice().reverse().forEach((d) => {
      const box = el('div', { class: 'v-diag-box' });
      const full = d.status === 'done' ? diagFull.get(d.id) : null;
      box.append(el('p', {}, `Diagnosis #${d.id}: ${d.status}${d.status === 'running' ? ` ${Math.round(100 * d.progress)} %` : ''}${d.verdict && !full ? ' — ' + d.verdict : ''}${d.error ? ' — ' + d.error : ''}`));
      if (full) renderDiagnosis(box, full);
      else if (d.ranking) box.append(candidateTable('Effects', d.ranking.map((c) => Object.assign({ class: 'effect', refined: true, sensitive: true }, c))));
      if (d.status === 'done' && !diagFull.has(d.id)) {
        diagFull.set(d.id, null);
        api('GET', `/api/diagnoses/${d.id}`)
          .then((j) => {
            if (j.result) {
              diagFull.set(d.id, j.result);
              refresh();
            }
          })
          .catch(() => diagFull.delete(d.id));
      }
      const added = versions.some((v) => (v.model_name || '').includes(' + ' + d.best + ' ('));
      if (d.best && !added) {
        const add = el('button', { type: 'button' }, `Add ${d.best} as a new version`);
        add.onclick = async () => {
          try {
            await api('POST', `/api/studies/${s.id}/versions`, { from_diagnosis: d.id });
            refresh();
          } catch (e) {
            msg.textContent = e.message;
          }
        };
        box.append(add);
      }
      dsec.append(box);
    });
    const busy = versions.some((v) => v.status === 'queued' || v.status === 'running') || (s.diagnoses || []).some((d) => d.status === 'queued' || d.status === 'running');
    clearTimeout(timer);
    if (busy) timer = setTimeout(refresh, 2000);
  }

  async function refresh() {
    if (!current) return;
    try {
      render(await api('GET', `/api/studies/${current}`));
      msg.textContent = '';
    } catch (e) {
      msg.textContent = e.message;
    }
  }

  pick.onchange = () => {
    current = pick.value || null;
    if (current) refresh();
    else {
      destroy();
      body.innerHTML = '';
    }
  };
  const tab = document.getElementById('tab-validation');
  if (tab) tab.addEventListener('click', () => {
    loadList();
    loadChoices();
  });
  loadRegistry();
  loadChoices();
  // deep link: #validation&study=<id> opens the tab on that study
  const deep = location.hash.match(/study=(\d+)/);
  if (deep) {
    current = deep[1];
    if (tab) tab.click();
    refresh();
  }
  loadList();
})();
