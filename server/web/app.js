// The shapedb search page: upload or pick a mesh, see its best matches as thumbnails, find
// similar ones, browse by class, and view a mesh's distinction heat map with the features a
// match paired. Talks to the server's JSON API only (/api/...).
const $ = (id) => document.getElementById(id);
let lastQuery = null;  // {kind: 'upload', file, text} or {kind: 'stored', id, name}
let viewerModule = null;  // viewer.js once loaded
const PAGE = 24;  // thumbnails per page of the collection or of a class
let browsing = null;  // {cls (null: the whole collection), after: the last id shown}

async function api(path, options) {
  const response = await fetch(path, options);
  const body = await response.json().catch(() => ({}));
  if (!response.ok) {
    const error = body.error || { code: String(response.status), message: response.statusText };
    throw new Error(`${error.code}: ${error.message}`);
  }
  return body;
}

function showError(error) {
  $('error').hidden = false;
  $('error').textContent = String(error.message || error);
}
function clearError() { $('error').hidden = true; }

// Whole-object thumbnails, or with the icons box ticked the most distinctive region.
function thumbnailUrl(id) {
  return $('icons').checked ? `/api/meshes/${id}/thumbnail?view=icon` : `/api/meshes/${id}/thumbnail`;
}

function card(mesh, extra, expectedClass) {
  const div = document.createElement('div');
  div.className = 'card';
  if (expectedClass) div.classList.add(mesh.class === expectedClass ? 'same' : 'other');
  div.dataset.id = mesh.id;
  div.dataset.name = mesh.name;
  const img = document.createElement('img');
  img.loading = 'lazy';
  img.alt = mesh.name;
  img.src = thumbnailUrl(mesh.id);
  // A mesh without distinction yet has no icon: fall back to its whole view.
  img.onerror = () => { if (!img.src.endsWith('/thumbnail')) img.src = `/api/meshes/${mesh.id}/thumbnail`; };
  const name = document.createElement('div');
  name.className = 'name';
  name.textContent = mesh.name;
  const cls = document.createElement('div');
  cls.textContent = mesh.class ?? 'unclassified';
  div.append(img, name, cls);
  if (extra) {
    const info = document.createElement('div');
    info.textContent = extra;
    div.append(info);
  }
  const similar = document.createElement('button');
  similar.textContent = 'find similar';
  similar.className = 'similar';
  similar.onclick = () => queryStored(mesh.id, mesh.name);
  div.append(similar);
  return div;
}

function showResults(result, title, expectedClass) {
  const grid = $('results');
  grid.replaceChildren();
  // Ranked by score: the cost plus the price of each correspondence missing.
  result.matches.forEach((m) => {
    const c = card(m, `#${m.rank} score ${m.score.toPrecision(4)} · cost ${m.cost.toPrecision(4)} · ` +
      `${m.matched} matched`, expectedClass);
    const view = document.createElement('button');
    view.textContent = 'view';
    view.className = 'view-match';
    view.onclick = () => openViewer(m);
    c.append(view);
    grid.append(c);
  });
  $('results-title').textContent = title;
  $('results-section').hidden = false;
}

// A new query closes the viewer of the previous one.
function resetViewer() {
  $('viewer').hidden = true;
  delete $('viewer').dataset.ready;
  delete $('viewer').dataset.features;
  if (viewerModule) {
    viewerModule.clear($('view-query'));
    viewerModule.clear($('view-target'));
  }
  $('caption-query').textContent = '';
  $('caption-target').textContent = '';
}

async function queryUpload(file) {
  clearError();
  resetViewer();
  const text = await file.arrayBuffer();
  lastQuery = { kind: 'upload', file, bytes: text };
  const form = new FormData();
  form.append('mesh', file, file.name);
  $('query-info').hidden = false;
  $('query-info').textContent = `Searching with ${file.name}…`;
  try {
    // The matched feature pairs too: the viewer draws them.
    const r = await api('/api/query?top=12&pairs=1', { method: 'POST', body: form });
    const votes = r.classes.slice(0, 3).map((v) => `${v.class} ${(100 * v.score).toFixed(0)}%`).join(', ');
    const q = r.query;
    $('query-info').textContent =
      `Query: ${file.name} (${r.input.vertices} vertices) — predicted class ${r.class} (${votes}); ` +
      `${q.targets} targets, ${q.searched} searched in ${(1000 * q.seconds).toFixed(0)} ms`;
    showResults(q, `Best matches for ${file.name}`, r.class);
  } catch (e) {
    $('query-info').hidden = true;
    showError(e);
  }
}

async function queryStored(id, name) {
  clearError();
  resetViewer();
  lastQuery = { kind: 'stored', id, name };
  try {
    const r = await api(`/api/query?top=12&pairs=1&id=${encodeURIComponent(id)}`);
    $('query-info').hidden = false;
    $('query-info').textContent = `Query: ${r.input.name} (${r.input.class ?? 'unclassified'}); ` +
      `${r.targets} targets, ${r.searched} searched in ${(1000 * r.seconds).toFixed(0)} ms`;
    showResults(r, `Most similar to ${r.input.name}`, r.input.class);
  } catch (e) {
    showError(e);
  }
}

