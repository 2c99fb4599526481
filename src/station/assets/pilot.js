// The pilot's monitor (seed 002's computer-generated image): the bottom as a horizontal plane
// with a 1 x 1 m grid, one vertical wall, the profile's models (a jacket: triangle lists the
// station read from glTF files), and the water's colour beyond the visibility, drawn
// with WebGL2 by this page's own renderer from the camera on the vehicle. GET /api/scene gives
// what stands still; the /api/pose WebSocket gives every cycle's pose, which is interpolated
// to the display's frames one cycle behind (never extrapolated). The grid is computed in the
// fragment shader (lines drawn as lines vanish behind the camera in software renderers), and
// everything is placed relative to the eye, so the grid stays sharp far from the origin.
// `?view=chase` or `?view=spectator` shows the vehicle itself from behind it or from a fixed
// point near its start (the instructor's choice on the station page); `?overlay=off` hides
// the line of figures; `?fps=N` caps the frame rate.
"use strict";

const query = new URLSearchParams(location.search);
const token = query.get("token");
const withToken = (path) => (token ? `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : path);
const $ = (id) => document.getElementById(id);

/**
 * The water between the eye and a surface, shared by both fragment shaders: none at a quarter of
 * the visibility, rising linearly to exactly the water's colour at the visibility (0: none).
 */
const FOG = `
uniform vec3 water;
uniform float visibility; // m; 0: infinite
vec3 fogged(vec3 surface, vec3 fromEye) {
  if (visibility <= 0.0) return surface;
  float f = clamp((length(fromEye) - 0.25 * visibility) / (0.75 * visibility), 0.0, 1.0);
  return mix(surface, water, f);
}`;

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
uniform float pixelsPerRadian; // the projection's focal length, px
${FOG}
out vec4 colour;
// A line's width is one pixel's footprint on the surface, d² / (d_n f) for a surface d_n away
// along its normal, computed rather than taken from screen derivatives (fwidth), which cost
// software renderers as much as the rest of the shader.
void main() {
  vec3 world = relative + gridPhase;
  vec2 p = surface == 0 ? world.xy : world.yz;
  float across = max(abs(surface == 0 ? relative.z : relative.x), 1e-3);
  vec2 w = vec2(max(dot(relative, relative) / (across * pixelsPerRadian), 1e-5));
  vec2 g = abs(fract(p - 0.5) - 0.5) / w;
  float line = 1.0 - min(min(g.x, g.y), 1.0);
  line *= 1.0 - smoothstep(0.25, 0.5, max(w.x, w.y));
  colour = vec4(fogged(mix(base, lineColour, line), relative), 1.0);
}`;

const MESH_VERTEX = `#version 300 es
precision highp float;
in vec3 position;          // the mesh's own frame, m (the vehicle's body axes; a model's NED)
in vec3 normal;
uniform mat3 turn;         // the mesh's frame to NED
uniform vec3 place;        // its origin relative to the eye, m
uniform mat4 viewProjection;
out vec3 relative;
out vec3 shade;
void main() {
  relative = place + turn * position;
  shade = turn * normal;
  gl_Position = viewProjection * vec4(relative, 1.0);
}`;

// The normal turned to face the eye, so a model's triangles light alike whichever way they
// wind; the light comes from above.
const MESH_FRAGMENT = `#version 300 es
precision highp float;
in vec3 relative;
in vec3 shade;
uniform vec3 base;
${FOG}
out vec4 colour;
void main() {
  vec3 normal = normalize(shade);
  if (dot(normal, relative) > 0.0) normal = -normal;
  float light = 0.45 + 0.55 * max(dot(normal, normalize(vec3(0.3, 0.2, -1.0))), 0.0);
  colour = vec4(fogged(base * light, relative), 1.0);
}`;

/** The vehicle as the spectator sees it: a box of its rough size, m (forward, starboard, down). */
const VEHICLE_BOX_M = [2.0, 1.2, 1.0];
const VEHICLE_COLOUR = [0.95, 0.72, 0.12];
/** Where the chase camera rides: behind the vehicle and above it, m (its heading's frame). */
const CHASE_OFFSET_M = [-6, 0, -2];
/** Where the fixed spectator stands from the vehicle's start (the scene's), m (north, east, down). */
const SPECTATOR_OFFSET_M = [-8, -8, -3];

const FLOOR = { base: [0.62, 0.56, 0.42], line: [0.16, 0.14, 0.10] };
const WALL = { base: [0.36, 0.38, 0.36], line: [0.12, 0.13, 0.12] };
/** How far the planes reach around the eye when the visibility is infinite, m. */
const INFINITE_REACH_M = 2000;

const state = { scene: null, poses: [], frames: [], ageWindow: [] };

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

function program(gl, vertex, fragment, names) {
  const made = gl.createProgram();
  gl.attachShader(made, compile(gl, gl.VERTEX_SHADER, vertex));
  gl.attachShader(made, compile(gl, gl.FRAGMENT_SHADER, fragment));
  gl.linkProgram(made);
  if (!gl.getProgramParameter(made, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(made));
  const uniforms = Object.fromEntries(names.map((n) => [n, gl.getUniformLocation(made, n)]));
  return { made, uniforms };
}

const PLANE_UNIFORMS = ["centre", "halfSize", "surface", "viewProjection", "gridPhase", "base", "lineColour", "water", "visibility", "pixelsPerRadian"];
const MESH_UNIFORMS = ["turn", "place", "viewProjection", "base", "water", "visibility"];

/** A box's 24 corners (with their faces' normals) and 36 indices, centred on the origin. */
function box([length, width, height]) {
  const half = [length / 2, width / 2, height / 2];
  const positions = [], normals = [], indices = [];
  for (let axis = 0; axis < 3; axis++) for (const sign of [-1, 1]) {
    const [u, v] = [(axis + 1) % 3, (axis + 2) % 3];
    const start = positions.length / 3;
    for (const [a, b] of [[-1, -1], [1, -1], [1, 1], [-1, 1]]) {
      const corner = [0, 0, 0];
      corner[axis] = sign * half[axis];
      corner[u] = a * half[u];
      corner[v] = b * half[v];
      positions.push(...corner);
      const n = [0, 0, 0];
      n[axis] = sign;
      normals.push(...n);
    }
    indices.push(start, start + 1, start + 2, start, start + 2, start + 3);
  }
  return { positions: new Float32Array(positions), normals: new Float32Array(normals), indices: new Uint32Array(indices) };
}

/** A mesh's vertex array: its positions, its normals and its 32-bit indices. */
function meshBuffers(gl, shader, mesh) {
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  for (const [name, data] of [["position", mesh.positions], ["normal", mesh.normals]]) {
    const at = gl.getAttribLocation(shader.made, name);
    gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    gl.enableVertexAttribArray(at);
    gl.vertexAttribPointer(at, 3, gl.FLOAT, false, 0, 0);
  }
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gl.createBuffer());
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, mesh.indices, gl.STATIC_DRAW);
  return { vao, count: mesh.indices.length };
}

