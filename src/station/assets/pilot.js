// The pilot's monitor (seed 002's computer-generated image): the bottom as a horizontal plane
// with a 1 x 1 m grid, one vertical wall, and the water's colour beyond the visibility, drawn
// with WebGL2 by this page's own renderer from the camera on the vehicle. GET /api/scene gives
// what stands still; the /api/pose WebSocket gives every cycle's pose, which is interpolated
// to the display's frames one cycle behind (never extrapolated). The grid is computed in the
// fragment shader (lines drawn as lines vanish behind the camera in software renderers), and
// everything is placed relative to the eye, so the grid stays sharp far from the origin.
"use strict";

const query = new URLSearchParams(location.search);
const token = query.get("token");
const withToken = (path) => (token ? `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : path);
const $ = (id) => document.getElementById(id);

const VERTEX = `#version 300 es
precision highp float;
precision highp int;
in vec2 corner;
uniform vec3 centre;      // the quad's centre, relative to the eye, m (NED)
uniform vec2 halfSize;    // its half-extents along its two axes, m
uniform int surface;      // 0: the bottom (north, east); 1: the wall (east, down)
uniform mat4 viewProjection;
out vec3 relative;
void main() {
  vec3 offset = surface == 0 ? vec3(corner * halfSize, 0.0) : vec3(0.0, corner * halfSize);
  relative = centre + offset;
  gl_Position = viewProjection * vec4(relative, 1.0);
}`;

const FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
in vec3 relative;
uniform int surface;
uniform vec3 gridPhase;   // the eye's position modulo the grid, m
uniform vec3 base;
uniform vec3 lineColour;
uniform vec3 water;
uniform float visibility; // m; 0: infinite
out vec4 colour;
void main() {
  vec3 world = relative + gridPhase;
  vec2 p = surface == 0 ? world.xy : world.yz;
  vec2 w = max(fwidth(p), vec2(1e-5));
  vec2 g = abs(fract(p - 0.5) - 0.5) / w;
  float line = 1.0 - min(min(g.x, g.y), 1.0);
  line *= 1.0 - smoothstep(0.25, 0.5, max(w.x, w.y));
  vec3 c = mix(base, lineColour, line);
  if (visibility > 0.0) {
    float f = clamp((length(relative) - 0.25 * visibility) / (0.75 * visibility), 0.0, 1.0);
    c = mix(c, water, f);
  }
  colour = vec4(c, 1.0);
}`;

const FLOOR = { base: [0.62, 0.56, 0.42], line: [0.16, 0.14, 0.10] };
const WALL = { base: [0.36, 0.38, 0.36], line: [0.12, 0.13, 0.12] };
/** How far the planes reach around the eye when the visibility is infinite, m. */
const INFINITE_REACH_M = 2000;

const state = { scene: null, poses: [], frames: [], ageWindow: [], socket: null };

function fail(why) {
  const problem = $("problem");
  problem.textContent = why;
  problem.style.display = "grid";
}

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
  return shader;
}

function program(gl) {
  const made = gl.createProgram();
  gl.attachShader(made, compile(gl, gl.VERTEX_SHADER, VERTEX));
  gl.attachShader(made, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT));
  gl.linkProgram(made);
  if (!gl.getProgramParameter(made, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(made));
  const names = ["centre", "halfSize", "surface", "viewProjection", "gridPhase", "base", "lineColour", "water", "visibility"];
  const uniforms = Object.fromEntries(names.map((n) => [n, gl.getUniformLocation(made, n)]));
  return { made, uniforms, corner: gl.getAttribLocation(made, "corner") };
}

// 3 x 3 matrices as row-major arrays of 9; NED frames.
const multiply = (a, b) => {
  const m = new Array(9);
  for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) {
    m[r * 3 + c] = a[r * 3] * b[c] + a[r * 3 + 1] * b[3 + c] + a[r * 3 + 2] * b[6 + c];
  }
  return m;
};
const rotX = (a) => [1, 0, 0, 0, Math.cos(a), -Math.sin(a), 0, Math.sin(a), Math.cos(a)];
const rotY = (a) => [Math.cos(a), 0, Math.sin(a), 0, 1, 0, -Math.sin(a), 0, Math.cos(a)];
const rotZ = (a) => [Math.cos(a), -Math.sin(a), 0, Math.sin(a), Math.cos(a), 0, 0, 0, 1];
const transpose = (m) => [m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]];
const apply = (m, v) => [0, 1, 2].map((r) => m[r * 3] * v[0] + m[r * 3 + 1] * v[1] + m[r * 3 + 2] * v[2]);
/** The camera's frame (forward, right, down) to WebGL's eye frame (right, up, backward). */
const CAMERA_TO_GL = [0, 1, 0, 0, 0, -1, -1, 0, 0];

