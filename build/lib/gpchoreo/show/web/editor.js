// The grid edits in the page: window.gpchoreo.grid for scripts, the edit bar and its keys, "Save beats",
// and the close-up of the grid over the song's onset strength (`gpchoreo beats SONG --view`).
//
// Times are song seconds (what a .beats file holds), signs as on the command line: shiftBarLine(1, t)
// moves the bar lines from t on one beat later, like `--downbeat-shift 1@t`. Every edit is undoable;
// saving downloads SONG.beats and never writes to the server.

import { NUDGE_S, beatsText, downbeatIndices } from './grid.js';

const WINDOW_S = 4;           // the close-up shows this long either side of the playhead
const $ = (id) => document.getElementById(id);
let page = null;              // {editor, cfg, metronome, songNow}, from setUpEditor

export function beatsFileName(cfg) {
  const song = cfg.songName || 'song';
  const dot = song.lastIndexOf('.');
  return `${dot > 0 ? song.slice(0, dot) : song}.beats`;
}

export function danceCommand(cfg) {
  const quote = (s) => (/^[\w@%+=:,./-]+$/.test(s) ? s : `'${s.replace(/'/g, "'\\''")}'`);
  return `gpchoreo dance ${quote(cfg.songName || 'SONG')} --beats ${quote(beatsFileName(cfg))}`;
}

// The API scripts and tests use (plain functions; errors are thrown with a message saying why).
export function gridApi(editor, cfg) {
  const n = () => editor.grid.times.length;
  return {
    beats: () => editor.grid.times.map((t, i) => [t, editor.grid.numbers[i]]),
    shiftBarLine: (k, fromSeconds) => (editor.shiftBarLine(k, fromSeconds), n()),
    nudge: (seconds, fromSeconds) => (editor.nudge(seconds, fromSeconds), n()),
    scaleTempo: (factor, fromSeconds) => (editor.scaleTempo(factor, fromSeconds), n()),
    downbeatAt: (seconds) => (editor.downbeatAt(seconds), n()),
    setMeter: (meter, fromSeconds) => (editor.setMeter(meter, fromSeconds), n()),
    tap: (seconds, fromSeconds) => editor.tap(seconds, fromSeconds),
    undo: () => editor.undo(),
    edited: () => editor.edited(),
    beatsText: () => beatsText(editor.grid),
    fileName: () => beatsFileName(cfg),
    command: () => danceCommand(cfg),
    _key: onKey,
  };
}

function say(text, isError) {
  const m = $('message');
  m.textContent = text;
  m.className = isError ? 'error' : '';
  m.hidden = false;
}

// One edit from the bar or a key: `whole` for the whole song, else from the playhead on.
function edit(name, whole) {
  const { editor, songNow } = page;
  const at = songNow();
  const from = whole ? undefined : at;
  try {
    if (name === 'bar-1') editor.shiftBarLine(-1, from);
    else if (name === 'bar+1') editor.shiftBarLine(1, from);
    else if (name === 'nudge-') editor.nudge(-NUDGE_S, from);
    else if (name === 'nudge+') editor.nudge(NUDGE_S, from);
    else if (name === 'half') editor.scaleTempo(0.5, from);
    else if (name === 'double') editor.scaleTempo(2, from);
    else if (name === 'down') editor.downbeatAt(at);
    else if (name === 'meter') editor.setMeter(+$('meter').value, from);
    else if (name === 'undo') { if (!editor.undo()) say('nothing to undo', false); }
    else if (name === 'tap') {
      const n = editor.tap(at, whole ? undefined : at);
      $('taps').textContent = n < 8 ? `${n}/8` : `${n} taps`;
    }
  } catch (err) {
    say(`not changed: ${err.message}`, true);
  }
}

function onKey(e) {
  if (!page || !page.editor.grid.times.length) return false;
  const whole = e.shiftKey || $('whole').checked;
  const keys = { BracketLeft: 'bar-1', BracketRight: 'bar+1', Minus: 'nudge-', Equal: 'nudge+', KeyH: 'half',
    KeyD: 'double', KeyB: 'down', KeyT: 'tap', KeyZ: 'undo' };
  if (e.code === 'KeyM') { toggleMetronome(); return true; }
  const name = keys[e.code];
  if (!name) return false;
  edit(name, whole);
  return true;
}

