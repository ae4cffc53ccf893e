// gpchoreo's dance viewer: a .vmd dance on an MMD model with its song, in three.js r171; or a song and its
// beat grid alone (`gpchoreo beats SONG --view`), with the model standing or no model at all.
//
// The page reads ./config.json (written by `gpchoreo view`, `gpchoreo beats --view` or `--export`):
//   {model|null, motion|null, audio|null, audioStartFrame, beats: [[motion seconds, bar, beat, beats in bar], ...],
//    grid: [[song seconds, beat number], ...]|null, songName, duration, onset: {fps, values}|null, title,
//    camera|null}   camera: a camera motion .vmd the page films through (key C: free orbit view and back)
// The grid is what the page edits, clicks and saves (grid.js, metronome.js, editor.js).
// URL parameters (for links to a moment, and for tests and video rendering):
//   t=SECONDS   start at this time of the motion (frame t*30), shown exactly
//   paused=1    start paused
//   physics=0|1 hair/skirt physics off or on (default on)
//   ui=0        hide the controls (video frames); hud=0 hides the time/beat caption
// window.gpchoreo is a small API for scripts: ready (a promise), renderAt(t), boneWorldPositions(names),
// setPhysics(on), setModelVisible(on), setCameraMotion(on), cameraState(), projectBones(names), state,
// grid (the edits, in song seconds: editor.js), metronome.

import * as THREE from 'three';
import { MMDLoader } from 'three/addons/loaders/MMDLoader.js';
import { MMDAnimationHelper } from 'three/addons/animation/MMDAnimationHelper.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { OutlineEffect } from 'three/addons/effects/OutlineEffect.js';
import { GridEditor, beatRows } from './grid.js';
import { Metronome } from './metronome.js';
import { gridApi, setUpEditor, drawOnset } from './editor.js';

const VMD_FPS = 30;
// Sequential renders closer than this step the physics forward; a larger jump resets it (a seek).
const MAX_PHYSICS_STEP = 0.25;
const IK_ITERATION_FACTOR = 10;

const params = new URLSearchParams(location.search);
const startT = Math.max(0, parseFloat(params.get('t') || '0') || 0);
const startPaused = params.get('paused') === '1';
let physicsOn = params.get('physics') !== '0';
if (params.get('ui') === '0') document.body.classList.add('noui');
if (params.get('hud') === '0') document.body.classList.add('nohud');

const $ = (id) => document.getElementById(id);
const state = { t: startT, duration: 0, playing: false, physics: physicsOn, missingTextures: [], error: null,
  lastRenderedT: null, renders: 0 };

let ready_resolve, ready_reject;
const ready = new Promise((res, rej) => { ready_resolve = res; ready_reject = rej; });
ready.catch(() => {});

function showMessage(text, isError) {
  const m = $('message');
  m.textContent = text;
  m.className = isError ? 'error' : '';
  m.hidden = false;
}

function fail(err) {
  const text = String(err && err.message ? err.message : err);
  state.error = text;
  console.error('gpchoreo:', text);
  showMessage(text, true);
  ready_reject(new Error(text));
}

// ------------------------------------------------------------------ scene
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
$('stage').appendChild(renderer.domElement);
const effect = new OutlineEffect(renderer);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x30343c);
// MMD units: about 8 cm each; a model stands about 20 units tall. The model faces +Z in three.js.
const camera = new THREE.PerspectiveCamera(35, window.innerWidth / window.innerHeight, 0.5, 2000);
camera.position.set(0, 12, 40);
scene.add(new THREE.AmbientLight(0xaaaaaa, 3));
const sun = new THREE.DirectionalLight(0xffffff, 3);
sun.position.set(-1, 1, 1).normalize();
scene.add(sun);
const grid = new THREE.GridHelper(60, 12, 0x6a707c, 0x4a505a);
scene.add(grid);

const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 10, 0);
controls.update();
controls.addEventListener('change', () => { dirty = true; });

