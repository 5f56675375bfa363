// Kiln's grading page: the live frame (before/after split, orbit camera), the tonemap curve
// editor, the grade controls and the LUT panel. Plain ES modules, no build step.
//
// Data flow: every control edits `state`; `changed()` rebuilds the recipe, validates it here
// (recipe.js mirrors lut-tools' checks) and, when valid, `sender` PUTs it to /api/recipe. Sends
// are coalesced: at most two requests in flight and one per `minInterval`, the newest recipe
// always wins (the server also replaces a LUT still waiting for a frame with a newer one), so a
// drag never queues stale bakes. The frame is fetched with /api/frame/next (a long poll that the
// render loop answers as soon as the frame in progress ends) only while a change is on its way;
// the events stream (/api/events) drives the status bar and tells the page about LUTs from
// elsewhere (HTTP, file watch).

import { HABLE_PRESETS, PIECEWISE_PRESETS, HABLE_FIELDS, PIECEWISE_FIELDS, OP_ORDER, DEFAULT_LOG2_OFFSET, presetNames, compileRecipe, resolveTonemap, mergeOrder, moveOp, srgbDecode, srgbEncode, displayEncode } from "./recipe.js";

const $ = (id) => document.getElementById(id);
// Downloads: `?format=` names, and their file endings where the name is not one.
const FORMATS = ["cube", "spi3d", "3dl", "csp", "clf", "vf", "pandora", "exr", "png", "tiff", "hald"];
const EXTENSION = { hald: "hald.png", pandora: "mga", tiff: "tif" };
// Uploads: every file ending the server's `?format=` knows (the rest are sniffed from content).
// The identity lattice to grade in another tool (`/api/identity?format=`).
const IDENTITY_FORMATS = ["png", "tif", "exr"];
const UPLOAD_EXTENSIONS = ["cube", "itx", "look", "spi3d", "spi1d", "3dl", "lut", "cub", "vf", "mga", "m3d", "csp", "clf", "ctf", "xml", "exr", "png", "tif", "tiff"];

// ---------------------------------------------------------------- state and the recipe
// White balance at D65's correlated colour temperature is left out of the recipe.
const WB_NEUTRAL = 6504;
const GRADE_DEFAULTS = () => ({
  whiteBalance: WB_NEUTRAL,
  exposure: 0,
  cdl: { slope: [1, 1, 1], offset: [0, 0, 0], power: [1, 1, 1], saturation: 1 },
  multiply: [1, 1, 1],
  saturation: 1,
  contrast: { amount: 1, pivot: 0.18 },
  lgg: { lift: [0, 0, 0], gamma: [1, 1, 1], gain: [1, 1, 1] },
});
const state = {
  ...GRADE_DEFAULTS(),
  // The ops' order; a multiply after the tonemap is the talk's tint.
  order: [...OP_ORDER],
  // curve "none": a grade without a tonemap (a CDL from set, say).
  tonemap: { curve: "hable", preset: "uncharted2-blog", params: { ...HABLE_PRESETS["uncharted2-blog"] } },
  domainMax: 2,
  // The lattice spacing (`shaper`, and `log2_offset` for log2), kept with any other domain field
  // from the recipe the page started from.
  domain: { shaper: "srgb" },
  input: "srgb",
  output: "srgb",
  size: 33,
};
const multiplyAfter = (s = state) => s.order.indexOf("multiply") > s.order.indexOf("tonemap");
const setMultiplyAfter = (after) => { state.order = moveOp(state.order, "multiply", after ? "tonemap" : null); };

const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);

/** Each op of `state`, or null where it is the identity (left out of the recipe). */
function opOf(key, s) {
  switch (key) {
    case "white_balance": return s.whiteBalance !== WB_NEUTRAL ? { op: "white_balance", temperature: s.whiteBalance } : null;
    case "exposure": return s.exposure !== 0 ? { op: "exposure", stops: s.exposure } : null;
    case "cdl": {
      const cdl = s.cdl;
      return same(cdl, GRADE_DEFAULTS().cdl) ? null : { op: "cdl", slope: [...cdl.slope], offset: [...cdl.offset], power: [...cdl.power], saturation: cdl.saturation };
    }
    case "multiply": return same(s.multiply, [1, 1, 1]) ? null : { op: "multiply", rgb: [...s.multiply] };
    case "saturation": return s.saturation !== 1 ? { op: "saturation", amount: s.saturation } : null;
    case "contrast": return s.contrast.amount !== 1 ? { op: "contrast", amount: s.contrast.amount, pivot: s.contrast.pivot } : null;
    case "lift_gamma_gain": return same(s.lgg, GRADE_DEFAULTS().lgg) ? null : { op: "lift_gamma_gain", lift: [...s.lgg.lift], gamma: [...s.lgg.gamma], gain: [...s.lgg.gain] };
    case "tonemap": {
      const t = s.tonemap;
      if (t.curve === "none") return null;
      const tonemap = { op: "tonemap", curve: t.curve };
      if (t.preset) tonemap.preset = t.preset;
      for (const f of t.curve === "hable" ? HABLE_FIELDS : PIECEWISE_FIELDS) tonemap[f] = t.params[f];
      return tonemap;
    }
    default: return null;
  }
}

