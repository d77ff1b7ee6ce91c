// The 3-D view (view.html) in a real headless Chromium (Debian's, driven by
// playwright-core). `cargo xtask test` writes the runs first and sets:
//   GM_RUNS       folder of `cargo xtask simulate`'s default runs
//   GM_ARTIFACTS  folder for the screenshots and the frame-time figures
//   GM_BROWSER    the Chromium binary (default /usr/bin/chromium)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

const RUNS = process.env.GM_RUNS;
const ART = process.env.GM_ARTIFACTS || path.join(RUNS || '.', 'artifacts');
const BROWSER = process.env.GM_BROWSER || '/usr/bin/chromium';
if (!RUNS) throw new Error('GM_RUNS is not set (run these tests by `cargo xtask test`)');
fs.mkdirSync(ART, { recursive: true });

let browser;
before(async () => {
  browser = await chromium.launch({
    executablePath: BROWSER,
    args: ['--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-extensions'],
  });
});
after(async () => { if (browser) await browser.close(); });

// A page opened from file://, with every console error, page error and
// request other than the page itself recorded.
async function open(file, hash = '') {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  const url = pathToFileURL(file).href;
  const seen = { errors: [], requests: [] };
  page.on('console', (m) => { if (m.type() === 'error') seen.errors.push(m.text()); });
  page.on('pageerror', (e) => seen.errors.push(String(e)));
  page.on('request', (r) => { if (r.url().split('#')[0] !== url) seen.requests.push(r.url()); });
  await page.goto(url + hash);
  await page.waitForFunction(() => window.gastricMill && window.gastricMill.ready);
  return { page, seen };
}

// trajectory.csv's cusps, and their linear interpolation between rows.
function trajectory(run) {
  const lines = fs.readFileSync(path.join(RUNS, run, 'trajectory.csv'), 'utf8').trim().split('\n');
  const head = lines[0].split(',');
  const cols = ['t', 'medial_y', 'medial_z', 'lateral_x', 'lateral_y', 'lateral_z'].map((c) => head.indexOf(c));
  const rows = lines.slice(1).map((l) => { const f = l.split(','); return cols.map((i) => Number(f[i])); });
  const at = (t) => {
    let lo = 0, hi = rows.length - 1;
    while (hi - lo > 1) { const m = (lo + hi) >> 1; if (rows[m][0] <= t) lo = m; else hi = m; }
    const a = rows[lo], b = rows[hi];
    const w = b[0] > a[0] ? Math.min(1, Math.max(0, (t - a[0]) / (b[0] - a[0]))) : 0;
    return a.map((v, k) => v + (b[k] - v) * w);
  };
  return { rows, at };
}

const page1 = path.join(RUNS, 'proctolin', 'view.html');
const pair = path.join(RUNS, 'compare-spontaneous-proctolin.html');

test('the view loads from file:// with no console error and no request', async () => {
  const { page, seen } = await open(page1);
  await page.evaluate(() => { window.gastricMill.play(); });
  await page.waitForTimeout(500);
  assert.deepEqual(seen.errors, []);
  assert.deepEqual(seen.requests, []);
  assert.deepEqual(await page.evaluate(() => window.gastricMill.runs), ['proctolin']);
  await page.close();
});

test('play advances the displayed time; space and the arrows control it', async () => {
  const { page, seen } = await open(page1);
  const t0 = await page.evaluate(() => window.gastricMill.setTime(1));
  assert.equal(t0, 1);
  await page.evaluate(() => window.gastricMill.play());
  await page.waitForTimeout(1000);
  const t1 = await page.evaluate(() => window.gastricMill.time());
  const shown = await page.locator('#gm-time').textContent();
  assert.ok(t1 > 1.3, `time after 1 s of play: ${t1}`);
  assert.match(shown, /^t = \d+\.\d{3} s$/);
  assert.ok(Math.abs(Number(shown.slice(4, -2)) - t1) < 0.5, `${shown} against ${t1}`);
  await page.keyboard.press('Space');
  assert.equal(await page.evaluate(() => window.gastricMill.playing()), false);
  const paused = await page.evaluate(() => window.gastricMill.time());
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.gastricMill.time()), paused);
  await page.evaluate(() => window.gastricMill.setTime(10));
  await page.keyboard.press('ArrowRight');
  const step = await page.evaluate(() => window.gastricMill.time());
  const frames = await page.evaluate(() => window.gastricMill.frameTimes(0));
  const next = frames.find((t) => t > 10 + 1e-12);
  assert.equal(step, next);
  await page.keyboard.press('Space');
  assert.equal(await page.evaluate(() => window.gastricMill.playing()), true);
  assert.deepEqual(seen.errors, []);
  await page.close();
});

