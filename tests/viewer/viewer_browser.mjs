// The viewer and the glTF export in a real browser: Debian's chromium, headless, driven by
// puppeteer-core (tools/web). For a shipped contact scene and a pendulum it runs the scene,
// writes view.html and trajectory.glb with the CLI, then checks, against trajectory.csv read
// here (not the page's data):
//   - view.html loads from disk with no console error and no request but its own file;
//   - at two frames, a screenshot has the moving body's colour at the pixel its trajectory.csv
//     position projects to through the page's camera, and not at the other frame's pixel (the
//     slider and frame buttons change the view);
//   - a click on that pixel names the body in the state panel;
//   - a generated mixed pile (every shape type, fixed walls) whose Newton solves are capped so that
//     steps fail loads without error and reports run.json's count of failed steps;
//   - trajectory.glb, loaded by three.js's GLTFLoader in the same browser, puts every body node
//     where trajectory.csv does at three sample times (1e-6).
// Environment: TUMBLE_CLI, TUMBLE_GEN_SCENE, TUMBLE_SCENES, TUMBLE_WEB (tools/web), TUMBLE_WORK (a scratch
// folder), CHROMIUM (default /usr/bin/chromium). Exit code 0 when every check passes.
import {execFileSync} from "node:child_process";
import fs from "node:fs";
import http from "node:http";
import {createRequire} from "node:module";
import path from "node:path";
import {pathToFileURL} from "node:url";

const env = (name, fallback) => {
  const value = process.env[name] ?? fallback;
  if (value === undefined) throw new Error(`${name} is not set`);
  return value;
};
const cli = env("TUMBLE_CLI");
const genScene = env("TUMBLE_GEN_SCENE");
const scenes = env("TUMBLE_SCENES");
const web = env("TUMBLE_WEB");
const work = env("TUMBLE_WORK");
const chromium = env("CHROMIUM", "/usr/bin/chromium");
const puppeteer = createRequire(path.join(web, "package.json"))("puppeteer-core");

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures += 1;
}

function readTrajectory(file) {
  const [header, ...rows] = fs.readFileSync(file, "utf8").trim().split("\n");
  const names = header.split(",");
  const frames = new Map();  // step -> {time, bodies: Map(name -> row object)}
  for (const row of rows) {
    const fields = row.split(",");
    const record = Object.fromEntries(names.map((n, i) => [n, i === 2 ? fields[i] : Number(fields[i])]));
    if (!frames.has(record.step)) frames.set(record.step, {time: record.time, bodies: new Map()});
    frames.get(record.step).bodies.set(record.body, record);
  }
  return [...frames.entries()].map(([step, frame]) => ({step, ...frame}));
}

// The pixel (CSS px, page coordinates) a world point projects to through a column-major
// world -> clip matrix and the canvas rectangle [left, top, width, height].
function project(m, rect, [x, y, z]) {
  const clip = [0, 1, 2, 3].map((r) => m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r]);
  const ndc = [clip[0] / clip[3], clip[1] / clip[3]];
  return [rect[0] + ((ndc[0] + 1) / 2) * rect[2], rect[1] + ((1 - ndc[1]) / 2) * rect[3]];
}

function hsl([r, g, b]) {
  const max = Math.max(r, g, b), min = Math.min(r, g, b), l = (max + min) / 2;
  if (max === min) return [0, 0, l];
  const d = max - min, s = l > 0.5 ? d / (2 - max - min) : d / (max + min);
  let h = max === r ? (g - b) / d + (g < b ? 6 : 0) : max === g ? (b - r) / d + 2 : (r - g) / d + 4;
  return [h / 6, s, l];
}
// A pixel shows the body when its hue is the body colour's and it is clearly coloured: lighting
// scales the brightness, not the hue; background and ground are grey.
function showsColor(pixel, color) {
  const [h, s] = hsl(pixel.map((c) => c / 255));
  const [hb] = hsl(color);
  const dh = Math.min(Math.abs(h - hb), 1 - Math.abs(h - hb));
  return s > 0.25 && dh < 0.04;
}