/** The recipe for `state`: its ops in `state.order`, identity ops left out. */
export function buildRecipe(s = state) {
  const ops = s.order.map((key) => opOf(key, s)).filter(Boolean);
  const recipe = { domain: { ...s.domain, max: s.domainMax }, ops, output: s.output };
  if (s.input !== "srgb") recipe.input = s.input;
  return recipe;
}

/**
 * Takes a recipe the server already uses: its ops, their order, and what the page has no control
 * for, so that the page's next change sends the same recipe with that change. Returns the ops the
 * recipe repeats: the page has one control for each, so it keeps the last one's values.
 */
function importRecipe(recipe) {
  Object.assign(state, GRADE_DEFAULTS());
  const { max, ...domain } = recipe.domain ?? {};
  if (max) state.domainMax = max;
  state.domain = { shaper: "srgb", ...domain };
  state.input = recipe.input ?? "srgb";
  state.output = recipe.output ?? "srgb";
  state.order = mergeOrder((recipe.ops || []).map((op) => op.op));
  if (!(recipe.ops || []).some((op) => op.op === "tonemap")) state.tonemap = { curve: "none", preset: "", params: {} };
  for (const op of recipe.ops || []) {
    switch (op.op) {
      case "white_balance": state.whiteBalance = op.temperature; break;
      case "exposure": state.exposure = op.stops; break;
      case "cdl": state.cdl = { slope: op.slope ?? [1, 1, 1], offset: op.offset ?? [0, 0, 0], power: op.power ?? [1, 1, 1], saturation: op.saturation ?? 1 }; break;
      case "multiply": state.multiply = [...op.rgb]; break;
      case "saturation": state.saturation = op.amount; break;
      case "contrast": state.contrast = { amount: op.amount, pivot: op.pivot ?? 0.18 }; break;
      case "lift_gamma_gain": state.lgg = { lift: op.lift ?? [0, 0, 0], gamma: op.gamma ?? [1, 1, 1], gain: op.gain ?? [1, 1, 1] }; break;
      case "tonemap": {
        const r = resolveTonemap(op);
        if (r.curve) {
          state.tonemap = { curve: r.family, preset: op.preset ?? "", params: { ...r.curve.params } };
        }
        break;
      }
      default: break; // lut-tools has no other ops (it refuses unknown ones)
    }
  }
  const names = (recipe.ops || []).map((op) => op.op);
  return [...new Set(names.filter((n, i) => names.indexOf(n) !== i))];
}

// ---------------------------------------------------------------- controls
/** A labelled slider with a number field, both editing `get()`/`set(v)`. */
function control(parent, { id, label, min, max, step, get, set, title }) {
  const row = document.createElement("div");
  row.className = "ctl";
  row.innerHTML = `<label for="${id}"></label><input type="range" id="${id}"><input type="number" id="${id}-n">`;
  row.querySelector("label").textContent = label;
  if (title) row.title = title;
  const range = row.children[1], number = row.children[2];
  range.min = min; range.max = max; range.step = step ?? (max - min) / 1000;
  number.step = "any";
  number.setAttribute("aria-label", `${label} (value)`);
  const show = () => { const v = get(); range.value = v; number.value = +(+v).toPrecision(6); };
  range.addEventListener("input", (e) => { set(+range.value); number.value = +(+range.value).toPrecision(6); changed(e); });
  number.addEventListener("input", (e) => { const v = number.value === "" ? NaN : +number.value; set(v); if (Number.isFinite(v)) range.value = v; changed(e); });
  row.show = show;
  show();
  parent.appendChild(row);
  controls.push(row);
  return row;
}
const controls = [];
const refreshControls = () => { controls.forEach((c) => c.show()); $("multiply-after").checked = multiplyAfter(); };

