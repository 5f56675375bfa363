// The recipe maths the page needs before anything is sent: the tonemap curves, evaluated exactly
// as lut-tools defines them, and the same validity checks (poles, non-finite values, parameter
// ranges), so that invalid parameters are caught here instead of costing a round trip.
//
// Sources mirrored (keep in step with them):
//   lut-tools/src/recipe/hable.rs     HableCurve::new / raw / eval / check, roots, first_root_in
//   lut-tools/src/recipe/piecewise.rs PiecewiseCurve::new / eval / white_point, PIECEWISE_PRESETS
//   lut-tools/src/recipe/ops.rs       Op::compile range rules, CompiledOp::bounds (interval bounds)
//   lut-tools/src/recipe/mod.rs       Recipe::compile (bounds carried from the domain to the curve)
//   lut-tools/src/color/srgb.rs       the extended sRGB curve
// Rust's f64::mul_add is fused; JS has no fma, so those two products round once more (≤ 1 ulp).

export const HABLE_PRESETS = {
  "uncharted2-blog": { shoulder_strength: 0.15, linear_strength: 0.5, linear_angle: 0.1, toe_strength: 0.2, toe_numerator: 0.02, toe_denominator: 0.3, white_point: 11.2, exposure_bias: 1.0 },
  "uncharted2-gdc": { shoulder_strength: 0.22, linear_strength: 0.3, linear_angle: 0.1, toe_strength: 0.2, toe_numerator: 0.01, toe_denominator: 0.3, white_point: 11.2, exposure_bias: 1.0 },
  // The block on the talk's "Tonemap Controls" slide, verbatim.
  "uncharted4-talk": { shoulder_strength: -2586.3655, linear_strength: 0.69, linear_angle: -767.6706, toe_strength: -8.5706, toe_numerator: 2.8784, toe_denominator: 107.4683, white_point: 0.0, exposure_bias: 0.0 },
};

export const PIECEWISE_PRESETS = {
  "piecewise-default": { toe_strength: 0.5, toe_length: 0.5, shoulder_strength: 2.0, shoulder_length: 0.5, shoulder_angle: 1.0, gamma: 1.0, exposure_bias: 0.0 },
  "piecewise-soft": { toe_strength: 0.2, toe_length: 0.3, shoulder_strength: 3.0, shoulder_length: 0.8, shoulder_angle: 0.3, gamma: 1.0, exposure_bias: 0.0 },
  "piecewise-punchy": { toe_strength: 0.8, toe_length: 0.6, shoulder_strength: 1.5, shoulder_length: 0.4, shoulder_angle: 0.6, gamma: 1.1, exposure_bias: 0.5 },
};

export const HABLE_FIELDS = ["shoulder_strength", "linear_strength", "linear_angle", "toe_strength", "toe_numerator", "toe_denominator", "white_point", "exposure_bias"];
export const PIECEWISE_FIELDS = ["toe_strength", "toe_length", "shoulder_strength", "shoulder_length", "shoulder_angle", "gamma", "exposure_bias"];

/** `domain.log2_offset` when a recipe leaves it out, as in lut-tools (`default_log2_offset`). */
export const DEFAULT_LOG2_OFFSET = 1 / 64;

// ---- the page's op order ----
/** The order the page puts ops in when nothing says otherwise (a multiply may also follow the tonemap). */
export const OP_ORDER = ["white_balance", "exposure", "cdl", "multiply", "saturation", "contrast", "lift_gamma_gain", "tonemap"];

/**
 * Inserts `key` where OP_ORDER would put it: a missing tonemap last, any other op before the
 * tonemap, just after the last op there that OP_ORDER puts before it (at the start if none).
 */
function insertCanonically(order, key) {
  if (key === "tonemap") {
    order.push(key);
    return order;
  }
  const rank = OP_ORDER.indexOf(key);
  const tonemap = order.indexOf("tonemap");
  const limit = tonemap < 0 ? order.length : tonemap;
  let at = 0;
  for (let i = 0; i < limit; i++) if (OP_ORDER.indexOf(order[i]) < rank) at = i + 1;
  order.splice(at, 0, key);
  return order;
}