test('scrubbing to t shows the cusps of trajectory.csv at t within 1 um', async () => {
  const traj = trajectory('proctolin');
  const { page, seen } = await open(page1);
  const frames = await page.evaluate(() => window.gastricMill.frameTimes(0));
  assert.equal(frames.length, traj.rows.length, 'one frame per trajectory row (10 ms)');
  // Row times, times between rows, and the ends.
  const times = [0, 0.005, 5, 7.777, 12.3456, 24.0051, 31.999, 43.715, 49.99, 50];
  let worst = 0;
  for (const t of times) {
    // Through the scrubber itself, as a user drags it.
    const got = await page.evaluate((t) => {
      const s = document.getElementById('gm-scrub');
      s.value = String(t);
      s.dispatchEvent(new Event('input'));
      return { t: window.gastricMill.time(), c: window.gastricMill.cusps(0) };
    }, t);
    assert.ok(Math.abs(got.t - t) < 1e-9, `scrubbed to ${t}, shows ${got.t}`);
    const want = traj.at(t);
    const page_ = [got.c.medial[1], got.c.medial[2], got.c.left[0], got.c.left[1], got.c.left[2]];
    page_.forEach((v, k) => { worst = Math.max(worst, Math.abs(v - want[k + 1])); });
    // The right cusp is the mirror image of the left.
    assert.deepEqual(got.c.right, [-got.c.left[0], got.c.left[1], got.c.left[2]]);
  }
  assert.ok(worst < 1e-3, `largest cusp difference ${worst} mm`);
  fs.writeFileSync(path.join(ART, 'scrub-cusp-error.txt'), `largest |page - trajectory.csv| over ${times.length} times: ${worst} mm\n`);
  assert.deepEqual(seen.errors, []);
  await page.close();
});

test('the side-by-side page keeps its runs in lockstep', async () => {
  const { page, seen } = await open(pair);
  assert.deepEqual(await page.evaluate(() => window.gastricMill.runs), ['spontaneous', 'proctolin']);
  await page.evaluate(() => { window.gastricMill.setTime(3); window.gastricMill.setSpeed(4); window.gastricMill.play(); });
  for (let k = 0; k < 5; k++) {
    await page.waitForTimeout(250);
    const [t, shown] = await page.evaluate(() => [window.gastricMill.time(), window.gastricMill.times()]);
    assert.ok(t > 3, `time ${t}`);
    // Both show the clock's time of the last frame drawn, which is one.
    assert.equal(shown.length, 2);
    assert.equal(shown[0], shown[1], `runs at ${shown}`);
  }
  await page.evaluate(() => window.gastricMill.pause());
  const t = await page.evaluate(() => window.gastricMill.setTime(20.005));
  const [shown, a, b] = await page.evaluate(() => [window.gastricMill.times(), window.gastricMill.cusps(0), window.gastricMill.cusps(1)]);
  assert.deepEqual(shown, [t, t]);
  const ta = trajectory('spontaneous').at(t), tb = trajectory('proctolin').at(t);
  assert.ok(Math.abs(a.medial[1] - ta[1]) < 1e-3 && Math.abs(b.medial[1] - tb[1]) < 1e-3);
  assert.deepEqual(seen.errors, []);
  assert.deepEqual(seen.requests, []);
  await page.close();
});

test('the default camera shows the teeth: nothing covers the medial tooth, as in the oblique view it did', async () => {
  const { page, seen } = await open(page1);
  const cam = await page.evaluate(() => window.gastricMill.camera());
  assert.deepEqual([Math.round(cam.az), Math.round(cam.el)], [-90, 0], `opens frontal, not ${JSON.stringify(cam)}`);
  // The share of 50 times across the run at which a nearer muscle, tissue
  // or ossicle is drawn over the medial tooth's centre.
  const covered = async () => page.evaluate(() => {
    let n = 0; const by = new Set();
    for (let k = 0; k < 50; k++) {
      const c = window.gastricMill.covering(0, 'medial', k);
      if (c.length) n++;
      c.forEach((x) => by.add(x));
    }
    return [n / 50, [...by]];
  });
  const [front, frontBy] = await covered();
  await page.evaluate(() => { window.gastricMill.view('oblique'); });
  const [oblique, obliqueBy] = await covered();
  fs.writeFileSync(path.join(ART, 'medial-tooth-covered.txt'),
    `medial tooth covered: frontal (default) ${front} ${JSON.stringify(frontBy)}; oblique ${oblique} ${JSON.stringify(obliqueBy)}\n`);
  assert.equal(front, 0, `the default view covers the medial tooth at ${front} of the times, by ${frontBy}`);
  assert.ok(oblique > 0.5, `the oblique view's cover (${oblique}) is what this test can see`);
  assert.deepEqual(seen.errors, []);
  await page.close();
});

