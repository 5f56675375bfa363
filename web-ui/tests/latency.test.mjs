// Slider input → new frame painted, over a scripted drag of the exposure slider (50 steps, one
// every 20 ms, as a fast mouse drag), against `kiln serve` at 960×540. Each step's latency runs
// from its input event to the paint of the first frame showing a recipe sent after it (the page
// coalesces, so a step can ride on a later request). Written to out/web-ui/latency.json.
import { test, after } from "node:test";
import assert from "node:assert/strict";
import { writeFileSync } from "node:fs";
import path from "node:path";
import { startServer, launch, openPage, settle, ARTIFACTS } from "./harness.mjs";

const STEPS = 50;
const INTERVAL_MS = 20;
const SIZE = process.env.KILN_UI_LATENCY_SIZE ?? "960x540";
const FPS = process.env.KILN_UI_LATENCY_FPS ?? "30"; // kiln serve's default
// `make run`'s mode: the scene re-renders only when the camera moves (KILN_UI_LATENCY_RENDER=continuous
// for a game-like loop).
const RENDER = process.env.KILN_UI_LATENCY_RENDER ?? "on-change";
// How frames travel: the page's default on loopback (raw RGBA), or KILN_UI_FRAMES=jpeg.
const FRAMES = process.env.KILN_UI_FRAMES;
// Where frames are graded (kiln serve --grading): auto, gpu or cpu.
const GRADING = process.env.KILN_UI_GRADING ?? "auto";
let server, browser;

after(async () => {
  try { if (browser) await browser.close(); } finally { if (server) await server.stop(); }
});

const pct = (sorted, p) => sorted[Math.min(sorted.length - 1, Math.ceil((p / 100) * sorted.length) - 1)];

test(`slider → painted frame at ${SIZE}: p50 and p99 over a ${STEPS}-step drag`, async () => {
  server = await startServer({ size: SIZE, args: ["--fps", FPS, "--render", RENDER, "--grading", GRADING] });
  browser = await launch();
  const { page, errors } = await openPage(browser, FRAMES ? `${server.url}/?frames=${FRAMES}` : server.url);
  await settle(page);
  // One warm-up change (first bake, first read-back path), not counted.
  await page.locator("#exposure").fill("0.1");
  await settle(page);
  const policy = process.env.KILN_UI_POLICY ? JSON.parse(process.env.KILN_UI_POLICY) : null;
  if (policy) await page.evaluate((p) => Object.assign(window.__kiln.sender, p), policy);
  const run = await page.evaluate(async ({ steps, interval }) => {
    const k = window.__kiln;
    k.latency.samples.length = 0;
    const paintsBefore = k.latency.paints.at(-1)?.frame ?? 0;
    const slider = document.getElementById("exposure");
    let paintsDuring = 0;
    const seen = new Set();
    for (let i = 1; i <= steps; i++) {
      slider.value = String(0.1 + (1.5 * i) / steps);
      slider.dispatchEvent(new Event("input", { bubbles: true }));
      await new Promise((r) => setTimeout(r, interval));
      for (const p of k.latency.paints) if (p.frame > paintsBefore && !seen.has(p.frame)) { seen.add(p.frame); paintsDuring++; }
    }
    const t0 = performance.now();
    while (!k.settled() && performance.now() - t0 < 15000) await new Promise((r) => setTimeout(r, 10));
    return { samples: [...k.latency.samples], paintsDuring, frames: k.latency.paints.at(-1)?.frame - paintsBefore };
  }, { steps: STEPS, interval: INTERVAL_MS });
  const stats = await (await fetch(`${server.url}/api/stats`)).json();
  await page.screenshot({ path: path.join(ARTIFACTS, "10-after-drag-960x540.png") });
  const sorted = [...run.samples].sort((a, b) => a - b);
  const result = {
    size: SIZE, fps: +FPS, render: RENDER, frames: FRAMES ?? "default", steps: STEPS, interval_ms: INTERVAL_MS, samples: sorted.length,
    p50_ms: +pct(sorted, 50).toFixed(1), p99_ms: +pct(sorted, 99).toFixed(1), max_ms: +sorted.at(-1).toFixed(1),
    frames_painted_during_drag: run.paintsDuring, server_frame_ms: stats.frame_ms ?? null, server_reload_ms: stats.reload_ms ?? null,
    date: new Date().toISOString(),
  };
  writeFileSync(path.join(ARTIFACTS, "latency.json"), `${JSON.stringify(result, null, 2)}\n`);
  console.log(`# input → painted at ${SIZE}: p50 ${result.p50_ms} ms, p99 ${result.p99_ms} ms, max ${result.max_ms} ms; ${run.paintsDuring} frames painted during the drag`);
  assert.equal(sorted.length, STEPS, "every step reached the screen");
  assert.ok(run.paintsDuring >= 3, "new frames appear while dragging");
  assert.deepEqual(errors, []);
  // The target is p99 ≤ 200 ms on the 2-core development machine; fail only far past it, as a
  // loaded CI machine is slower.
  assert.ok(result.p99_ms < 1000, `p99 ${result.p99_ms} ms`);
});