window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  mmdCamera.aspect = camera.aspect;
  mmdCamera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  drawTicks();
  dirty = true;
});

let helper = null, mesh = null, mixer = null, audio = null, audioOffset = 0, beats = [];
let dirty = true, loaded = false, cfg = null, editor = null;

// ------------------------------------------------------------------ time
function clampT(t) { return Math.min(Math.max(t, 0), state.duration); }

// Pose the model exactly at motion time t (seconds): every animation action is put at t, then the
// helper runs a zero-length update (IK, grant/付与 bones), then physics: stepped when t follows the last
// render closely, reset and settled on a seek.
function poseAt(t) {
  t = clampT(t);
  if (!mixer) { state.t = t; state.lastRenderedT = t; return; }   // no dance: a standing model or none
  const prev = state.lastRenderedT;
  const step = prev === null ? -1 : t - prev;
  const sequential = step > 0 && step <= MAX_PHYSICS_STEP;
  // three.js keeps key times in float32 and holds a key's value until the next key when keys are one
  // frame apart (MMD's rule). frame/30 in float32 can land just after t, which would show the frame
  // before: evaluate a hair later (far below a frame, a few float32 steps at this t).
  const te = t + Math.max(1e-4, 4e-7 * t);
  for (const action of mixer._actions) action.time = te;
  mixer.time = te;
  // Physics is stepped below with the real time step, not the zero-length update (and the flag is set
  // directly: helper.enable() would also re-enable IK links that physics owns).
  helper.enabled.physics = false;
  helper.update(0);
  helper.enabled.physics = physicsOn;
  const physics = helper.objects.get(mesh).physics;
  if (physicsOn && physics) {
    if (sequential) {
      physics.update(step);
    } else {
      physics.reset();
      physics.warmup(30);
    }
  }
  applyCameraMotion(te);
  state.t = t;
  state.lastRenderedT = t;
}

function render() {
  if (mesh) effect.render(scene, activeCamera());
  drawOnset(cfg, editor, state.t - audioOffset);
  state.renders += 1;
  dirty = false;
}

function renderAt(t) {
  if (!loaded) throw new Error('the page is not loaded yet');
  poseAt(t);
  updateUi();
  render();
  return state.t;
}

// ------------------------------------------------------------------ beats and the time bar
function beatAt(t) {
  // The last beat at or before t (binary search over beat times).
  let lo = 0, hi = beats.length - 1, k = -1;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    if (beats[mid][0] <= t + 1e-6) { k = mid; lo = mid + 1; } else hi = mid - 1;
  }
  return k < 0 ? null : beats[k];
}

function fmtTime(t) {
  const m = Math.floor(t / 60), s = t - 60 * m;
  return `${m}:${s.toFixed(1).padStart(4, '0')}`;
}

function beatText(t) {
  const b = beatAt(t);
  if (!b) return '';
  const [, bar, beat, n] = b;
  return bar > 0 ? `bar ${bar} · beat ${beat}/${n}` : `beat ${beat}`;
}

function updateUi() {
  const frame = Math.round(state.t * VMD_FPS);
  $('clock').textContent = `${fmtTime(state.t)} / ${fmtTime(state.duration)}`;
  $('beat').textContent = beatText(state.t);
  $('hud-time').textContent = mixer ? `${fmtTime(state.t)}  frame ${frame}` : fmtTime(state.t);
  $('hud-beat').textContent = beatText(state.t);
  const w = $('timebar').clientWidth;
  $('playhead').style.left = `${state.duration ? (state.t / state.duration) * w : 0}px`;
  $('play').innerHTML = state.playing ? '&#10074;&#10074;' : '&#9654;';
  $('physics').checked = physicsOn;
}

