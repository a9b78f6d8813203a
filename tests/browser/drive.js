// Drives Debian's headless Chromium through the results page (run by tests/browser.rs).
// Usage: node drive.js <base url> <output dir>
// Checks: a bad N50 shows the API's error next to the form; a tiny sweep submitted through the
// form finishes; every stress-strain plot and the modulus plot hold data and have their
// series' colours on the canvas; the snapshot canvases show glass and PVB, and the detail window
// follows the damage; the token field, downloads, and the Validation tab's upload, study,
// comparison, diagnosis and new version; no console errors.
// Prints one JSON report line on success; exits 1 with the reason on failure.
'use strict';

const fs = require('fs');
const os = require('os');
const path = require('path');
const { chromium } = require('playwright-core');

const [baseUrl, outDir] = process.argv.slice(2);
if (!baseUrl || !outDir) {
  console.error('usage: node drive.js <base url> <output dir>');
  process.exit(2);
}
const CHROMIUM = process.env.FRAGLAM_CHROMIUM || '/usr/bin/chromium';
const SWEEP_TIMEOUT_MS = Number(process.env.FRAGLAM_SWEEP_TIMEOUT_MS || 180000);

function fail(msg) {
  throw new Error(msg);
}

// Count canvas pixels close to an rgb colour (antialiasing leaves the line centre near exact).
async function countColour(page, selector, rgb, tol) {
  return page.$$eval(
    selector,
    (cvs, [rgb, tol]) =>
      cvs.map((cv) => {
        const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
        let n = 0;
        for (let i = 0; i < d.length; i += 4) {
          if (Math.abs(d[i] - rgb[0]) <= tol && Math.abs(d[i + 1] - rgb[1]) <= tol && Math.abs(d[i + 2] - rgb[2]) <= tol && d[i + 3] > 200) n++;
        }
        return n;
      }),
    [rgb, tol],
  );
}

function parseRgb(s) {
  const m = /^rgb\((\d+),\s*(\d+),\s*(\d+)\)$/.exec(s);
  if (m) return [Number(m[1]), Number(m[2]), Number(m[3])];
  const h = /^#([0-9a-f]{2})([0-9a-f]{2})([0-9a-f]{2})$/i.exec(s);
  if (h) return [parseInt(h[1], 16), parseInt(h[2], 16), parseInt(h[3], 16)];
  return null;
}