/**
 * A recipe's op order as the page keeps it: the ops it names, in its order (first occurrence
 * each), then every other op of OP_ORDER where `insertCanonically` puts it. So an imported recipe
 * keeps its order when the page adds an op to it.
 */
export function mergeOrder(keys) {
  const order = [];
  for (const k of keys) if (OP_ORDER.includes(k) && !order.includes(k)) order.push(k);
  if (!order.includes("tonemap")) insertCanonically(order, "tonemap");
  for (const k of OP_ORDER) if (!order.includes(k)) insertCanonically(order, k);
  return order;
}

/** `order` with `key` moved to just after `after`, or (after = null) back where OP_ORDER puts it among the rest. */
export function moveOp(order, key, after) {
  const rest = order.filter((k) => k !== key);
  if (after === null) return insertCanonically(rest, key);
  rest.splice(rest.indexOf(after) + 1, 0, key);
  return rest;
}

/** `preset_names()` of tonemap.rs: every preset with its family. */
export function presetNames() {
  return [
    ...Object.keys(HABLE_PRESETS).map((n) => [n, "hable"]),
    ...Object.keys(PIECEWISE_PRESETS).map((n) => [n, "hable-piecewise"]),
  ];
}

// ---- sRGB (srgb.rs) ----
export function srgbDecode(u) {
  return u <= 0.04045 ? u / 12.92 : Math.pow((u + 0.055) / 1.055, 2.4);
}
export function srgbEncode(x) {
  return x > 0.0031308 ? 1.055 * Math.pow(x, 1 / 2.4) - 0.055 : x * 12.92;
}
/** The recipe's `"output": "srgb"`: clamp to [0, 1], then encode. */
export function displayEncode(x) {
  const v = x > 0 ? Math.min(x, 1) : 0;
  return srgbEncode(v);
}

// ---- Hable (hable.rs) ----
const signum = (b) => (b > 0 || Object.is(b, 0) ? 1 : b < 0 || Object.is(b, -0) ? -1 : NaN);

/** Real roots of a x² + b x + c without cancellation (hable.rs `roots`). */
export function roots(a, b, c) {
  if (a === 0) return b === 0 ? [] : [-c / b];
  const disc = b * b - 4 * a * c;
  if (disc < 0) return [];
  const q = -0.5 * (b + signum(b) * Math.sqrt(disc));
  if (q === 0) return [0];
  return [q / a, c / q];
}

function firstRootIn(a, b, c, lo, hi) {
  const r = roots(a, b, c).filter((x) => x >= lo && x <= hi);
  return r.length ? Math.min(...r) : null;
}

/** `HableCurve::new`: the cancellation-free form x (p x + q) / (F (A x² + B x + D F)). */
export function hableCurve(params) {
  const { shoulder_strength: a, linear_strength: b, linear_angle: c, toe_strength: d, toe_numerator: e, toe_denominator: f } = params;
  const k = { params, p: a * (f - e), q: b * (c * f - e), a, b, df: d * f, f, inputScale: Math.pow(2, params.exposure_bias), outputScale: 1 };
  k.raw = (x) => {
    if (x <= 1) return (x * (k.p * x + k.q)) / (k.f * ((k.a * x + k.b) * x + k.df));
    const r = 1 / x; // divided through by x² so that 1e30 stays finite
    return (k.q * r + k.p) / (k.f * ((k.df * r + k.b) * r + k.a));
  };
  if (params.white_point > 0) k.outputScale = 1 / k.raw(params.white_point);
  /** `eval`: f(max(x,0)·2^bias) / f(W). */
  k.eval = (x) => k.raw(x > 0 ? x * k.inputScale : 0) * k.outputScale;
  k.slopeQuadratic = () => [k.f * (k.p * k.b - k.q * k.a), k.f * 2 * k.p * k.df, k.f * k.q * k.df];
  k.turningPoints = () => roots(...k.slopeQuadratic()).filter((x) => x > 0);
  /** Linear scene value that maps to 1 (null: unnormalised). */
  k.whitePoint = () => (params.white_point > 0 ? params.white_point / k.inputScale : null);
  return k;
}