function drawTicks() {
  const c = $('ticks');
  const w = c.clientWidth, h = c.clientHeight;
  if (!w || !h) return;
  c.width = w; c.height = h;
  const g = c.getContext('2d');
  g.clearRect(0, 0, w, h);
  if (!state.duration) return;
  for (const [bt, bar, beat] of beats) {
    if (bt < 0 || bt > state.duration) continue;
    const x = Math.round((bt / state.duration) * w) + 0.5;
    const down = beat === 1 && bar > 0;
    g.strokeStyle = down ? '#c8ccd4' : '#5a606c';
    g.beginPath(); g.moveTo(x, down ? 0 : h * 0.6); g.lineTo(x, h); g.stroke();
  }
}

// ------------------------------------------------------------------ playing
let clockBase = 0, clockStart = 0;

function audioTime(t) { return t - audioOffset; }

function syncAudio(t) {
  if (!audio) return;
  const at = audioTime(t);
  if (!state.playing || at < 0 || (audio.duration && at >= audio.duration)) {
    if (!audio.paused) audio.pause();
    return;
  }
  if (audio.paused) {
    audio.currentTime = at;
    audio.play().catch(() => {
      // The browser wants a click before sound: pause and offer a play button.
      pause();
      $('start').hidden = false;
    });
  } else if (Math.abs(audio.currentTime - at) > 0.15) {
    audio.currentTime = at;
  }
}

function play() {
  if (!loaded) return;
  if (state.t >= state.duration) state.t = 0;
  state.playing = true;
  clockBase = state.t; clockStart = performance.now();
  $('start').hidden = true;
  syncAudio(state.t);
  updateUi();
}

function pause() {
  state.playing = false;
  if (audio && !audio.paused) audio.pause();
  updateUi();
}

function seek(t) {
  if (!loaded) return;
  state.t = clampT(t);
  clockBase = state.t; clockStart = performance.now();
  if (audio && !audio.paused) audio.pause();
  syncAudio(state.t);
  renderAt(state.t);
}

function barSeek(direction) {
  // The previous/next downbeat from now.
  const downs = beats.filter((b) => b[2] === 1 && b[1] > 0).map((b) => b[0]);
  if (!downs.length) return seek(state.t + 2 * direction);
  if (direction > 0) {
    const n = downs.find((d) => d > state.t + 1e-3);
    seek(n === undefined ? state.duration : n);
  } else {
    const p = downs.filter((d) => d < state.t - 0.05);
    seek(p.length ? p[p.length - 1] : 0);
  }
}

function tick() {
  requestAnimationFrame(tick);
  if (!loaded) return;
  if (state.playing) {
    let t;
    if (audio && !audio.paused && !audio.ended) {
      t = audio.currentTime + audioOffset;
      clockBase = t; clockStart = performance.now();
    } else {
      t = clockBase + (performance.now() - clockStart) / 1000;
    }
    if (t >= state.duration) { t = state.duration; pause(); }
    syncAudio(t);
    poseAt(t);
    updateUi();
    render();
  } else if (dirty) {
    render();
  }
}

function setPhysics(on) {
  physicsOn = !!on;
  state.physics = physicsOn;
  state.lastRenderedT = null; // the next render resets the physics at the current pose
  if (mixer && helper.objects.get(mesh).physics) helper.enable('physics', physicsOn);
  if (loaded) renderAt(state.t);
}

document.addEventListener('keydown', (e) => {
  if (e.target && e.target.tagName === 'INPUT' && e.target.type !== 'checkbox') return;
  const frame = 1 / VMD_FPS;
  if (e.code === 'Space') { state.playing ? pause() : play(); }
  else if (e.code === 'ArrowRight') { e.shiftKey ? barSeek(1) : seek(state.t + 1); }
  else if (e.code === 'ArrowLeft') { e.shiftKey ? barSeek(-1) : seek(state.t - 1); }
  else if (e.key === '.') seek(state.t + frame);
  else if (e.key === ',') seek(state.t - frame);
  else if (e.key === 'Home') seek(0);
  else if (e.key === 'p') setPhysics(!physicsOn);
  else if (e.key === 'c' && cameraMotion) setCameraMotion(!state.cameraMotion);
  else if (!editorKey(e)) return;
  e.preventDefault();
});

