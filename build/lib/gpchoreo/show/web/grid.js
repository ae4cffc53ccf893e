// The beat grid the page plays and edits: beat times in seconds of the song, each beat's number in its bar.
// Plain functions on {times, numbers} (no page, no sound), and GridEditor, which keeps the undo history.
//
// Edits follow the command line's rules (music/beatgrid.py): a bar line at or after `from` moves, one
// before it stays; an edited grid is numbered from its downbeats as numbers_from_downbeats() numbers it;
// beatsText() writes what io/beats.py writes (time<TAB>number, microseconds, rounded as Python rounds).

export const SAME_TIME_S = 1e-6;       // two times closer than this are one time (beatgrid.SAME_TIME_S)
export const MIN_BEAT_INTERVAL_S = 60 / 800;   // read_grid refuses beats closer than this
export const METER_RANGE = [2, 12];     // beatgrid.GRID_METER_RANGE
export const BPM_RANGE = [20, 400];     // beatgrid.GRID_BPM_RANGE
export const NUDGE_S = 0.01;
export const TAPS_NEEDED = 8;
const TAP_GAP_S = 2.0;                 // a tap this long after the last one starts a new run of taps

const mod = (a, m) => ((a % m) + m) % m;

// The first beat at or after t (times.length if none); undefined / null (the whole song): 0.
export function firstFrom(times, t) {
  if (t === undefined || t === null) return 0;
  if (typeof t !== 'number' || Number.isNaN(t)) throw new Error(`a time in seconds, got ${t}`);
  let lo = 0, hi = times.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (times[mid] < t - SAME_TIME_S) lo = mid + 1; else hi = mid;
  }
  return lo;
}

export function downbeatIndices(numbers) {
  const out = [];
  numbers.forEach((n, i) => { if (n === 1) out.push(i); });
  return out;
}

// BeatGrid.meter: the commonest bar length (ties to the longer); with under two downbeats the highest number.
export function meterOf(numbers) {
  const d = downbeatIndices(numbers);
  if (d.length >= 2) return commonestGap(d);
  return Math.max(...numbers);
}

function commonestGap(d) {
  const counts = new Map();
  for (let i = 1; i < d.length; i++) counts.set(d[i] - d[i - 1], (counts.get(d[i] - d[i - 1]) || 0) + 1);
  let best = 0, bestCount = -1;
  for (const [len, c] of counts) if (c > bestCount || (c === bestCount && len > best)) { best = len; bestCount = c; }
  return best;
}

// beatgrid._label_at: the number of beat j inside or outside the grid, counting on at the meter outside.
function labelAt(numbers, j, meter) {
  const n = numbers.length;
  if (j >= 0 && j < n) return numbers[j];
  if (j < 0) return mod(numbers[0] - 1 + j, meter) + 1;
  return mod(numbers[n - 1] - 1 + (j - n + 1), meter) + 1;
}

// beatgrid.numbers_from_downbeats: numbered from each bar's downbeat; a pickup counts back at the meter.
export function numbersFromDownbeats(n, downs, meter) {
  if (!downs.length) throw new Error('the edit leaves no bar line in the grid');
  if (downs.length >= 2) meter = commonestGap(downs);
  const out = new Array(n);
  let k = -1;
  for (let i = 0; i < n; i++) {
    while (k + 1 < downs.length && downs[k + 1] <= i) k++;
    out[i] = k >= 0 ? i - downs[k] + 1 : mod(i - downs[0], meter) + 1;
  }
  return out;
}