async function main() {
  if (!fs.existsSync(CHROMIUM)) fail(`${CHROMIUM} not found: install Debian's chromium package (apt-get install chromium)`);
  fs.mkdirSync(outDir, { recursive: true });
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'fraglam-chromium-'));
  // A fresh profile; without the background-networking flags Chromium keeps calling home.
  const ctx = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1400, height: 1000 },
    args: [
      '--headless',
      '--no-sandbox',
      '--disable-gpu',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
      '--disable-default-apps',
      '--disable-extensions',
    ],
  });
  const problems = [];
  let expect422 = false;
  // The first browser error ends any wait below at once, with that error as the reason.
  let onProblem = null;
  const problem = new Promise((_, reject) => {
    onProblem = reject;
  });
  problem.catch(() => {});
  const report = (msg) => {
    problems.push(msg);
    onProblem(new Error(`browser reported: ${msg}`));
  };
  const guard = (p) => Promise.race([p, problem]);
  const page = ctx.pages()[0] || (await ctx.newPage());
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    // The deliberate bad request below makes Chromium log the 422 response itself.
    if (expect422 && /status of 4(22|00)/.test(m.text())) return;
    report(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => report(`page error: ${e.message}`));
  page.on('requestfailed', (r) => report(`request failed: ${r.url()} ${r.failure() && r.failure().errorText}`));
  page.on('response', (r) => {
    if (r.status() >= 400 && !(expect422 && (r.status() === 422 || r.status() === 400))) report(`HTTP ${r.status()} for ${r.url()}`);
  });

  try {
    await guard(page.goto(baseUrl, { waitUntil: 'load' }));
    await guard(page.waitForSelector('#sweep-form'));
    if (!(await page.$('#validation'))) fail('no #validation container');
    const hasUplot = await page.evaluate(() => typeof window.uPlot === 'function');
    if (!hasUplot) fail('vendored uPlot did not load');

    // 0. The API token field: once set, the page's API requests carry it as a bearer token
    // (this server has no token, so it ignores the header; the 401 path is tested in guard.rs).
    await page.fill('#api-token', 't0ken');
    await page.dispatchEvent('#api-token', 'change');
    await guard(page.waitForFunction(() => document.getElementById('status').textContent === 'token set'));
    // the next API request (the sweep list is polled every few seconds)
    const authReq = await guard(page.waitForRequest((r) => new URL(r.url()).pathname.startsWith('/api/'), { timeout: 10000 }));
    const authSeen = authReq.headers().authorization || '';
    if (authSeen !== 'Bearer t0ken') fail(`an API request after setting the token carried authorization "${authSeen}"`);
    await page.fill('#api-token', '');
    await page.dispatchEvent('#api-token', 'change');

    // 1. Bad input: the API's error is shown next to the form, naming the field.
    await page.fill('#f-n50', '10, -5');
    expect422 = true;
    await page.click('#f-submit');
    await guard(page.waitForSelector('#form-error:not([hidden])', { timeout: 10000 }));
    const errText = await page.textContent('#form-error');
    expect422 = false;
    if (!/n50/.test(errText)) fail(`error box does not name the n50 field: "${errText}"`);
    if (!(await page.$('#f-n50.invalid'))) fail('N50 input not marked invalid');

    // 1b. Effects come from the registry: the picker lists GET /api/effects, an added effect has
    // one input per parameter with the registry's default, and a bad value is named by its path.
    const registry = await page.evaluate(async () => (await (await fetch('/api/effects')).json()).effects);
    const offered = await page.$$eval('#f-effect-pick option', (os) => os.map((o) => o.value));
    if (offered.join(',') !== registry.map((e) => e.name).join(',')) fail(`effect picker offers ${offered}, registry has ${registry.map((e) => e.name)}`);
    const eff = registry[0];
    await page.selectOption('#f-effect-pick', eff.name);
    await page.click('#f-effect-add');
    const params = await page.$$eval('#f-effect-list .effect-row input[data-param]', (is) => is.map((i) => [i.dataset.param, Number(i.value)]));
    if (JSON.stringify(params) !== JSON.stringify(eff.params.map((p) => [p.name, p.default]))) fail(`effect inputs ${JSON.stringify(params)} differ from the registry's ${eff.name} parameters`);
    const req = await page.evaluate(() => window.fraglam.buildSweepRequest());
    if (!req.base.effects || req.base.effects[0].name !== eff.name) fail(`sweep request lacks the effect: ${JSON.stringify(req.base)}`);
    await page.fill(`#f-effect-list input[data-param="${eff.params[0].name}"]`, '');
    await page.click('#f-submit');
    const effErr = await page.textContent('#form-error');
    if (!effErr.includes(`base.effects[0].${eff.params[0].name}`)) fail(`effect error does not name the parameter: "${effErr}"`);
    if (!(await page.$('#f-effect-list input.invalid'))) fail('bad effect parameter not marked invalid');
    await page.click('#f-effect-list .effect-row button');
    if (await page.$('#f-effect-list .effect-row')) fail('effect row not removed');

    // 2. A tiny sweep through the form: 2 N50 x 2 crack layouts x calibrated, coarse, 3 mm.
    await page.fill('#f-name', 'browser test');
    await page.fill('#f-n50', '10, 45');
    await page.check('input[name=cracks][value=aligned]');
    await page.check('input[name=cracks][value=offset]');
    await page.check('input[name=adhesion][value=calibrated]');
    await page.uncheck('input[name=adhesion][value=shared_nodes]');
    await page.selectOption('#f-resolution', 'coarse');
    await page.fill('#f-displacement', '3');
    // weakened adhesion, so that glass-PVB bonds break within 3 mm and the specimen view has
    // damage to follow (coarse, 3 mm: none without it)
    await page.selectOption('#f-effect-pick', 'adhesion_loss');
    await page.click('#f-effect-add');
    await page.fill('#f-effect-list input[data-param="factor"]', '0.1');
    await page.fill('#f-effect-list input[data-param="band_mm"]', '5');
    const count = await page.textContent('#f-count');
    if (!/^4 cases/.test(count)) fail(`case count shows "${count}", expected 4 cases`);
    await page.click('#f-submit');
    await guard(page.waitForSelector('#form-error', { state: 'hidden', timeout: 10000 }));
    const t0 = Date.now();
    await guard(page.waitForSelector('#sweep-view[data-state=finished]', { timeout: SWEEP_TIMEOUT_MS }));
    const sweepMs = Date.now() - t0;
    const sweep = await page.evaluate(() => window.fraglam.state.sweep);
    if (sweep.cases.length !== 4) fail(`sweep has ${sweep.cases.length} cases, expected 4`);
    const notDone = sweep.cases.filter((c) => c.status !== 'done');
    if (notDone.length) fail(`cases not done: ${JSON.stringify(notDone)}`);
    const listed = await page.textContent('#sweep-list');
    if (!/browser test/.test(listed)) fail('sweep list does not show the new sweep');

    // 3. Stress-strain plots: one per (cracks, adhesion) with one series per N50, drawn.
    await guard(page.waitForFunction(() => window.fraglam.plots.curves.length === 2 && window.fraglam.plots.modulus, null, { timeout: 20000 }));
    const curveInfo = await page.evaluate(() =>
      window.fraglam.plots.curves.map((p) => ({
        key: p.key,
        series: p.u.series.slice(1).map((s, i) => ({
          label: s.label,
          stroke: typeof s.stroke === 'function' ? s.stroke(p.u, i + 1) : s.stroke,
          points: p.u.data[i + 1].filter((v) => v !== null && v !== undefined && Number.isFinite(v)).length,
        })),
        xLabel: p.u.axes[0].label,
        yLabel: p.u.axes[1].label,
      })),
    );
    const keys = curveInfo.map((c) => c.key).sort();
    if (keys.join(' ') !== 'aligned|calibrated offset|calibrated') fail(`curve plots for ${keys}, expected aligned|calibrated and offset|calibrated`);
    const curveCanvases = await page.$$('#curve-plots canvas');
    if (curveCanvases.length !== 2) fail(`${curveCanvases.length} curve canvases`);
    for (const [pi, c] of curveInfo.entries()) {
      if (c.series.length !== 2) fail(`${c.key}: ${c.series.length} series, expected 2 (N50 10 and 45)`);
      if (c.xLabel !== 'strain [-]' || c.yLabel !== 'equivalent stress [MPa]') fail(`${c.key}: axis labels ${c.xLabel} / ${c.yLabel}`);
      let drawn = 0;
      for (const s of c.series) {
        if (s.points < 10) fail(`${c.key} ${s.label}: only ${s.points} points`);
        const rgb = parseRgb(s.stroke);
        if (!rgb) fail(`${c.key} ${s.label}: unparsable stroke ${s.stroke}`);
        const n = (await countColour(page, `#curve-plots .plot-cell:nth-child(${pi + 1}) canvas`, rgb, 24))[0];
        s.pixels = n;
        drawn += n;
      }
      // Both N50 lines may overlap near the origin, but together they must cover a line's length.
      if (drawn < 100) fail(`${c.key}: series colours cover only ${drawn} px`);
    }

    // 3b. Fig. 6 marks where each curve ends (the result's curve_end): a marker drawn on the last
    // point of every series whose case has one, its reason in the legend label and the note.
    const ends = await page.evaluate(async (id) => {
      const r = await fetch(`/api/sweeps/${id}/curves`);
      const curves = (await r.json()).curves;
      return window.fraglam.plots.curves.map((p) => {
        const want = p.jobs.map((j) => (curves.find((c) => c.job_id === j) || {}).curve_end).map((e) => (e ? e.reason : null));
        const got = (p.u.root.dataset.curveEnds || '').split(' ').filter(Boolean);
        const labels = p.u.series.slice(1).map((s) => s.label);
        // dark outline pixels (#222) in a 30 px box around each marker, on the canvas
        const cv = p.u.root.querySelector('canvas');
        const g = cv.getContext('2d');
        const dark = p.ends.map((e) => {
          if (!e) return null;
          const x = Math.round(p.u.valToPos(e.strain, 'x', true));
          const y = Math.round(p.u.valToPos(e.stress, 'y', true));
          const d = g.getImageData(x - 15, y - 15, 30, 30).data;
          let n = 0;
          for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 34) <= 8 && Math.abs(d[i + 1] - 34) <= 8 && Math.abs(d[i + 2] - 34) <= 8 && d[i + 3] > 200) n++;
          return n;
        });
        const note = (p.u.root.parentElement.querySelector('.curve-end-note') || {}).textContent || '';
        return { key: p.key, want, got, labels, dark, note };
      });
    }, sweep.id);
    for (const e of ends) {
      const expected = e.want.filter(Boolean).length;
      if (expected === 0) fail(`${e.key}: no case has curve_end (${JSON.stringify(e.want)}); the engine reports it for every run`);
      if (e.got.length !== expected) fail(`${e.key}: ${e.got.length} curve-end markers drawn, expected ${expected}: ${JSON.stringify(e)}`);
      e.want.forEach((reason, i) => {
        if (!reason) return;
        const word = reason === 'failure' ? 'failure' : 'displacement limit';
        if (!e.labels[i].includes(word)) fail(`${e.key}: legend "${e.labels[i]}" does not name the curve end (${reason})`);
        if (!(e.dark[i] > 5)) fail(`${e.key}: curve-end marker of series ${i + 1} not on the canvas (${e.dark[i]} outline px)`);
      });
      if (!/ends at/.test(e.note)) fail(`${e.key}: no curve-end note: "${e.note}"`);
    }

    // 4. Initial modulus against N50: two lines (aligned, offset), two points each, drawn.
    const mod = await page.evaluate(() => {
      const u = window.fraglam.plots.modulus;
      return {
        series: u.series.slice(1).map((s, i) => ({ label: s.label, stroke: typeof s.stroke === 'function' ? s.stroke(u, i + 1) : s.stroke, points: u.data[i + 1].filter((v) => Number.isFinite(v)).length })),
        xLabel: u.axes[0].label,
        yLabel: u.axes[1].label,
      };
    });
    if (mod.xLabel !== 'N50 [-]' || mod.yLabel !== 'initial modulus [MPa]') fail(`modulus axis labels ${mod.xLabel} / ${mod.yLabel}`);
    if (mod.series.length !== 2) fail(`modulus plot has ${mod.series.length} series, expected 2`);
    for (const s of mod.series) {
      if (s.points !== 2) fail(`modulus ${s.label}: ${s.points} points, expected 2`);
      const rgb = parseRgb(s.stroke);
      if (!rgb) fail(`modulus ${s.label}: unparsable stroke ${s.stroke}`);
      s.pixels = (await countColour(page, '#modulus-plot canvas', rgb, 24))[0];
      if (s.pixels < 30) fail(`modulus ${s.label}: colour covers only ${s.pixels} px`);
    }

    // 5. Specimen snapshot: glass, fragments and PVB on both canvases.
    await guard(page.waitForSelector('#snap-detail[data-drawn]', { timeout: 20000 }));
    // The page's own palette (a colour change in app.js must not break the test).
    const snapColours = await page.evaluate(() => {
      const c = window.fraglam.colours;
      return { pvb: c.pvb, glass: c.glass, frag: c.fragFill };
    });
    const snap = {};
    for (const [name, hex] of Object.entries(snapColours)) {
      const [ov, de] = await countColour(page, '#snap-overview, #snap-detail', parseRgb(hex), 6);
      snap[name] = { overview: ov, detail: de };
    }
    for (const name of ['pvb', 'glass', 'frag']) {
      if (snap[name].detail < 200) fail(`snapshot detail: only ${snap[name].detail} px of ${name}`);
      if (snap[name].overview < 50) fail(`snapshot overview: only ${snap[name].overview} px of ${name}`);
    }
    // The slider steps through the job's snapshots.
    const nSnaps = await page.evaluate(() => Number(document.getElementById('snap-slider').max) + 1);
    if (nSnaps < 2) fail(`only ${nSnaps} snapshot(s) to step through`);
    await page.fill('#snap-slider', '0');
    await guard(page.waitForFunction(() => /:0$/.test(document.getElementById('snap-detail').dataset.drawn)));
    const label0 = await page.textContent('#snap-label');
    if (!/u = 0\.00 mm/.test(label0)) fail(`first snapshot label "${label0}"`);
    await page.fill('#snap-slider', String(nSnaps - 1));
    await guard(page.waitForFunction((n) => document.getElementById('snap-detail').dataset.drawn.endsWith(`:${n - 1}`), nSnaps));
    const label = await page.textContent('#snap-label');
    // The slider is tied to a marker on the case's curve, and the views carry a scale bar.
    const marker = await page.evaluate(() => [...document.querySelectorAll('#curve-plots .uplot')].map((r) => r.dataset.marker).filter(Boolean));
    const snapJob = await page.evaluate(() => window.fraglam.state.snapJobId);
    if (marker.length !== 1 || marker[0] !== `${snapJob}:${nSnaps - 1}`) fail(`curve marker ${JSON.stringify(marker)}, expected job ${snapJob} snapshot ${nSnaps - 1}`);
    const scale = await page.evaluate(() => [document.getElementById('snap-detail').dataset.scaleMm, document.getElementById('snap-overview').dataset.scaleMm].map(Number));
    if (!(scale[0] > 0 && scale[1] > scale[0])) fail(`scale bars ${scale} mm (detail, overview)`);
    // The detail window follows the damage: on the case with the most broken bonds at the end,
    // the window (of the chosen width, centred where the page put it) holds as many broken bonds
    // as the best window found here by brute force over every bond's position.
    const best = await page.evaluate(async (ids) => {
      let top = null;
      for (const id of ids) {
        const j = await (await fetch(`/api/jobs/${id}`)).json();
        const s = j.result.snapshots;
        const n = (s[s.length - 1].broken || []).length;
        if (!top || n > top.n) top = { id, n };
      }
      return top;
    }, sweep.cases.map((c) => c.job_id));
    if (!best || best.n === 0) fail('no case has broken bonds at its last snapshot: nothing for the window to follow');
    await page.selectOption('#snap-job', String(best.id));
    await guard(page.waitForFunction((id) => (document.getElementById('snap-detail').dataset.drawn || '').startsWith(`${id}:`), best.id));
    await page.fill('#snap-slider', String(nSnaps - 1));
    await guard(page.waitForFunction((n) => document.getElementById('snap-detail').dataset.drawn.endsWith(`:${n - 1}`), nSnaps));
    const follow = await page.evaluate(() => {
      const st = window.fraglam.state;
      const snaps = st.jobs.get(st.snapJobId).result.snapshots;
      const snap = snaps[st.snapIndex];
      const w = Number(document.getElementById('snap-window').value);
      const xs = (snap.broken || []).map((b) => (b[0] + b[2]) / 2);
      const inWin = (c) => xs.filter((x) => Math.abs(x - c) <= w / 2 + 0.75).length;
      const bestAny = Math.max(...xs.map((x) => xs.filter((y) => y >= x && y <= x + w).length));
      return { centre: st.snapCentreMm, inWindow: inWin(st.snapCentreMm), best: bestAny, broken: xs.length, follow: document.getElementById('snap-follow').checked };
    });
    if (!follow.follow || follow.inWindow < follow.best) fail(`detail window misses the damage: ${JSON.stringify(follow)}`);

    // 6. Ratio plot (offset / aligned, calibrated): one series with both N50, drawn.
    const ratio = await page.evaluate(() => {
      const u = window.fraglam.plots.ratio;
      if (!u) return null;
      return { series: u.series.slice(1).map((s, i) => ({ label: s.label, stroke: typeof s.stroke === 'function' ? s.stroke(u, i + 1) : s.stroke, points: u.data[i + 1].filter((v) => Number.isFinite(v)).length })) };
    });
    if (!ratio || ratio.series.length !== 1 || ratio.series[0].points !== 2) fail(`ratio plot ${JSON.stringify(ratio)}`);
    const ratioRgb = parseRgb(ratio.series[0].stroke);
    if (!ratioRgb) fail(`ratio plot: unparsable stroke ${ratio.series[0].stroke}`);
    ratio.pixels = (await countColour(page, '#ratio-plot canvas', ratioRgb, 24))[0];
    if (ratio.pixels < 30) fail(`ratio plot colour covers only ${ratio.pixels} px`);
    const sub = await page.textContent('#sweep-sub');
    if (!/resolution coarse/.test(sub) || !/to 3 mm/.test(sub) || !/engine /.test(sub)) fail(`sweep subtitle "${sub}" lacks resolution, displacement or engine`);
    // Fig. 7 legend: four distinct colours would be needed for four series; here two, distinct.
    if (mod.series[0].stroke === mod.series[1].stroke) fail('modulus series share a colour');

    // 7. Downloads: metrics CSV through the link, curves by content negotiation, the archive.
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#dl-metrics')]);
    const metricsCsv = fs.readFileSync(await dl.path(), 'utf8');
    const mLines = metricsCsv.trim().split('\n');
    if (!/^job_id,test,/.test(mLines[0]) || !mLines[0].includes('initial_modulus_mpa')) fail(`metrics CSV header "${mLines[0]}"`);
    if (mLines.length !== 5) fail(`metrics CSV has ${mLines.length - 1} rows, expected 4`);
    const curvesHead = await page.evaluate(async (id) => {
      const r = await fetch(`/api/sweeps/${id}/export/curves`, { headers: { Accept: 'text/csv' } });
      return [r.headers.get('content-type'), (await r.text()).split('\n')[0]];
    }, sweep.id);
    if (!/text\/csv/.test(curvesHead[0]) || !curvesHead[1].endsWith('displacement_mm,force_n,strain,stress_mpa')) fail(`curves CSV by Accept: ${curvesHead}`);
    const zipHead = await page.evaluate(async (id) => {
      const r = await fetch(`/api/sweeps/${id}/export/archive`);
      const b = new Uint8Array(await r.arrayBuffer());
      return [r.headers.get('content-type'), String.fromCharCode(b[0], b[1]), b.length];
    }, sweep.id);
    if (zipHead[0] !== 'application/zip' || zipHead[1] !== 'PK') fail(`archive: ${zipHead}`);
    // Plots save as PNG and SVG.
    const [png] = await Promise.all([page.waitForEvent('download'), page.click('#modulus-plot .save-png')]);
    const pngBytes = fs.readFileSync(await png.path());
    if (pngBytes.toString('latin1', 1, 4) !== 'PNG') fail('modulus PNG is not a PNG');
    const [svg] = await Promise.all([page.waitForEvent('download'), page.click('#modulus-plot .save-svg')]);
    const svgText = fs.readFileSync(await svg.path(), 'utf8');
    if ((svgText.match(/<polyline/g) || []).length !== 2 || !svgText.includes('initial modulus [MPa]')) fail('modulus SVG lacks its two series or axis label');

    const shot = path.join(outDir, 'page.png');
    await page.screenshot({ path: shot, fullPage: true });
    await page.locator('#snap-detail').screenshot({ path: path.join(outDir, 'snapshot.png') });

    // The validation loop has its own tab: switching shows it and hides the sweeps.
    await page.click('#tab-validation');
    if (!(await page.isVisible('#validation')) || (await page.isVisible('#panel-sweeps'))) fail('Validation tab does not switch panels');
    // 8. Upload a measurement through the page: a European-locale CSV (semicolons, decimal
    // commas, a units row); first a bad file, whose error must be the API's line and column.
    await page.fill('#v-m-name', 'page upload');
    await page.fill('#v-m-n50', '45');
    await page.selectOption('#v-m-res', 'coarse');
    await page.fill('#v-m-unc', '2');
    await page.setInputFiles('#v-m-file', { name: 'bad.csv', mimeType: 'text/csv', buffer: Buffer.from('displacement_mm;force_n\n0,1;1\n0,2;x\n0,3;3\n') });
    expect422 = true;
    await page.click('#v-m-upload');
    await guard(page.waitForSelector('#v-m-error:not([hidden])', { timeout: 10000 }));
    expect422 = false;
    const upErr = await page.textContent('#v-m-error');
    if (!/line 3, column 2/.test(upErr)) fail(`upload error does not give line and column: "${upErr}"`);
    const good = 'Displacement;Force\nmm;N\n0,1;5,0\n0,2;9,5\n0,3;14,0\n0,4;18,2\n0,5;22,1\n';
    await page.setInputFiles('#v-m-file', { name: 'lab.csv', mimeType: 'text/csv', buffer: Buffer.from(good) });
    await page.click('#v-m-upload');
    await guard(page.waitForFunction(() => /measurement #\d+: 5 points of force_n against displacement_mm/.test(document.getElementById('v-m-result').textContent), null, { timeout: 10000 }));
    // a model from the registry (no effects: the baseline) and a study comparing it
    await page.fill('#v-o-name', 'page baseline');
    await page.click('#v-o-create');
    await guard(page.waitForFunction(() => /model #\d+ created/.test(document.getElementById('v-o-result').textContent), null, { timeout: 10000 }));
    await guard(page.waitForSelector('#v-s-meas input', { timeout: 10000 }));
    await guard(page.waitForSelector('#v-s-models input', { timeout: 10000 }));
    await page.fill('#v-s-name', 'page study');
    await page.check('#v-s-meas input >> nth=0');
    await page.check('#v-s-models input >> nth=0');
    await page.click('#v-s-create');
    await guard(page.waitForFunction(() => /page baseline/.test(document.getElementById('v-body').textContent), null, { timeout: 10000 }));
    // 9. The comparison finishes: the error-per-version plot has a log error axis and its line
    // drawn; the overlay axes carry units.
    await guard(page.waitForFunction(() => window.fraglamValidation && window.fraglamValidation.plots().length >= 2, null, { timeout: 120000 }));
    const vplots = await page.evaluate(() => window.fraglamValidation.plots().map((u) => ({ title: u.root.querySelector('.u-title') && u.root.querySelector('.u-title').textContent, distr: u.scales.y.distr, x: u.axes[0].label, y: u.axes[1].label })));
    const errPlot = vplots.find((p) => /Error per model version/.test(p.title || ''));
    if (!errPlot || errPlot.distr !== 3) fail(`error-per-version plot not on a log axis: ${JSON.stringify(vplots)}`);
    const overlay = vplots.find((p) => /model vs measurement/.test(p.title || ''));
    if (!overlay || overlay.x !== 'displacement [mm]' || overlay.y !== 'force [N]') fail(`overlay axes ${JSON.stringify(overlay)}`);
    const errPx = (await countColour(page, '#v-body .v-plot:first-child canvas', [0x1f, 0x77, 0xb4], 24))[0];
    // one version so far: one ring marker (about 15 px of the exact colour after antialiasing)
    if (errPx < 8) fail(`error-per-version plot: model error colour covers only ${errPx} px`);
    // 10. A diagnosis from the page (one effect, one input, coarse search): the verdict kind,
    // effects and inputs in separate tables, significance against the best alternative.
    await page.fill('#v-d-candidates', 'edge_debond');
    await page.fill('#v-d-inputs', 'interlayer_mm');
    await page.fill('#v-d-grid', '3');
    await page.fill('#v-d-seeds', '1');
    await page.click('#v-diagnose');
    await guard(page.waitForSelector('#v-verdict-kind', { timeout: 240000 }));
    const diag = await page.evaluate(() => {
      const box = document.querySelector('.v-diag-box');
      return { text: box.textContent, heads: [...box.querySelectorAll('h4')].map((h) => h.textContent), cols: [...box.querySelectorAll('th')].map((t) => t.textContent), kind: document.getElementById('v-verdict-kind').textContent };
    });
    if (!diag.heads.includes('Effects') || !diag.heads.some((h) => /^Inputs/.test(h))) fail(`diagnosis tables ${JSON.stringify(diag.heads)}`);
    if (!diag.cols.includes('significant vs best alternative') || !diag.cols.includes('significant vs baseline')) fail(`diagnosis columns ${JSON.stringify(diag.cols)}`);
    if (!/edge_debond/.test(diag.text) || !/interlayer_mm/.test(diag.text)) fail(`diagnosis lacks its candidates: ${diag.text.slice(0, 300)}`);
    if (!/95 %|not identifiable|\[/.test(diag.text)) fail(`diagnosis shows no interval: ${diag.text.slice(0, 300)}`);
    // 11. A new version from the page: a second model (with an effect from the registry),
    // picked for the study's next version and compared
    await page.fill('#v-o-name', 'page edge');
    await page.selectOption('#v-o-pick', 'edge_debond');
    await page.click('#v-o-add');
    await page.click('#v-o-create');
    await guard(page.waitForFunction(() => /model #2 created/.test(document.getElementById('v-o-result').textContent), null, { timeout: 10000 }));
    await guard(page.waitForFunction(() => [...document.querySelectorAll('#v-version-model option')].some((o) => o.value === '2'), null, { timeout: 10000 }));
    await page.selectOption('#v-version-model', '2');
    const nVersions = await page.evaluate(() => document.querySelectorAll('#v-body .v-table')[0].querySelectorAll('tr').length - 1);
    await page.click('#v-version-add');
    await guard(page.waitForFunction((n) => document.querySelectorAll('#v-body .v-table')[0].querySelectorAll('tr').length - 1 === n + 1, nVersions, { timeout: 20000 }));
    await page.screenshot({ path: path.join(outDir, 'validation.png'), fullPage: true });
    await page.click('#tab-sweeps');
    if (!(await page.isVisible('#curve-plots'))) fail('Sweeps tab does not come back');

    if (problems.length) fail(`browser reported:\n  ${problems.join('\n  ')}`);
    console.log(JSON.stringify({ ok: true, sweep_ms: sweepMs, error_shown: errText, curves: curveInfo, modulus: mod, snapshot: snap, snapshots: nSnaps, snap_label: label, screenshot: shot }));
  } finally {
    await page.screenshot({ path: path.join(outDir, 'last.png'), fullPage: true }).catch(() => {});
    await ctx.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }
}

main().catch((e) => {
  console.error(`browser test failed: ${e.message}`);
  process.exit(1);
});