/** `HableCurve::check` over curve inputs [0, xMax]: {error: [field, message]} or {warnings}. */
export function hableCheck(k, xMax) {
  const p = k.params;
  for (const name of HABLE_FIELDS) {
    if (!Number.isFinite(p[name])) return { error: [name, `must be finite, got ${p[name]}`] };
  }
  if (p.toe_denominator === 0) return { error: ["toe_denominator", "must not be 0 (the curve divides by E/F)"] };
  if (p.white_point < 0) return { error: ["white_point", `must be 0 (unnormalised) or positive, got ${p.white_point}`] };
  if (!(p.exposure_bias >= -64 && p.exposure_bias <= 64)) return { error: ["exposure_bias", `${p.exposure_bias} stops is outside -64..=64`] };
  const x = xMax * k.inputScale;
  const span = Math.max(x, p.white_point);
  let pole = firstRootIn(k.a * k.f, k.b * k.f, k.df * k.f, 0, span);
  if (pole === null && k.f * k.df === 0) pole = 0; // denominator(0) == 0
  if (pole !== null) {
    return { error: ["shoulder_strength", `the denominator F(Ax²+Bx+DF) reaches zero at x = ${pole.toFixed(6)} inside the curve's domain [0, ${span.toFixed(6)}]: a pole (check shoulder_strength, linear_strength, toe_strength)`] };
  }
  if (p.white_point > 0) {
    const fw = k.raw(p.white_point);
    if (!(Number.isFinite(fw) && fw > 0)) return { error: ["white_point", `f(white_point) = ${fw}: the curve cannot be normalised by it`] };
  }
  const warnings = [];
  const [c2, c1, c0] = k.slopeQuadratic();
  const slopeAt = (v) => c2 * v * v + (c1 * v + c0);
  const probes = [0, x, ...roots(c2, c1, c0).filter((r) => r > 0 && r < x)].sort((m, n) => m - n);
  for (let i = 0; i + 1 < probes.length; i++) {
    const [w0, w1] = [probes[i], probes[i + 1]];
    if (w1 > w0 && slopeAt(0.5 * (w0 + w1)) < 0) {
      warnings.push(`the curve decreases for linear scene values [${(w0 / k.inputScale).toFixed(4)}, ${(w1 / k.inputScale).toFixed(4)}]: it is not monotonic there`);
    }
  }
  const atZero = k.raw(0);
  if (atZero !== 0) warnings.push(`f(0) = ${atZero}, not 0`);
  if (k.eval(0.18 / k.inputScale) < 0) return { error: ["toe_numerator", "the curve is negative at mid grey (0.18)"] };
  return { warnings };
}

// ---- Piecewise (piecewise.rs) ----
function segment(s) {
  s.eval = (x) => {
    const x0 = (x - s.offset_x) * s.scale_x;
    const y0 = x0 > 0 ? Math.exp(s.ln_a + s.b * Math.log(x0)) : 0;
    return y0 * s.scale_y + s.offset_y;
  };
  s.isFinite = () => [s.offset_x, s.offset_y, s.scale_x, s.scale_y, s.ln_a, s.b].every(Number.isFinite);
  return s;
}