const RGB = ["R", "G", "B"];
function buildGrade() {
  const root = $("grade-controls");
  const heading = (t) => { const h = document.createElement("h3"); h.textContent = t; root.appendChild(h); };
  heading("White balance");
  control(root, { id: "white-balance", label: "white balance (K, from daylight to D65)", min: 4000, max: 25000, step: 10, get: () => state.whiteBalance, set: (v) => (state.whiteBalance = v) });
  heading("Exposure");
  control(root, { id: "exposure", label: "exposure (stops)", min: -4, max: 4, step: 0.01, get: () => state.exposure, set: (v) => (state.exposure = v) });
  heading("CDL");
  for (const [key, lo, hi] of [["slope", 0, 2], ["offset", -0.2, 0.2], ["power", 0.2, 3]]) {
    RGB.forEach((ch, i) => control(root, { id: `cdl-${key}-${i}`, label: `${key} ${ch}`, min: lo, max: hi, get: () => state.cdl[key][i], set: (v) => (state.cdl[key][i] = v) }));
  }
  control(root, { id: "cdl-saturation", label: "saturation", min: 0, max: 2, get: () => state.cdl.saturation, set: (v) => (state.cdl.saturation = v) });
  heading("Multiply (tint)");
  RGB.forEach((ch, i) => control(root, { id: `multiply-${i}`, label: `multiply ${ch}`, min: 0, max: 2, get: () => state.multiply[i], set: (v) => (state.multiply[i] = v) }));
  heading("Saturation and contrast");
  control(root, { id: "saturation", label: "saturation", min: 0, max: 2, get: () => state.saturation, set: (v) => (state.saturation = v) });
  control(root, { id: "contrast", label: "contrast", min: 0.25, max: 3, get: () => state.contrast.amount, set: (v) => (state.contrast.amount = v) });
  control(root, { id: "pivot", label: "contrast pivot", min: 0.01, max: 1, get: () => state.contrast.pivot, set: (v) => (state.contrast.pivot = v) });
  heading("Lift / gamma / gain");
  for (const [key, lo, hi] of [["lift", -0.5, 0.5], ["gamma", 0.2, 3], ["gain", 0, 2]]) {
    RGB.forEach((ch, i) => control(root, { id: `lgg-${key}-${i}`, label: `${key} ${ch}`, min: lo, max: hi, get: () => state.lgg[key][i], set: (v) => (state.lgg[key][i] = v) }));
  }
  const tint = $("tint");
  tint.addEventListener("input", (e) => {
    const hex = tint.value;
    state.multiply = [1, 3, 5].map((k) => +srgbDecode(parseInt(hex.slice(k, k + 2), 16) / 255).toFixed(4));
    refreshControls();
    changed(e);
  });
  $("cyan").addEventListener("click", (e) => {
    // lut-tools/recipes/uncharted4-talk-cyan.json: multiply [0.85, 1, 1] after the curve.
    state.multiply = [0.85, 1, 1];
    setMultiplyAfter(true);
    refreshControls();
    changed(e);
  });
  $("multiply-after").addEventListener("change", (e) => { setMultiplyAfter($("multiply-after").checked); changed(e); });
  $("reset-grade").addEventListener("click", (e) => { Object.assign(state, GRADE_DEFAULTS()); setMultiplyAfter(false); refreshControls(); changed(e); });
}

const HABLE_RANGES = { shoulder_strength: [0, 1], linear_strength: [0, 1], linear_angle: [0, 1], toe_strength: [0, 1], toe_numerator: [0, 0.1], toe_denominator: [0, 1], white_point: [0, 20], exposure_bias: [-4, 4] };
const PIECEWISE_RANGES = { toe_strength: [0, 1], toe_length: [0, 1], shoulder_strength: [0, 16], shoulder_length: [0.00001, 1], shoulder_angle: [0, 1], gamma: [0.1, 3], exposure_bias: [-4, 4] };
const HABLE_LABELS = { shoulder_strength: "shoulder A", linear_strength: "linear B", linear_angle: "linear angle C", toe_strength: "toe D", toe_numerator: "toe num. E", toe_denominator: "toe denom. F", white_point: "white point W", exposure_bias: "bias (stops)" };

function buildTonemapParams() {
  const root = $("tonemap-params");
  root.replaceChildren();
  controls.splice(0, controls.length, ...controls.filter((c) => !c.dataset.tonemap));
  const t = state.tonemap;
  const hable = t.curve === "hable";
  for (const f of t.curve === "none" ? [] : hable ? HABLE_FIELDS : PIECEWISE_FIELDS) {
    let [lo, hi] = (hable ? HABLE_RANGES : PIECEWISE_RANGES)[f];
    const v = t.params[f];
    if (v < lo || v > hi) { lo = Math.min(lo, v - Math.abs(v)); hi = Math.max(hi, v + Math.abs(v)); }
    const row = control(root, { id: `tm-${f}`, label: hable ? HABLE_LABELS[f] : f.replace(/_/g, " "), title: f, min: lo, max: hi, get: () => state.tonemap.params[f], set: (x) => (state.tonemap.params[f] = x) });
    row.dataset.tonemap = f;
  }
  const presets = $("preset");
  presets.replaceChildren(...presetNames().filter(([, fam]) => fam === t.curve).map(([n]) => new Option(n, n)), new Option(t.curve === "none" ? "(no tonemap)" : "(custom)", ""));
  presets.disabled = t.curve === "none";
  presets.value = t.preset && presetNames().some(([n]) => n === t.preset) ? t.preset : "";
  $("curve-family").value = t.curve;
}

function setPreset(name) {
  const fam = presetNames().find(([n]) => n === name)?.[1] ?? state.tonemap.curve;
  const base = fam === "hable" ? HABLE_PRESETS[name] : PIECEWISE_PRESETS[name];
  state.tonemap = { curve: fam, preset: name, params: { ...(base ?? state.tonemap.params) } };
  buildTonemapParams();
}

// ---------------------------------------------------------------- validation and the curve
let compiled = null;

function showValidation(result, source) {
  const tmErr = $("tonemap-error"), grErr = $("grade-error"), warn = $("tonemap-warning");
  document.querySelectorAll("[aria-invalid=true]").forEach((el) => el.removeAttribute("aria-invalid"));
  tmErr.hidden = grErr.hidden = true;
  if (!result.ok) {
    const box = result.op === "tonemap" ? tmErr : grErr;
    box.textContent = `${result.field}: ${result.message} — not sent`;
    box.hidden = false;
    const f = result.opField && result.opField.replace(/\[\d\]$/, "");
    if (result.op === "tonemap" && f) {
      for (const id of [`tm-${f}`, `tm-${f}-n`]) $(id)?.setAttribute("aria-invalid", "true");
    }
    if (result.field === "domain.log2_offset") $("log2-offset").setAttribute("aria-invalid", "true");
    // The control being edited too (a pole is reported on shoulder_strength, as lut-tools does).
    if (source?.target?.closest?.(".ctl")) source.target.setAttribute("aria-invalid", "true");
    return;
  }
  warn.hidden = result.warnings.length === 0;
  warn.textContent = result.warnings.join("; ");
}