/** Where the eye is (NED, m) and how the camera is turned (camera to NED), from a pose. */
function camera(pose, scene) {
  const [, , , roll, pitch, yaw] = pose.eta;
  const body = multiply(multiply(rotZ(yaw), rotY(pitch)), rotX(roll));
  const mount = apply(body, scene.camera_mount_m);
  const eye = [0, 1, 2].map((i) => pose.eta[i] + mount[i]);
  const turned = multiply(multiply(body, rotZ(pose.pan_rad)), rotY(pose.tilt_rad));
  return { eye, turned };
}

/** Column-major view-projection for a camera at the origin turned by `turned`. */
function viewProjection(turned, fovy, aspect, near, far) {
  const v = multiply(CAMERA_TO_GL, transpose(turned));
  const f = 1 / Math.tan(fovy / 2);
  const p = [f / aspect, f, (far + near) / (near - far), (2 * far * near) / (near - far)];
  // P * [v 0; 0 1], column-major.
  const m = new Float32Array(16);
  for (let c = 0; c < 3; c++) {
    m[c * 4 + 0] = p[0] * v[c];
    m[c * 4 + 1] = p[1] * v[3 + c];
    m[c * 4 + 2] = p[2] * v[6 + c];
    m[c * 4 + 3] = -v[6 + c];
  }
  m[14] = p[3];
  return m;
}

const wrap = (a) => Math.atan2(Math.sin(a), Math.cos(a));
const lerp = (a, b, t) => a + (b - a) * t;

/** The pose at rig time `t`, between the two poses around it (the newest when `t` is past it). */
function poseAt(poses, t) {
  const newest = poses[poses.length - 1];
  if (t >= newest.time_s || poses.length === 1) return { pose: newest, from: newest };
  let i = poses.length - 1;
  while (i > 0 && poses[i - 1].time_s > t) i--;
  const a = poses[Math.max(i - 1, 0)], b = poses[i];
  if (b.time_s <= a.time_s || t <= a.time_s) return { pose: a, from: b };
  const k = (t - a.time_s) / (b.time_s - a.time_s);
  const eta = a.eta.map((x, j) => (j < 3 ? lerp(x, b.eta[j], k) : x + wrap(b.eta[j] - x) * k));
  const pose = { ...b, eta, pan_rad: lerp(a.pan_rad, b.pan_rad, k), tilt_rad: lerp(a.tilt_rad, b.tilt_rad, k),
    field_of_view_rad: lerp(a.field_of_view_rad, b.field_of_view_rad, k) };
  return { pose, from: b };
}