$('play').addEventListener('click', () => (state.playing ? pause() : play()));
$('start-button').addEventListener('click', () => play());
$('physics').addEventListener('change', (e) => setPhysics(e.target.checked));
{
  const bar = $('timebar');
  let dragging = false;
  const at = (e) => {
    const r = bar.getBoundingClientRect();
    return ((e.clientX - r.left) / r.width) * state.duration;
  };
  bar.addEventListener('pointerdown', (e) => { dragging = true; bar.setPointerCapture(e.pointerId); seek(at(e)); });
  bar.addEventListener('pointermove', (e) => { if (dragging) seek(at(e)); });
  bar.addEventListener('pointerup', () => { dragging = false; });
}

// ------------------------------------------------------------------ missing textures
// A texture that failed to load would sample as black (or leave a material transparent): drop it so
// the material shows its own diffuse colour, and say so once.
function dropFailedTextures(failedUrls) {
  const failed = new Set(failedUrls);
  const dropped = new Set();
  const mats = Array.isArray(mesh.material) ? mesh.material : [mesh.material];
  for (const m of mats) {
    for (const key of ['map', 'matcap', 'gradientMap']) {
      const tex = m[key];
      if (!tex) continue;
      const img = tex.image;
      const bad = img === undefined || img === null || (img.complete === false) ||
        (img.width === 0) || failed.has(tex.userData && tex.userData.url);
      if (bad) {
        m[key] = null;
        m.needsUpdate = true;
        dropped.add(key === 'map' ? (m.userData.MMD && m.userData.MMD.mapFileName) || m.name
          : key === 'matcap' ? (m.userData.MMD && m.userData.MMD.matcapFileName) || m.name : m.name + ' (toon)');
      }
    }
  }
  return [...dropped];
}

// ------------------------------------------------------------------ loading
async function loadConfig() {
  const r = await fetch('./config.json', { cache: 'no-store' });
  if (!r.ok) throw new Error(`config.json: HTTP ${r.status}`);
  return r.json();
}

// MMD (since 7.40) keeps a per-key physics switch in bytes 2 and 3 of a bone key's 64-byte curve block, where
// row 0 would hold the Z and rotation curves' x1. Rows 1-3 are row 0 shifted by 1-3 bytes, so the real values
// survive at bytes 17 and 18. three.js reads bytes 2 and 3 as they are; gpchoreo's reader (io/bezier.py) takes
// the shifted copy whenever row 1 is one. Same rule here, so both play the same curves.
function repairCurves(vmd) {
  let repaired = 0;
  for (const m of vmd.motions) {
    const a = m.interpolation;
    if (!a || a.length < 32) continue;
    let shifted = true;
    for (let i = 3; i < 15; i++) if (a[16 + i] !== a[i + 1]) { shifted = false; break; }
    if (shifted && (a[2] !== a[17] || a[3] !== a[18])) { a[2] = a[17]; a[3] = a[18]; repaired++; }
  }
  return repaired;
}

function loadModelAndMotion(cfg) {
  // Resolves once the model, the motion and every texture have loaded or failed.
  return new Promise((resolve, reject) => {
    const failedUrls = [];
    let mesh = null, vmd = null, settled = false, texturesDone = false;
    const manager = new THREE.LoadingManager();
    const loader = new MMDLoader(manager);
    const finish = () => {
      if (settled || !mesh || vmd === null || !texturesDone) return;
      settled = true;
      if (!vmd) { resolve({ mesh, animation: null, failedUrls, repaired: 0 }); return; }
      const repaired = repairCurves(vmd);
      resolve({ mesh, animation: loader.animationBuilder.build(vmd, mesh), failedUrls, repaired });
    };
    const fatal = (what) => (err) => {
      // Texture failures arrive here too (as image error events); only the model or motion is fatal.
      if (err && err.type === 'error' && err.target instanceof HTMLImageElement) return;
      if (!settled) {
        settled = true;
        reject(new Error(`could not load ${what}: ${err && err.message ? err.message : err}`));
      }
    };
    manager.onError = (url) => { failedUrls.push(url); };
    manager.onLoad = () => { texturesDone = true; finish(); };
    loader.load(cfg.model, (m) => { mesh = m; finish(); }, undefined, fatal(cfg.model));
    if (cfg.motion) loader.loadVMD(cfg.motion, (v) => { vmd = v; finish(); }, undefined, fatal(cfg.motion));
    else vmd = false;   // the model alone
  });
}