/** `PiecewiseCurve::new`: {curve} or {error: [field, message]}. */
export function piecewiseCurve(params) {
  const ranges = [["toe_strength", 0, 1], ["toe_length", 0, 1], ["shoulder_strength", 0, 16], ["shoulder_length", 1e-5, 1], ["shoulder_angle", 0, 1], ["gamma", 1e-3, 10], ["exposure_bias", -64, 64]];
  for (const [name, lo, hi] of ranges) {
    const v = params[name];
    if (!(Number.isFinite(v) && v >= lo && v <= hi)) return { error: [name, `must be in ${lo}..=${hi}, got ${v}`] };
  }
  const toeLength = Math.pow(params.toe_length, 2.2);
  let x0 = 0.5 * toeLength;
  let y0 = (1 - params.toe_strength) * x0;
  const remainingY = 1 - y0;
  const initialW = x0 + remainingY;
  const y1Offset = (1 - params.shoulder_length) * remainingY;
  let x1 = x0 + y1Offset;
  let y1 = y0 + y1Offset;
  const extraW = Math.pow(2, params.shoulder_strength) - 1;
  const white = initialW + extraW;
  let overshootX = white * 2 * params.shoulder_angle * params.shoulder_strength;
  let overshootY = 0.5 * params.shoulder_angle * params.shoulder_strength;
  const g = params.gamma;
  x0 /= white; x1 /= white; overshootX /= white;
  const [m, b] = x1 > x0 ? [(y1 - y0) / (x1 - x0), y0 - ((y1 - y0) / (x1 - x0)) * x0] : [1, y0 - x0];
  const mid = segment({ offset_x: -(b / m), offset_y: 0, scale_x: 1, scale_y: 1, ln_a: g * Math.log(m), b: g });
  const slopeGamma = (x) => g * m * Math.pow(m * x + b, g - 1);
  const toeM = slopeGamma(x0);
  const shoulderM = slopeGamma(x1);
  y0 = Math.max(Math.pow(y0, g), 1e-5);
  y1 = Math.max(Math.pow(y1, g), 1e-5);
  overshootY = Math.pow(1 + overshootY, g) - 1;
  const solve = (x, y, slope) => { const bb = (slope * x) / y; return [Math.log(y) - bb * Math.log(x), bb]; };
  let toe = mid;
  if (x0 > 0) {
    const [lnA, bb] = solve(x0, y0, toeM);
    toe = segment({ offset_x: 0, offset_y: 0, scale_x: 1, scale_y: 1, ln_a: lnA, b: bb });
  }
  const shoulderX = 1 + overshootX - x1;
  const shoulderY = 1 + overshootY - y1;
  if (!(shoulderX > 0 && shoulderY > 0)) {
    return { error: ["shoulder_length", "the shoulder has no room above the linear section; lower shoulder_length or raise shoulder_strength"] };
  }
  const [lnA, bS] = solve(shoulderX, shoulderY, shoulderM);
  const shoulder = segment({ offset_x: 1 + overshootX, offset_y: 1 + overshootY, scale_x: -1, scale_y: -1, ln_a: lnA, b: bS });
  const invScale = 1 / shoulder.eval(1);
  // Copies, as the Rust segments are values: `mid` may also be `toe`.
  const segments = [toe, mid, shoulder].map((s) => segment({ ...s, offset_y: s.offset_y * invScale, scale_y: s.scale_y * invScale }));
  if (!(Number.isFinite(invScale) && invScale > 0 && segments.every((s) => s.isFinite()))) {
    return { error: ["shoulder_strength", "the curve's segments are not finite for these parameters"] };
  }
  if (segments.some((s) => s.b <= 0)) return { error: ["toe_strength", "a segment of the curve would decrease (power ≤ 0)"] };
  const inputScale = Math.pow(2, params.exposure_bias);
  const invWhite = 1 / white;
  const curve = {
    params,
    eval(x) {
      const v = x > 0 ? x * inputScale : 0;
      const nx = v * invWhite;
      return segments[nx < x0 ? 0 : nx < x1 ? 1 : 2].eval(nx);
    },
    whitePoint: () => 1 / invWhite / inputScale,
    turningPoints: () => [],
  };
  return { curve };
}

// ---- The recipe's ops: rules (ops.rs Op::compile), evaluation, bounds (CompiledOp::bounds) ----
const LUMA = [0.2126, 0.7152, 0.0722];
const saturate = (v, amount) => {
  if (amount === 1) return v;
  const l = LUMA[0] * v[0] + LUMA[1] * v[1] + LUMA[2] * v[2];
  return v.map((c) => amount * (c - l) + l);
};

function checkRange(field, values, ok, rule) {
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    const at = values.length > 1 ? `[${i}]` : "";
    if (!Number.isFinite(v)) return [`${field}${at}`, `must be finite, got ${v}`];
    if (!ok(v)) return [`${field}${at}`, `must be ${rule}, got ${v}`];
  }
  return null;
}

/** The tonemap op's curve: {curve, family} or {error}. */
export function resolveTonemap(op) {
  const family = op.curve || (op.preset && op.preset.startsWith("piecewise") ? "hable-piecewise" : "hable");
  if (family === "hable") {
    const base = HABLE_PRESETS[op.preset] || {};
    const p = {};
    for (const f of HABLE_FIELDS) {
      p[f] = op[f] ?? base[f] ?? (f === "exposure_bias" ? 0 : undefined);
      if (p[f] === undefined) return { error: [f, "is required without a preset"] };
    }
    return { curve: hableCurve(p), family };
  }
  const base = PIECEWISE_PRESETS[op.preset] || PIECEWISE_PRESETS["piecewise-default"];
  const p = {};
  for (const f of PIECEWISE_FIELDS) p[f] = op[f] ?? base[f];
  const r = piecewiseCurve(p);
  return r.error ? r : { curve: r.curve, family };
}