// Refuse what read_grid would refuse (the saved file must dance), naming the time.
export function checkGrid(g) {
  const { times, numbers } = g;
  if (times.length < 2) throw new Error('the edit leaves fewer than two beats');
  for (let i = 1; i < times.length; i++) {
    if (!(times[i] - times[i - 1] >= MIN_BEAT_INTERVAL_S)) {
      throw new Error(`beats ${Math.round(1000 * (times[i] - times[i - 1]))} ms apart at ${times[i].toFixed(3)} s `
        + `(no music has beats under ${Math.round(1000 * MIN_BEAT_INTERVAL_S)} ms apart)`);
    }
  }
  const bpm = 60 / median(times.slice(1).map((t, i) => t - times[i]));
  if (!(bpm >= BPM_RANGE[0] && bpm <= BPM_RANGE[1])) {
    throw new Error(`a tempo of ${Math.round(bpm)} BPM (grids of ${BPM_RANGE[0]}..${BPM_RANGE[1]} BPM are accepted)`);
  }
  const longest = Math.max(...numbers);
  if (longest > METER_RANGE[1]) {
    throw new Error(`beat ${longest} of a bar at ${times[numbers.indexOf(longest)].toFixed(3)} s `
      + `(bars of ${METER_RANGE[0]}..${METER_RANGE[1]} beats are accepted)`);
  }
  const d = downbeatIndices(numbers);
  for (let i = 1; i < d.length; i++) {
    if (d[i] - d[i - 1] > METER_RANGE[1]) {
      throw new Error(`a bar of ${d[i] - d[i - 1]} beats at ${times[d[i - 1]].toFixed(3)} s `
        + `(bars of ${METER_RANGE[0]}..${METER_RANGE[1]} beats are accepted)`);
    }
  }
  const complete = d.length >= 2 || (d.length === 1 && times.length - d[0] >= meterOf(numbers));
  if (!complete) throw new Error('the edit leaves no complete bar');
  return g;
}

function withDownbeats(times, downs, meter) {
  const n = times.length;
  const kept = [...new Set(downs)].filter((i) => i >= 0 && i < n).sort((a, b) => a - b);
  return checkGrid({ times, numbers: numbersFromDownbeats(n, kept, meter) });
}

// ------------------------------------------------------------------ the edits (each returns a new grid)
// Bar lines at or after `from` move k beats later (k < 0: earlier); BeatGrid.shift_downbeat(k, start).
export function shiftBarLine(g, k, from) {
  if (!Number.isInteger(k)) throw new Error(`shiftBarLine: a whole number of beats, got ${k}`);
  if (!k) return g;
  const { times, numbers } = g, n = times.length, m = meterOf(numbers);
  const j0 = firstFrom(times, from);
  const downs = [];
  for (let i = -Math.abs(k); i < n + Math.abs(k); i++) {
    if (labelAt(numbers, i, m) === 1) downs.push(i >= j0 || j0 === 0 ? i + k : i);
  }
  return withDownbeats(times.slice(), downs, m);
}

// Every beat at or after `from` `seconds` later (negative: earlier); a beat moved before 0 s is dropped.
export function nudge(g, seconds, from) {
  if (!Number.isFinite(seconds)) throw new Error(`nudge: seconds must be a number, got ${seconds}`);
  const j0 = firstFrom(g.times, from);
  const times = g.times.map((t, i) => (i >= j0 ? t + seconds : t));
  const keep = times.map((t) => t >= 0);
  const out = { times: times.filter((_, i) => keep[i]), numbers: g.numbers.filter((_, i) => keep[i]) };
  return checkGrid(out);
}

// Tempo x2 (a beat half-way between each two from `from` on) or x1/2 (every other beat from `from` on,
// keeping the first bar line at or after it). Bars keep their number of beats, so they halve / double.
export function scaleTempo(g, factor, from) {
  if (factor !== 2 && factor !== 0.5) throw new Error(`scaleTempo: factor must be 2 or 0.5, got ${factor}`);
  const { times, numbers } = g, n = times.length, m = meterOf(numbers);
  const j0 = firstFrom(times, from);
  if (j0 >= n) return g;
  const downs = downbeatIndices(numbers);
  const anchorOld = downs.find((d) => d >= j0);
  const newTimes = times.slice(0, j0);
  const before = downs.filter((d) => d < j0);
  let anchor = -1;
  if (factor === 2) {
    for (let i = j0; i < n; i++) {
      if (i === anchorOld) anchor = newTimes.length;
      newTimes.push(times[i]);
      if (i + 1 < n) newTimes.push((times[i] + times[i + 1]) / 2);
    }
  } else {
    const parity = anchorOld === undefined ? j0 : anchorOld;
    for (let i = j0; i < n; i++) {
      if (mod(i - parity, 2) !== 0) continue;
      if (i === anchorOld) anchor = newTimes.length;
      newTimes.push(times[i]);
    }
  }
  const after = [];
  if (anchor < 0 && before.length) {   // no bar line after `from`: the bar before it goes on at the new tempo
    for (let i = before[before.length - 1] + m; i < newTimes.length; i += m) if (i >= j0) after.push(i);
  }
  if (anchor >= 0) {
    for (let i = anchor; i >= j0; i -= m) after.push(i);
    for (let i = anchor + m; i < newTimes.length; i += m) after.push(i);
  }
  return withDownbeats(newTimes, before.concat(after), m);
}