async function initAmmo() {
  if (typeof window.Ammo !== 'function') return false;
  window.Ammo = await window.Ammo();
  return true;
}

// The song time now (seconds): the <audio> element's clock while it plays, else the page's.
function songNow() {
  if (state.playing && audio && !audio.paused && !audio.ended) return audio.currentTime;
  const t = state.playing ? clockBase + (performance.now() - clockStart) / 1000 : state.t;
  return t - audioOffset;
}

function setUpGrid() {
  const rows = Array.isArray(cfg.grid) ? cfg.grid : [];
  const grid = { times: rows.map((r) => r[0]), numbers: rows.map((r) => r[1]) };
  const gridChanged = (g) => {
    beats = beatRows(g, audioOffset);
    metronome.reset();
    drawTicks();
    updateUi();
    dirty = true;
    render();
  };
  editor = new GridEditor(grid, cfg.duration || state.duration, gridChanged);
  if (rows.length) beats = beatRows(grid, audioOffset);
  window.gpchoreo.grid = gridApi(editor, cfg);
  setUpEditor({ editor, cfg, metronome, songNow });
}

const metronome = new Metronome(() => ({ playing: state.playing, song: songNow() }),
  () => (editor ? editor.grid : { times: [], numbers: [] }));
let editorKey = () => false;

async function main() {
  cfg = await loadConfig();
  document.title = cfg.title ? `${cfg.title} · gpchoreo` : 'gpchoreo';
  beats = Array.isArray(cfg.beats) ? cfg.beats : [];
  audioOffset = (cfg.audioStartFrame || 0) / VMD_FPS;
  setUpGrid();
  editorKey = window.gpchoreo.grid._key;
  if (cfg.audio) {
    audio = new Audio(cfg.audio);
    audio.preload = 'auto';
  }
  if (!cfg.model) {
    document.body.classList.add('nomodel');
    return finishLoading(false);
  }
  const [haveAmmo, mmd] = await Promise.all([initAmmo(), loadModelAndMotion(cfg), loadCameraMotion(cfg)]);
  mesh = mmd.mesh;
  const dropped = dropFailedTextures(mmd.failedUrls);
  state.missingTextures = dropped;
  state.repairedCurves = mmd.repaired;
  if (dropped.length) {
    const text = `missing textures, showing material colours: ${dropped.join(', ')}`;
    console.warn('gpchoreo:', text);
    showMessage(text, false);
  }
  scene.add(mesh);
  helper = new MMDAnimationHelper({ afterglow: 0.0, resetPhysicsOnLoop: false });
  if (!mmd.animation) return finishLoading(false);   // a model standing still beside the song's grid
  helper.add(mesh, { animation: mmd.animation, physics: haveAmmo });
  if (haveAmmo) helper.enable('physics', physicsOn);
  else { physicsOn = false; state.physics = false; $('physics').disabled = true; }
  mixer = helper.objects.get(mesh).mixer;
  // three.js's CCD clamps a knee's Euler angles after each free rotation, so with the model's own
  // iteration count (20 for most legs) it stops up to 0.15 units short of a reachable 足ＩＫ target, where
  // MMD plants the foot. Ten times the iterations converge (CCD stops early once nothing moves).
  for (const ik of helper.objects.get(mesh).ikSolver.iks) ik.iteration = IK_ITERATION_FACTOR * (ik.iteration || 1);
  state.duration = mmd.animation.duration;
  return finishLoading(true);
}

