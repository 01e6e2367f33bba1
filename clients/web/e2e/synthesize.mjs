// End-to-end test of the web page served by `mograph serve`, in headless Chromium
// (playwright-core driving Debian's /usr/bin/chromium). See README.md next to this file.
//
//   node synthesize.mjs --mograph /path/to/mograph [--screenshot /tmp/mograph-e2e.png]
//
// Steps (each failure exits 1 with the reason):
//   1. starts `mograph serve --port P --data-dir TMP` on a free loopback port, waits for
//      /healthz and for the `default` graph (built from the generated set) to be ready;
//   2. opens http://127.0.0.1:P/ (the page embedded in the binary), checks the title and
//      that the page listed the graphs through the API (relative URLs, same origin);
//   3. synthesis 1: "Units per metre" = 100 (the generated set is in centimetres),
//      preset "90° turn", Synthesize; waits for status "done" and checks the report
//      table (frames > 0, transitions, path error) and the timeline (frames - 1);
//   4. synthesis 2: Clear, then a path drawn by clicking three points on the floor view;
//      same checks;
//   5. synthesis 3: the same drawn path with Method = motion matching; same checks;
//   6. drive mode: Drive starts a motion-matching session, "w" held for 3 s (W = +Z,
//      up on the floor view), then "d" for 3 s (+X): the character must have moved
//      at least 1 m along the commanded axis each time, more than across it;
//   7. an error path: Clear, Synthesize with no path -> the page's own error message;
//   8. screenshot of the page after synthesis 2, then stops the server (SIGTERM, exit 0).
import { spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { createRequire } from "node:module";

const args = process.argv.slice(2);
const opt = (name, def) => { const i = args.indexOf(name); return i >= 0 && i + 1 < args.length ? args[i + 1] : def; };
const mograph = opt("--mograph", process.env.MOGRAPH_BIN);
const screenshot = opt("--screenshot", "/tmp/mograph-e2e.png");
const chromiumPath = opt("--chromium", process.env.CHROMIUM || "/usr/bin/chromium");
if (!mograph) { console.error("usage: node synthesize.mjs --mograph PATH/TO/mograph [--screenshot FILE.png]"); process.exit(2); }

// playwright-core is resolved from the current directory (installed outside the repo).
const require = createRequire(join(process.cwd(), "noop.js"));
const { chromium } = require("playwright-core");

function fail(msg) { throw new Error(msg); }
function freePort() {
  return new Promise((resolve, reject) => {
    const s = createServer(); s.once("error", reject);
    s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => resolve(p)); });
  });
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function getJson(url) { const r = await fetch(url); return { status: r.status, body: await r.json() }; }

const port = await freePort();
const base = `http://127.0.0.1:${port}`;
const dataDir = mkdtempSync(join(tmpdir(), "mograph-e2e-"));
const log = [];
const server = spawn(mograph, ["serve", "--host", "127.0.0.1", "--port", String(port), "--data-dir", dataDir],
  { stdio: ["ignore", "pipe", "pipe"] });
for (const s of [server.stdout, server.stderr]) s.on("data", (d) => log.push(d.toString()));
const serverExit = new Promise((resolve) => server.on("exit", (code, signal) => resolve({ code, signal })));