function drawCurve() {
  const cv = $("curve"), g = cv.getContext("2d");
  const W = cv.width, H = cv.height, pad = 22;
  const max = state.domainMax;
  g.fillStyle = "#0a0a0a"; g.fillRect(0, 0, W, H);
  const X = (u) => pad + (u / max) * (W - pad - 6), Y = (y) => H - pad - y * (H - pad - 8);
  g.strokeStyle = "#2a2a2a"; g.lineWidth = 1; g.font = "10px system-ui"; g.fillStyle = "#777";
  const tick = max <= 2 ? 0.5 : max / 4;
  for (let u = 0; u <= max + 1e-9; u += tick) { g.beginPath(); g.moveTo(X(u), Y(0)); g.lineTo(X(u), Y(1)); g.stroke(); g.fillText(u.toFixed(1), X(u) - 7, H - 8); }
  for (const y of [0, 0.5, 1]) { g.beginPath(); g.moveTo(X(0), Y(y)); g.lineTo(X(max), Y(y)); g.stroke(); g.fillText(y.toFixed(1), 2, Y(y) + 3); }
  const legend = $("curve-legend");
  const tonemapOp = buildRecipe().ops.find((o) => o.op === "tonemap");
  const r = tonemapOp ? resolveTonemap(tonemapOp) : { curve: null };
  if (r.error) { legend.textContent = "the curve is invalid"; return; }
  const curve = r.curve;
  const decode = state.input === "linear" ? (u) => u : srgbDecode;
  const encode = state.output === "linear" ? (x) => x : displayEncode;
  const N = 240;
  // The whole recipe on the grey axis, per channel (thin), when the grade is not neutral.
  if (compiled?.ok && (buildRecipe().ops.length > 1 || !curve)) {
    ["#f66", "#6f6", "#69f"].forEach((col, c) => {
      g.strokeStyle = col; g.globalAlpha = 0.6; g.beginPath();
      for (let i = 0; i <= N; i++) { const u = (i / N) * max; const y = compiled.eval([u, u, u])[c]; i ? g.lineTo(X(u), Y(y)) : g.moveTo(X(u), Y(y)); }
      g.stroke(); g.globalAlpha = 1;
    });
  }
  const inputName = state.input === "linear" ? "linear" : "sRGB-encoded";
  const outputName = state.output === "linear" ? "linear" : "display sRGB";
  if (!curve) { legend.textContent = `no tonemap: the grade alone · x: LUT input (${inputName}, 0–${max}) · y: ${outputName}`; return; }
  // The tonemap alone: the output against the LUT input.
  g.strokeStyle = "#eee"; g.lineWidth = 2; g.beginPath();
  for (let i = 0; i <= N; i++) {
    const u = (i / N) * max;
    const y = encode(curve.eval(decode(u)));
    i ? g.lineTo(X(u), Y(Number.isFinite(y) ? y : 0)) : g.moveTo(X(u), Y(y));
  }
  g.stroke(); g.lineWidth = 1;
  const wp = curve.whitePoint();
  if (wp === null) {
    legend.textContent = "white point: W = 0, unnormalised curve";
  } else {
    const uw = state.input === "linear" ? wp : srgbEncode(wp);
    const inside = uw <= max;
    g.strokeStyle = "#fc6"; g.setLineDash([3, 3]); g.beginPath(); g.moveTo(X(Math.min(uw, max)), Y(0)); g.lineTo(X(Math.min(uw, max)), Y(1)); g.stroke(); g.setLineDash([]);
    g.fillStyle = "#fc6"; g.fillText(inside ? "W" : "W →", X(Math.min(uw, max)) - (inside ? 3 : 22), 12);
    legend.textContent = `white point: linear ${wp.toFixed(3)} = input ${uw.toFixed(3)}${state.input === "linear" ? "" : " sRGB"}${inside ? "" : " (beyond the domain, at the right edge)"} · x: LUT input (${inputName}, 0–${max}) · y: ${outputName}`;
  }
}

// ---------------------------------------------------------------- sending (coalesced)
// Measured on the 2-core machine at 960×540 (web-ui/tests/latency.test.mjs): two in flight with a
// 30 ms floor beat one in flight (p50 +70 ms) and sending once per frame just before its end.
const sender = { inFlight: 0, dirty: false, lastSent: 0, minInterval: 30, timer: 0, seq: 0, maxInFlight: 2, floor: 30 };
const ourIds = new Set();
/** What the server bounds recipes by (`GET /api/settings`), for `compileRecipe`. */
const limits = {};
const latency = { inputs: [], applied: [], paints: [], samples: [], log: [] };

function changed(event) {
  const t = event?.timeStamp ?? performance.now();
  compiled = compileRecipe(buildRecipe(), limits);
  showValidation(compiled, event);
  drawCurve();
  if (!compiled.ok) {
    sender.dirty = false; // nothing is sent for an invalid curve
    latency.inputs = [];
    return;
  }
  latency.inputs.push({ seq: ++sender.seq, t });
  sender.dirty = true;
  setLive(true);
  pump();
}

