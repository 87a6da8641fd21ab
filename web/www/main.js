// The page: picks a shipped scenario, settles and shakes it on this browser's GPU through the
// library's executor (vibrobed_web.js, built by scripts/web.sh), and draws it every frame.
// ?test=SCENARIO&steps=N&seed=S[&air=0|1][&check=K] runs N steps after settling without drawing
// and prints one console line `vibrobed-web {json}`, every particle's state at step K (500)
// included (scripts/test-web.sh reads it). The live page's window.vibrobedLive() says what it
// shows now, for scripts/web_controls.py, which drives its controls.
import init, { Bed, scenario_names, shader_sources, shipped } from './vibrobed_web.js';

const q = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);
const G = 9.81;

function fail(e) {
  const text = String(e && e.message ? e.message : e);
  $('message').textContent = text;
  console.log('vibrobed-web-error ' + JSON.stringify({ error: text }));
}

async function main() {
  if (!navigator.gpu) {
    fail('This browser has no WebGPU (navigator.gpu is missing): vibrobed needs it to run the bed on ' +
      'the GPU. Chrome or Edge 113+, or Firefox/Safari with WebGPU enabled, have it; ' +
      'the native simulator (vibrobed run) needs no browser.');
    return;
  }
  await init();
  if (q.has('shaders')) await shaders();
  else if (q.has('test')) await test();
  else await live();
}

// The adapter in words, as the browser describes it (wgpu's adapter info is empty on the web).
async function adapterName() {
  const a = await navigator.gpu.requestAdapter();
  if (!a) return 'none';
  const i = a.info || {};
  return [i.vendor, i.architecture, i.device, i.description].filter(Boolean).join(' ') || 'unnamed';
}

// ---- every shader through the browser's compiler ----
async function shaders() {
  const adapter = await navigator.gpu.requestAdapter();
  const device = await adapter.requestDevice({ requiredLimits: { maxStorageBuffersPerShaderStage: adapter.limits.maxStorageBuffersPerShaderStage } });
  const failed = [];
  const all = shader_sources();
  for (const [name, code] of all) {
    const m = device.createShaderModule({ code, label: name });
    const info = await m.getCompilationInfo();
    const errors = info.messages.filter((x) => x.type === 'error');
    if (errors.length) failed.push({ name, errors: errors.map((x) => `${x.lineNum}:${x.linePos} ${x.message}`) });
  }
  console.log('vibrobed-web-shaders ' + JSON.stringify({ compiled: all.length, failed }));
}

// ---- test mode ----
async function test() {
  const name = q.get('test');
  // whole steps: a fraction would end in a step(0) that never reaches the count
  const steps = Math.max(0, Math.floor(Number(q.get('steps') ?? 1000)));
  const seed = Number(q.get('seed') ?? 1);
  const air = q.has('air') ? q.get('air') === '1' : undefined;
  const settle = q.has('settle') ? q.get('settle') === '1' : undefined;
  const limit = q.has('buffer_limit') ? Number(q.get('buffer_limit')) : undefined;
  try {
    const adapter = await adapterName();
    const bed = await Bed.create(name, seed, air, settle, limit);
    const info = bed.info();
    const t0 = performance.now();
    let fr = await bed.step(0);
    while (fr.settling) fr = await bed.step(4096);
    const t1 = performance.now();
    // every particle's state at `check` steps (the horizon of the GPU-against-CPU tests)
    const check = Math.min(steps, Math.max(0, Math.floor(Number(q.get('check') ?? 500))));
    while (fr.steps < check) fr = await bed.step(Math.min(4096, check - fr.steps));
    const early = { steps: fr.steps, t: fr.t,
      state: Array.from(fr.state, (v) => Number(v.toPrecision(9))) };
    while (fr.steps < steps) fr = await bed.step(Math.min(4096, steps - fr.steps));
    const t2 = performance.now();
    const shake = (t2 - t1) / 1000;
    console.log('vibrobed-web ' + JSON.stringify({
      scenario: name, seed, air: info.air, particles: info.particles,
      t: fr.t, steps: fr.steps, delta: fr.delta, kinetic_energy: fr.kinetic_energy,
      bed_height: fr.bed_height, settle_time: fr.settle_time, dt: info.dt,
      adapter, executor: info.executor,
      settle_wall_s: (t1 - t0) / 1000, shake_wall_s: shake,
      particle_steps_per_second: shake > 0 ? info.particles * fr.steps / shake : null,
      // every particle at `check` steps: x, z (m), vx, vz (m/s), ω (rad/s), as
      // scripts/web_check.py compares them
      early,
    }));
  } catch (e) { fail(e); }
}