/** One op, compiled: {steps: [{apply, bounds}], warnings} or {error: [field, message]}. */
function compileOp(op, input) {
  const scale = (s) => ({ apply: (v) => v.map((c, i) => c * s[i]) });
  const perChannel = (f) => ({ apply: (v) => v.map((c, i) => f(c, i)) });
  const satStep = (amount) => ({ apply: (v) => saturate(v, amount), linear: amount });
  let e;
  switch (op.op) {
    case "white_balance":
      // lut-tools' ops.rs: Bradford adaptation from CIE daylight at `temperature` to D65. The page
      // checks only the range; the server bakes the matrix (and answers 422 if the curve then fails).
      if ((e = checkRange("temperature", [op.temperature], (t) => t >= 4000 && t <= 25000, "in 4000..=25000 K (the CIE daylight locus)"))) return { error: e };
      return { steps: [] };
    case "exposure":
      if ((e = checkRange("stops", [op.stops], (s) => Math.abs(s) <= 64, "within ±64"))) return { error: e };
      return { steps: [scale([0, 1, 2].map(() => Math.pow(2, op.stops)))] };
    case "multiply":
      if ((e = checkRange("rgb", op.rgb, (v) => v >= 0, ">= 0"))) return { error: e };
      return { steps: [scale(op.rgb)] };
    case "cdl": {
      const slope = op.slope ?? [1, 1, 1], offset = op.offset ?? [0, 0, 0], power = op.power ?? [1, 1, 1], sat = op.saturation ?? 1;
      if ((e = checkRange("slope", slope, (v) => v >= 0, ">= 0") || checkRange("offset", offset, () => true, "finite") ||
        checkRange("power", power, (v) => v > 0, "> 0") || checkRange("saturation", [sat], (v) => v >= 0, ">= 0"))) return { error: e };
      const steps = [perChannel((c, i) => { const y = slope[i] * c + offset[i]; return y > 0 && power[i] !== 1 ? Math.pow(y, power[i]) : y; })];
      if (sat !== 1) steps.push(satStep(sat));
      return { steps };
    }
    case "saturation":
      if ((e = checkRange("amount", [op.amount], (v) => v >= 0, ">= 0"))) return { error: e };
      return { steps: [satStep(op.amount)] };
    case "contrast": {
      const pivot = op.pivot ?? 0.18;
      if ((e = checkRange("amount", [op.amount], (v) => v > 0, "> 0") || checkRange("pivot", [pivot], (v) => v > 0, "> 0"))) return { error: e };
      return { steps: [perChannel((c) => (c > 0 ? pivot * Math.pow(c / pivot, op.amount) : 0))] };
    }
    case "lift_gamma_gain": {
      const lift = op.lift ?? [0, 0, 0], gamma = op.gamma ?? [1, 1, 1], gain = op.gain ?? [1, 1, 1];
      if ((e = checkRange("lift", lift, (v) => v < 1, "< 1") || checkRange("gamma", gamma, (v) => v > 0, "> 0") ||
        checkRange("gain", gain, (v) => v >= 0, ">= 0"))) return { error: e };
      return { steps: [perChannel((c, i) => { const y = gain[i] * ((1 - lift[i]) * c + lift[i]); return y > 0 && gamma[i] !== 1 ? Math.pow(y, 1 / gamma[i]) : y; })] };
    }
    case "tonemap": {
      const r = resolveTonemap(op);
      if (r.error) return r;
      const xMax = Math.max(0, ...input.map((i) => i.hi));
      let warnings = [];
      if (r.family === "hable") {
        const c = hableCheck(r.curve, xMax);
        if (c.error) return c;
        warnings = c.warnings;
      }
      const curve = r.curve;
      const step = {
        apply: (v) => v.map((c) => curve.eval(c)),
        // Tonemap::range_on: the ends and any turning point inside.
        bounds: (b) => b.map(({ lo, hi }) => {
          const s = Math.pow(2, curve.params.exposure_bias);
          const xs = [lo, hi, ...curve.turningPoints().map((x) => x / s).filter((x) => x > lo && x < hi)];
          const ys = xs.map((x) => curve.eval(x));
          return { lo: Math.min(...ys), hi: Math.max(...ys) };
        }),
      };
      return { steps: [step], warnings, curve, family: r.family };
    }
    default:
      return { error: ["op", `unknown op \`${op.op}\``] };
  }
}