async function pixelAt(decoder, png, [x, y]) {
  return decoder.evaluate(async (data, x, y) => {
    const image = new Image();
    image.src = "data:image/png;base64," + data;
    await image.decode();
    const canvas = document.createElement("canvas");
    canvas.width = image.width;
    canvas.height = image.height;
    const g = canvas.getContext("2d");
    g.drawImage(image, 0, 0);
    return Array.from(g.getImageData(Math.round(x), Math.round(y), 1, 1).data.slice(0, 3));
  }, png.toString("base64"), x, y);
}

async function checkView(browser, decoder, name, dir, body) {
  const page = await browser.newPage();
  await page.setViewport({width: 1200, height: 800, deviceScaleFactor: 1});
  const errors = [], requests = [];
  const pageUrl = pathToFileURL(path.join(dir, "view.html")).href;
  page.on("console", (message) => message.type() === "error" && errors.push(message.text()));
  page.on("pageerror", (error) => errors.push(String(error)));
  page.on("request", (request) => request.url() !== pageUrl && requests.push(request.url()));
  const started = Date.now();
  await page.goto(pageUrl, {waitUntil: "load"});
  await page.waitForFunction(() => window.tumbleViewer !== undefined, {timeout: 30000});
  console.log(`     ${name}: view.html loaded in ${Date.now() - started} ms`);
  const trajectory = readTrajectory(path.join(dir, "trajectory.csv"));
  const frames = await page.evaluate(() => window.tumbleViewer.frames);
  check(frames === trajectory.length, `${name}: the page has trajectory.csv's ${trajectory.length} frames`);
  const bodyIndex = await page.evaluate((b) => window.tumbleViewer.bodies.indexOf(b), body);
  const color = await page.evaluate((b) => window.tumbleViewer.bodyColor(b), bodyIndex);

  const shots = [];
  for (const [k, fraction] of [[0, 0.25], [1, 0.9]]) {
    const frame = Math.round(fraction * (frames - 1));
    if (k === 0) {
      // The slider, as a user drags it.
      await page.evaluate((f) => {
        const slider = document.getElementById("slider");
        slider.value = String(f);
        slider.dispatchEvent(new Event("input"));
      }, frame);
    } else {
      // The frame buttons: back one from the next frame.
      await page.evaluate((f) => window.tumbleViewer.setFrame(f + 1), frame);
      await page.click("#back");
    }
    await page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
    check(await page.evaluate(() => window.tumbleViewer.frame()) === frame, `${name}: frame ${frame} shown`);
    const row = trajectory[frame].bodies.get(body);
    const m = await page.evaluate(() => window.tumbleViewer.viewProjection());
    const rect = await page.evaluate(() => window.tumbleViewer.canvasRect());
    const pixel = project(m, rect, [row.x, row.y, row.z]);
    const png = await page.screenshot({type: "png"});
    fs.writeFileSync(path.join(dir, `screenshot-${k}.png`), png);
    shots.push({frame, pixel, png, time: row.time});
  }
  for (const [k, shot] of shots.entries()) {
    const here = await pixelAt(decoder, shot.png, shot.pixel);
    check(showsColor(here, color),
          `${name}: at t = ${shot.time} s the pixel (${shot.pixel.map(Math.round)}) of ${body}'s position shows it: rgb ${here}`);
    const other = shots[1 - k];
    const there = await pixelAt(decoder, shot.png, other.pixel);
    check(!showsColor(there, color),
          `${name}: at t = ${shot.time} s ${body} is not at its t = ${other.time} s pixel: rgb ${there}`);
  }
  // Picking: a click on the body's pixel names it.
  await page.evaluate((f) => window.tumbleViewer.setFrame(f), shots[1].frame);
  await page.mouse.click(shots[1].pixel[0], shots[1].pixel[1]);
  await page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
  const picked = await page.evaluate(() => window.tumbleViewer.pickedText());
  check(picked.startsWith(body), `${name}: a click on ${body} shows its state: ${JSON.stringify(picked.split("\n")[0])}`);
  check(errors.length === 0, `${name}: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  check(requests.length === 0, `${name}: no network requests ${requests.length ? JSON.stringify(requests) : ""}`);
  await page.close();
}

async function checkPile(browser, dir) {
  const page = await browser.newPage();
  const errors = [];
  page.on("console", (message) => message.type() === "error" && errors.push(message.text()));
  page.on("pageerror", (error) => errors.push(String(error)));
  await page.goto(pathToFileURL(path.join(dir, "view.html")).href, {waitUntil: "load"});
  await page.waitForFunction(() => window.tumbleViewer !== undefined, {timeout: 30000});
  const run = JSON.parse(fs.readFileSync(path.join(dir, "run.json"), "utf8"));
  const failed = run.totals.nonconverged_steps;
  const text = await page.evaluate(() => document.getElementById("failures").textContent);
  check(failed > 0 && text.startsWith(`${failed} step`),
        `pile: the page reports run.json's ${failed} steps that did not converge: ${JSON.stringify(text)}`);
  const bodies = await page.evaluate(() => window.tumbleViewer.bodies.length);
  check(bodies === run.settings.bodies.length, `pile: all ${bodies} bodies are in the page`);
  await page.evaluate(() => window.tumbleViewer.play());
  // Waits for the first animation frames rather than a fixed 500 ms: under ctest -j2 on two
  // cores a clean clone's run saw the time still at 0 after 500 ms (the test took 15 s, not 8.5).
  const moved = await page
    .waitForFunction(() => window.tumbleViewer.time() > 0, {timeout: 10000})
    .then(() => true, () => false);
  check(moved, "pile: playing moves the time on");
  check(errors.length === 0, `pile: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await page.close();
}

// Serves three.js and the run directories on loopback for the GLTFLoader page (the viewer itself
// needs no server).
function serve(roots) {
  const server = http.createServer((request, response) => {
    const url = decodeURIComponent(new URL(request.url, "http://x").pathname);
    if (url === "/gltf.html") {
      response.writeHead(200, {"content-type": "text/html"});
      response.end(`<!doctype html><link rel="icon" href="data:,"><script type="importmap">{"imports": {"three": "/three/build/three.module.js",
        "three/addons/": "/three/examples/jsm/"}}</script>
        <script type="module">
          import * as THREE from "three";
          import {GLTFLoader} from "three/addons/loaders/GLTFLoader.js";
          window.sample = async (file, node_names) => {
            const gltf = await new GLTFLoader().loadAsync(file);
            const clip = gltf.animations[0];
            const times = Array.from(clip.tracks[0].times);
            const mixer = new THREE.AnimationMixer(gltf.scene);
            const action = mixer.clipAction(clip);
            action.setLoop(THREE.LoopOnce);  // else the last sample's time wraps round to the first
            action.clampWhenFinished = true;
            action.play();
            const picks = [0, Math.floor(times.length / 2), times.length - 1];
            return picks.map((k) => {
              mixer.setTime(times[k]);
              gltf.scene.updateMatrixWorld(true);
              return {sample: k, time: times[k], nodes: Object.fromEntries(node_names.map((n) => {
                const node = gltf.scene.getObjectByName(n);
                return [n, node ? [...node.position.toArray(), ...node.quaternion.toArray()] : null];
              }))};
            });
          };
          window.ready = true;
        </script>`);
      return;
    }
    for (const [prefix, root] of Object.entries(roots)) {
      if (!url.startsWith(prefix)) continue;
      const file = path.join(root, url.slice(prefix.length));
      if (!file.startsWith(root) || !fs.existsSync(file)) break;
      const type = file.endsWith(".js") ? "text/javascript" : "application/octet-stream";
      response.writeHead(200, {"content-type": type});
      response.end(fs.readFileSync(file));
      return;
    }
    response.writeHead(404);
    response.end();
  });
  return new Promise((done) => server.listen(0, "127.0.0.1", () => done(server)));
}

async function checkGltf(browser, name, dir, port) {
  const page = await browser.newPage();
  const errors = [];
  page.on("pageerror", (error) => errors.push(String(error)));
  page.on("console", (message) => message.type() === "error" && errors.push(message.text()));
  await page.goto(`http://127.0.0.1:${port}/gltf.html`);
  await page.waitForFunction(() => window.ready === true, {timeout: 30000});
  const trajectory = readTrajectory(path.join(dir, "trajectory.csv"));
  const names = [...trajectory[0].bodies.keys()];
  const samples = await page.evaluate((file, names) => window.sample(file, names),
                                      `/runs/${path.basename(dir)}/trajectory.glb`, names);
  let worst = 0, missing = 0;
  for (const sample of samples) {
    const frame = trajectory[sample.sample];
    for (const body of names) {
      const node = sample.nodes[body];
      if (!node) { missing += 1; continue; }
      const row = frame.bodies.get(body);
      const position = [row.x, row.y, row.z];
      const q = [row.qx, row.qy, row.qz, row.qw];
      const sign = q.reduce((s, v, i) => s + v * node[3 + i], 0) < 0 ? -1 : 1;  // q and -q: one rotation
      for (let i = 0; i < 3; ++i) worst = Math.max(worst, Math.abs(node[i] - position[i]));
      for (let i = 0; i < 4; ++i) worst = Math.max(worst, Math.abs(sign * node[3 + i] - q[i]));
    }
    check(Math.abs(sample.time - frame.time) < 1e-6, `${name}: glTF sample ${sample.sample} at t = ${frame.time} s`);
  }
  check(missing === 0, `${name}: GLTFLoader finds a node for each of the ${names.length} bodies`);
  check(worst <= 1e-6, `${name}: glTF node transforms at three times are trajectory.csv's (largest difference ${worst.toExponential(2)})`);
  check(errors.length === 0, `${name}: GLTFLoader without errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await page.close();
}

const runs = [
  {name: "rolling_sphere", scene: "rolling_sphere.json", args: [], body: "ball"},
  {name: "pendulum", scene: "pendulum.json", args: ["--duration", "0.8"], body: "bob"},
];
fs.rmSync(work, {recursive: true, force: true});
fs.mkdirSync(work, {recursive: true});
for (const run of runs) {
  run.dir = path.join(work, run.name);
  execFileSync(cli, ["run", path.join(scenes, run.scene), "-o", run.dir, ...run.args], {stdio: "inherit"});
  execFileSync(cli, ["view", run.dir], {stdio: "inherit"});
  execFileSync(cli, ["export", run.dir, "--gltf"], {stdio: "inherit"});
}
const pileScene = path.join(work, "pile.json");
fs.writeFileSync(pileScene, execFileSync(genScene, ["pile", "--bodies", "12", "--seed", "5", "--duration", "0.5"]));
const pileDir = path.join(work, "pile");
execFileSync(cli, ["run", pileScene, "-o", pileDir, "--set", "solver.max_iterations=3",
                   "--set", "solver.max_step_splits=0", "--set", "solver.on_failure=continue"],
             {stdio: ["ignore", "inherit", "ignore"]});
execFileSync(cli, ["view", pileDir], {stdio: "inherit"});
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--allow-file-access-from-files"],
});
const server = await serve({"/three/": path.join(web, "node_modules", "three"), "/runs/": work});
try {
  const decoder = await browser.newPage();
  for (const run of runs) await checkView(browser, decoder, run.name, run.dir, run.body);
  await checkPile(browser, pileDir);
  for (const run of runs) await checkGltf(browser, run.name, run.dir, server.address().port);
} finally {
  server.close();
  await browser.close();
}
console.log(failures === 0 ? "all viewer checks passed" : `${failures} viewer check(s) failed`);
process.exit(failures === 0 ? 0 : 1);