function nearestBeat(times, t) {
  const j = firstFrom(times, t);
  if (j >= times.length) return times.length - 1;
  if (j > 0 && t - times[j - 1] < times[j] - t) return j - 1;
  return j;
}

// "Beat 1 is here": the beat nearest t becomes a downbeat; the nearest bar line moves there and the
// bar lines after it follow (those before it stay).
export function downbeatAt(g, t) {
  if (!Number.isFinite(t)) throw new Error(`downbeatAt: a time in seconds, got ${t}`);
  const a = nearestBeat(g.times, t);
  const downs = downbeatIndices(g.numbers);
  if (!downs.length) return withDownbeats(g.times.slice(), [a], meterOf(g.numbers));
  let d = downs[0];
  for (const x of downs) if (Math.abs(x - a) <= Math.abs(d - a)) d = x;   // ties to the later one
  return shiftBarLine(g, a - d, g.times[d]);
}

// Meter n from the first bar line at or after `from` on (every n beats a bar line).
export function setMeter(g, n, from) {
  if (!(Number.isInteger(n) && n >= METER_RANGE[0] && n <= METER_RANGE[1])) {
    throw new Error(`setMeter: a bar of ${METER_RANGE[0]}..${METER_RANGE[1]} beats, got ${n}`);
  }
  const { times, numbers } = g;
  const j0 = firstFrom(times, from);
  const downs = downbeatIndices(numbers);
  const anchor = downs.find((d) => d >= j0);
  if (anchor === undefined) return g;
  const out = downs.filter((d) => d < anchor);
  for (let i = anchor; i < times.length; i += n) out.push(i);
  return withDownbeats(times.slice(), out, n);
}

// Tempo and phase from taps (seconds, one tap a beat, the first on beat 1): least squares over the taps,
// each counted as the nearest whole number of beats after the first. Replaces the beats from `from` on
// (default: the whole song, 0 s to `duration`).
export function fromTaps(g, taps, from, duration) {
  if (taps.length < TAPS_NEEDED) throw new Error(`tap at least ${TAPS_NEEDED} times`);
  const gaps = taps.slice(1).map((t, i) => t - taps[i]).sort((a, b) => a - b);
  const guess = gaps[gaps.length >> 1];
  const ks = taps.map((t) => Math.round((t - taps[0]) / guess));
  const km = ks.reduce((a, b) => a + b, 0) / ks.length, tm = taps.reduce((a, b) => a + b, 0) / taps.length;
  let sxy = 0, sxx = 0;
  ks.forEach((k, i) => { sxy += (k - km) * (taps[i] - tm); sxx += (k - km) * (k - km); });
  const period = sxy / sxx, t0 = tm - period * km;
  if (!(period >= MIN_BEAT_INTERVAL_S && period <= 3)) throw new Error('taps: no steady beat in them');
  const m = meterOf(g.numbers);
  // a quarter beat of slack: from the first tap itself, the fitted beat may land a little before it
  const start = from === undefined || from === null ? 0 : Math.max(0, from - period / 4);
  const end = Math.max(duration || 0, g.times[g.times.length - 1], taps[taps.length - 1]);
  const j0 = firstFrom(g.times, start);
  const times = g.times.slice(0, j0);
  const downs = downbeatIndices(g.numbers).filter((d) => d < j0);
  const last = times.length ? times[times.length - 1] : -Infinity;
  for (let k = Math.ceil((start - t0) / period - 1e-9); t0 + k * period <= end + 1e-9; k++) {
    const t = t0 + k * period;
    if (t < 0 || t - last < period / 2) continue;
    if (mod(k, m) === 0) downs.push(times.length);
    times.push(t);
  }
  return withDownbeats(times, downs, m);
}