function pump() {
  if (!sender.dirty || sender.inFlight >= sender.maxInFlight) return;
  const wait = sender.lastSent + sender.minInterval - performance.now();
  if (wait > 0) {
    if (!sender.timer) sender.timer = setTimeout(() => { sender.timer = 0; pump(); }, wait);
    return;
  }
  sender.dirty = false;
  sendRecipe(buildRecipe(), sender.seq);
}

async function sendRecipe(recipe, seq) {
  sender.inFlight++;
  sender.lastSent = performance.now();
  const sentAt = sender.lastSent;
  watchFrames();
  try {
    const res = await fetch(`/api/recipe?size=${state.size}`, { method: "PUT", headers: { "content-type": "application/json" }, body: JSON.stringify(recipe) });
    const body = await res.json().catch(() => ({}));
    if (!res.ok) {
      showError(`${res.status} ${body.error ?? ""}: ${body.detail ?? res.statusText}`);
      latency.inputs = latency.inputs.filter((i) => i.seq > seq);
      return;
    }
    ourIds.add(body.id);
    if ($("st-lut").textContent === body.id) showLut(body.id, body.source);
    sender.minInterval = Math.max(sender.floor, (body.bake_ms ?? 0) * 1.5);
    if (body.applied) {
      clearError("ui");
      $("st-reload").textContent = `${body.latency_ms.toFixed(0)} ms server`;
      latency.applied.push({ seq, frame: body.frame });
      latency.log.push({ seq, frame: body.frame, sent: sentAt, answered: performance.now(), server_ms: body.latency_ms });
      if (latency.log.length > 200) latency.log.splice(0, latency.log.length - 200);
      resolveLatencies();
    }
  } catch (e) {
    showError(`sending the recipe failed: ${e.message}`);
  } finally {
    sender.inFlight--;
    pump();
    setLive(waitingForFrame());
  }
}

// Input → painted: an input is on screen once a frame at or after the one that first showed a
// recipe sent after it has been painted.
function resolveLatencies() {
  for (const a of latency.applied) {
    const p = latency.paints.find((q) => q.frame >= a.frame);
    if (!p) continue;
    a.done = true;
    const shown = latency.inputs.filter((i) => i.seq <= a.seq);
    latency.inputs = latency.inputs.filter((i) => i.seq > a.seq);
    for (const i of shown) latency.samples.push(p.t - i.t);
    if (shown.length) {
      const ms = p.t - shown[shown.length - 1].t;
      $("st-reload").textContent = `${ms.toFixed(0)} ms input→paint`;
    }
  }
  latency.applied = latency.applied.filter((a) => !a.done);
  if (latency.samples.length > 1000) latency.samples.splice(0, latency.samples.length - 1000);
  if (latency.paints.length > 64) latency.paints.splice(0, latency.paints.length - 64);
}

// ---------------------------------------------------------------- frames
const view = { painted: 0, fetched: 0, lut: null, polls: 0, need: 0 };

const waitingForFrame = () => sender.inFlight > 0 || sender.dirty || latency.applied.length > 0 || camera.inFlight || camera.dirty ||
  view.painted < view.need || (frameEvents.lut && frameEvents.lut !== view.lut);

/** Keeps a /api/frame/next request outstanding while something is on its way. */
function watchFrames(need = 0) {
  view.need = Math.max(view.need, need);
  if (view.polls === 0) pollFrame();
}

// Two polls overlap: as soon as one frame's headers arrive the next request goes out, so the
// server's wait for the following frame runs while this one is decoded and painted.
async function pollFrame() {
  view.polls++;
  let chained = false;
  const tStart = performance.now();
  try {
    const res = await fetch(`/api/frame/next?format=${FRAME_FORMAT}&after=${Math.max(view.painted, view.fetched)}`, { cache: "no-store" });
    if (!res.ok) throw new Error(`${res.status}`);
    if (res.status === 204) return; // no newer frame yet (on-change rendering): ask again if still waiting
    const tHeaders = performance.now();
    const frame = +res.headers.get("x-kiln-frame");
    const lut = res.headers.get("x-kiln-lut-id");
    view.fetched = Math.max(view.fetched, frame);
    if (view.polls < 2 && waitingForFrame()) { chained = true; pollFrame(); }
    const image = await frameImage(res);
    const tImage = performance.now(); // body read (and a JPEG decoded)
    if (frame > view.painted) {
      paint($("after"), image);
      view.painted = frame;
      view.lut = lut;
      await afterPaint();
      latency.paints.push({ frame, t: performance.now(), tStart, tHeaders, tImage });
      window.__kiln.painted = { frame, lut };
      resolveLatencies();
    } else if (image.close) image.close();
  } catch (e) {
    if (e.name !== "AbortError") await new Promise((r) => setTimeout(r, 200));
  } finally {
    view.polls--;
  }
  if (!chained && view.polls === 0 && waitingForFrame()) pollFrame();
  else if (view.polls === 0) setLive(waitingForFrame());
}

/** Marks the frame as streaming changes (cheaper scaling, see style.css) or settled. */
function setLive(on) {
  $("stage").classList.toggle("live", on);
}

