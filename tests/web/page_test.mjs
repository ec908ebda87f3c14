// The web search page of `shapedb serve` in headless Chromium (puppeteer-core, Debian's
// chromium): the page opens on the collection (paged) and the class tree; upload a copy of a
// stored mesh, see a ranked grid whose first result is that mesh with the frames' legend, open
// the viewer (the upload coloured by its predicted distinction), save a screenshot; a query by
// a stored mesh's name resets the viewer; "find similar", browsing, icons; a whole error
// message; and the layout at phone width.
//
//   node tests/web/page_test.mjs SHAPEDB_BINARY WORK_DIR
//
// Exit 0 passed, 1 failed, 77 skipped (no puppeteer-core or no chromium).
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const [shapedb, work] = process.argv.slice(2);
const chromium = ['/usr/bin/chromium', '/usr/bin/chromium-browser'].find((p) => fs.existsSync(p));
let puppeteer;
try {
  puppeteer = (await import('puppeteer-core')).default;
} catch {
  console.log('SKIP: puppeteer-core is not installed (npm ci)');
  process.exit(77);
}
if (!chromium) {
  console.log('SKIP: chromium is not installed');
  process.exit(77);
}

function fail(message) {
  console.error('FAIL: ' + message);
  process.exitCode = 1;
  throw new Error(message);
}

fs.rmSync(work, { recursive: true, force: true });
fs.mkdirSync(work, { recursive: true });
// A small classified database of the project's own procedural shapes.
execFileSync(shapedb, ['demo', '--out', path.join(work, 'demo'), '--per-class', '3', '--points', '32'],
             { stdio: ['ignore', 'ignore', 'inherit'] });
const db = path.join(work, 'demo', 'db');
const stored = JSON.parse(execFileSync(shapedb, ['--db', db, 'list', '--json']).toString());
const target = stored[4];
const copy = path.join(work, `copy-of-${target.name}.off`);
execFileSync(shapedb, ['--db', db, 'export', String(target.id), copy]);