function draw(gl, shader, quad) {
  const scene = state.scene;
  if (!scene || state.poses.length === 0) return null;
  const now = performance.now();
  const newest = state.poses[state.poses.length - 1];
  const rigNow = newest.time_s + (now - newest.arrived) / 1000;
  const shown = rigNow - 1 / scene.rate_hz;
  const { pose, from } = poseAt(state.poses, shown);
  const { eye, turned } = camera(pose, scene);
  const width = canvas.clientWidth * devicePixelRatio, height = canvas.clientHeight * devicePixelRatio;
  if (canvas.width !== width || canvas.height !== height) { canvas.width = width; canvas.height = height; }
  gl.viewport(0, 0, canvas.width, canvas.height);
  const visibility = pose.visibility_m ?? 0;
  const reach = visibility > 0 ? visibility + 2 : INFINITE_REACH_M;
  const water = scene.water_colour_rgb;
  gl.clearColor(water[0], water[1], water[2], 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  gl.useProgram(shader.made);
  const u = shader.uniforms;
  gl.uniformMatrix4fv(u.viewProjection, false, viewProjection(turned, pose.field_of_view_rad, canvas.width / canvas.height, 0.05, reach * 1.8));
  gl.uniform3fv(u.gridPhase, eye.map((x) => x - Math.floor(x)));
  gl.uniform3fv(u.water, water);
  gl.uniform1f(u.visibility, visibility);
  gl.bindVertexArray(quad);
  const planes = [{ surface: 0, centre: [0, 0, scene.floor_depth_m - eye[2]], half: [reach, reach], look: FLOOR }];
  if (scene.wall_north_m !== null && scene.wall_north_m !== undefined) {
    const half = scene.floor_depth_m / 2;
    planes.push({ surface: 1, centre: [scene.wall_north_m - eye[0], 0, half - eye[2]], half: [reach, half], look: WALL });
  }
  for (const plane of planes) {
    gl.uniform1i(u.surface, plane.surface);
    gl.uniform3fv(u.centre, plane.centre);
    gl.uniform2fv(u.halfSize, plane.half);
    gl.uniform3fv(u.base, plane.look.base);
    gl.uniform3fv(u.lineColour, plane.look.line);
    gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
  }
  const ageMs = Date.now() - from.sent_unix_ms + (from.time_s - shown) * 1000;
  return { pose, eye, ageMs: Math.max(ageMs, 0) };
}

function keepStats(now, drawn) {
  state.frames.push(now);
  while (state.frames.length && state.frames[0] < now - 1000) state.frames.shift();
  state.ageWindow.push([now, drawn.ageMs]);
  while (state.ageWindow.length && state.ageWindow[0][0] < now - 2000) state.ageWindow.shift();
  const pilot = window.pilot;
  pilot.frames += 1;
  pilot.fps = state.frames.length;
  pilot.ageMs = drawn.ageMs;
  pilot.maxAgeMs = Math.max(...state.ageWindow.map(([, age]) => age));
  pilot.pose = drawn.pose;
  pilot.eye = drawn.eye;
}

function overlay(drawn) {
  const p = drawn.pose, deg = (r) => Math.round((r * 180) / Math.PI);
  const heading = ((deg(p.eta[5]) % 360) + 360) % 360;
  const visibility = p.visibility_m === null ? "infinite" : `${p.visibility_m} m`;
  $("overlay").textContent = `${window.pilot.fps} fps · pose ${Math.round(drawn.ageMs)} ms old · depth ${p.eta[2].toFixed(1)} m · heading ${String(heading).padStart(3, "0")}° · pan ${deg(p.pan_rad)}° tilt ${deg(p.tilt_rad)}° · fov ${deg(p.field_of_view_rad)}° · visibility ${visibility}`;
}

function listen() {
  const socket = new WebSocket(withToken(`ws://${location.host}/api/pose`));
  socket.onmessage = (message) => {
    const pose = JSON.parse(message.data);
    pose.arrived = performance.now();
    const last = state.poses[state.poses.length - 1];
    if (last && pose.time_s < last.time_s) state.poses.length = 0;
    state.poses.push(pose);
    if (state.poses.length > 16) state.poses.shift();
    window.pilot.poses += 1;
  };
  socket.onclose = () => setTimeout(listen, 1000);
}

const canvas = $("view");
window.pilot = { frames: 0, poses: 0, fps: 0, ageMs: null, maxAgeMs: null, pose: null, eye: null, scene: null,
  /** The canvas's pixels in the rectangle (top-left origin), RGBA bytes, rows top to bottom. */
  pixels(x, y, w, h) {
    const gl = window.pilot.gl, out = new Uint8Array(w * h * 4);
    gl.readPixels(x, canvas.height - y - h, w, h, gl.RGBA, gl.UNSIGNED_BYTE, out);
    const rows = [];
    for (let r = h - 1; r >= 0; r--) rows.push(Array.from(out.subarray(r * w * 4, (r + 1) * w * 4)));
    return rows;
  } };
if (query.get("overlay") === "off") $("overlay").classList.add("hidden");

async function start() {
  const gl = canvas.getContext("webgl2", { antialias: false, preserveDrawingBuffer: true });
  if (!gl) return fail("this browser has no WebGL2: the pilot's view cannot be drawn");
  window.pilot.gl = gl;
  const shader = program(gl);
  const quad = gl.createVertexArray();
  gl.bindVertexArray(quad);
  gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
  gl.enableVertexAttribArray(shader.corner);
  gl.vertexAttribPointer(shader.corner, 2, gl.FLOAT, false, 0, 0);
  gl.enable(gl.DEPTH_TEST);
  const response = await fetch(withToken("/api/scene"));
  if (!response.ok) return fail(`the station refused the scene: ${response.status}`);
  state.scene = await response.json();
  window.pilot.scene = state.scene;
  listen();
  const frame = (now) => {
    const drawn = draw(gl, shader, quad);
    if (drawn) { keepStats(now, drawn); overlay(drawn); }
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
}

start().catch((error) => fail(`the pilot's view failed: ${error.message}`));