function toggleMetronome() {
  const on = page.metronome.setOn(!page.metronome.on);
  $('metro').classList.toggle('on', on);
}

function save() {
  const blob = new Blob([beatsText(page.editor.grid)], { type: 'text/plain' });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = beatsFileName(page.cfg);
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  $('command').textContent = `saved ${a.download}; dance on it: ${danceCommand(page.cfg)}`;
}

function showState() {
  const g = page.editor.grid;
  const steps = page.editor.history.length;
  $('undo').disabled = steps === 0;
  $('gridinfo').textContent = `${g.times.length} beats, ${downbeatIndices(g.numbers).length} bar lines`
    + (steps ? `, ${steps} edit${steps > 1 ? 's' : ''}` : '');
}

export function setUpEditor(context) {
  page = context;
  if (!page.editor.grid.times.length) { $('editbar').hidden = true; return; }
  const changed = page.editor.onChange;   // edits from scripts show in the bar too
  page.editor.onChange = (g) => { changed(g); showState(); };
  for (const b of document.querySelectorAll('#editbar [data-edit]')) {
    b.addEventListener('click', (e) => edit(b.dataset.edit, e.shiftKey || $('whole').checked));
  }
  $('meter').addEventListener('change', () => edit('meter', $('whole').checked));
  $('metro').addEventListener('click', toggleMetronome);
  $('save').addEventListener('click', save);
  $('command').textContent = `Save beats, then: ${danceCommand(page.cfg)}`;
  if (page.cfg.onset) $('onset').hidden = false;
  showState();
}

// The close-up: the onset strength (grey) with the beats (blue) and bar lines (red, numbered) around the
// playhead (the red line in the middle).
export function drawOnset(cfg, editor, songT) {
  const c = $('onset');
  if (!cfg || !cfg.onset || !editor || c.hidden) return;
  const w = c.clientWidth, h = c.clientHeight;
  if (!w || !h) return;
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const g = c.getContext('2d');
  g.fillStyle = '#1c1f24';
  g.fillRect(0, 0, w, h);
  const t0 = songT - WINDOW_S, x = (t) => ((t - t0) / (2 * WINDOW_S)) * w;
  const { fps, values } = cfg.onset;
  g.strokeStyle = '#9aa0aa';
  g.beginPath();
  for (let i = Math.max(0, Math.floor(t0 * fps)); i < Math.min(values.length, Math.ceil((songT + WINDOW_S) * fps)); i++) {
    const y = h - 6 - values[i] * (h - 30);
    if (i === Math.max(0, Math.floor(t0 * fps))) g.moveTo(x(i / fps), y); else g.lineTo(x(i / fps), y);
  }
  g.stroke();
  const { times, numbers } = editor.grid;
  let bar = 0;
  g.font = '12px system-ui, sans-serif';
  for (let i = 0; i < times.length; i++) {
    if (numbers[i] === 1) bar++;
    if (times[i] < t0 || times[i] > songT + WINDOW_S) continue;
    const down = numbers[i] === 1;
    g.strokeStyle = down ? '#ff6a5a' : '#5a9aff';
    g.lineWidth = down ? 2 : 1;
    g.beginPath(); g.moveTo(x(times[i]) + 0.5, down ? 16 : h * 0.35); g.lineTo(x(times[i]) + 0.5, h); g.stroke();
    g.fillStyle = down ? '#ff8a7a' : '#8ab4ff';
    g.fillText(down ? `bar ${bar}` : String(numbers[i]), x(times[i]) + 3, down ? 12 : h * 0.35 + 10);
  }
  g.lineWidth = 1;
  g.strokeStyle = '#ffffff';
  g.beginPath(); g.moveTo(w / 2 + 0.5, 0); g.lineTo(w / 2 + 0.5, h); g.stroke();
}
