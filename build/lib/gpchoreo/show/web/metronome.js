// The metronome: a click on every beat of the grid, a higher one on beat 1, mixed with the song.
//
// Clicks are AudioBufferSourceNodes started at exact AudioContext times, scheduled a little ahead from a
// timer (the timer may be late by tens of ms; the clicks are not). The song plays in an <audio> element,
// so the song time of an AudioContext time is kept as an anchor (one sample of both clocks), taken again
// whenever the two drift apart by more than DRIFT_S or the song is paused or seeked.
// renderClicks() renders the same clicks into an OfflineAudioContext: what the tests listen to.

export const CLICK_HZ = { down: 1760, beat: 880 };
const CLICK_S = 0.03;
const LOOKAHEAD_S = 0.2;
const TIMER_MS = 25;
const DRIFT_S = 0.015;

// One click: a sine burst that starts at full level (a sharp onset on its beat) and decays over 30 ms.
function clickBuffer(ctx, hz) {
  const n = Math.round(CLICK_S * ctx.sampleRate);
  const buf = ctx.createBuffer(1, n, ctx.sampleRate);
  const x = buf.getChannelData(0);
  for (let i = 0; i < n; i++) {
    const t = i / ctx.sampleRate;
    x[i] = 0.6 * Math.sin(2 * Math.PI * hz * t + Math.PI / 2) * Math.exp(-t / (CLICK_S / 5));
  }
  return buf;
}

function clickBuffers(ctx) {
  return { down: clickBuffer(ctx, CLICK_HZ.down), beat: clickBuffer(ctx, CLICK_HZ.beat) };
}

function startClick(ctx, buffers, when, isDown) {
  const src = ctx.createBufferSource();
  src.buffer = isDown ? buffers.down : buffers.beat;
  src.connect(ctx.destination);
  src.start(Math.max(when, 0));
  return src;
}

// The clicks of `grid` ({times, numbers}, song seconds) from song time `start` to `end`, rendered offline:
// a Float32Array of mono samples, sample 0 at `start`.
export async function renderClicks(grid, start, end, sampleRate = 44100) {
  const length = Math.ceil((end - start) * sampleRate);
  const ctx = new OfflineAudioContext(1, length, sampleRate);
  const buffers = clickBuffers(ctx);
  grid.times.forEach((t, i) => {
    if (t >= start && t < end) startClick(ctx, buffers, t - start, grid.numbers[i] === 1);
  });
  const out = await ctx.startRendering();
  return out.getChannelData(0);
}

export class Metronome {
  // clock(): {playing, song} with song the song time in seconds now; getGrid(): the grid to click.
  constructor(clock, getGrid) {
    this.clock = clock;
    this.getGrid = getGrid;
    this.on = false;
    this.ctx = null;
    this.anchor = null;
    this.pending = [];      // [song time, source] scheduled and not yet played
    this.done = new Set();  // song times already scheduled in this run
    this.timer = null;
  }

  setOn(on) {
    this.on = !!on;
    if (this.on && !this.ctx) {
      const Ctx = window.AudioContext || window.webkitAudioContext;
      this.ctx = new Ctx({ latencyHint: 'interactive' });
      this.buffers = clickBuffers(this.ctx);
    }
    if (this.on && this.ctx.state === 'suspended') this.ctx.resume().catch(() => {});
    if (this.on && !this.timer) this.timer = setInterval(() => this.schedule(), TIMER_MS);
    if (!this.on) { this.reset(); clearInterval(this.timer); this.timer = null; }
    this.schedule();
    return this.on;
  }

  // The clicks of the grid now, song time `start` to `end`, rendered offline (renderClicks).
  render(start, end, sampleRate = 44100) { return renderClicks(this.getGrid(), start, end, sampleRate); }

  // The grid changed, or the song was paused or seeked: forget what was scheduled ahead.
  reset() {
    const now = this.ctx ? this.ctx.currentTime : 0;
    const played = new Set();   // kept, or a beat that clicked a moment ago would click again
    for (const [t, src, when] of this.pending) {
      if (when > now) { try { src.stop(); } catch (e) { /* already ended */ } } else played.add(t);
    }
    this.pending = [];
    this.done = played;
    this.anchor = null;
  }

  schedule() {
    if (!this.on || !this.ctx) return;
    const { playing, song } = this.clock();
    if (!playing || this.ctx.state !== 'running') { if (this.anchor) this.reset(); return; }
    const now = this.ctx.currentTime;
    const predicted = this.anchor ? this.anchor.song + (now - this.anchor.ctx) : null;
    if (predicted === null || Math.abs(predicted - song) > DRIFT_S) {
      if (this.anchor) this.reset();
      this.anchor = { ctx: now, song };
    }
    const from = this.anchor.song + (now - this.anchor.ctx);
    const grid = this.getGrid();
    this.pending = this.pending.filter((p) => p[2] > now - 1);
    for (let i = 0; i < grid.times.length; i++) {
      const t = grid.times[i];
      if (t < from - 0.005 || t > from + LOOKAHEAD_S || this.done.has(t)) continue;
      const when = this.anchor.ctx + (t - this.anchor.song);
      this.pending.push([t, startClick(this.ctx, this.buffers, when, grid.numbers[i] === 1), when]);
      this.done.add(t);
    }
  }
}