/** The scene's models, a mesh for each part: its triangles about the model's origin (NED). */
function sceneMeshes(gl, shader, scene) {
  return scene.models.flatMap((model) => model.parts.map((part) => ({
    ...meshBuffers(gl, shader, {
      positions: new Float32Array(part.positions_m), normals: new Float32Array(part.normals), indices: new Uint32Array(part.indices),
    }),
    colour: part.colour_rgb,
    origin: model.position_ned_m,
  })));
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

const bodyTurn = (eta) => multiply(multiply(rotZ(eta[5]), rotY(eta[4])), rotX(eta[3]));
const normalise = (v) => { const n = Math.hypot(...v); return v.map((x) => x / n); };
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

/** A camera at `eye` turned to look at `target` with the world's down as its down. */
function lookingAt(eye, target) {
  const forward = normalise(target.map((x, i) => x - eye[i]));
  const right = normalise(cross([0, 0, 1], forward));
  const down = cross(forward, right);
  return { eye, turned: [forward[0], right[0], down[0], forward[1], right[1], down[1], forward[2], right[2], down[2]] };
}

/**
 * Where the eye is (NED, m) and how the camera is turned (camera to NED), from a pose: the
 * pilot's camera on its mount, panned and tilted; the chase camera behind and above the
 * vehicle; or the spectator standing still near the vehicle's start, looking at it.
 */
function camera(pose, scene, mode) {
  const position = pose.eta.slice(0, 3);
  if (mode === "chase") {
    const behind = apply(rotZ(pose.eta[5]), CHASE_OFFSET_M);
    return lookingAt(position.map((x, i) => x + behind[i]), position);
  }
  if (mode === "spectator") {
    return lookingAt(scene.start_ned_m.map((x, i) => x + SPECTATOR_OFFSET_M[i]), position);
  }
  const body = bodyTurn(pose.eta);
  const mount = apply(body, scene.camera_mount_m);
  const eye = position.map((x, i) => x + mount[i]);
  const turned = multiply(multiply(body, rotZ(pose.pan_rad)), rotY(pose.tilt_rad));
  return { eye, turned };
}

/** The view the page shows: `?view=pilot` (the default), `chase` or `spectator`. */
const VIEWS = ["pilot", "chase", "spectator"];
const chosenView = () => (VIEWS.includes(query.get("view")) ? query.get("view") : "pilot");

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

function draw(gl, shaders, quad, meshes) {
  const scene = state.scene;
  if (!scene || state.poses.length === 0) return null;
  const now = performance.now();
  const newest = state.poses[state.poses.length - 1];
  const rigNow = newest.time_s + (now - newest.arrived) / 1000;
  const shown = rigNow - 1 / scene.rate_hz;
  const { pose, from } = poseAt(state.poses, shown);
  const mode = chosenView();
  const { eye, turned } = camera(pose, scene, mode);
  const width = canvas.clientWidth * devicePixelRatio, height = canvas.clientHeight * devicePixelRatio;
  if (canvas.width !== width || canvas.height !== height) { canvas.width = width; canvas.height = height; }
  gl.viewport(0, 0, canvas.width, canvas.height);
  // The spectator's views are the seed's computed view: infinite visibility, or the vehicle
  // would vanish in the water a few metres off.
  const visibility = mode === "pilot" ? pose.visibility_m ?? 0 : 0;
  const reach = visibility > 0 ? visibility + 2 : INFINITE_REACH_M;
  const water = scene.water_colour_rgb;
  gl.clearColor(water[0], water[1], water[2], 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  const projection = viewProjection(turned, pose.field_of_view_rad, canvas.width / canvas.height, 0.05, reach * 1.8);
  const view = { eye, projection, visibility, water };
  // The meshes first: the planes' grid, the costly shader, is then run only where nothing
  // stands in front of it (the depth test drops the rest before shading).
  for (const model of meshes.models) drawMesh(gl, shaders.mesh, model, IDENTITY, model.origin, model.colour, view);
  if (mode !== "pilot") {
    const turn = bodyTurn(pose.eta);
    drawMesh(gl, shaders.mesh, meshes.vehicle, turn, pose.eta.slice(0, 3), VEHICLE_COLOUR, view);
  }
  const pixelsPerRadian = canvas.height / 2 / Math.tan(pose.field_of_view_rad / 2);
  drawPlanes(gl, shaders.plane, quad, { reach, pixelsPerRadian, ...view });
  const ageMs = Date.now() - from.sent_unix_ms + (from.time_s - shown) * 1000;
  return { pose, eye, ageMs: Math.max(ageMs, 0) };
}

/** The bottom and the wall about the eye, reaching `reach` m. */
function drawPlanes(gl, shader, quad, { eye, projection, visibility, water, reach, pixelsPerRadian }) {
  const scene = state.scene;
  gl.useProgram(shader.made);
  const u = shader.uniforms;
  gl.uniformMatrix4fv(u.viewProjection, false, projection);
  gl.uniform3fv(u.gridPhase, eye.map((x) => x - Math.floor(x)));
  gl.uniform3fv(u.water, water);
  gl.uniform1f(u.visibility, visibility);
  gl.uniform1f(u.pixelsPerRadian, pixelsPerRadian);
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
}

const IDENTITY = [1, 0, 0, 0, 1, 0, 0, 0, 1];

/** A mesh turned by `turn` (its frame to NED) with its origin at `origin` (NED, m). */
function drawMesh(gl, shader, mesh, turn, origin, colour, { eye, projection, visibility, water }) {
  gl.useProgram(shader.made);
  const u = shader.uniforms;
  gl.uniformMatrix4fv(u.viewProjection, false, projection);
  gl.uniformMatrix3fv(u.turn, false, new Float32Array(transpose(turn)));
  gl.uniform3fv(u.place, origin.map((x, i) => x - eye[i]));
  gl.uniform3fv(u.base, colour);
  gl.uniform3fv(u.water, water);
  gl.uniform1f(u.visibility, visibility);
  gl.bindVertexArray(mesh.vao);
  gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_INT, 0);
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
  const shaders = { plane: program(gl, VERTEX, FRAGMENT, PLANE_UNIFORMS), mesh: program(gl, MESH_VERTEX, MESH_FRAGMENT, MESH_UNIFORMS) };
  const quad = gl.createVertexArray();
  gl.bindVertexArray(quad);
  gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
  const corner = gl.getAttribLocation(shaders.plane.made, "corner");
  gl.enableVertexAttribArray(corner);
  gl.vertexAttribPointer(corner, 2, gl.FLOAT, false, 0, 0);
  gl.enable(gl.DEPTH_TEST);
  const response = await fetch(withToken("/api/scene"));
  if (!response.ok) return fail(`the station refused the scene: ${response.status}`);
  state.scene = await response.json();
  window.pilot.scene = state.scene;
  const meshes = { vehicle: meshBuffers(gl, shaders.mesh, box(VEHICLE_BOX_M)), models: sceneMeshes(gl, shaders.mesh, state.scene) };
  window.pilot.sceneTriangles = meshes.models.reduce((sum, mesh) => sum + mesh.count / 3, 0);
  listen();
  // `?fps=N` caps the frame rate (the station's thumbnail asks for 10).
  const cap = Number(query.get("fps")) > 0 ? 1000 / Number(query.get("fps")) : 0;
  let last = -Infinity;
  const frame = (now) => {
    requestAnimationFrame(frame);
    if (now - last < cap) return;
    last = now;
    const drawn = draw(gl, shaders, quad, meshes);
    if (drawn) { keepStats(now, drawn); overlay(drawn); }
  };
  requestAnimationFrame(frame);
}

start().catch((error) => fail(`the pilot's view failed: ${error.message}`));