// A page of the collection (cls null) or of a class and the classes below it; `more` appends
// the next page.
async function browse(cls, more = false) {
  clearError();
  try {
    const after = more && browsing ? `&after=${browsing.after}` : '';
    const filter = cls === null ? '' : `&class=${encodeURIComponent(cls)}`;
    const meshes = await api(`/api/meshes?limit=${PAGE}${after}${filter}`);
    const grid = $('browse');
    if (more) grid.append(...meshes.map((m) => card(m)));
    else grid.replaceChildren(...meshes.map((m) => card(m)));
    browsing = { cls, after: meshes.length ? meshes[meshes.length - 1].id : (browsing?.after ?? 0) };
    const shown = grid.children.length;
    $('browse-title').textContent = cls === null ? `The collection (${shown} shown)` : `Class ${cls} (${shown} shown)`;
    $('more').hidden = meshes.length < PAGE;
    $('browse-section').hidden = false;
  } catch (e) {
    showError(e);
  }
}

// The classes as a tree, parents above their children, each with the meshes of its subtree.
function classTree(classes) {
  const children = new Map();
  for (const c of classes) {
    const key = c.parent ?? '';
    if (!children.has(key)) children.set(key, []);
    children.get(key).push(c);
  }
  const total = new Map();
  const count = (c) => {
    if (!total.has(c.name)) total.set(c.name, c.member_count + (children.get(c.name) ?? []).reduce((n, k) => n + count(k), 0));
    return total.get(c.name);
  };
  const items = [];
  const walk = (c, depth) => {
    if (count(c) === 0) return;
    const li = document.createElement('li');
    if (depth > 0) li.className = 'child';
    li.style.paddingLeft = `${depth}em`;
    const b = document.createElement('button');
    b.textContent = `${c.name} (${count(c)})`;
    b.onclick = () => browse(c.name);
    li.append(b);
    items.push(li);
    for (const k of children.get(c.name) ?? []) walk(k, depth + 1);
  };
  for (const root of children.get('') ?? []) walk(root, 0);
  return items;
}

async function openViewer(match) {
  $('viewer').hidden = false;
  let viewer;
  try {
    viewer = viewerModule = await import('./viewer.js');
  } catch (e) {
    showError(new Error('the 3D viewer needs three.js bundled at build time (npm ci, then build): ' + e.message));
    return;
  }
  const queryPoints = match.pairs.map((p) => p.query_position);
  const targetPoints = match.pairs.map((p) => p.target_position);
  $('caption-target').textContent = `${match.name} (${match.class ?? 'unclassified'}): distinction heat map`;
  if (lastQuery.kind === 'stored') {
    $('caption-query').textContent = `${lastQuery.name}: distinction heat map`;
    await viewer.showStored($('view-query'), lastQuery.id, queryPoints);
  } else {
    // Coloured by its predicted distinction, as the stored match is by its own.
    let scores = null;
    try {
      const form = new FormData();
      form.append('mesh', lastQuery.file, lastQuery.file.name);
      scores = (await api('/api/distinction', { method: 'POST', body: form })).vertex_scores;
    } catch (e) {
      showError(e);
    }
    $('caption-query').textContent = `${lastQuery.file.name} (uploaded): predicted distinction`;
    await viewer.showUpload($('view-query'), lastQuery.file.name, lastQuery.bytes, queryPoints, scores);
  }
  await viewer.showStored($('view-target'), match.id, targetPoints);
  // How many matched features the viewer marks (the query asked for the pairs).
  $('viewer').dataset.features = String(queryPoints.length);
  $('viewer').dataset.ready = 'true';
  $('viewer').scrollIntoView();
}

async function init() {
  try {
    const s = await api('/api/status');
    $('status').textContent = `${s.meshes} meshes, ${s.classes} classes · distinction ` +
      (s.distinction.generation ? (s.distinction.maintained ? 'maintained' : 'exact') : 'not built') +
      (s.read_only ? ' · read-only' : '');
    const classes = await api('/api/classes');
    $('classes').replaceChildren(...classTree(classes));
    // The page opens on the collection itself.
    await browse(null);
  } catch (e) {
    showError(e);
  }
  $('show-all').onclick = () => browse(null);
  $('more').onclick = () => browse(browsing ? browsing.cls : null, true);
  $('by-ref').addEventListener('submit', (e) => {
    e.preventDefault();
    const ref = $('ref').value.trim();
    if (ref) queryStored(ref, ref);
  });
  const drop = $('drop');
  drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    if (e.dataTransfer.files.length) queryUpload(e.dataTransfer.files[0]);
  });
  $('icons').addEventListener('change', () => {
    for (const card of document.querySelectorAll('.card')) card.querySelector('img').src = thumbnailUrl(card.dataset.id);
  });
  $('file').addEventListener('change', (e) => { if (e.target.files.length) queryUpload(e.target.files[0]); });
  $('close-viewer').onclick = () => { $('viewer').hidden = true; };
}

init();