// On loopback, frames come as raw RGBA: 2 MB cost less than a JPEG encode on the server and a
// decode here, on the same cores as the renderer. From another host (a forwarded port), JPEG.
// `?frames=jpeg|rgba` picks one.
const LOOPBACK = ["127.0.0.1", "localhost", "[::1]"].includes(location.hostname);
const FRAME_FORMAT = new URLSearchParams(location.search).get("frames") ?? (LOOPBACK ? "rgba" : "jpeg");

async function frameImage(res) {
  if (FRAME_FORMAT !== "rgba") return createImageBitmap(await res.blob());
  const w = +res.headers.get("x-kiln-width"), h = +res.headers.get("x-kiln-height");
  const bytes = new Uint8ClampedArray(await res.arrayBuffer());
  if (!(w > 0 && h > 0) || bytes.length !== w * h * 4) throw new Error(`a ${w}×${h} frame of ${bytes.length} bytes`);
  return new ImageData(bytes, w, h);
}

/** Draws an ImageData (raw frames) or an ImageBitmap (decoded ones, closed here). */
function paint(canvas, image) {
  if (canvas.width !== image.width || canvas.height !== image.height) { canvas.width = image.width; canvas.height = image.height; }
  const g = canvas.getContext("2d");
  if (image instanceof ImageData) g.putImageData(image, 0, 0);
  else { g.drawImage(image, 0, 0); image.close(); }
  $("noframe").hidden = true;
}

// Resolves once the frame holding the last canvas change has been painted.
const afterPaint = () => new Promise((r) => requestAnimationFrame(() => { const ch = new MessageChannel(); ch.port1.onmessage = () => r(); ch.port2.postMessage(0); }));

let beforeLoading = false;
async function loadBefore() {
  if (!$("compare").checked || beforeLoading) return;
  beforeLoading = true;
  try {
    const res = await fetch(`/api/frame/before?format=${FRAME_FORMAT}`, { cache: "no-store" });
    if (res.ok) paint($("before"), await frameImage(res));
  } finally { beforeLoading = false; }
}

function layoutSplit() {
  const on = $("compare").checked;
  const before = $("before"), line = $("split-line"), stage = $("stage"), after = $("after");
  before.hidden = line.hidden = !on;
  $("split").disabled = !on;
  if (!on) return;
  // The drawn image's box inside the stage (object-fit: contain).
  const sw = stage.clientWidth, sh = stage.clientHeight;
  const scale = Math.min(sw / after.width, sh / after.height);
  const w = after.width * scale, left = (sw - w) / 2;
  const x = left + (w * $("split").value) / 100;
  before.style.clipPath = `inset(0 ${sw - x}px 0 0)`;
  line.style.left = `${x - 1}px`;
}

// ---------------------------------------------------------------- camera orbit
const camera = { cam: null, yaw: 0, pitch: 0, radius: 1, inFlight: false, dirty: false };

async function loadCamera() {
  const res = await fetch("/api/camera");
  if (!res.ok) return;
  camera.cam = (await res.json()).camera;
  const [px, py, pz] = camera.cam.position, [tx, ty, tz] = camera.cam.target;
  const d = [px - tx, py - ty, pz - tz];
  camera.radius = Math.hypot(...d);
  camera.yaw = Math.atan2(d[0], d[2]);
  camera.pitch = Math.asin(d[1] / camera.radius);
}

function orbit(dYaw, dPitch) {
  if (!camera.cam) return;
  camera.yaw += dYaw;
  camera.pitch = Math.max(-1.45, Math.min(1.45, camera.pitch + dPitch));
  camera.dirty = true;
  setLive(true);
  sendCamera();
}

async function sendCamera() {
  if (camera.inFlight || !camera.dirty) return;
  camera.dirty = false;
  camera.inFlight = true;
  const [tx, ty, tz] = camera.cam.target, r = camera.radius;
  const position = [tx + r * Math.cos(camera.pitch) * Math.sin(camera.yaw), ty + r * Math.sin(camera.pitch), tz + r * Math.cos(camera.pitch) * Math.cos(camera.yaw)];
  watchFrames();
  try {
    const res = await fetch("/api/camera", { method: "PUT", headers: { "content-type": "application/json" }, body: JSON.stringify({ position }) });
    const b = await res.json().catch(() => ({}));
    if (!res.ok) showError(`camera: ${b.detail ?? res.status}`);
    else if (b.frame) view.need = Math.max(view.need, b.frame);
  } finally {
    camera.inFlight = false;
    if (camera.dirty) sendCamera(); else { loadBefore(); watchFrames(view.need); setLive(waitingForFrame()); }
  }
}

