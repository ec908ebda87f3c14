// The shapedb search page: upload or pick a mesh, see its best matches as thumbnails, find
// similar ones, browse by class, and view a mesh's distinction heat map with the features a
// match paired. Talks to the server's JSON API only (/api/...).
const $ = (id) => document.getElementById(id);
let lastQuery = null;  // {kind: 'upload', file, text} or {kind: 'stored', id, name}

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

async function queryUpload(file) {
  clearError();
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

async function browse(cls) {
  clearError();
  try {
    const meshes = await api(`/api/meshes?class=${encodeURIComponent(cls)}`);
    const grid = $('browse');
    grid.replaceChildren(...meshes.map((m) => card(m)));
    $('browse-title').textContent = `Class ${cls} (${meshes.length})`;
    $('browse-section').hidden = false;
  } catch (e) {
    showError(e);
  }
}

async function openViewer(match) {
  $('viewer').hidden = false;
  let viewer;
  try {
    viewer = await import('./viewer.js');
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
    $('caption-query').textContent = `${lastQuery.file.name} (uploaded)`;
    await viewer.showUpload($('view-query'), lastQuery.file.name, lastQuery.bytes, queryPoints);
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
    $('classes').replaceChildren(...classes.filter((c) => c.member_count > 0).map((c) => {
      const li = document.createElement('li');
      const b = document.createElement('button');
      b.textContent = `${c.name} (${c.member_count})`;
      b.onclick = () => browse(c.name);
      li.append(b);
      return li;
    }));
  } catch (e) {
    showError(e);
  }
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