test('the mill fills its scene in every view, inside the canvas', async () => {
  const { page, seen } = await open(page1);
  for (const view of ['frontal', 'dorsal', 'lateral', 'oblique']) {
    const e = await page.evaluate((v) => { window.gastricMill.view(v); window.gastricMill.setTime(5); return window.gastricMill.extentOnScreen(0); }, view);
    assert.ok(e.x0 >= 0 && e.x1 <= e.W && e.y0 >= e.top - 1e-6 && e.y1 <= e.H - e.bottom + 1e-6, `${view}: ${JSON.stringify(e)}`);
    const fill = Math.max((e.x1 - e.x0) / e.W, (e.y1 - e.y0) / (e.H - e.top - e.bottom));
    assert.ok(fill > 0.9, `${view}: the mill fills ${fill} of its scene`);
  }
  assert.deepEqual(seen.errors, []);
  await page.close();
});

test('a pair page colours both runs on one scale; labels switch on', async () => {
  const single = [];
  for (const run of ['spontaneous', 'proctolin']) {
    const { page } = await open(path.join(RUNS, run, 'view.html'));
    single.push(await page.evaluate(() => window.gastricMill.scales()));
    await page.close();
  }
  assert.notDeepEqual(single[0], single[1], 'the two runs have scales of their own');
  const { page, seen } = await open(pair);
  const both = await page.evaluate(() => window.gastricMill.scales());
  assert.deepEqual(both, {
    maxTension: Math.max(single[0].maxTension, single[1].maxTension),
    maxActivation: Math.max(single[0].maxActivation, single[1].maxActivation),
  });
  // Each label set draws on the scene (pixels change), and off again restores it.
  const changed = () => page.evaluate(() => {
    const c = document.querySelector('canvas.scene');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    if (!window.plainScene) { window.plainScene = d; return 0; }
    let n = 0;
    for (let i = 0; i < d.length; i++) if (d[i] !== window.plainScene[i]) n++;
    return n;
  });
  await page.evaluate(() => window.gastricMill.setTime(5));
  await changed();
  for (const k of ['muscles', 'ossicles', 'teeth']) {
    await page.evaluate((k) => window.gastricMill.setLabels({ [k]: true }), k);
    const n = await changed();
    assert.ok(n > 200, `labels of the ${k}: ${n} values changed`);
    await page.evaluate((k) => window.gastricMill.setLabels({ [k]: false }), k);
    assert.equal(await changed(), 0, `labels of the ${k} switched off`);
  }
  assert.deepEqual(seen.errors, []);
  await page.close();
});

test('a screenshot at t = 5 s is not blank (kept as an artefact)', async () => {
  for (const [file, name] of [[page1, 'view-proctolin-t5.png'], [pair, 'view-pair-t5.png']]) {
    const { page, seen } = await open(file);
    await page.evaluate(() => window.gastricMill.setTime(5));
    await page.screenshot({ path: path.join(ART, name), fullPage: true });
    // The scene canvases: how much is drawn, in how many colours.
    const ink = await page.evaluate(() => Array.from(document.querySelectorAll('canvas.scene')).map((c) => {
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let drawn = 0; const colours = new Set();
      for (let i = 0; i < d.length; i += 4) {
        if (d[i] < 245 || d[i + 1] < 245 || d[i + 2] < 245) drawn++;
        colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
      }
      return { share: drawn / (d.length / 4), colours: colours.size };
    }));
    for (const k of ink) {
      assert.ok(k.share > 0.03, `only ${(100 * k.share).toFixed(2)} % of the scene is drawn`);
      assert.ok(k.colours > 50, `${k.colours} colours`);
    }
    assert.ok(fs.statSync(path.join(ART, name)).size > 20000);
    assert.deepEqual(seen.errors, []);
    await page.close();
  }
});

test('frame time while playing (measured and reported, not asserted)', async () => {
  const { page, seen } = await open(pair);
  await page.evaluate(() => { window.gastricMill.setTime(0); window.gastricMill.resetStats(); window.gastricMill.play(); });
  await page.waitForTimeout(3000);
  const s = await page.evaluate(() => { window.gastricMill.pause(); return window.gastricMill.stats(); });
  assert.ok(s.drawMs.n > 10, `only ${s.drawMs.n} frames drawn in 3 s`);
  const line = `frame time (two runs, ${JSON.stringify(s.pixels)} px scenes): draw mean ${s.drawMs.mean.toFixed(2)} ms, `
    + `p95 ${s.drawMs.p95.toFixed(2)} ms, max ${s.drawMs.max.toFixed(2)} ms; frame interval mean `
    + `${s.intervalMs.mean.toFixed(2)} ms, p95 ${s.intervalMs.p95.toFixed(2)} ms (${s.drawMs.n} frames)`;
  fs.writeFileSync(path.join(ART, 'frame-time.json'), JSON.stringify(s, null, 2));
  console.log(line);
  assert.deepEqual(seen.errors, []);
  await page.close();
});
