// How `tumble view` scales: a run of N bodies (default 1000: spheres, boxes, capsules and
// cylinders of random sizes with random spins, on a jittered grid, no gravity) for F output
// frames (default 1000), written by `tumble run`, turned into view.html, then opened in Debian's
// chromium (headless, software WebGL) R times (default 5): the median time from navigation to
// the first drawn frame, the playback rate over 3 s, and the file size per body-frame.
//
//   node tools/bench/view_load.mjs [--bodies N] [--frames F] [--repeats R]
//
// Needs build/tumble and tools/web/node_modules (tools/build). Speed is measured here, never
// asserted in a test (docs/viewer.md gives the figures).
import {execFileSync} from "node:child_process";
import fs from "node:fs";
import {createRequire} from "node:module";
import os from "node:os";
import path from "node:path";
import {fileURLToPath, pathToFileURL} from "node:url";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const option = (name, fallback) => {
  const at = process.argv.indexOf(name);
  return at >= 0 ? Number(process.argv[at + 1]) : fallback;
};
const bodies = option("--bodies", 1000), frames = option("--frames", 1000);
const repeats = option("--repeats", 5);
const puppeteer = createRequire(path.join(root, "tools/web/package.json"))("puppeteer-core");

// A fixed-seed generator (mulberry32), so that every run draws the same scene.
let seed = 12345;
const random = () => {
  seed = (seed + 0x6d2b79f5) | 0;
  let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
  t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
  return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
};
const uniform = (a, b) => a + (b - a) * random();
const side = Math.ceil(Math.cbrt(bodies)), spacing = 0.5;
const shapes = [
  () => ({type: "sphere", radius: uniform(0.03, 0.1)}),
  () => ({type: "box", size: [uniform(0.04, 0.18), uniform(0.04, 0.18), uniform(0.04, 0.18)]}),
  () => ({type: "capsule", radius: uniform(0.02, 0.06), length: uniform(0.05, 0.2)}),
  () => ({type: "cylinder", radius: uniform(0.03, 0.1), height: uniform(0.04, 0.2)}),
];
const scene = {
  description: `view_load: ${bodies} tumbling bodies`,
  time_step: 1 / 60,
  steps: frames - 1,
  gravity: [0, 0, 0],
  bodies: Array.from({length: bodies}, (_, i) => ({
    name: `b${i}`,
    shape: shapes[i % shapes.length](),
    position: [i % side, Math.floor(i / side) % side, Math.floor(i / side / side)].map(
        (k) => k * spacing + uniform(-0.02, 0.02)),
    orientation: {rotation_vector: [uniform(-3, 3), uniform(-3, 3), uniform(-3, 3)]},
    angular_velocity: [uniform(-2, 2), uniform(-2, 2), uniform(-2, 2)],
  })),
};
const work = fs.mkdtempSync(path.join(os.tmpdir(), "tumble_view_load_"));
const sceneFile = path.join(work, "scene.json"), dir = path.join(work, "run");
fs.writeFileSync(sceneFile, JSON.stringify(scene));
const cli = path.join(root, "build/tumble");
let started = Date.now();
execFileSync(cli, ["run", sceneFile, "-o", dir], {stdio: "inherit"});
console.log(`tumble run: ${((Date.now() - started) / 1000).toFixed(1)} s`);
started = Date.now();
execFileSync(cli, ["view", dir], {stdio: "inherit"});
const viewSeconds = (Date.now() - started) / 1000;
const bytes = fs.statSync(path.join(dir, "view.html")).size;

const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
});
const loads = [], rates = [];
for (let r = 0; r < repeats; ++r) {
  const page = await browser.newPage();
  await page.setViewport({width: 1200, height: 800});
  const begin = Date.now();
  await page.goto(pathToFileURL(path.join(dir, "view.html")).href);
  await page.waitForFunction(() => window.tumbleViewer !== undefined, {timeout: 120000, polling: 10});
  loads.push(Date.now() - begin);
  // Playback: frames drawn per second of wall time while playing at 1x (16.7 s of simulated
  // time: it plays throughout the 3 s measured).
  rates.push(await page.evaluate(() => new Promise((done) => {
    const viewer = window.tumbleViewer;
    viewer.play();
    let drawn = 0, last = viewer.time();
    const start = performance.now();
    const tick = () => {
      if (viewer.time() !== last) { drawn += 1; last = viewer.time(); }
      if (performance.now() - start < 3000) requestAnimationFrame(tick);
      else done(drawn / ((performance.now() - start) / 1000));
    };
    requestAnimationFrame(tick);
  })));
  await page.close();
}
await browser.close();
const median = (values) => [...values].sort((a, b) => a - b)[Math.floor(values.length / 2)];
console.log(`bodies ${bodies}, frames ${frames}: tumble view ${viewSeconds.toFixed(2)} s, ` +
            `view.html ${(bytes / 1e6).toFixed(1)} MB (${(bytes / (bodies * frames)).toFixed(1)} bytes per body-frame)`);
console.log(`load to first frame: median ${median(loads)} ms of ${repeats} (${loads.join(", ")})`);
console.log(`playback: median ${median(rates).toFixed(1)} frames/s (${rates.map((r) => r.toFixed(1)).join(", ")})`);
fs.rmSync(work, {recursive: true, force: true});