function stepBounds(step, input) {
  if (step.bounds) return step.bounds(input);
  if (step.linear !== undefined) {
    // linear_bounds of the saturation matrix: rows are amount·I + (1 − amount)·luma.
    const a = step.linear;
    return [0, 1, 2].map((r) => {
      let lo = 0, hi = 0;
      for (let c = 0; c < 3; c++) {
        const w = (r === c ? a : 0) + (1 - a) * LUMA[c];
        const [x, y] = [w * input[c].lo, w * input[c].hi];
        lo += Math.min(x, y); hi += Math.max(x, y);
      }
      return { lo, hi };
    });
  }
  // Per-channel ops are non-decreasing for valid parameters: map the ends.
  return [0, 1, 2].map((c) => {
    const at = (x) => { const v = [0, 0, 0]; v[c] = x; return step.apply(v)[c]; };
    return { lo: at(input[c].lo), hi: at(input[c].hi) };
  });
}

/**
 * `Recipe::compile`: validates every op over what can reach it. Returns {ok: true, eval(u),
 * warnings, tonemap} (eval: sRGB-encoded grey-axis input to output) or {ok: false, field, message}.
 * `domainMaxLimit` is the largest `domain.max`, as the server gives it (`GET /api/settings`,
 * `domain_max_limit`); without it only `domain.max > 0` is checked here, and the server checks
 * the rest.
 */
export function compileRecipe(recipe, { domainMaxLimit = Infinity } = {}) {
  const max = recipe.domain?.max ?? 2;
  if (!(Number.isFinite(max) && max > 0 && max <= domainMaxLimit)) {
    const range = Number.isFinite(domainMaxLimit) ? `in (0, ${domainMaxLimit}]` : "> 0";
    return { ok: false, field: "domain.max", message: `must be ${range}, got ${max}` };
  }
  const offset = recipe.domain?.log2_offset ?? DEFAULT_LOG2_OFFSET;
  if (!(Number.isFinite(offset) && offset > 0)) return { ok: false, field: "domain.log2_offset", message: `must be > 0, got ${offset}` };
  // `"input": "linear"`: the ops see the coordinate itself, not its sRGB decode.
  const decode = recipe.input === "linear" ? (u) => u : srgbDecode;
  let bounds = [0, 1, 2].map(() => ({ lo: 0, hi: decode(max) }));
  const steps = [];
  const warnings = [];
  let tonemap = null;
  for (let i = 0; i < recipe.ops.length; i++) {
    const r = compileOp(recipe.ops[i], bounds);
    if (r.error) return { ok: false, field: `ops[${i}].${r.error[0]}`, message: r.error[1], op: recipe.ops[i].op, opField: r.error[0] };
    for (const w of r.warnings || []) warnings.push(`ops[${i}]: ${w}`);
    if (r.curve) tonemap = { curve: r.curve, family: r.family, bounds };
    for (const s of r.steps) {
      bounds = stepBounds(s, bounds);
      if (bounds.some((b) => !(Number.isFinite(b.lo) && Number.isFinite(b.hi)))) {
        return { ok: false, field: `ops[${i}]`, message: "values overflow to infinity over the domain", op: recipe.ops[i].op };
      }
      steps.push(s);
    }
  }
  const linear = recipe.output === "linear";
  return {
    ok: true,
    warnings,
    tonemap,
    max,
    eval(rgb) {
      let v = rgb.map((u) => decode(u > 0 ? Math.min(u, max) : 0));
      for (const s of steps) v = s.apply(v);
      return linear ? v : v.map(displayEncode);
    },
  };
}