const server = spawn(shapedb, ['--db', db, 'serve', '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
const url = await new Promise((resolve, reject) => {
  let out = '';
  const timer = setTimeout(() => reject(new Error('the server did not start')), 60000);
  server.stdout.on('data', (chunk) => {
    out += chunk;
    const m = out.match(/on (http:\/\/127\.0\.0\.1:\d+\/)/);
    if (m) { clearTimeout(timer); resolve(m[1]); }
  });
  server.on('exit', (code) => reject(new Error('the server exited with ' + code)));
});

const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ['--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader', '--window-size=1280,1000'],
});
const errors = [];
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 1000 });
  page.on('pageerror', (e) => errors.push(String(e)));
  // The one request meant to fail (an unknown mesh's name) is not a page error.
  const meant = (u) => (u || '').includes('no-such-mesh');
  page.on('console', (m) => { if (m.type() === 'error' && !meant(m.location()?.url)) errors.push(m.text()); });
  page.on('response', (r) => { if (r.status() >= 400 && !meant(r.url())) errors.push(`HTTP ${r.status()} for ${r.url()}`); });
  const distinctionAnswers = [];
  page.on('response', (r) => { if (r.url().endsWith('/api/distinction')) distinctionAnswers.push(r.status()); });
  await page.goto(url, { waitUntil: 'networkidle0' });
  await page.waitForSelector('#classes li button', { timeout: 30000 });
  const status = await page.$eval('#status', (e) => e.textContent);
  if (!status.includes(`${stored.length} meshes`)) fail(`status line '${status}'`);
  // It opens on the collection, a page of 24 thumbnails, and "more" pages on to the end.
  await page.waitForSelector('#browse .card', { timeout: 30000 });
  const landing = await page.$$eval('#browse .card', (l) => l.length);
  if (landing !== Math.min(24, stored.length)) fail(`the landing page shows ${landing} meshes`);
  if (await page.$eval('#browse-title', (e) => !e.textContent.includes('collection'))) fail('no collection title');
  if (!(await page.$eval('#more', (e) => e.hidden))) {
    await page.click('#more');
    await page.waitForFunction(() => document.querySelector('#more').hidden, { timeout: 30000 });
  }
  // The class browser shows parent classes with their children below them.
  const children = await page.$$eval('#classes li.child', (l) => l.length);
  if (children === 0) fail('the class browser shows no child classes under parents');

  // Upload a copy of a stored mesh: it is the first result, and the class is predicted.
  const input = await page.$('#file');
  await input.uploadFile(copy);
  await page.waitForSelector('#results .card', { timeout: 60000 });
  const first = await page.$eval('#results .card', (e) => e.dataset.name);
  if (first !== target.name) fail(`first result '${first}', expected '${target.name}'`);
  const info = await page.$eval('#query-info', (e) => e.textContent);
  if (!info.includes(`predicted class ${target.class}`)) fail(`query line '${info}'`);
  const cards = await page.$$eval('#results .card', (l) => l.length);
  if (cards < 5) fail(`only ${cards} results`);
  if (await page.$eval('#legend', (e) => e.offsetParent === null)) fail('the frames have no legend');
  // Thumbnails are the server's PNGs and load.
  await page.waitForFunction(() => [...document.querySelectorAll('#results img')].every((i) => i.complete && i.naturalWidth > 0),
                             { timeout: 60000 });

  // The viewer: the uploaded query and the first match side by side, with matched features.
  await page.click('#results .card .view-match');
  await page.waitForSelector('#viewer[data-ready="true"]', { timeout: 60000 });
  const canvases = await page.$$eval('#viewer canvas', (l) => l.length);
  if (canvases !== 2) fail(`${canvases} viewer canvases`);
  // The matched features show: the page asks for the pairs (pairs=1) and marks each.
  const features = await page.$eval('#viewer', (e) => Number(e.dataset.features));
  if (!(features > 0)) fail(`the viewer marks ${features} matched features`);
  // The uploaded query is coloured by its predicted distinction.
  if (!distinctionAnswers.includes(200)) fail(`the predicted distinction of the upload: ${distinctionAnswers}`);
  const caption = await page.$eval('#caption-query', (e) => e.textContent);
  if (!caption.includes('predicted distinction')) fail(`query caption '${caption}'`);
  await new Promise((r) => setTimeout(r, 500));
  await page.screenshot({ path: path.join(work, 'page.png'), fullPage: true });

  // A stored mesh by its name: a new query, and the viewer of the last one is reset.
  await page.type('#ref', target.name);
  await page.click('#by-ref button');
  await page.waitForFunction((n) => document.querySelector('#results-title').textContent.includes(`Most similar to ${n}`),
                             { timeout: 60000 }, target.name);
  if (!(await page.$eval('#viewer', (e) => e.hidden && !e.dataset.ready))) fail('the viewer kept the previous query');

  // Find similar on the second result, then browse a class.
  const second = await page.$$eval('#results .card', (l) => l[1].dataset.name);
  await page.evaluate(() => document.querySelectorAll('#results .card .similar')[1].click());
  await page.waitForFunction((n) => document.querySelector('#results-title').textContent.includes(n), { timeout: 60000 }, second);
  await page.click('#classes li button');
  await page.waitForSelector('#browse .card', { timeout: 30000 });
  // The icons box: every card shows its most distinctive region, and the icons load.
  await page.click('#icons');
  await page.waitForFunction(() => [...document.querySelectorAll('.card img')].every(
    (i) => i.src.includes('view=icon') && i.complete && i.naturalWidth > 0), { timeout: 60000 });
  await page.screenshot({ path: path.join(work, 'icons.png'), fullPage: true });

  // An error is shown whole, however long.
  const missing = 'no-such-mesh-' + 'x'.repeat(120);
  await page.$eval('#ref', (e) => { e.value = ''; });
  await page.type('#ref', missing);
  await page.click('#by-ref button');
  await page.waitForSelector('#error:not([hidden])', { timeout: 30000 });
  const shown = await page.$eval('#error', (e) => ({ text: e.textContent, cut: e.scrollWidth > e.clientWidth + 1 }));
  if (!shown.text.includes(missing) || !shown.text.startsWith('NotFound')) fail(`error '${shown.text}'`);
  if (shown.cut) fail('the error message is cut');

  // Phone width: no sideways scrolling, the side bar above the results, errors still whole.
  await page.setViewport({ width: 420, height: 900 });
  await new Promise((r) => setTimeout(r, 300));
  const layout = await page.evaluate(() => ({
    overflow: document.documentElement.scrollWidth - window.innerWidth,
    aside: document.querySelector('aside').getBoundingClientRect().bottom,
    content: document.querySelector('#content').getBoundingClientRect().top,
    cut: document.querySelector('#error').scrollWidth > document.querySelector('#error').clientWidth + 1,
  }));
  if (layout.overflow > 1) fail(`at 420 px the page scrolls sideways by ${layout.overflow} px`);
  if (layout.aside > layout.content + 1) fail('at 420 px the side bar is not above the results');
  if (layout.cut) fail('at 420 px the error message is cut');
  await page.screenshot({ path: path.join(work, 'phone.png'), fullPage: true });
  if (errors.length) fail('page errors: ' + errors.join('; '));
  console.log(`PASS: ${url}, first result ${first}, screenshot ${path.join(work, 'page.png')}`);
} catch (e) {
  if (!process.exitCode) {
    console.error('FAIL: ' + e.message + (errors.length ? ' (page errors: ' + errors.join('; ') + ')' : ''));
    process.exitCode = 1;
  }
} finally {
  await browser.close();
  server.kill('SIGTERM');
}