function setupStage() {
  const stage = $("stage");
  let drag = null;
  stage.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; stage.setPointerCapture(e.pointerId); stage.classList.add("dragging"); });
  stage.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag = { x: e.clientX, y: e.clientY };
    orbit(-dx * 0.008, dy * 0.008);
  });
  const end = () => { drag = null; stage.classList.remove("dragging"); };
  stage.addEventListener("pointerup", end);
  stage.addEventListener("pointercancel", end);
  stage.addEventListener("keydown", (e) => {
    const step = e.shiftKey ? 0.2 : 0.05;
    const moves = { ArrowLeft: [step, 0], ArrowRight: [-step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (moves[e.key]) { e.preventDefault(); orbit(...moves[e.key]); }
  });
  $("compare").addEventListener("change", () => { layoutSplit(); loadBefore(); });
  $("split").addEventListener("input", layoutSplit);
  new ResizeObserver(layoutSplit).observe(stage);
}

// ---------------------------------------------------------------- LUT panel
/** The LUT panel's selects for what `state` holds; a value the list lacks is added to it. */
function showRecipeFrame() {
  const pick = (id, value) => {
    const select = $(id);
    if (![...select.options].some((o) => o.value === String(value))) select.append(new Option(String(value), String(value)));
    select.value = String(value);
  };
  pick("domain-max", state.domainMax);
  pick("lattice", state.domain.shaper ?? "srgb");
  $("log2-offset").value = String(state.domain.log2_offset ?? DEFAULT_LOG2_OFFSET);
  $("log2-offset").disabled = (state.domain.shaper ?? "srgb") !== "log2";
  pick("lut-input", state.input);
  pick("lut-output", state.output);
}

function setupLutPanel() {
  $("cube-size").addEventListener("change", (e) => { state.size = +$("cube-size").value; changed(e); });
  $("interp").addEventListener("change", () => sendInterpolation($("interp").value));
  $("downloads").append(...FORMATS.map((f) => { const a = document.createElement("a"); a.href = `/api/lut?format=${f}`; a.textContent = `.${EXTENSION[f] ?? f}`; a.download = ""; a.addEventListener("click", download); return a; }));
  const identity = $("identity");
  for (const f of IDENTITY_FORMATS) {
    const a = document.createElement("a");
    a.textContent = `.${f}`;
    a.download = "";
    a.id = `identity-${f}`;
    a.addEventListener("click", download);
    identity.append(a);
  }
  const setIdentity = () => { for (const f of IDENTITY_FORMATS) $(`identity-${f}`).href = `/api/identity?size=${state.size}&format=${f}&max=${state.domainMax}`; };
  setIdentity();
  $("cube-size").addEventListener("change", setIdentity);
  // The recipe's frame: its domain, lattice spacing, input and output.
  showRecipeFrame();
  $("domain-max").addEventListener("change", (e) => { state.domainMax = +$("domain-max").value; setIdentity(); changed(e); });
  $("lattice").addEventListener("change", (e) => {
    state.domain = { ...state.domain, shaper: $("lattice").value };
    $("log2-offset").disabled = state.domain.shaper !== "log2";
    changed(e);
  });
  // An empty or unparsable field is NaN, which the recipe's validation refuses by name.
  $("log2-offset").addEventListener("input", (e) => {
    state.domain = { ...state.domain, log2_offset: $("log2-offset").value === "" ? Number.NaN : +$("log2-offset").value };
    changed(e);
  });
  $("lut-input").addEventListener("change", (e) => { state.input = $("lut-input").value; changed(e); });
  $("lut-output").addEventListener("change", (e) => { state.output = $("lut-output").value; changed(e); });
  const drop = $("drop"), file = $("lut-file");
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => { e.preventDefault(); drop.classList.remove("over"); if (e.dataTransfer.files[0]) upload(e.dataTransfer.files[0]); });
  drop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); file.click(); } });
  file.addEventListener("change", () => { if (file.files[0]) upload(file.files[0]); file.value = ""; });
}

async function upload(f) {
  const ext = f.name.split(".").pop().toLowerCase();
  const query = UPLOAD_EXTENSIONS.includes(ext) ? `?format=${ext}` : "";
  watchFrames();
  try {
    const res = await fetch(`/api/lut${query}`, { method: "PUT", body: f });
    const body = await res.json().catch(() => ({}));
    if (!res.ok) { showError(`${f.name}: ${body.detail ?? res.statusText}`); return; }
    ourIds.add(body.id);
    if ($("st-lut").textContent === body.id) showLut(body.id, body.source);
    clearError("ui");
  } catch (e) {
    showError(`${f.name}: upload failed: ${e.message}`);
  }
}

// ---------------------------------------------------------------- status bar and events
const frameEvents = { lut: null };
/**
 * A download link's click: fetched here, so that a refusal shows its reason in the status bar
 * (a browser's own download of a 422 only says that it failed). A format that cannot hold the
 * recipe's domain, .spi3d with a 0–2 domain say, is such a refusal.
 */
async function download(e) {
  e.preventDefault();
  const link = e.currentTarget;
  try {
    const res = await fetch(link.href);
    if (!res.ok) {
      const body = await res.json().catch(() => ({}));
      showError(`${link.textContent}: ${body.detail ?? `${res.status} ${res.statusText}`}`);
      return;
    }
    const name = /filename="([^"]+)"/.exec(res.headers.get("content-disposition") ?? "")?.[1] ?? `kiln${link.textContent}`;
    const url = URL.createObjectURL(await res.blob());
    const save = document.createElement("a");
    save.href = url;
    save.download = name;
    save.click();
    setTimeout(() => URL.revokeObjectURL(url), 60_000);
  } catch (err) {
    showError(`${link.textContent}: download failed: ${err.message}`);
  }
}

function showError(message) { $("st-error").textContent = message; $("st-error").title = message; }
function clearError() { $("st-error").textContent = ""; $("st-error").title = ""; }