// dance: false when the page has no motion (its length is the song's, and there is nothing to simulate).
function finishLoading(dance) {
  if (!dance) {
    state.duration = cfg.duration || 0;
    state.physics = physicsOn = false;
    $('physics').disabled = true;
  }
  loaded = true;
  if (!editor.duration) editor.duration = Math.max(0, state.duration - audioOffset);
  drawTicks();
  renderAt(startT);
  window.gpchoreo.mesh = mesh;
  window.gpchoreo.helper = helper;
  window.gpchoreo.loaded = true;
  ready_resolve(state);
  if (!startPaused) play();
}

// ------------------------------------------------------------------ the camera motion (--camera)
// MMD's camera: eye = target + R (0, 0, distance), R = Ry Rx Rz of the key's Euler angles (yaw outermost),
// each channel on its own curve, keys one frame apart a cut (gpchoreo's body/camera.py). three.js's
// buildCameraAnimation interpolates an eye it composes as q (target + (0, 0, -d)) with q in XYZ order, which
// is not where MMD puts the camera once the target is off the rotation axis. So the page takes the target
// and fov tracks three.js builds, adds rotation and distance tracks made by the same builder (three.js's
// MMD Bezier interpolant and one-frame rule) and composes them as MMD does. Key C: free orbit view and back.
const mmdCamera = new THREE.PerspectiveCamera(30, window.innerWidth / window.innerHeight, 0.5, 4000);
let cameraMotion = null;
state.cameraMotion = false;

function activeCamera() { return state.cameraMotion ? mmdCamera : camera; }

function loadCameraMotion(cfg) {
  if (!cfg.camera) return Promise.resolve(null);
  return new Promise((resolve, reject) => {
    const loader = new MMDLoader();
    loader.loadVMD(cfg.camera, (vmd) => {
      try {
        cameraMotion = buildCameraMotion(loader.animationBuilder, vmd);
        state.cameraMotion = true;
        resolve(cameraMotion);
      } catch (err) { reject(err); }
    }, undefined, (err) => reject(new Error(`could not load ${cfg.camera}: ${err && err.message ? err.message : err}`)));
  });
}

function buildCameraMotion(builder, vmd) {
  if (!vmd.cameras || !vmd.cameras.length) throw new Error('the camera motion has no camera keys');
  const clip = builder.buildCameraAnimation(vmd);
  const track = (name) => clip.tracks.find((tr) => tr.name === name);
  const cams = vmd.cameras.slice().sort((a, b) => a.frameNum - b.frameNum);
  const times = [], rots = [], dists = [], rCurves = [], dCurves = [];
  for (const c of cams) {
    times.push(c.frameNum / VMD_FPS);
    rots.push(c.rotation[0], c.rotation[1], c.rotation[2]); // the parser's right-handed angles: (-rx, -ry, rz)
    dists.push(c.distance);
    const ip = c.interpolation; // six curves x (x1, x2, y1, y2): target X Y Z, rotation, distance, fov
    for (let j = 0; j < 3; j++) for (let k = 0; k < 4; k++) rCurves.push(ip[12 + k] / 127);
    for (let k = 0; k < 4; k++) dCurves.push(ip[16 + k] / 127);
  }
  const rot = builder._createTrack('.rotation', THREE.VectorKeyframeTrack, times, rots, rCurves);
  const dist = builder._createTrack('.distance', THREE.NumberKeyframeTrack, times, dists, dCurves);
  const at = (tr, n) => { const f = tr.createInterpolant(new Float32Array(n)); return (t) => f.evaluate(t); };
  return { target: at(track('target.position'), 3), fov: at(track('.fov'), 1), rotation: at(rot, 3),
    distance: at(dist, 1), threeEye: at(track('.position'), 3), keys: cams.length };
}

const _euler = new THREE.Euler(), _offset = new THREE.Vector3();

