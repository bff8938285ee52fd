// The page of `tumble view DIR` (docs/viewer.md): a run's shapes played along its trajectory, with
// its energy plot. Bundled with three.js (npm package `three`) by esbuild into one script that
// the CLI inlines into view.html, so the page needs no network and no server.
//
// The CLI writes two data elements before this script:
//   #tumble-run     JSON: bodies (name, fixed, parts: geometry index, scale and offset in the
//                   shape frame), geometries (base64 float32
//                   positions and normals, uint32 indices, shape frame), ground, up axis, the
//                   output steps and times, energy columns, failures.
//   #tumble-states  base64 of the deflated trajectory: float32 values of x y z qw qx qy qz vx vy
//                   vz wx wy wz (trajectory.csv's columns) ordered by body, column, frame, their
//                   bytes split into four planes (view.cpp, packed_states).
// window.tumbleViewer exposes the state the browser tests check against trajectory.csv.
import * as THREE from "three";

const kStateSize = 13;
const kSpeeds = [0.1, 0.25, 0.5, 1, 2, 4, 10];
const kClickSlop = 4;  // px a pointer may move between down and up and still be a click (pick)

function decodeBase64(text) {
  if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text.trim());
  const binary = atob(text.trim());
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; ++i) bytes[i] = binary.charCodeAt(i);
  return bytes;
}
const floats = (text) => new Float32Array(decodeBase64(text).buffer);

// The inverse of view.cpp's packed_states: inflate, then put each float's four bytes together.
async function unpackStates(text) {
  const stream = new Blob([decodeBase64(text)]).stream().pipeThrough(new DecompressionStream("deflate"));
  const planes = new Uint8Array(await new Response(stream).arrayBuffer());
  const count = planes.length / 4, bytes = new Uint8Array(planes.length);
  for (let plane = 0; plane < 4; ++plane) {
    const offset = plane * count;
    for (let i = 0; i < count; ++i) bytes[4 * i + plane] = planes[offset + i];
  }
  return new Float32Array(bytes.buffer);
}
const uints = (text) => new Uint32Array(decodeBase64(text).buffer);

// Distinct saturated colours (golden-ratio hues); fixed bodies are grey. sRGB components in [0, 1].
function bodyColor(index, fixed) {
  if (fixed) return [0.55, 0.55, 0.55];
  const color = new THREE.Color();
  color.setHSL((index * 0.618033988749895 + 0.05) % 1, 0.75, 0.5, THREE.SRGBColorSpace);
  return color.getRGB(new THREE.Color(), THREE.SRGBColorSpace).toArray();
}

function formatVector(values, digits = 4) {
  return "(" + values.map((v) => v.toPrecision(digits)).join(", ") + ")";
}

class OrbitCamera {
  // Turns about `target` with the left button, pans with the right button or shift, zooms with
  // the wheel; `up` is the scene's up axis (against gravity).
  constructor(camera, element, up, onChange) {
    this.camera = camera;
    this.up = up.clone().normalize();
    this.target = new THREE.Vector3();
    this.distance = 1;
    this.azimuth = -0.9;
    this.elevation = 0.45;
    this.onChange = onChange;
    // A basis with `up` as z: e1, e2 span the horizontal plane.
    const helper = Math.abs(this.up.z) < 0.9 ? new THREE.Vector3(0, 0, 1) : new THREE.Vector3(1, 0, 0);
    this.e1 = new THREE.Vector3().crossVectors(helper, this.up).normalize();
    this.e2 = new THREE.Vector3().crossVectors(this.up, this.e1);
    camera.up.copy(this.up);
    let drag = null;
    element.addEventListener("pointerdown", (event) => {
      drag = {x: event.clientX, y: event.clientY, pan: event.button === 2 || event.shiftKey};
      element.setPointerCapture(event.pointerId);
    });
    element.addEventListener("pointermove", (event) => {
      if (!drag) return;
      const dx = event.clientX - drag.x, dy = event.clientY - drag.y;
      drag.x = event.clientX;
      drag.y = event.clientY;
      if (drag.pan) {
        const scale = (2 * this.distance * Math.tan((camera.fov * Math.PI) / 360)) / element.clientHeight;
        const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
        const upward = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
        this.target.addScaledVector(right, -dx * scale).addScaledVector(upward, dy * scale);
      } else {
        this.azimuth -= dx * 0.008;
        this.elevation = Math.min(1.55, Math.max(-1.55, this.elevation + dy * 0.008));
      }
      this.update();
    });
    element.addEventListener("pointerup", () => (drag = null));
    element.addEventListener("contextmenu", (event) => event.preventDefault());
    element.addEventListener("wheel", (event) => {
      event.preventDefault();
      this.distance *= Math.exp(event.deltaY * 0.001);
      this.update();
    }, {passive: false});
  }
  frame(center, radius) {
    this.target.copy(center);
    this.distance = (radius / Math.sin((this.camera.fov * Math.PI) / 360)) * 1.1;
    this.camera.near = this.distance / 1000;
    this.camera.far = this.distance * 100;
    this.update();
  }
  update() {
    const c = Math.cos(this.elevation);
    const offset = new THREE.Vector3()
        .addScaledVector(this.e1, c * Math.cos(this.azimuth))
        .addScaledVector(this.e2, c * Math.sin(this.azimuth))
        .addScaledVector(this.up, Math.sin(this.elevation))
        .multiplyScalar(this.distance);
    this.camera.position.copy(this.target).add(offset);
    this.camera.lookAt(this.target);
    this.camera.updateProjectionMatrix();
    this.camera.updateMatrixWorld();
    this.onChange();
  }
}

