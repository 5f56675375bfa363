// The grading page on a capture from the user's own engine (`kiln serve --image frame.exr`):
// the status bar says so, a LUT grades the capture, and dragging the frame moves nothing.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawnSync } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import { ROOT, startServer, launch, openPage, settle, canvasMean, darkCube, luma, ARTIFACTS } from "./harness.mjs";

const dir = mkdtempSync(path.join(os.tmpdir(), "kiln-capture-"));
const capture = path.join(dir, "capture.exr");
let server, browser, page, errors;

before(async () => {
  // The capture: an HDR frame as an engine would write it, here the minimal scene's.
  const made = spawnSync(path.join(ROOT, "target/release/kiln"), ["render", "--scene", "minimal", "--size", "320x180", "--frames", "1", "-o", path.join(dir, "frame.png"), "--hdr", capture], { env: { ...process.env, NODEVICE_SELECT: "1" }, encoding: "utf8", timeout: 120_000 });
  assert.equal(made.status, 0, made.stderr);
  server = await startServer({ size: null, args: ["--image", capture] });
  browser = await launch();
  ({ page, errors } = await openPage(browser, server.url));
  await settle(page);
});

after(async () => {
  try {
    if (browser) await browser.close();
  } finally {
    if (server) await server.stop();
    rmSync(dir, { recursive: true, force: true });
  }
});

test("the status bar says the frame is a capture, at the capture's size", async () => {
  assert.match(await page.textContent("#st-mode"), /^capture/);
  const stats = await fetch(`${server.url}/api/stats`).then((r) => r.json());
  assert.equal(stats.mode, "capture");
  assert.deepEqual(stats.size, [320, 180]);
  assert.equal((await fetch(`${server.url}/api/camera`)).status, 409);
  await page.screenshot({ path: path.join(ARTIFACTS, "capture-01-loaded.png") });
});

test("a LUT grades the capture, and dragging the frame changes nothing", async () => {
  const before = luma(await canvasMean(page));
  const old = await page.evaluate(() => window.__kiln.painted.lut);
  await page.setInputFiles("#lut-file", { name: "dark.cube", mimeType: "text/plain", buffer: Buffer.from(darkCube()) });
  await page.waitForFunction((id) => window.__kiln.painted.lut !== id, old);
  await settle(page);
  const dark = luma(await canvasMean(page));
  assert.ok(dark < before * 0.6, `darker: ${before.toFixed(1)} → ${dark.toFixed(1)}`);
  const box = await page.locator("#stage").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 80, box.y + box.height / 2, { steps: 4 });
  await page.mouse.up();
  await settle(page);
  assert.equal(luma(await canvasMean(page)).toFixed(3), dark.toFixed(3));
  assert.equal(await page.textContent("#st-error"), "");
  assert.deepEqual(errors, []);
});