// ------------------------------------------------------------------ the file
// Python's f"{x:.6f}": the double's exact decimal value, rounded half to even (toFixed rounds ties up).
export function fixed6(x) {
  const neg = x < 0 || Object.is(x, -0);
  const [whole, frac] = Math.abs(x).toFixed(100).split('.');
  const head = frac.slice(0, 6), rest = frac.slice(6);
  let up = rest[0] > '5' || (rest[0] === '5' && (/[1-9]/.test(rest.slice(1)) || (+head[5]) % 2 === 1));
  let digits = BigInt(whole + head) + (up ? 1n : 0n);
  const s = digits.toString().padStart(7, '0');
  return `${neg ? '-' : ''}${s.slice(0, -6)}.${s.slice(-6)}`;
}

export function beatsText(g) {
  return g.times.map((t, i) => `${fixed6(t)}\t${g.numbers[i]}\n`).join('');
}

// Per beat for the time bar and the counter: [seconds, bar (1-based, 0 in a pickup), beat in bar, beats in
// that bar] (show/viewer.beats_for_page, from show/labels.beat_labels).
export function beatRows(g, offset = 0) {
  const { times, numbers } = g;
  const d = downbeatIndices(numbers);
  const n = times.length;
  const counts = d.map((x, j) => (j + 1 < d.length ? d[j + 1] : n) - x);
  if (counts.length > 1) counts[counts.length - 1] = counts[counts.length - 2];
  const meter = counts.length ? roundHalfEven(median(counts)) : 4;
  const rows = [];
  let j = -1;
  for (let i = 0; i < n; i++) {
    while (j + 1 < d.length && d[j + 1] <= i) j++;
    if (!d.length) rows.push([times[i] + offset, 0, i + 1, 0]);
    else if (j < 0) rows.push([times[i] + offset, 0, Math.max(meter - (d[0] - i) + 1, 1), meter]);
    else rows.push([times[i] + offset, j + 1, i - d[j] + 1, counts[j]]);
  }
  return rows;
}

function roundHalfEven(x) {   // numpy's round
  const r = Math.round(x);
  return Math.abs(x % 1) === 0.5 && r % 2 !== 0 ? r - 1 : r;
}

function median(a) {
  const s = a.slice().sort((x, y) => x - y), h = s.length >> 1;
  return s.length % 2 ? s[h] : (s[h - 1] + s[h]) / 2;
}

// ------------------------------------------------------------------ the history
export class GridEditor {
  // grid: {times, numbers} as loaded; duration: the song's length in seconds (taps lay beats up to it).
  constructor(grid, duration, onChange) {
    this.loaded = grid;
    this.grid = grid;
    this.duration = duration;
    this.history = [];
    this.taps = [];
    this.onChange = onChange || (() => {});
  }

  apply(next, keepTaps = false) {
    this.history.push(this.grid);
    this.grid = next;
    if (!keepTaps) this.taps = [];
    this.onChange(this.grid);
    return this.grid;
  }

  shiftBarLine(k, from) { return this.apply(shiftBarLine(this.grid, k, from)); }
  nudge(seconds, from) { return this.apply(nudge(this.grid, seconds, from)); }
  scaleTempo(factor, from) { return this.apply(scaleTempo(this.grid, factor, from)); }
  downbeatAt(t) { return this.apply(downbeatAt(this.grid, t)); }
  setMeter(n, from) { return this.apply(setMeter(this.grid, n, from)); }

  // One tap; from the eighth tap of a run on, the grid follows the taps (one undo returns to the grid
  // before the run). Returns the number of taps in the run.
  tap(t, from) {
    if (!Number.isFinite(t)) throw new Error(`tap: a time in seconds, got ${t}`);
    const last = this.taps[this.taps.length - 1];
    if (last !== undefined && !(t > last && t - last < TAP_GAP_S)) this.taps = [];
    if (!this.taps.length) this.tapBase = { grid: this.grid, from, applied: false };
    this.taps.push(t);
    if (this.taps.length >= TAPS_NEEDED) {
      const base = this.tapBase;
      const next = fromTaps(base.grid, this.taps, base.from, this.duration);
      if (base.applied) { this.grid = next; this.onChange(next); } else { this.apply(next, true); base.applied = true; }
    }
    return this.taps.length;
  }

  undo() {
    this.taps = [];
    if (!this.history.length) return false;
    this.grid = this.history.pop();
    this.onChange(this.grid);
    return true;
  }

  edited() { return this.grid !== this.loaded; }
}