// ---- the live page ----
const state = { bed: null, info: null, paused: false, generation: 0, hist: [], scale: 1, pad: 0,
  ticks: 0, last: null };

// What the live page shows now, for a test that drives its controls over DevTools
// (scripts/web_controls.py): the controls' values, and the last frame's drive, steps and bed.
window.vibrobedLive = () => ({
  controls: { f: +$('f').value, gamma: +$('gamma').value, air: $('air').checked,
    paused: state.paused, seed: +$('seed_v').textContent, pause_label: $('pause').textContent },
  generation: state.generation, ticks: state.ticks, air: state.info ? state.info.air : null,
  seed: state.info ? state.info.seed : null, message: $('message').textContent,
  frame: state.last && { settling: state.last.settling, steps: state.last.steps, t: state.last.t,
    frequency: state.last.frequency, gamma: state.last.gamma, base_z: state.last.base_z,
    kinetic_energy: state.last.kinetic_energy },
});

function amplitude(f, gamma) { return gamma * G / (2 * Math.PI * f) ** 2; }

function layout(info, f, gamma) {
  const c = $('bed');
  const pad = Math.min(Math.max(amplitude(f, gamma), 0.02 * info.height), 0.5 * info.height);
  state.pad = pad;
  state.scale = Math.min((c.width - 20) / info.width, (c.height - 20) / (info.height + 2 * pad));
}

function draw(fr) {
  const { info, scale, pad } = state;
  const c = $('bed'), g = c.getContext('2d');
  g.fillStyle = '#fff';
  g.fillRect(0, 0, c.width, c.height);
  const x0 = (c.width - info.width * scale) / 2;
  const y0 = c.height - 10 - pad * scale; // the rest height of the base
  const X = (x) => x0 + x * scale, Y = (z) => y0 - z * scale;
  const w = info.walls;
  g.strokeStyle = '#444';
  g.lineWidth = 2;
  g.beginPath();
  for (let k = 0; k < w.length; k += 4) {
    g.moveTo(X(w[k]), Y(w[k + 1] + fr.base_z));
    g.lineTo(X(w[k + 2]), Y(w[k + 3] + fr.base_z));
  }
  g.stroke();
  const xs = fr.xs, n = xs.length / 4;
  const colours = [...info.colours];
  for (let s = 0; s < colours.length; s++) {
    g.fillStyle = colours[s];
    g.beginPath();
    for (let i = 0; i < n; i++) {
      if (xs[4 * i + 3] !== s || (i === 0 && info.tracer)) continue;
      const x = X(xs[4 * i]), y = Y(xs[4 * i + 1]), r = xs[4 * i + 2] * scale;
      g.moveTo(x + r, y);
      g.arc(x, y, r, 0, 2 * Math.PI);
    }
    g.fill();
  }
  if (info.tracer && n > 0) {
    g.fillStyle = '#20c040';
    g.beginPath();
    g.arc(X(xs[0]), Y(xs[1]), Math.max(xs[2] * scale, 3), 0, 2 * Math.PI);
    g.fill();
  }
}