class EnergyPlot {
  // kinetic, potential and total against time, a cursor at the current time and a red line at
  // each step that did not converge; a click or drag on it sets the time.
  constructor(canvas, energy, failures, onSeek) {
    this.canvas = canvas;
    this.energy = energy;
    this.failures = failures;
    this.series = [["total", "#222222"], ["kinetic", "#d0452f"], ["potential", "#2f6fd0"]]
        .filter(([name]) => energy[name]);
    let lo = Infinity, hi = -Infinity;
    for (const [name] of this.series)
      for (const v of energy[name])
        if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!Number.isFinite(lo)) { lo = -1; hi = 1; }  // nothing finite to draw
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const pad = 0.05 * (hi - lo);
    this.lo = lo - pad;
    this.hi = hi + pad;
    this.t0 = energy.time[0];
    this.t1 = energy.time[energy.time.length - 1] > this.t0 ? energy.time[energy.time.length - 1] : this.t0 + 1;
    const seek = (event) => {
      const box = canvas.getBoundingClientRect();
      const u = (event.clientX - box.left - this.left) / (box.width - this.left - this.right);
      onSeek(this.t0 + Math.min(1, Math.max(0, u)) * (this.t1 - this.t0));
    };
    let down = false;
    canvas.addEventListener("pointerdown", (e) => { down = true; canvas.setPointerCapture(e.pointerId); seek(e); });
    canvas.addEventListener("pointermove", (e) => down && seek(e));
    canvas.addEventListener("pointerup", () => (down = false));
    this.left = 64;
    this.right = 12;
  }
  draw(time) {
    const canvas = this.canvas, ratio = window.devicePixelRatio || 1;
    const width = canvas.clientWidth, height = canvas.clientHeight;
    if (canvas.width !== Math.round(width * ratio)) canvas.width = Math.round(width * ratio);
    if (canvas.height !== Math.round(height * ratio)) canvas.height = Math.round(height * ratio);
    const g = canvas.getContext("2d");
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    g.clearRect(0, 0, width, height);
    const top = 10, bottom = 22, left = this.left, right = this.right;
    const x = (t) => left + ((t - this.t0) / (this.t1 - this.t0)) * (width - left - right);
    const y = (v) => top + ((this.hi - v) / (this.hi - this.lo)) * (height - top - bottom);
    g.strokeStyle = "#bbbbbb";
    g.strokeRect(left, top, width - left - right, height - top - bottom);
    g.fillStyle = "#333333";
    g.font = "11px sans-serif";
    g.fillText(this.hi.toPrecision(4) + " J", 4, top + 10);
    g.fillText(this.lo.toPrecision(4) + " J", 4, height - bottom);
    g.fillText(this.t0.toPrecision(3) + " s", left, height - 6);
    g.fillText(this.t1.toPrecision(3) + " s", width - right - 40, height - 6);
    g.strokeStyle = "#e00000";
    for (const failure of this.failures) {
      g.beginPath();
      g.moveTo(x(failure.time), top);
      g.lineTo(x(failure.time), height - bottom);
      g.stroke();
    }
    this.series.forEach(([name, color], k) => {
      const values = this.energy[name], times = this.energy.time;
      g.strokeStyle = color;
      g.beginPath();
      let pen = false;
      for (let i = 0; i < values.length; ++i) {
        if (!Number.isFinite(values[i])) { pen = false; continue; }
        if (pen) g.lineTo(x(times[i]), y(values[i])); else g.moveTo(x(times[i]), y(values[i]));
        pen = true;
      }
      g.stroke();
      g.fillStyle = color;
      g.fillText(name, left + 8 + 70 * k, top + 12);
    });
    g.strokeStyle = "#0a8f3c";
    g.lineWidth = 2;
    g.beginPath();
    g.moveTo(x(time), top);
    g.lineTo(x(time), height - bottom);
    g.stroke();
    g.lineWidth = 1;
  }
}

