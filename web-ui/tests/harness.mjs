// Test harness: a real `kiln serve` on a free port and headless Debian Chromium driven by
// playwright-core. Everything has a timeout, and the server is killed at the end (also when a
// test fails or the runner is interrupted).
import { spawn } from "node:child_process";
import { mkdirSync } from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const ARTIFACTS = path.join(ROOT, "out/web-ui");
mkdirSync(ARTIFACTS, { recursive: true });

const children = new Set();
const killAll = () => { for (const c of children) { try { c.kill("SIGKILL"); } catch { /* gone */ } } };
process.on("exit", killAll);
for (const sig of ["SIGINT", "SIGTERM"]) process.on(sig, () => { killAll(); process.exit(130); });

export const withTimeout = (promise, ms, what) => {
  let timer;
  return Promise.race([promise, new Promise((_, reject) => { timer = setTimeout(() => reject(new Error(`timed out after ${ms} ms: ${what}`)), ms); })]).finally(() => clearTimeout(timer));
};

/** Starts `kiln serve --addr 127.0.0.1:0` and reads the address it prints; waits for /healthz.
 * `size: null` leaves the size to the server (a capture has its own). */
export async function startServer({ size = "480x270", args = [] } = {}) {
  const bin = path.join(ROOT, "target/release/kiln");
  const sized = size ? ["--size", size] : [];
  const child = spawn(bin, ["serve", "--addr", "127.0.0.1:0", ...sized, "--web-ui", path.join(ROOT, "web-ui"), ...args], {
    cwd: ROOT, env: { ...process.env, NODEVICE_SELECT: "1", RUST_LOG: process.env.RUST_LOG ?? "warn" }, stdio: ["ignore", "pipe", "pipe"],
  });
  children.add(child);
  let log = "";
  child.stderr.on("data", (d) => { log += d; });
  const url = await withTimeout(new Promise((resolve, reject) => {
    let out = "";
    child.stdout.on("data", (d) => { out += d; const m = out.match(/kiln serve: (http:\/\/[\d.]+:\d+)\//); if (m) resolve(m[1]); });
    child.on("exit", (code) => reject(new Error(`kiln serve exited with ${code}:\n${log}`)));
  }), 60_000, "kiln serve to print its address");
  await withTimeout((async () => {
    for (;;) {
      try { if ((await fetch(`${url}/healthz`)).ok) return; } catch { /* not yet */ }
      await new Promise((r) => setTimeout(r, 100));
    }
  })(), 30_000, "/healthz");
  const stop = async () => {
    if (child.exitCode !== null) return;
    child.kill("SIGTERM");
    try { await withTimeout(new Promise((r) => child.once("exit", r)), 10_000, "kiln serve to stop"); } catch { child.kill("SIGKILL"); }
    children.delete(child);
  };
  return { url, stop, log: () => log };
}

export async function launch() {
  return withTimeout(chromium.launch({
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"],
    timeout: 60_000,
  }), 90_000, "chromium to start");
}

/** Opens the page, collecting console errors and uncaught exceptions. */
export async function openPage(browser, url, viewport = { width: 1280, height: 720 }) {
  const page = await browser.newPage({ viewport });
  page.setDefaultTimeout(20_000);
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => errors.push(`pageerror: ${e.message}`));
  await page.goto(url, { waitUntil: "load" });
  await page.waitForFunction(() => window.__kiln?.ready && window.__kiln.painted);
  return { page, errors };
}

export const settle = (page) => page.waitForFunction(() => window.__kiln.settled(), null, { timeout: 20_000 });

/** Mean of the after canvas, per channel, in 0–255 codes. */
export const canvasMean = (page, id = "after") => page.evaluate((id) => {
  const c = document.getElementById(id);
  const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
  const m = [0, 0, 0];
  for (let i = 0; i < d.length; i += 4) { m[0] += d[i]; m[1] += d[i + 1]; m[2] += d[i + 2]; }
  const n = d.length / 4;
  return m.map((v) => v / n);
}, id);

/** Mean absolute difference, in codes, between the after canvas and an image at `src`. */
export const diffAgainst = (page, src) => page.evaluate(async (src) => {
  const bmp = await createImageBitmap(await (await fetch(src)).blob());
  const c = document.getElementById("after");
  const o = new OffscreenCanvas(c.width, c.height).getContext("2d");
  o.drawImage(bmp, 0, 0);
  const a = c.getContext("2d").getImageData(0, 0, c.width, c.height).data, b = o.getImageData(0, 0, c.width, c.height).data;
  let sum = 0, n = 0;
  for (let i = 0; i < a.length; i += 4) for (let k = 0; k < 3; k++) { sum += Math.abs(a[i + k] - b[i + k]); n++; }
  return sum / n;
}, src);

/** A 2³ .cube over 0–2 whose output is a quarter of its input: a much darker frame. */
export function darkCube() {
  let s = "TITLE \"dark\"\nLUT_3D_SIZE 2\nDOMAIN_MIN 0 0 0\nDOMAIN_MAX 2 2 2\n";
  for (let b = 0; b < 2; b++) for (let g = 0; g < 2; g++) for (let r = 0; r < 2; r++) s += `${r * 0.25} ${g * 0.25} ${b * 0.25}\n`;
  return s;
}

export const luma = (m) => 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2];
