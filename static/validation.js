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
  let current = null;
  let timer = null;

  async function api(method, path, body) {
    const opt = { method, headers: {} };
    if (body !== undefined) {
      opt.headers['content-type'] = 'application/json';
      opt.body = JSON.stringify(body);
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
  root.append(bar, body);

  async function loadList() {
    try {
      const v = await api('GET', '/api/studies');
      pick.innerHTML = '';
      pick.append(el('option', { value: '' }, v.studies.length ? '— choose a study —' : 'no studies yet (POST /api/studies)'));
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

  function plot(parent, title, xLabel, yLabel, data, series, height, xIncrs) {
    const cell = el('div', { class: 'v-plot' });
    parent.append(cell);
    const u = new uPlot(
      {
        title,
        width: Math.max(320, Math.min(560, parent.clientWidth || 520)),
        height: height || 240,
        scales: { x: { time: false } },
        axes: [Object.assign({ label: xLabel, size: 40 }, xIncrs ? { incrs: xIncrs } : {}), { label: yLabel, size: 60 }],
        series: [{ label: xLabel }].concat(series),
        legend: { live: false },
      },
      data,
      cell,
    );
    plots.push(u);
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
      plot(head, 'Error per model version', 'version', 'normalised error [%]',
        [xs, done.map((v) => 100 * v.error), done.map((v) => 100 * v.noise_level)],
        [
          { label: 'model error', stroke: '#1f77b4', width: 2, points: { show: true, size: 8 } },
          { label: 'noise level', stroke: '#999', dash: [4, 4], width: 1, points: { show: false } },
        ], 220, [1]);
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
      plot(row, `${m.name}: model vs measurement`, m.x_name, m.y_name, data, series);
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
        plot(row, `${m.name}: residual (measured − model)`, m.x_name, m.y_name, rd, rs);
      }
    });
    // diagnoses
    const dsec = el('div', { class: 'v-diag' });
    body.append(dsec);
    const lastModel = versions.length ? versions[versions.length - 1].model_id : null;
    if (lastModel) {
      const b = el('button', { type: 'button', id: 'v-diagnose' }, `Diagnose version ${versions.length}`);
      b.onclick = async () => {
        try {
          await api('POST', '/api/diagnoses', { study_id: s.id, model_id: lastModel });
          refresh();
        } catch (e) {
          msg.textContent = e.message;
        }
      };
      dsec.append(b);
    }
    (s.diagnoses || []).slice().reverse().forEach((d) => {
      const box = el('div', { class: 'v-diag-box' });
      box.append(el('p', {}, `Diagnosis #${d.id}: ${d.status}${d.status === 'running' ? ` ${Math.round(100 * d.progress)} %` : ''}${d.verdict ? ' — ' + d.verdict : ''}${d.error ? ' — ' + d.error : ''}`));
      if (d.ranking) {
        const t = el('table', { class: 'v-table' });
        const h = el('tr', {});
        h.append(...['#', 'effect', 'fitted', 'error left', 'share of misfit', 'ΔBIC', 'significant'].map((x) => el('th', {}, x)));
        t.append(h);
        d.ranking.forEach((c) => {
          const tr = el('tr', {});
          const fitted = (c.fitted || []).map((f) => `${f.name} = ${f.value.toPrecision(4)}${f.unit === '1' ? '' : ' ' + f.unit}`).join(', ');
          tr.append(el('td', {}, c.rank), el('td', {}, c.effect), el('td', {}, fitted), el('td', {}, pct(c.error_left)),
            el('td', {}, pct(c.share_of_misfit)), el('td', {}, Number.isFinite(c.delta_bic) ? c.delta_bic.toFixed(1) : '–'), el('td', {}, c.significant ? 'yes' : 'no'));
          t.append(tr);
        });
        box.append(t);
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
  if (tab) tab.addEventListener('click', loadList);
  // deep link: #validation&study=<id> opens the tab on that study
  const deep = location.hash.match(/study=(\d+)/);
  if (deep) {
    current = deep[1];
    if (tab) tab.click();
    refresh();
  }
  loadList();
})();