function plot() {
  const c = $('plot'), g = c.getContext('2d'), h = state.hist;
  g.fillStyle = '#fff';
  g.fillRect(0, 0, c.width, c.height);
  const L = 50, R = c.width - 50, T = 20, B = c.height - 30;
  g.strokeStyle = '#999';
  g.lineWidth = 1;
  g.strokeRect(L, T, R - L, B - T);
  g.fillStyle = '#222';
  g.font = '12px sans-serif';
  g.fillText('Δ(t) (black, ±0.5)   kinetic energy (grey, log, 1e-9 to 1e-3 J)', L, 14);
  if (h.length < 2) return;
  const t0 = h[0].t, t1 = h[h.length - 1].t || 1;
  const X = (t) => L + (R - L) * (t - t0) / Math.max(t1 - t0, 1e-9);
  g.fillText(`${t0.toFixed(4)} s`, L, B + 16);
  g.fillText(`${t1.toFixed(4)} s`, R - 50, B + 16);
  g.fillText('+0.5', 10, T + 4);
  g.fillText('0', 30, (T + B) / 2 + 4);
  g.fillText('-0.5', 10, B);
  g.strokeStyle = '#ddd';
  g.beginPath(); g.moveTo(L, (T + B) / 2); g.lineTo(R, (T + B) / 2); g.stroke();
  const line = (colour, y) => {
    g.strokeStyle = colour;
    g.lineWidth = 1.5;
    g.beginPath();
    h.forEach((p, i) => (i ? g.lineTo : g.moveTo).call(g, X(p.t), y(p)));
    g.stroke();
  };
  line('#888', (p) => B - (B - T) * Math.min(Math.max((Math.log10(Math.max(p.ke, 1e-12)) + 9) / 6, 0), 1));
  line('#000', (p) => (T + B) / 2 - (B - T) * Math.min(Math.max(p.delta, -0.5), 0.5));
}

function stats(fr, fps, psps) {
  const i = state.info;
  $('stats').textContent = [
    `${i.description}`,
    `${i.particles} particles, ${i.air ? 'with air' : 'in vacuum'}, Δt ${(i.dt * 1e6).toFixed(3)} µs`,
    `adapter  ${i.adapter}`,
    `executor ${i.executor}`,
    fr.settling ? `settling: ${fr.settle_time.toFixed(3)} s` :
      `t ${fr.t.toFixed(4)} s  (settled in ${fr.settle_time.toFixed(3)} s)  f ${fr.frequency} Hz  Γ ${fr.gamma.toFixed(2)}`,
    `Δ ${fr.delta.toFixed(4)}   kinetic energy ${fr.kinetic_energy.toExponential(3)} J   bed height ${(fr.bed_height * 1e3).toFixed(2)} mm`,
    `${fps.toFixed(1)} frames/s   ${(psps / 1e6).toFixed(2)} M particle-steps/s`,
  ].join('\n');
}

