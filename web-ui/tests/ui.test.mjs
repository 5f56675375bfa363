// The grading page in a real browser (headless Debian Chromium) against a real `kiln serve` at
// 480×270. Screenshots of the main states go to out/web-ui/.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import { startServer, launch, openPage, settle, canvasMean, diffAgainst, darkCube, luma, ARTIFACTS } from "./harness.mjs";

const dir = mkdtempSync(path.join(os.tmpdir(), "kiln-web-ui-"));
const watched = path.join(dir, "watched.cube");
let server, browser, page, errors;
const shot = (name) => page.screenshot({ path: path.join(ARTIFACTS, `${name}.png`) });
const putCount = () => { let n = 0; const on = (r) => { if (r.method() === "PUT" && r.url().includes("/api/recipe")) n++; }; page.on("request", on); return { get: () => n, stop: () => page.off("request", on) }; };

before(async () => {
  server = await startServer({ args: ["--watch", watched, "--watch-timeout-ms", "300", "--debounce-ms", "20"] });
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

test("the page loads with no console errors, every control labelled", async () => {
  await shot("01-loaded");
  assert.deepEqual(errors, []);
  const unlabelled = await page.evaluate(() => [...document.querySelectorAll("input, select, button")]
    .filter((el) => el.type !== "file" && !(el.labels?.length || el.getAttribute("aria-label") || el.textContent.trim()))
    .map((el) => el.id));
  assert.deepEqual(unlabelled, []);
  assert.match(await page.textContent("#st-lut"), /^[0-9a-f]{16}$/);
  assert.match(await page.textContent("#st-source"), /start-up/);
});

test("moving the exposure slider gives a brighter frame", async () => {
  const before = luma(await canvasMean(page));
  const framesBefore = (await page.evaluate(() => window.__kiln.painted)).frame;
  const scaling = () => page.evaluate(() => getComputedStyle(document.getElementById("after")).imageRendering);
  assert.equal(await scaling(), "auto", "a settled frame scales smoothly");
  // Record the scaling each time the stage goes live: a LUT-only frame can land before a check
  // from here would run.
  await page.evaluate(() => {
    const stage = document.getElementById("stage"), after = document.getElementById("after");
    window.__liveScaling = [];
    new MutationObserver(() => {
      if (stage.classList.contains("live")) window.__liveScaling.push(getComputedStyle(after).imageRendering);
    }).observe(stage, { attributes: true, attributeFilter: ["class"] });
  });
  try {
    await page.locator("#exposure").fill("1.5");
    await settle(page);
    await page.waitForFunction(() => !document.getElementById("stage").classList.contains("live"));
    const liveScaling = await page.evaluate(() => window.__liveScaling);
    assert.ok(liveScaling.length > 0, "the stage went live while the change streamed in");
    assert.deepEqual(liveScaling, liveScaling.map(() => "pixelated"), "while a change streams in, the cheaper scaling");
    assert.equal(await scaling(), "auto", "smooth again once settled");
    const now = await page.evaluate(() => window.__kiln.painted);
    const brighter = luma(await canvasMean(page));
    assert.ok(now.frame > framesBefore, "a new frame was painted");
    assert.ok(brighter > before + 10, `brighter: ${before.toFixed(1)} → ${brighter.toFixed(1)}`);
    assert.equal(await page.textContent("#st-lut"), now.lut);
    assert.equal(await page.textContent("#st-source"), "(UI)");
    await shot("02-exposure");
  } finally {
    // The tests share one page: leave it as found even when an assertion fails.
    await page.click("#reset-grade");
    await settle(page);
  }
});

test("picking a preset gives the frame the server renders for that recipe", async () => {
  await page.selectOption("#preset", "uncharted2-gdc");
  await settle(page);
  const ui = await page.evaluate(() => window.__kiln.painted);
  await shot("03-preset-gdc");
  // The server's own bake of the plain preset is the same LUT (the id is a content hash)...
  const res = await fetch(`${server.url}/api/recipe`, { method: "PUT", body: JSON.stringify({ ops: [{ op: "tonemap", preset: "uncharted2-gdc" }] }) });
  assert.equal(res.status, 200);
  const applied = await res.json();
  assert.equal(applied.id, ui.lut, "the page sent the preset's recipe");
  // ...and its render is the painted frame (on loopback the page paints raw RGBA: exactly).
  await settle(page);
  const diff = await diffAgainst(page, "/api/frame?format=png");
  assert.equal(diff, 0, `mean abs difference ${diff.toFixed(4)} codes`);
  const talk = luma(await canvasMean(page));
  await page.selectOption("#preset", "uncharted4-talk");
  await settle(page);
  assert.notEqual(luma(await canvasMean(page)).toFixed(2), talk.toFixed(2), "another preset changes the frame");
  await page.selectOption("#curve-family", "hable-piecewise");
  await settle(page);
  assert.equal(await page.inputValue("#preset"), "piecewise-default");
  await shot("04-piecewise");
  await page.selectOption("#curve-family", "hable");
  await settle(page);
});

test("an invalid curve parameter shows the error and sends nothing", async () => {
  let puts = putCount();
  try {
    await page.locator("#tm-toe_denominator-n").fill("0");
    await page.waitForSelector("#tonemap-error:not([hidden])");
    assert.match(await page.textContent("#tonemap-error"), /toe_denominator.*must not be 0/);
    await page.waitForTimeout(500);
    assert.equal(puts.get(), 0, "no recipe was sent for F = 0");
    puts.stop();
    await page.locator("#tm-toe_denominator-n").fill("0.3");
    await settle(page);
    puts = putCount();
    await page.locator("#tm-toe_strength-n").fill("-1");
    assert.match(await page.textContent("#tonemap-error"), /pole/);
    assert.equal(await page.getAttribute("#tm-toe_strength-n", "aria-invalid"), "true", "the edited field is marked");
    assert.equal(await page.getAttribute("#tm-shoulder_strength-n", "aria-invalid"), "true", "the field lut-tools names is marked");
    await shot("05-invalid");
    await page.waitForTimeout(500);
    assert.equal(puts.get(), 0, "no recipe was sent for a pole");
  } finally {
    puts.stop();
    await page.locator("#tm-toe_denominator-n").fill("0.3");
    await page.locator("#tm-toe_strength-n").fill("0.2");
    await settle(page);
  }
  assert.equal(await page.isHidden("#tonemap-error"), true);
});

test("a recipe the server refuses (422) is shown in the status bar", async () => {
  const isRecipe = (u) => u.pathname === "/api/recipe";
  // The page would never send this; swap the body on the way so that the server's own check runs.
  const bad = JSON.stringify({ ops: [{ op: "tonemap", preset: "uncharted2-blog", toe_denominator: 0 }] });
  await page.route(isRecipe, async (route) => route.fulfill({ response: await route.fetch({ postData: bad }) }));
  try {
    await page.locator("#exposure").fill("0.25");
    await page.waitForFunction(() => /422/.test(document.getElementById("st-error").textContent)).catch(async (e) => {
      throw new Error(`${e.message}; status bar: ${await page.textContent("#status")}`);
    });
    assert.match(await page.textContent("#st-error"), /toe_denominator/);
  } finally {
    await page.unroute(isRecipe);
    await page.locator("#exposure").fill("0");
    await settle(page);
  }
  assert.equal(await page.textContent("#st-error"), "");
});

test("uploading a .cube changes the frame", async () => {
  const before = luma(await canvasMean(page));
  // Read before the upload: a fast server paints the new LUT before setInputFiles returns.
  const old = await page.evaluate(() => window.__kiln.painted.lut);
  await page.setInputFiles("#lut-file", { name: "dark.cube", mimeType: "text/plain", buffer: Buffer.from(darkCube()) });
  await page.waitForFunction((id) => window.__kiln.painted.lut !== id, old);
  await settle(page);
  const dark = luma(await canvasMean(page));
  assert.ok(dark < before * 0.6, `darker: ${before.toFixed(1)} → ${dark.toFixed(1)}`);
  assert.equal(await page.textContent("#st-source"), "(UI)");
  await shot("06-uploaded-cube");
});

test("a recipe's white balance survives the page's next change", async () => {
  const recipe = { domain: { shaper: "srgb", max: 2 }, ops: [{ op: "white_balance", temperature: 5000 }, { op: "tonemap", preset: "uncharted2-blog" }], output: "srgb" };
  const res = await fetch(`${server.url}/api/recipe`, { method: "PUT", headers: { "content-type": "application/json" }, body: JSON.stringify(recipe) });
  assert.equal(res.status, 200);
  await page.reload();
  await settle(page);
  assert.equal(+(await page.inputValue("#white-balance-n")), 5000);
  await page.locator("#exposure").fill("0.2");
  await settle(page);
  const used = await (await fetch(`${server.url}/api/recipe`)).json();
  assert.deepEqual(used.ops[0], { op: "white_balance", temperature: 5000 });
  assert.equal(used.ops[1].op, "exposure");
});

test("a recipe's op order, lattice spacing, input and output, and its lack of a tonemap survive the page's next change", async () => {
  const put = (recipe) => fetch(`${server.url}/api/recipe`, { method: "PUT", headers: { "content-type": "application/json" }, body: JSON.stringify(recipe) });
  // A CDL from set, saturation first: no tonemap, linear in and out, on a log2 lattice.
  const recipe = {
    domain: { shaper: "log2", max: 1, log2_offset: 0.03125 },
    input: "linear",
    ops: [{ op: "saturation", amount: 0.8 }, { op: "cdl", slope: [1.1, 1, 0.9], offset: [0, 0, 0], power: [1, 1, 1], saturation: 1 }],
    output: "linear",
  };
  assert.equal((await put(recipe)).status, 200);
  const before = await (await fetch(`${server.url}/api/recipe`)).json();
  try {
    await page.reload();
    await settle(page);
    assert.equal(await page.inputValue("#curve-family"), "none");
    assert.deepEqual(await Promise.all(["#domain-max", "#lattice", "#lut-input", "#lut-output"].map((id) => page.inputValue(id))),
      ["1", "log2", "linear", "linear"]);
    await page.locator("#exposure").fill("0.2");
    await settle(page);
    const used = await (await fetch(`${server.url}/api/recipe`)).json();
    assert.deepEqual(used.ops[0], { op: "exposure", stops: 0.2 });
    assert.deepEqual({ ...used, ops: used.ops.slice(1) }, before);
    await shot("06b-grade-without-tonemap");
  } finally {
    assert.equal((await put({ domain: { shaper: "srgb", max: 2 }, ops: [{ op: "tonemap", preset: "uncharted2-blog" }], output: "srgb" })).status, 200);
    await page.reload();
    await settle(page);
  }
});

test("the LUT panel sets the recipe's domain, lattice spacing, input and output", async () => {
  const recipeNow = async () => (await fetch(`${server.url}/api/recipe`)).json();
  try {
    for (const [id, value] of [["#domain-max", "4"], ["#lattice", "log2"], ["#lut-input", "linear"], ["#lut-output", "linear"]]) {
      await page.selectOption(id, value);
      await settle(page);
    }
    const used = await recipeNow();
    assert.equal(used.domain.max, 4);
    assert.equal(used.domain.shaper, "log2");
    assert.equal(used.input, "linear");
    assert.equal(used.output, "linear");
  } finally {
    for (const [id, value] of [["#domain-max", "2"], ["#lattice", "srgb"], ["#lut-input", "srgb"], ["#lut-output", "srgb"]]) {
      await page.selectOption(id, value);
      await settle(page);
    }
  }
  const back = await recipeNow();
  assert.deepEqual([back.domain.max, back.domain.shaper, back.input ?? "srgb", back.output], [2, "srgb", "srgb", "srgb"]);
});

test("the domain menu offers no max past the server's limit, and reaches it", async () => {
  const settings = await (await fetch(`${server.url}/api/settings`)).json();
  assert.ok(Number.isFinite(settings.domain_max_limit), JSON.stringify(settings));
  const offered = await page.evaluate(() => [...document.querySelectorAll("#domain-max option")].map((o) => +o.value));
  assert.ok(offered.every((m) => m <= settings.domain_max_limit), `${offered} past ${settings.domain_max_limit}`);
  assert.ok(offered.includes(settings.domain_max_limit), `${offered} lacks ${settings.domain_max_limit}`);
});

test("a log2 lattice's offset goes into the recipe, and one that is not > 0 is named and not sent", async () => {
  const recipeNow = async () => (await fetch(`${server.url}/api/recipe`)).json();
  assert.equal(await page.isDisabled("#log2-offset"), true, "no offset for an sRGB lattice");
  let puts;
  try {
    await page.selectOption("#lattice", "log2");
    assert.equal(await page.isDisabled("#log2-offset"), false);
    await page.locator("#log2-offset").fill("0.001");
    await settle(page);
    assert.deepEqual([(await recipeNow()).domain.shaper, (await recipeNow()).domain.log2_offset], ["log2", 0.001]);
    puts = putCount();
    await page.locator("#log2-offset").fill("0");
    await page.waitForSelector("#grade-error:not([hidden])");
    assert.match(await page.textContent("#grade-error"), /domain\.log2_offset.*> 0/);
    assert.equal(await page.getAttribute("#log2-offset", "aria-invalid"), "true");
    await page.waitForTimeout(500);
    assert.equal(puts.get(), 0, "no recipe was sent for an offset of 0");
  } finally {
    puts?.stop();
    await page.locator("#log2-offset").fill("0.015625");
    await page.selectOption("#lattice", "srgb");
    await settle(page);
  }
  assert.equal(await page.isHidden("#grade-error"), true);
  assert.equal((await recipeNow()).domain.shaper, "srgb");
});

test("every download link on the LUT panel fetches the file or says why not, the identity lattice at the panel's size", async () => {
  const links = await page.$$eval("#downloads a, #identity a", (as) => as.map((a) => a.href));
  const identity = links.filter((h) => h.includes("/api/identity"));
  assert.deepEqual(identity.map((h) => new URL(h).searchParams.get("format")), ["png", "tif", "exr"]);
  const size = await page.$eval("#cube-size", (e) => e.value);
  for (const href of identity) assert.equal(new URL(href).searchParams.get("size"), size, href);
  // A format that cannot hold the 0–2 domain (.spi3d, .3dl, .hald) is a 422 that says which can.
  for (const href of links) {
    const reply = await fetch(href);
    const body = Buffer.from(await reply.arrayBuffer());
    if (reply.status === 422 && href.includes("/api/lut")) {
      assert.match(body.toString(), /0–1.*\.cube/, href);
      continue;
    }
    assert.equal(reply.status, 200, `${href}: ${reply.status} ${body}`);
    assert.ok(body.length > 0, href);
  }
});

test("a download the server refuses says why in the status bar, and one it serves saves the file", async () => {
  await page.click("#downloads a:text-is('.spi3d')");
  await page.waitForFunction(() => /\.spi3d: .*0–1.*\.cube/.test(document.getElementById("st-error").textContent), null, { timeout: 5_000 });
  const [saved] = await Promise.all([page.waitForEvent("download"), page.click("#identity-tif")]);
  assert.equal(saved.suggestedFilename(), `kiln-identity-${await page.$eval("#cube-size", (e) => e.value)}.tif`);
  const bytes = readFileSync(await saved.path());
  assert.deepEqual([...bytes.subarray(0, 4)], [0x49, 0x49, 0x2a, 0x00], "a little-endian TIFF");
});

test("a recipe that repeats an op says that the page's next change keeps one", async () => {
  const put = (recipe) => fetch(`${server.url}/api/recipe`, { method: "PUT", headers: { "content-type": "application/json" }, body: JSON.stringify(recipe) });
  const recipe = { ops: [{ op: "exposure", stops: 0.5 }, { op: "tonemap", preset: "uncharted2-blog" }, { op: "exposure", stops: -0.25 }] };
  assert.equal((await put(recipe)).status, 200);
  try {
    await page.reload();
    await settle(page);
    assert.match(await page.textContent("#st-error"), /repeats `exposure`/);
    assert.equal(+(await page.inputValue("#exposure-n")), -0.25);
  } finally {
    assert.equal((await put({ domain: { shaper: "srgb", max: 2 }, ops: [{ op: "tonemap", preset: "uncharted2-blog" }], output: "srgb" })).status, 200);
    await page.reload();
    await settle(page);
  }
});

test("switching the interpolation re-renders the frame with it", async () => {
  const painted = await page.evaluate(() => window.__kiln.painted.frame);
  try {
    await page.selectOption("#interp", "trilinear");
    await page.waitForFunction((old) => window.__kiln.painted.frame > old, painted, { timeout: 10_000 });
    const settings = await (await fetch(`${server.url}/api/settings`)).json();
    assert.equal(settings.interpolation, "trilinear");
  } finally {
    await page.selectOption("#interp", "tetrahedral");
  }
  await page.waitForFunction(async (url) => (await (await fetch(url)).json()).interpolation === "tetrahedral", `${server.url}/api/settings`, { timeout: 10_000 });
  await settle(page);
});

test("breaking the watched file shows the error in the status bar within a second", async () => {
  writeFileSync(watched, darkCube().replace("0.25 0 0", "0.5 0 0"));
  await page.waitForFunction(() => /file watch/.test(document.getElementById("st-source").textContent), null, { timeout: 10_000 });
  await settle(page);
  const t0 = Date.now();
  writeFileSync(watched, "LUT_3D_SIZE 2\n0 0 0\nnot a number\n");
  await page.waitForFunction(() => /watch/.test(document.getElementById("st-error").textContent), null, { timeout: 5_000 });
  const ms = Date.now() - t0;
  await shot("07-watch-error");
  assert.ok(ms < 1000, `the error took ${ms} ms`);
  writeFileSync(path.join(ARTIFACTS, "watch-error-ms.txt"), `${ms}\n`);
});

test("dragging the frame orbits the camera", async () => {
  const cam0 = await (await fetch(`${server.url}/api/camera`)).json();
  const box = await page.locator("#stage").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  for (let i = 1; i <= 10; i++) await page.mouse.move(box.x + box.width / 2 + i * 12, box.y + box.height / 2);
  await page.mouse.up();
  await settle(page);
  const cam1 = await (await fetch(`${server.url}/api/camera`)).json();
  assert.notDeepEqual(cam1.camera.position, cam0.camera.position);
  await page.focus("#stage");
  await page.keyboard.press("ArrowLeft");
  await settle(page);
  const cam2 = await (await fetch(`${server.url}/api/camera`)).json();
  assert.notDeepEqual(cam2.camera.position, cam1.camera.position, "the arrow keys orbit too");
  await page.check("#compare");
  await page.waitForFunction(() => !document.getElementById("before").hidden);
  await page.waitForTimeout(500);
  // The before half is the frame without the LUT: it differs from the after half.
  const [b, a] = [await canvasMean(page, "before"), await canvasMean(page, "after")];
  assert.ok(Math.abs(luma(a) - luma(b)) > 1, `before ${luma(b).toFixed(1)} vs after ${luma(a).toFixed(1)}`);
  await shot("08-before-after");
});

test("from another host the page takes JPEG frames (?frames=jpeg), within 2 codes of the PNG", async () => {
  // From a recipe, so that the page's GET /api/recipe finds one (a 404 logs a console error).
  const res = await fetch(`${server.url}/api/recipe`, { method: "PUT", body: JSON.stringify({ ops: [{ op: "tonemap", preset: "uncharted2-blog" }] }) });
  assert.equal(res.status, 200);
  const other = await openPage(browser, `${server.url}/?frames=jpeg`);
  try {
    await settle(other.page);
    const diff = await diffAgainst(other.page, "/api/frame?format=png");
    assert.ok(diff > 0 && diff < 2, `mean abs difference ${diff.toFixed(2)} codes`);
    assert.deepEqual(other.errors, []);
  } finally {
    await other.page.close();
  }
});

for (const [w, h] of [[1280, 720], [1920, 1080]]) {
  test(`at ${w}×${h} the whole frame is on screen without scrolling`, async () => {
    await page.setViewportSize({ width: w, height: h });
    await page.waitForTimeout(200);
    const fit = await page.evaluate(() => {
      const r = document.getElementById("after").getBoundingClientRect();
      const s = document.getElementById("status").getBoundingClientRect();
      return { bottom: r.bottom, right: r.right, top: r.top, width: r.width, statusBottom: s.bottom, scroll: document.documentElement.scrollHeight, inner: innerHeight, innerW: innerWidth, scrollW: document.documentElement.scrollWidth };
    });
    assert.ok(fit.top >= 0 && fit.bottom <= fit.inner && fit.right <= fit.innerW, JSON.stringify(fit));
    assert.ok(fit.width >= w * 0.6, `the frame is ${fit.width}px wide`);
    assert.ok(fit.scroll <= fit.inner && fit.scrollW <= fit.innerW, "the page does not scroll");
    assert.ok(fit.statusBottom <= fit.inner, "the status bar is visible");
    await shot(`09-${w}x${h}`);
  });
}

test("no console errors over the whole run", () => {
  assert.deepEqual(errors.filter((e) => !/422|Unprocessable/.test(e)), []);
});