async function main() {
  const started = performance.now();
  const run = JSON.parse(document.getElementById("tumble-run").textContent);
  const states = await unpackStates(document.getElementById("tumble-states").textContent);
  const bodies = run.bodies, frames = run.times.length;
  // Column k of body b at frame f (packed_states' order).
  const at = (b, k) => (b * kStateSize + k) * frames;
  const element = (id) => document.getElementById(id);
  element("title").textContent = run.title;

  const viewport = element("view");
  const renderer = new THREE.WebGLRenderer({antialias: run.antialias});
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  viewport.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0.82, 0.82, 0.82);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
  const up = new THREE.Vector3(...run.up);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a8a, 1.8));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  scene.add(sun);

  // One InstancedMesh per geometry, an instance per body part (view.cpp, DrawnSurfaces): a pile
  // of spheres, boxes, capsules and cylinders of any sizes is three draw calls.
  const geometries = run.geometries.map((g) => {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(floats(g.positions), 3));
    geometry.setAttribute("normal", new THREE.BufferAttribute(floats(g.normals), 3));
    geometry.setIndex(new THREE.BufferAttribute(uints(g.indices), 1));
    geometry.computeBoundingSphere();
    return geometry;
  });
  const users = geometries.map(() => []);  // per geometry: the body of each instance
  const instances = bodies.map(() => []);  // per body: [geometry, instance, part matrix]
  const radius = new Float64Array(bodies.length);  // of a sphere about the body's origin
  bodies.forEach((body, b) => {
    for (const part of body.parts) {
      const local = new THREE.Matrix4().compose(new THREE.Vector3(...part.offset),
          new THREE.Quaternion(), new THREE.Vector3(...part.scale));
      instances[b].push([part.geometry, users[part.geometry].length, local]);
      users[part.geometry].push(b);
      const bound = geometries[part.geometry].boundingSphere;
      radius[b] = Math.max(radius[b], Math.hypot(...part.offset) +
          (bound.center.length() + bound.radius) * Math.max(...part.scale.map(Math.abs)));
    }
  });
  const meshes = geometries.map((geometry, g) => {
    const mesh = new THREE.InstancedMesh(geometry, new THREE.MeshLambertMaterial(), users[g].length);
    mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    users[g].forEach((body, k) =>
      mesh.setColorAt(k, new THREE.Color().setRGB(...bodyColor(body, bodies[body].fixed), THREE.SRGBColorSpace)));
    mesh.frustumCulled = false;
    mesh.userData.bodies = users[g];
    scene.add(mesh);
    return mesh;
  });

  // The extent of the motion: every body's positions over the run, widened by its size.
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let b = 0; b < bodies.length; ++b)
    for (let k = 0; k < 3; ++k)
      for (let f = 0, s = at(b, k); f < frames; ++f) {
        lo[k] = Math.min(lo[k], states[s + f] - radius[b]);
        hi[k] = Math.max(hi[k], states[s + f] + radius[b]);
      }
  const box = new THREE.Box3(new THREE.Vector3(...lo), new THREE.Vector3(...hi));
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  if (run.ground) {
    // The ground: a disc-sized square on the plane normal·p = height, under the motion.
    const normal = new THREE.Vector3(...run.ground.normal).normalize();
    const size = Math.max(4 * sphere.radius, 1);
    const plane = new THREE.Mesh(new THREE.PlaneGeometry(size, size),
        new THREE.MeshStandardMaterial({color: new THREE.Color(0.93, 0.93, 0.93), roughness: 1}));
    const grid = new THREE.GridHelper(size, 20, 0x9a9a9a, 0xb8b8b8);
    grid.rotation.x = Math.PI / 2;  // GridHelper lies in xz; the plane in xy
    grid.position.z = 1e-4 * size;
    plane.add(grid);
    const centre = sphere.center.clone().addScaledVector(normal, run.ground.height - normal.dot(sphere.center));
    plane.position.copy(centre);
    plane.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), normal);
    scene.add(plane);
  }
  // Joints (each side: the body's centre of mass to the anchor) and springs (attachment to
  // attachment) as line segments; a world end's "from" of a joint side is its anchor itself.
  const links = run.links.filter((l) => !(l.kind === "joint" && l.from.body < 0));
  const linkGeometry = new THREE.BufferGeometry();
  const linkPositions = new Float32Array(links.length * 6);
  linkGeometry.setAttribute("position", new THREE.BufferAttribute(linkPositions, 3));
  const linkColors = new Float32Array(links.length * 6);
  links.forEach((l, i) => linkColors.set(l.kind === "joint" ? [0.15, 0.15, 0.15, 0.15, 0.15, 0.15] : [0.1, 0.45, 0.1, 0.1, 0.45, 0.1], 6 * i));
  linkGeometry.setAttribute("color", new THREE.BufferAttribute(linkColors, 3));
  const linkLines = new THREE.LineSegments(linkGeometry, new THREE.LineBasicMaterial({vertexColors: true}));
  linkLines.frustumCulled = false;
  scene.add(linkLines);
  const orbit = new OrbitCamera(camera, renderer.domElement, up, () => (dirty = true));
  sun.position.copy(up).multiplyScalar(3).add(orbit.e1.clone().multiplyScalar(-1)).add(orbit.e2).multiplyScalar(sphere.radius * 4);

  // Time and playback.
  let frame = 0, time = run.times[0], playing = false, speed = 1, dirty = true, picked = -1;
  const slider = element("slider");
  slider.max = String(frames - 1);
  const speedSelect = element("speed");
  for (const s of kSpeeds) speedSelect.add(new Option(s + "×", String(s), s === 1, s === 1));
  speedSelect.onchange = () => (speed = Number(speedSelect.value));

  const position = new THREE.Vector3(), p1 = new THREE.Vector3(), quaternion = new THREE.Quaternion(), q1 = new THREE.Quaternion();
  const matrix = new THREE.Matrix4(), part = new THREE.Matrix4(), unit = new THREE.Vector3(1, 1, 1);
  const bodyMatrix = bodies.map(() => new THREE.Matrix4());  // shape frame -> world at `time`
  // The pose of every body at `time`: linear between the two output steps around it (slerp for
  // the orientation), exact at an output step.
  function pose() {
    let f = frame;
    while (f + 1 < frames && run.times[f + 1] <= time) ++f;
    while (f > 0 && run.times[f] > time) --f;
    frame = f;
    const g = f + 1 < frames ? f + 1 : f;
    const u = g > f ? Math.min(1, Math.max(0, (time - run.times[f]) / (run.times[g] - run.times[f]))) : 0;
    const v = (b, k, frame) => states[at(b, k) + frame];
    for (let b = 0; b < bodies.length; ++b) {
      position.set(v(b, 0, f), v(b, 1, f), v(b, 2, f));
      quaternion.set(v(b, 4, f), v(b, 5, f), v(b, 6, f), v(b, 3, f));
      if (u > 0) {
        position.lerp(p1.set(v(b, 0, g), v(b, 1, g), v(b, 2, g)), u);
        q1.set(v(b, 4, g), v(b, 5, g), v(b, 6, g), v(b, 3, g));
        quaternion.slerp(q1, u);
      }
      matrix.compose(position, quaternion, unit);
      bodyMatrix[b].copy(matrix);
      for (const [geometry, k, local] of instances[b]) meshes[geometry].setMatrixAt(k, part.multiplyMatrices(matrix, local));
    }
    for (const mesh of meshes) {
      mesh.instanceMatrix.needsUpdate = true;
      mesh.boundingSphere = null;  // recomputed by the raycaster when a click picks
    }
    // A link end in the world at this pose: body origin + R p (the bodies' poses at `time`).
    links.forEach((l, i) => {
      for (const [k, endpoint] of [[0, l.from], [1, l.to]]) {
        p1.set(...endpoint.point);
        if (endpoint.body >= 0) p1.applyMatrix4(bodyMatrix[endpoint.body]);
        linkPositions.set([p1.x, p1.y, p1.z], 6 * i + 3 * k);
      }
    });
    linkGeometry.attributes.position.needsUpdate = true;
  }
  function showPicked() {
    const info = element("picked");
    if (picked < 0) { info.textContent = "Click a body to see its state."; return; }
    const v = Array.from({length: kStateSize}, (_, k) => states[at(picked, k) + frame]);
    info.textContent = `${bodies[picked].name}${bodies[picked].fixed ? " (fixed)" : ""} at step ${run.steps[frame]}\n` +
        `x ${formatVector(v.slice(0, 3))} m\nq ${formatVector(v.slice(3, 7))}\n` +
        `v ${formatVector(v.slice(7, 10))} m/s\nω ${formatVector(v.slice(10, 13))} rad/s`;
  }
  function setTime(t) {
    time = Math.min(run.times[frames - 1], Math.max(run.times[0], t));
    dirty = true;
  }
  function setFrame(f) {
    frame = Math.min(frames - 1, Math.max(0, Math.round(f)));
    setTime(run.times[frame]);
  }
  function setPlaying(on) {
    playing = on && frames > 1;
    element("play").textContent = playing ? "❚❚ Pause" : "▶ Play";
    if (playing && time >= run.times[frames - 1]) setTime(run.times[0]);
  }
  element("play").onclick = () => setPlaying(!playing);
  element("back").onclick = () => { setPlaying(false); setFrame(frame - (run.times[frame] < time ? 0 : 1)); };
  element("forward").onclick = () => { setPlaying(false); setFrame(frame + 1); };
  slider.oninput = () => { setPlaying(false); setFrame(Number(slider.value)); };
  window.addEventListener("keydown", (event) => {
    if (event.key === " ") { event.preventDefault(); setPlaying(!playing); }
    else if (event.key === "ArrowRight") element("forward").onclick();
    else if (event.key === "ArrowLeft") element("back").onclick();
  });

  const plot = new EnergyPlot(element("energy"), run.energy, run.failures, (t) => { setPlaying(false); setTime(t); });
  element("failures").textContent = run.running ? "the run is still going (run.json's totals come at its end)"
      : run.nonconverged_steps > 0 ? `${run.nonconverged_steps} step(s) did not converge (red lines)`
      : "every step converged";

  // Picking: a click (not a drag) on a body shows its name and state.
  const raycaster = new THREE.Raycaster();
  let downAt = null;
  renderer.domElement.addEventListener("pointerdown", (e) => (downAt = [e.clientX, e.clientY]));
  renderer.domElement.addEventListener("pointerup", (event) => {
    if (!downAt || Math.hypot(event.clientX - downAt[0], event.clientY - downAt[1]) > kClickSlop) return;
    const rect = renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
        -((event.clientY - rect.top) / rect.height) * 2 + 1);
    raycaster.setFromCamera(ndc, camera);
    for (const mesh of meshes) mesh.computeBoundingSphere();
    const hit = raycaster.intersectObjects(meshes, false)[0];
    picked = hit ? hit.object.userData.bodies[hit.instanceId] : -1;
    dirty = true;
  });

  function resize() {
    const width = viewport.clientWidth, height = viewport.clientHeight;
    renderer.setSize(width, height, false);
    renderer.domElement.style.width = width + "px";
    renderer.domElement.style.height = height + "px";
    camera.aspect = width / height;
    camera.updateProjectionMatrix();
    dirty = true;
  }
  window.addEventListener("resize", resize);
  resize();
  orbit.frame(sphere.center, sphere.radius);

  function render() {
    pose();
    slider.value = String(frame);
    element("clock").textContent = `t = ${time.toFixed(4)} s · step ${run.steps[frame]} · frame ${frame + 1}/${frames}`;
    renderer.render(scene, camera);
    plot.draw(time);
    showPicked();
    dirty = false;
  }
  let last = performance.now();
  function loop(now) {
    const elapsed = (now - last) / 1000;
    last = now;
    if (playing) {
      setTime(time + elapsed * speed);
      if (time >= run.times[frames - 1]) setPlaying(false);
    }
    if (dirty) render();
    requestAnimationFrame(loop);
  }
  render();
  requestAnimationFrame(loop);

  window.tumbleViewer = {
    frames, bodies: bodies.map((b) => b.name), times: run.times, steps: run.steps,
    loadMilliseconds: performance.now() - started,
    setFrame: (f) => { setPlaying(false); setFrame(f); render(); },
    setTime: (t) => { setPlaying(false); setTime(t); render(); },
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    frame: () => frame,
    time: () => time,
    pickedText: () => element("picked").textContent,
    // Column-major world -> clip matrix of the camera and the canvas size in CSS pixels, for
    // projecting a trajectory.csv position onto the screenshot.
    viewProjection: () => camera.projectionMatrix.clone().multiply(camera.matrixWorldInverse).toArray(),
    canvasRect: () => { const r = renderer.domElement.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; },
    bodyColor: (b) => bodyColor(b, bodies[b].fixed),
  };
}

main().catch((error) => {
  console.error(error);
  document.getElementById("title").textContent = "tumble view could not show this run: " + error;
});