/** The status bar says whether the frame is the scene or a capture; a capture has no camera to orbit. */
function showMode(stats) {
  const capture = stats?.mode === "capture";
  $("st-mode").textContent = capture ? `capture${stats.capture ? ` ${stats.capture}` : ""}` : "scene";
  $("stage").classList.toggle("no-camera", capture);
  if (capture) $("stage").setAttribute("aria-label", "The live frame: a capture from your engine, graded by the LUT (it has no camera).");
}

function showLut(id, source) {
  $("st-lut").textContent = id;
  const names = { http: "HTTP", watch: "file watch", startup: "start-up" };
  $("st-source").textContent = ourIds.has(id) ? "(UI)" : `(${names[source] ?? source})`;
}

function setupEvents() {
  const events = new EventSource("/api/events");
  events.addEventListener("frame", (e) => {
    const d = JSON.parse(e.data);
    $("st-frame").textContent = d.frame;
    $("st-frame-ms").textContent = `${d.ms.toFixed(1)} ms`;
    frameEvents.lut = d.lut;
    if (d.lut !== view.lut) watchFrames();
  });
  events.addEventListener("lut", (e) => {
    const d = JSON.parse(e.data);
    showLut(d.id, d.source);
    if (!ourIds.has(d.id)) $("st-reload").textContent = `${d.latency_ms.toFixed(0)} ms ${d.source}`;
    clearError();
    watchFrames(d.frame);
  });
  events.addEventListener("error", (e) => {
    if (!e.data) return; // the connection's own error; EventSource reconnects by itself
    const d = JSON.parse(e.data);
    showError(`${d.source}${d.path && !d.message.includes(d.path) ? ` ${d.path}` : ""}: ${d.message}`);
  });
  events.addEventListener("watch", (e) => {
    const d = JSON.parse(e.data);
    if (d.change === "removed") showError(`watch: ${d.path} was removed; the LUT in use stays`);
  });
}

/** The LUT pass's interpolation; the server re-runs the LUT pass with it. */
async function sendInterpolation(interpolation) {
  try {
    const res = await fetch("/api/settings", { method: "PUT", headers: { "content-type": "application/json" }, body: JSON.stringify({ interpolation }) });
    const body = await res.json().catch(() => ({}));
    if (!res.ok) { showError(`${res.status} ${body.error ?? ""}: ${body.detail ?? res.statusText}`); return; }
    watchFrames(body.frame ?? 0);
  } catch (e) {
    showError(`changing the interpolation failed: ${e.message}`);
  }
}

// ---------------------------------------------------------------- start
async function start() {
  window.__kiln = {
    state, buildRecipe, latency, sender, painted: null, ready: false,
    /** Nothing pending: no input waiting, no request in flight, and the LUT last applied is painted. */
    settled: () => !sender.dirty && sender.inFlight === 0 && latency.inputs.length === 0 && latency.applied.length === 0 &&
      !camera.inFlight && view.polls === 0 && view.painted > 0 && view.painted >= view.need && (!frameEvents.lut || frameEvents.lut === view.lut),
  };
  try {
    const res = await fetch("/api/recipe");
    const repeated = res.ok ? importRecipe(await res.json()) : [];
    if (repeated.length) showError(`the recipe in use repeats ${repeated.map((n) => `\`${n}\``).join(", ")}: the page edits one of each, so its next change keeps only the last one's values`);
  } catch { /* a LUT that did not come from a recipe: keep the defaults */ }
  const settings = await fetch("/api/settings").then((r) => (r.ok ? r.json() : null)).catch(() => null);
  if (settings?.interpolation) $("interp").value = settings.interpolation;
  if (Number.isFinite(settings?.domain_max_limit)) {
    limits.domainMaxLimit = settings.domain_max_limit;
    for (const o of [...$("domain-max").options]) if (+o.value > limits.domainMaxLimit) o.remove();
  }
  const stats = await fetch("/api/stats").then((r) => (r.ok ? r.json() : null)).catch(() => null);
  showMode(stats);
  if (stats?.lut) { showLut(stats.lut.id, stats.lut.source); if (stats.lut.size) { state.size = stats.lut.size; if ([...$("cube-size").options].some((o) => +o.value === stats.lut.size)) $("cube-size").value = stats.lut.size; } }
  buildGrade();
  buildTonemapParams();
  $("multiply-after").checked = multiplyAfter();
  $("curve-family").addEventListener("change", (e) => {
    const fam = $("curve-family").value;
    if (fam === "none") {
      state.tonemap = { curve: "none", preset: "", params: {} };
      buildTonemapParams();
    } else {
      setPreset(fam === "hable" ? "uncharted2-blog" : "piecewise-default");
    }
    changed(e);
  });
  $("preset").addEventListener("change", (e) => {
    if ($("preset").value) setPreset($("preset").value);
    else state.tonemap.preset = "";
    changed(e);
  });
  setupLutPanel();
  setupStage();
  setupEvents();
  compiled = compileRecipe(buildRecipe(), limits);
  showValidation(compiled);
  drawCurve();
  // A capture has no camera: nothing to orbit.
  if (stats?.mode !== "capture") await loadCamera().catch(() => {});
  watchFrames();
  window.__kiln.ready = true;
}

start();