let browser;
let ok = false;
try {
  // 1. service up, default graph ready.
  const t0 = Date.now();
  for (;;) {
    if (server.exitCode !== null) fail("mograph serve exited early:\n" + log.join(""));
    try { const h = await getJson(base + "/healthz"); if (h.status === 200 && h.body.status === "ok") break; } catch {}
    if (Date.now() - t0 > 60000) fail("no /healthz answer within 60 s");
    await sleep(200);
  }
  for (;;) {
    const g = await getJson(base + "/v1/graphs/default");
    if (g.status === 200 && g.body.status === "ready") break;
    if (g.status === 200 && g.body.status === "failed") fail("default graph failed: " + JSON.stringify(g.body));
    if (Date.now() - t0 > 300000) fail("default graph not ready within 300 s: " + JSON.stringify(g.body));
    await sleep(500);
  }
  console.log(`service on ${base}, default graph ready after ${((Date.now() - t0) / 1000).toFixed(1)} s`);

  // 2. the page, from the service itself.
  browser = await chromium.launch({
    executablePath: chromiumPath, headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync"],
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  const consoleErrors = [];
  page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  const apiRequests = [];
  page.on("request", (r) => { if (r.url().includes("/v1/")) apiRequests.push(r.method() + " " + r.url()); });
  const resp = await page.goto(base + "/");
  if (!resp || resp.status() !== 200) fail("GET / answered " + (resp && resp.status()));
  if (!(resp.headers()["content-type"] || "").startsWith("text/html")) fail("GET / content-type " + resp.headers()["content-type"]);
  const title = await page.title();
  if (!title.startsWith("mograph")) fail("unexpected title: " + title);
  await page.waitForFunction(() => document.getElementById("graph").options.length > 0, null, { timeout: 10000 });
  const graphs = await page.$$eval("#graph option", (os) => os.map((o) => o.textContent));
  if (!graphs.some((t) => t.startsWith("default") && t.includes("ready"))) fail("graph list: " + JSON.stringify(graphs));
  if (!apiRequests.some((r) => r === `GET ${base}/v1/graphs`)) fail("the page did not call its own origin: " + JSON.stringify(apiRequests));
  console.log(`page "${title}" listed graphs ${JSON.stringify(graphs)}`);

  async function synthesizeAndCheck(label) {
    await page.click("#go");
    await page.waitForFunction(() => { const s = document.getElementById("status"); return s.className === "ok" && s.textContent === "done" || s.className === "error"; },
      null, { timeout: 60000 });
    const status = await page.$eval("#status", (s) => ({ kind: s.className, text: s.textContent }));
    if (status.kind !== "ok") fail(`${label}: status ${status.kind}: ${status.text}`);
    const report = Object.fromEntries(await page.$$eval("#report tr", (rows) => rows.map((r) => [r.cells[0].textContent, r.cells[1].textContent])));
    const frames = Number(report["frames"]);
    if (!(frames > 0)) fail(`${label}: report frames ${report["frames"]}`);
    const meanErr = Number(report["mean path error (bl)"]);
    if (!Number.isFinite(meanErr) || meanErr < 0) fail(`${label}: mean path error ${report["mean path error (bl)"]}`);
    const timelineMax = Number(await page.$eval("#frame", (f) => f.max));
    if (timelineMax !== frames - 1) fail(`${label}: timeline has ${timelineMax + 1} frames, report ${frames}`);
    if (await page.$eval("#download", (b) => b.disabled)) fail(`${label}: Download BVH still disabled`);
    console.log(`${label}: frames ${frames}, duration ${report["duration s"]} s, transitions ${report["transitions"]}, ` +
      `mean path error ${meanErr} bl, max ${report["max path error (bl)"]}`);
    return report;
  }

  // 3. preset path, centimetres.
  await page.fill("#unit", "100");
  await page.selectOption("#preset", "turn");
  const presetPoints = await page.evaluate(() => state.path.length);
  if (presetPoints !== 3) fail("preset turn gave " + presetPoints + " points");
  await synthesizeAndCheck("preset 90° turn");

  // 4. a path drawn with the mouse on the floor view (top view: up = +Z).
  await page.click("#clear");
  const box = await page.locator("#floor").boundingBox();
  const pts = [[0.5, 0.75], [0.5, 0.35], [0.75, 0.2]];
  for (const [fx, fy] of pts) await page.mouse.click(box.x + fx * box.width, box.y + fy * box.height);
  const drawn = await page.evaluate(() => state.path);
  if (drawn.length !== 3) fail("drawn path has " + drawn.length + " points");
  await synthesizeAndCheck("drawn 3-point path");
  await page.evaluate(() => { state.playing = false; });
  await sleep(300);
  await page.screenshot({ path: screenshot });
  console.log("screenshot: " + screenshot);

  // 5. the same path by motion matching.
  await page.evaluate(() => { state.playing = true; });
  await page.selectOption("#method", "motion_matching");
  const mm = await synthesizeAndCheck("drawn 3-point path, motion matching");
  if (!(Number(mm["transitions"]) > 0)) fail("motion matching: no switches: " + JSON.stringify(mm));
  await page.selectOption("#method", "graph_search");

  // 6. drive mode: a session steered by held keys.
  await page.click("#drive");
  await page.waitForFunction(() => document.getElementById("drivestatus").dataset.x !== undefined, null, { timeout: 10000 });
  const where = () => page.$eval("#drivestatus", (d) => [Number(d.dataset.x), Number(d.dataset.z)]);
  const drivePhase = async (key, axis, label) => {
    const a = await where();
    await page.keyboard.down(key); await sleep(3000); await page.keyboard.up(key);
    await sleep(300);
    const b = await where();
    const along = b[axis] - a[axis], across = Math.abs(b[1 - axis] - a[1 - axis]);
    console.log(`drive ${label}: moved ${along.toFixed(1)} units along, ${across.toFixed(1)} across`);
    if (!(along > 100 && along > across)) fail(`drive ${label}: moved ${along.toFixed(1)} along, ${across.toFixed(1)} across (from ${a} to ${b})`);
  };
  await drivePhase("w", 1, "W (+Z) 3 s");
  await drivePhase("d", 0, "D (+X) 3 s");
  await page.click("#drive");  // stops and deletes the session

  // 7. the page's own validation message.
  await page.click("#clear");
  await page.click("#go");
  const err = await page.$eval("#status", (s) => ({ kind: s.className, text: s.textContent }));
  if (err.kind !== "error" || !err.text.includes("at least 2 points")) fail("empty path: " + JSON.stringify(err));

  if (consoleErrors.length) fail("console errors: " + consoleErrors.join("\n"));
  ok = true;
} catch (e) {
  console.error("FAIL: " + e.message);
} finally {
  if (browser) await browser.close();
  server.kill("SIGTERM");
  const exit = await Promise.race([serverExit, sleep(20000).then(() => null)]);
  if (!exit) { server.kill("SIGKILL"); console.error("FAIL: mograph serve did not stop within 20 s of SIGTERM"); ok = false; }
  else if (exit.code !== 0) { console.error(`FAIL: mograph serve exited with ${exit.code ?? exit.signal} after SIGTERM`); ok = false; }
  rmSync(dataDir, { recursive: true, force: true });
  if (!ok) console.error("--- server log:\n" + log.join("").split("\n").slice(-40).join("\n"));
}
console.log(ok ? "PASS" : "FAILED");
process.exit(ok ? 0 : 1);
