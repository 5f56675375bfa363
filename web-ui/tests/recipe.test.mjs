// The page's recipe maths (web-ui/recipe.js) against lut-tools itself: `lut bake` of the same
// recipes, lattice point by lattice point, and the same verdicts on invalid parameters.
import { test, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import { ROOT } from "./harness.mjs";
import { compileRecipe, presetNames, hableCurve, hableCheck, HABLE_PRESETS, OP_ORDER, mergeOrder, moveOp } from "../recipe.js";

const dir = mkdtempSync(path.join(os.tmpdir(), "kiln-recipe-"));
after(() => rmSync(dir, { recursive: true, force: true }));
const LUT = path.join(ROOT, "target/release/lut");

function bake(recipe, size) {
  const file = path.join(dir, "r.json"), out = path.join(dir, "r.cube");
  writeFileSync(file, JSON.stringify(recipe));
  execFileSync(LUT, ["bake", "--recipe", file, "--size", String(size), "-o", out], { stdio: ["ignore", "ignore", "pipe"], timeout: 30_000 });
  return readFileSync(out, "utf8").split("\n").filter((l) => /^[-\d.eE+]+\s+[-\d.eE+]+\s+[-\d.eE+]+$/.test(l.trim())).map((l) => l.trim().split(/\s+/).map(Number));
}

function compare(recipe, size = 9) {
  const rows = bake(recipe, size);
  assert.equal(rows.length, size ** 3);
  const c = compileRecipe(recipe);
  assert.ok(c.ok, JSON.stringify(c));
  const max = recipe.domain?.max ?? 2;
  let worst = 0, i = 0;
  for (let b = 0; b < size; b++) for (let g = 0; g < size; g++) for (let r = 0; r < size; r++) {
    const u = [r, g, b].map((k) => (k / (size - 1)) * max);
    const ours = c.eval(u), theirs = rows[i++];
    for (let k = 0; k < 3; k++) worst = Math.max(worst, Math.abs(ours[k] - theirs[k]));
  }
  return worst;
}

for (const [name] of presetNames()) {
  test(`${name}: the page's curve equals lut bake`, () => {
    const worst = compare({ ops: [{ op: "tonemap", preset: name }] });
    assert.ok(worst < 2e-6, `max |page − lut| = ${worst}`); // the .cube holds f32
  });
}

test("the example grade (every op before the curve) equals lut bake", () => {
  const recipe = JSON.parse(readFileSync(path.join(ROOT, "lut-tools/recipes/example-grade.json"), "utf8"));
  recipe.ops.push({ op: "lift_gamma_gain", lift: [0.02, 0, -0.01], gamma: [1.1, 1, 0.9], gain: [1, 0.95, 1.05] });
  const worst = compare(recipe);
  assert.ok(worst < 2e-6, `max |page − lut| = ${worst}`);
});

test("a linear-input recipe (as `lut bake --cdl` makes) equals lut bake", () => {
  const recipe = { input: "linear", domain: { max: 1.5 }, ops: [{ op: "cdl", slope: [1.2, 1, 0.8], offset: [0.02, 0, -0.05], power: [1.1, 1, 0.9], saturation: 0.9 }, { op: "tonemap", preset: "uncharted2-blog" }] };
  const worst = compare(recipe);
  assert.ok(worst < 2e-6, `max |page − lut| = ${worst}`);
});

test("the same parameters are refused, naming the same field", () => {
  const cases = [
    [{ op: "tonemap", preset: "uncharted2-blog", toe_denominator: 0 }, "toe_denominator"],
    [{ op: "tonemap", preset: "uncharted2-blog", toe_strength: -1 }, "shoulder_strength"], // a pole
    [{ op: "tonemap", preset: "uncharted2-gdc", white_point: -2 }, "white_point"],
    [{ op: "tonemap", preset: "piecewise-default", gamma: 0 }, "gamma"],
    [{ op: "tonemap", preset: "piecewise-default", toe_strength: 1.5 }, "toe_strength"],
    [{ op: "cdl", power: [1, 0, 1] }, "power[1]"],
    [{ op: "contrast", amount: 0 }, "amount"],
  ];
  for (const [op, field] of cases) {
    const ours = compileRecipe({ ops: [op] });
    assert.equal(ours.ok, false, JSON.stringify(op));
    assert.equal(ours.field, `ops[0].${field}`);
    const file = path.join(dir, "bad.json");
    writeFileSync(file, JSON.stringify({ ops: [op] }));
    let stderr = "";
    try { execFileSync(LUT, ["bake", "--recipe", file, "-o", path.join(dir, "bad.cube")], { stdio: ["ignore", "ignore", "pipe"], timeout: 30_000 }); } catch (e) { stderr = String(e.stderr); }
    assert.match(stderr, new RegExp(`ops\\[0\\]\\.${field.replace(/[[\]]/g, "\\$&")}`), `lut bake on ${JSON.stringify(op)}: ${stderr}`);
  }
});

test("a log2 lattice's offset is refused where lut-tools refuses it, and honoured where it is not", () => {
  for (const log2_offset of [0, -0.01, Number.NaN]) {
    const ours = compileRecipe({ domain: { shaper: "log2", log2_offset }, ops: [] });
    assert.equal(ours.ok, false, String(log2_offset));
    assert.equal(ours.field, "domain.log2_offset");
  }
  const file = path.join(dir, "bad-offset.json");
  writeFileSync(file, JSON.stringify({ domain: { shaper: "log2", log2_offset: 0 }, ops: [] }));
  let stderr = "";
  try { execFileSync(LUT, ["bake", "--recipe", file, "-o", path.join(dir, "bad.cube")], { stdio: ["ignore", "ignore", "pipe"], timeout: 30_000 }); } catch (e) { stderr = String(e.stderr); }
  assert.match(stderr, /domain\.log2_offset/);
  const fine = { domain: { shaper: "log2", log2_offset: 0.001 }, ops: [{ op: "exposure", stops: 1 }] };
  assert.equal(compileRecipe(fine).ok, true);
  writeFileSync(file, JSON.stringify(fine));
  execFileSync(LUT, ["bake", "--recipe", file, "-o", path.join(dir, "fine.cube")], { stdio: ["ignore", "ignore", "pipe"], timeout: 30_000 });
});

test("domain.max is bounded by the limit the page is given, and only by > 0 without one", () => {
  for (const max of [17, 0, -1, Number.NaN]) {
    const ours = compileRecipe({ domain: { max }, ops: [] }, { domainMaxLimit: 16 });
    assert.equal(ours.ok, false, String(max));
    assert.equal(ours.field, "domain.max");
  }
  assert.match(compileRecipe({ domain: { max: 17 }, ops: [] }, { domainMaxLimit: 16 }).message, /\(0, 16\]/);
  assert.equal(compileRecipe({ domain: { max: 16 }, ops: [] }, { domainMaxLimit: 16 }).ok, true);
  assert.equal(compileRecipe({ domain: { max: 17 }, ops: [] }).ok, true, "no limit given: the server checks it");
  assert.equal(compileRecipe({ domain: { max: 0 }, ops: [] }).ok, false);
});

test("the talk's preset warns that it turns down over 0–2 sRGB, as lut-tools does", () => {
  const c = compileRecipe({ ops: [{ op: "tonemap", preset: "uncharted4-talk" }] });
  assert.ok(c.ok && c.warnings.some((w) => /not monotonic/.test(w)), JSON.stringify(c.warnings));
  // Monotonic on 0–1 (hable.rs test `the_talk_preset_warns_…`).
  assert.deepEqual(hableCheck(hableCurve(HABLE_PRESETS["uncharted4-talk"]), 1.0).warnings, []);
});

test("an imported recipe keeps its op order, and ops the page adds go where the page's order puts them", () => {
  assert.deepEqual(mergeOrder([]), OP_ORDER);
  assert.deepEqual(mergeOrder(OP_ORDER), OP_ORDER);
  // Saturation before the CDL, the tint after the curve: kept; the rest slot in around them.
  assert.deepEqual(mergeOrder(["saturation", "cdl", "tonemap", "multiply"]),
    ["white_balance", "exposure", "saturation", "cdl", "contrast", "lift_gamma_gain", "tonemap", "multiply"]);
  // A repeated op keeps its first place; a grade op never lands after the tonemap.
  assert.deepEqual(mergeOrder(["contrast", "exposure", "contrast"]),
    ["white_balance", "contrast", "exposure", "cdl", "multiply", "saturation", "lift_gamma_gain", "tonemap"]);
  assert.deepEqual(mergeOrder(["tonemap", "multiply"]),
    ["white_balance", "exposure", "cdl", "saturation", "contrast", "lift_gamma_gain", "tonemap", "multiply"]);
  const after = moveOp(OP_ORDER, "multiply", "tonemap");
  assert.deepEqual(after.slice(-2), ["tonemap", "multiply"]);
  assert.deepEqual(moveOp(after, "multiply", null), OP_ORDER);
});