function applyCameraMotion(t) {
  if (!cameraMotion) return;
  const c = cameraMotion.target(t), r = cameraMotion.rotation(t);
  const d = cameraMotion.distance(t)[0];
  // MMD R = Ry(-ry) Rx(-rx) Rz(-rz) on left-handed coordinates is Ry(ry) Rx(rx) Rz(-rz) once Z is flipped
  _euler.set(-r[0], -r[1], -r[2], 'YXZ');
  mmdCamera.quaternion.setFromEuler(_euler);
  _offset.set(0, 0, -d).applyQuaternion(mmdCamera.quaternion);
  mmdCamera.position.set(c[0], c[1], c[2]).add(_offset);
  mmdCamera.fov = cameraMotion.fov(t)[0];
  mmdCamera.updateProjectionMatrix();
  mmdCamera.updateMatrixWorld(true);
}

// The camera motion's channels at motion time t (MMD coordinates and angles), for scripts and tests.
function cameraAt(t) {
  if (!cameraMotion) return null;
  const c = cameraMotion.target(t), r = cameraMotion.rotation(t);
  const e = cameraMotion.threeEye(t); // where three.js's own camera animation would put the eye
  return { target: [c[0], c[1], -c[2]], rotation: [-r[0], -r[1], r[2]], distance: cameraMotion.distance(t)[0],
    fov: cameraMotion.fov(t)[0], threeEye: [e[0], e[1], -e[2]] };
}

function setCameraMotion(on) {
  state.cameraMotion = !!on && !!cameraMotion;
  dirty = true;
  if (mesh) renderAt(state.t);
}

// The camera drawn now, in MMD coordinates: eye, forward (unit), up, vertical fov in degrees.
function cameraState() {
  const cam = activeCamera();
  cam.updateMatrixWorld(true);
  const f = new THREE.Vector3(0, 0, -1).applyQuaternion(cam.quaternion);
  const u = new THREE.Vector3(0, 1, 0).applyQuaternion(cam.quaternion);
  return { motion: state.cameraMotion, position: [cam.position.x, cam.position.y, -cam.position.z],
    forward: [f.x, f.y, -f.z], up: [u.x, u.y, -u.z], fov: cam.fov, aspect: cam.aspect };
}

// Bones through the camera drawn now: normalised device coordinates (x right, y up, -1..1 on screen) and
// whether the bone is in front of the camera.
function projectBones(names) {
  const cam = activeCamera();
  cam.updateMatrixWorld(true);
  return mapBoneWorldPositions(names, (v) => {
    const front = v.clone().applyMatrix4(cam.matrixWorldInverse).z < 0;
    v.project(cam);
    return [v.x, v.y, front];
  });
}

// {name: fn(world position of the bone, a three.js Vector3 it may change)}; null for a bone the model lacks.
function mapBoneWorldPositions(names, fn) {
  if (!mesh) throw new Error('the model is not loaded yet');
  mesh.updateMatrixWorld(true);
  const out = {};
  const v = new THREE.Vector3();
  for (const name of names) {
    const bone = mesh.skeleton.bones.find((b) => b.name === name);
    if (!bone) { out[name] = null; continue; }
    bone.getWorldPosition(v);
    out[name] = fn(v);
  }
  return out;
}

// Bone world positions in MMD coordinates (three.js flips Z for its right-handed space; undo it).
function boneWorldPositions(names) {
  return mapBoneWorldPositions(names, (v) => [v.x, v.y, -v.z]);
}

window.gpchoreo = {
  ready, state, renderAt, boneWorldPositions, setPhysics, play, pause, seek, setCameraMotion, cameraState, cameraAt,
  projectBones, metronome,
  setModelVisible(on) { if (mesh) { mesh.visible = !!on; render(); } },
  audio() { return audio ? { playing: !audio.paused && !audio.ended, time: audio.currentTime } : null; },
  loaded: false,
};

main().catch(fail);
requestAnimationFrame(tick);
