// Renders a baked GLB in headless Chromium (the viewer page, three.js) and compares the
// screenshot with the engine's own PNG preview of the same camera.
//
// Usage: node viewer/screenshot.mjs FILE.glb CAMERA.json PREVIEW.png SHOT.png
//
// Serves the repository root on 127.0.0.1 (an ephemeral port), opens
// viewer/index.html?file=...&camera=..., waits for the first frame and writes the canvas to
// SHOT.png. Then compares SHOT with PREVIEW per pixel in 8-bit sRGB and prints:
//   mean |difference| over all pixels and channels (in 1/255), and
//   the share of pixels whose largest channel difference exceeds 32/255.
// Exits 1 if mean > MEAN_BOUND or share > SHARE_BOUND (see docs/gltf.md for why they may
// differ at all), 2 if the browser cannot run (the caller reports that loudly).
import { createServer } from "node:http";
import { readFile, writeFile } from "node:fs/promises";
import { resolve, relative, extname, sep } from "node:path";
import { chromium } from "playwright-core";
import { PNG } from "pngjs";

const MEAN_BOUND = 2.0; // 1/255 units
const SHARE_BOUND = 0.02;
const ROOT = resolve(new URL("..", import.meta.url).pathname);
const [glb, cameraFile, previewFile, shotFile] = process.argv.slice(2);
if (!shotFile) {
  console.error("usage: node viewer/screenshot.mjs FILE.glb CAMERA.json PREVIEW.png SHOT.png");
  process.exit(64);
}

const TYPES = { ".html": "text/html", ".js": "text/javascript", ".json": "application/json",
  ".glb": "model/gltf-binary", ".gltf": "model/gltf+json" };

// Serves files under ROOT and the three given files (which may live anywhere) by fixed names.
const extra = { "/_files/scene.glb": resolve(glb), "/_files/camera.json": resolve(cameraFile) };
const server = createServer(async (req, res) => {
  const path = decodeURIComponent(new URL(req.url, "http://x").pathname);
  const file = extra[path] ?? resolve(ROOT, "." + path);
  if (!extra[path] && relative(ROOT, file).split(sep)[0] === "..") {
    res.writeHead(403).end();
    return;
  }
  try {
    const body = await readFile(file);
    res.writeHead(200, { "content-type": TYPES[extname(file)] ?? "application/octet-stream" });
    res.end(body);
  } catch {
    res.writeHead(404).end();
  }
});
await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
const port = server.address().port;

let browser;
try {
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--no-first-run", "--disable-quic"],
  });
} catch (e) {
  console.error(`browser cannot run: ${e.message.split("\n")[0]}`);
  server.close();
  process.exit(2);
}
let code = 0;
try {
  const page = await browser.newPage();
  page.on("pageerror", (e) => console.error(`page: ${e.message}`));
  await page.goto(`http://127.0.0.1:${port}/viewer/index.html?file=/_files/scene.glb&camera=/_files/camera.json`);
  await page.waitForFunction(() => window.radiosityRendered || window.radiosityError, null,
    { timeout: 120000 });
  const error = await page.evaluate(() => window.radiosityError);
  if (error) throw new Error(`viewer: ${error}`);
  await writeFile(shotFile, await page.locator("canvas").screenshot());
  const shot = PNG.sync.read(await readFile(shotFile));
  const preview = PNG.sync.read(await readFile(previewFile));
  if (shot.width !== preview.width || shot.height !== preview.height) {
    throw new Error(`sizes differ: screenshot ${shot.width}x${shot.height}, preview ${preview.width}x${preview.height}`);
  }
  let sum = 0;
  let large = 0;
  const n = shot.width * shot.height;
  for (let p = 0; p < n; p++) {
    let worst = 0;
    for (let c = 0; c < 3; c++) {
      const d = Math.abs(shot.data[4 * p + c] - preview.data[4 * p + c]);
      sum += d;
      worst = Math.max(worst, d);
    }
    if (worst > 32) large++;
  }
  const mean = sum / (3 * n);
  const share = large / n;
  console.log(`screenshot vs preview: mean |difference| ${mean.toFixed(2)}/255 (bound ${MEAN_BOUND}), ` +
    `pixels off by more than 32/255: ${(100 * share).toFixed(2)} % (bound ${100 * SHARE_BOUND} %)`);
  if (mean > MEAN_BOUND || share > SHARE_BOUND) code = 1;
} catch (e) {
  console.error(e.message);
  code = 1;
} finally {
  await browser.close();
  server.close();
}
process.exit(code);