async function start(seed) {
  const generation = ++state.generation;
  $('message').textContent = '';
  state.hist = [];
  state.last = null;
  // the bed let go of gives its GPU device back now (a step in flight holds its own share)
  if (state.bed) state.bed.free();
  state.bed = null;
  $('seed_v').textContent = seed;
  try {
    const settle = q.get('settle') === '0' ? false : undefined;
    const bed = await Bed.create($('scenario').value, seed, $('air').checked, settle, undefined);
    if (generation !== state.generation) { bed.free(); return; }
    state.bed = bed;
    state.info = bed.info();
    state.info.adapter = await adapterName();
    layout(state.info, +$('f').value, +$('gamma').value);
    if (+$('f').value !== state.info.frequency || +$('gamma').value !== state.info.gamma) {
      bed.set_drive(+$('f').value, +$('gamma').value);
    }
  } catch (e) { fail(e); return; }
  let frames = 0, steps = 0, since = performance.now(), fps = 0, psps = 0, told = false;
  // ?bench=S: frames and particle-steps a second over the first S seconds of shaking, drawn
  const bench = { s: Number(q.get('bench') ?? 0), t0: null, frames: 0, steps: 0 };
  const loop = async () => {
    if (generation !== state.generation) return;
    state.ticks++;
    if (!state.paused) try {
      const fr = await state.bed.step(+$('spf').value);
      if (generation !== state.generation) return;
      state.last = fr;
      draw(fr);
      steps += fr.advanced;
      if (!fr.settling) {
        state.hist.push({ t: fr.t, delta: fr.delta, ke: fr.kinetic_energy });
        if (state.hist.length > 2000) state.hist.splice(0, state.hist.length - 2000);
      }
      {
        if (!told) {
          told = true;
          const r = $('bed').getBoundingClientRect();
          console.log('vibrobed-web-drawn ' + JSON.stringify({
            scale_px_per_m: state.scale, canvas: [r.left, r.top, r.width, r.height],
            counts: [...state.info.counts], diameters: [...state.info.diameters],
            colours: [...state.info.colours], tracer_species: state.info.tracer ? fr.xs[3] : -1,
            adapter: state.info.adapter, settling: fr.settling, steps: fr.steps,
          }));
        }
      }
      plot();
      frames++;
      if (bench.s > 0 && !fr.settling) {
        if (bench.t0 === null) bench.t0 = performance.now();
        else { bench.frames++; bench.steps += fr.advanced; }
        const el = (performance.now() - bench.t0) / 1000;
        if (el >= bench.s) {
          console.log('vibrobed-web-bench ' + JSON.stringify({
            scenario: $('scenario').value, air: state.info.air, particles: state.info.particles,
            steps_a_frame: +$('spf').value, seconds: el, frames: bench.frames,
            frames_per_second: bench.frames / el,
            particle_steps_per_second: state.info.particles * bench.steps / el,
            adapter: state.info.adapter, executor: state.info.executor,
          }));
          bench.s = 0;
        }
      }
      const now = performance.now();
      if (now - since > 1000) {
        fps = frames * 1000 / (now - since);
        psps = state.info.particles * steps * 1000 / (now - since);
        frames = 0; steps = 0; since = now;
      }
      stats(fr, fps, psps);
    } catch (e) {
      // a failed step, or a fault in drawing: the message says it, the loop stops
      if (generation === state.generation) fail(e);
      return;
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}

async function live() {
  const names = scenario_names();
  const sel = $('scenario');
  for (const n of names) sel.add(new Option(n, n));
  sel.value = q.get('scenario') ?? 'mixture-a';
  const asShipped = () => {
    // the sliders and the air box start where the scenario stands
    let i;
    try { i = shipped(sel.value); } catch (e) { fail(e); return false; }
    $('air').checked = i.air;
    $('f').value = i.frequency;
    $('gamma').value = i.gamma;
    show();
    return true;
  };
  const show = () => {
    $('f_v').textContent = $('f').value;
    $('gamma_v').textContent = (+$('gamma').value).toFixed(2);
    $('spf_v').textContent = $('spf').value;
  };
  const drive = () => {
    show();
    if (!state.bed) return;
    try {
      state.bed.set_drive(+$('f').value, +$('gamma').value);
      layout(state.info, +$('f').value, +$('gamma').value);
    } catch (e) { fail(e); }
  };
  $('f').addEventListener('input', drive);
  $('gamma').addEventListener('input', drive);
  $('spf').addEventListener('input', show);
  $('spf').value = q.get('spf') ?? 512;
  $('pause').onclick = () => {
    state.paused = !state.paused;
    $('pause').textContent = state.paused ? 'go on' : 'pause';
  };
  $('reset').onclick = () => start(1 + Math.floor(Math.random() * 1e6));
  $('air').onchange = () => start(+$('seed_v').textContent || 1);
  sel.onchange = () => { if (asShipped()) start(1); };
  if (asShipped()) start(Number(q.get('seed') ?? 1));
}

main().catch(fail);
