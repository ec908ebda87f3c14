// The 3D viewer: a stored mesh coloured by its distinction (the server's heat map PLY) or an
// uploaded mesh, with the matched features as coloured spheres (pair i has the same colour on
// both sides). three.js comes from the copy bundled at build time.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { PLYLoader } from 'three/addons/loaders/PLYLoader.js';
import { STLLoader } from 'three/addons/loaders/STLLoader.js';
import { OBJLoader } from 'three/addons/loaders/OBJLoader.js';

const views = new Map();  // element -> {renderer, stop}

function parseOff(text) {
  const tokens = text.replace(/#[^\n]*/g, ' ').trim().split(/\s+/);
  let i = tokens[0].toUpperCase().endsWith('OFF') ? 1 : 0;
  const nv = +tokens[i++], nf = +tokens[i++];
  i++;
  const positions = new Float32Array(3 * nv);
  for (let v = 0; v < 3 * nv; v++) positions[v] = +tokens[i++];
  const index = [];
  for (let f = 0; f < nf; f++) {
    const n = +tokens[i++];
    const face = tokens.slice(i, i + n).map(Number);
    i += n;
    for (let k = 1; k + 1 < n; k++) index.push(face[0], face[k], face[k + 1]);
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  g.setIndex(index);
  return g;
}

function show(element, geometry, points) {
  const old = views.get(element);
  if (old) { old.stop(); element.replaceChildren(); }
  geometry.computeVertexNormals();
  geometry.computeBoundingSphere();
  const { center, radius } = geometry.boundingSphere;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xfafafa);
  const colored = !!geometry.getAttribute('color');
  const material = new THREE.MeshLambertMaterial({ vertexColors: colored, color: colored ? 0xffffff : 0xb0bec5,
                                                   side: THREE.DoubleSide });
  scene.add(new THREE.Mesh(geometry, material));
  points.forEach((p, i) => {
    const sphere = new THREE.Mesh(new THREE.SphereGeometry(radius * 0.035, 16, 12),
                                  new THREE.MeshBasicMaterial({ color: new THREE.Color().setHSL(i / Math.max(1, points.length), 0.9, 0.45) }));
    sphere.position.set(p[0], p[1], p[2]);
    scene.add(sphere);
  });
  scene.add(new THREE.AmbientLight(0xffffff, 0.6));
  const light = new THREE.DirectionalLight(0xffffff, 0.9);
  scene.add(light);
  const width = element.clientWidth || 400, height = element.clientHeight || 340;
  const camera = new THREE.PerspectiveCamera(40, width / height, radius / 100, radius * 100);
  camera.position.set(center.x + radius * 1.6, center.y + radius * 1.1, center.z + radius * 2.2);
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setSize(width, height);
  element.append(renderer.domElement);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(center);
  controls.update();
  let running = true;
  const frame = () => {
    if (!running) return;
    light.position.copy(camera.position);
    renderer.render(scene, camera);
    requestAnimationFrame(frame);
  };
  frame();
  views.set(element, { stop: () => { running = false; renderer.dispose(); } });
}

// Empties a view (a new query resets the viewer).
export function clear(element) {
  const old = views.get(element);
  if (old) old.stop();
  views.delete(element);
  element.replaceChildren();
}

// Red (distinctive) to blue (not), normalized over the mesh: the ramp of the server's heat maps
// (engine::HeatColor, piecewise linear through blue, cyan, green, yellow and red), here for an
// uploaded mesh, whose colours the server does not write.
const STOPS = [[0, 0, 1], [0, 1, 1], [0, 1, 0], [1, 1, 0], [1, 0, 0]];
function heatColors(scores) {
  let lo = Infinity, hi = -Infinity;
  for (const s of scores) { lo = Math.min(lo, s); hi = Math.max(hi, s); }
  const colors = new Float32Array(3 * scores.length);
  scores.forEach((s, i) => {
    const x = 4 * (hi > lo ? (s - lo) / (hi - lo) : 0.5);
    const k = Math.min(3, Math.floor(x)), f = x - k;
    for (let c = 0; c < 3; c++) colors[3 * i + c] = STOPS[k][c] + f * (STOPS[k + 1][c] - STOPS[k][c]);
  });
  return colors;
}

export async function showStored(element, id, points) {
  const response = await fetch(`/api/meshes/${id}/heatmap`);
  if (!response.ok) throw new Error(`heat map of mesh ${id}: HTTP ${response.status}`);
  show(element, new PLYLoader().parse(await response.arrayBuffer()), points);
}

// An uploaded mesh; with `scores` (one per vertex of the file, its predicted distinction) it is
// coloured as a stored one is, else grey.
export async function showUpload(element, name, bytes, points, scores) {
  const ext = name.toLowerCase().split('.').pop();
  let geometry;
  if (ext === 'off') geometry = parseOff(new TextDecoder().decode(bytes));
  else if (ext === 'ply') geometry = new PLYLoader().parse(bytes);
  else if (ext === 'stl') geometry = new STLLoader().parse(bytes);
  else {
    const group = new OBJLoader().parse(new TextDecoder().decode(bytes));
    geometry = group.children[0].geometry;
  }
  geometry.deleteAttribute?.('color');
  const count = geometry.getAttribute('position').count;
  if (scores && scores.length === count) {
    geometry.setAttribute('color', new THREE.BufferAttribute(heatColors(scores), 3));
  }
  show(element, geometry, points);
}
