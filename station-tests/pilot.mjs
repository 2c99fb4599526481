// The pilot's view end to end, in headless Chromium with software WebGL2 (SwiftShader):
// `hilbridge demo --vehicle sub300 --station` and its /pilot page at 1280 x 720. Frozen and
// repositioned by the station, the page's own pixels are measured against the camera's
// geometry, computed here apart from the page: the bottom's grid lines stand where the
// perspective of the camera's height on its mount and the joystick's pan and tilt put them
// (at two heights), the heading turns them (along a row, where the heading plus the pan puts
// them and not where the heading alone would), every pixel farther than the visibility is
// exactly the water's colour and the bottom nearer than it is not, the wall shows when the
// camera faces it and not when it looks away, an infinite visibility shows the far bottom, and
// the console's glTF jacket has its leg where the file and the profile put it. Running, the
// page's frame rate and the age of the pose on screen are measured; the chase and spectator
// views show the vehicle. Screenshots are kept.
// Usage: node pilot.mjs HILBRIDGE_BINARY [SCREENSHOT_DIR]
import { spawn } from "node:child_process";
import { mkdirSync } from "node:fs";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const [binary, shots = "target/station-e2e"] = process.argv.slice(2);
const repo = resolve(dirname(fileURLToPath(import.meta.url)), "..");
mkdirSync(shots, { recursive: true });
const results = [];
const WIDTH = 1280, HEIGHT = 720;

function check(name, ok, detail = "") {
  results.push([name, ok]);
  console.log(`test ${name} ... ${ok ? "ok" : `FAILED ${detail}`}`);
}

const demo = spawn(resolve(binary), ["demo", "--vehicle", "sub300", "--duration-s", "120", "--quiet", "--station", "127.0.0.1:0"],
  { cwd: repo, stdio: ["ignore", "pipe", "pipe"] });
let stderr = "";
demo.stderr.on("data", (chunk) => (stderr += chunk));
demo.stdout.on("data", () => {});
const exited = new Promise((r) => demo.on("exit", (code) => r(code)));
const deadline = Date.now() + 20000;
while (!/instructor station: (http:\/\/\S+)/.test(stderr)) {
  if (Date.now() > deadline) throw new Error(`no station: ${stderr}`);
  await new Promise((r) => setTimeout(r, 50));
}
const base = stderr.match(/instructor station: (http:\/\/\S+)/)[1].replace(/\/(\?.*)?$/, "");

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--ignore-gpu-blocklist",
    "--disable-background-networking", "--disable-component-update", "--no-first-run"],
});
const page = await browser.newPage({ viewport: { width: WIDTH, height: HEIGHT } });
const pageErrors = [];
page.on("pageerror", (error) => pageErrors.push(error.message));
const settle = (ms) => new Promise((r) => setTimeout(r, ms));
const command = (body) => page.evaluate((b) => fetch("/api/command", {
  method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(b) }).then((r) => r.status), body);

try {
  await page.goto(`${base}/pilot?overlay=off`);
  await page.waitForFunction(() => window.pilot && window.pilot.frames > 10, null, { timeout: 30000 });
  const problem = await page.evaluate(() => document.getElementById("problem").textContent);
  check("the page draws with WebGL2 from the rig's poses", !problem && pageErrors.length === 0, problem + pageErrors.join("; "));
  const scene = await page.evaluate(() => window.pilot.scene);
  const water = scene.water_colour_rgb.map((c) => Math.round(c * 255));

  // Running: the frame rate and the pose's age, over three seconds.
  await settle(3000);
  const running = await page.evaluate(() => ({ fps: window.pilot.fps, maxAgeMs: window.pilot.maxAgeMs, ageMs: window.pilot.ageMs }));
  const bound = 2 * (1000 / Math.max(running.fps, 1)) + 1000 / scene.rate_hz;
  console.log(`pilot view: ${running.fps} frames/s at ${WIDTH}x${HEIGHT}, pose on screen ${running.ageMs.toFixed(1)} ms old (at most ${running.maxAgeMs.toFixed(1)} ms over 2 s; bound ${bound.toFixed(1)} ms)`);
  check("the page measures its frame rate and the pose's age", running.fps > 0 && running.maxAgeMs > 0, JSON.stringify(running));
  const view = await page.evaluate(() => [window.pilot.pose.pan_rad, window.pilot.pose.tilt_rad].map((r) => r * 180 / Math.PI));
  check("the demo's camera joystick panned the view 30° right and tilted it 20° down (half deflection for 2 s at 30°/s and 20°/s)",
    Math.abs(view[0] - 30) < 0.7 && Math.abs(view[1] + 20) < 0.5, view);
  check("the pose on screen is never older than two display frames plus one cycle", running.maxAgeMs <= bound, JSON.stringify(running));

  const place = async (pose, visibility) => {
    // A reposition is refused until the freeze has reached the cycle: asked again until taken.
    for (let tries = 0; (await command({ command: "reposition", ...pose })) !== 200; tries++) {
      if (tries > 50) throw new Error("the station refused every reposition");
      await settle(100);
    }
    await command(visibility === null ? { command: "set_visibility" } : { command: "set_visibility", visibility_m: visibility });
    await page.waitForFunction(([depth, heading, vis]) => {
      const p = window.pilot.pose;
      return p && Math.abs(p.eta[2] - depth) < 1e-9 && Math.abs(p.eta[5] - heading) < 1e-9 && p.visibility_m === vis;
    }, [pose.depth_m, (pose.heading_deg * Math.PI) / 180, visibility], { timeout: 10000 });
    await settle(400);
    return page.evaluate(() => ({ eye: window.pilot.eye, pose: window.pilot.pose }));
  };
  const column = async (x) => (await page.evaluate(([x, h]) => window.pilot.pixels(x, 0, 1, h).map((row) => row.slice(0, 3)), [x, HEIGHT]));
  const row = async (y) => {
    const [pixels] = await page.evaluate(([y, w]) => window.pilot.pixels(0, y, w, 1), [y, WIDTH]);
    return Array.from({ length: WIDTH }, (_, x) => pixels.slice(x * 4, x * 4 + 3));
  };
  const same = (pixel, colour) => pixel.every((v, i) => v === colour[i]);
  /** The jacket's legs' red (nothing else in the scene is as red): how many pixels show it. */
  const red = ([r, g, b]) => r > g + 30 && r > b + 30;
  // Counted in the page, as `red` says (the whole frame is too large to hand over).
  const redPixels = () => page.evaluate(([w, h]) => window.pilot.pixels(0, 0, w, h)
    .reduce((n, line) => { for (let x = 0; x < w; x++) { const [r, g, b] = line.slice(x * 4, x * 4 + 3); if (r > g + 30 && r > b + 30) n++; } return n; }, 0), [WIDTH, HEIGHT]);
  const f = HEIGHT / 2 / Math.tan(0.8726646259971648 / 2);
  const luma = (pixels) => pixels.map(([r, g, b]) => 0.3 * r + 0.59 * g + 0.11 * b);

  // The camera's geometry, written here apart from the page's: a level vehicle at `pose`, the
  // camera on the profile's mount, turned by the heading and the pan and tilted by the tilt.
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cameraOf = (pose, yaw = pose.eta[5] + pose.pan_rad) => {
    const [m, psi, tilt] = [scene.camera_mount_m, pose.eta[5], pose.tilt_rad];
    const eye = [pose.eta[0] + m[0] * Math.cos(psi) - m[1] * Math.sin(psi), pose.eta[1] + m[0] * Math.sin(psi) + m[1] * Math.cos(psi), pose.eta[2] + m[2]];
    const forward = [Math.cos(tilt) * Math.cos(yaw), Math.cos(tilt) * Math.sin(yaw), -Math.sin(tilt)];
    const right = [-Math.sin(yaw), Math.cos(yaw), 0];
    return { eye, forward, right, down: cross(forward, right) };
  };
  /** Where a point (NED) falls on the screen: pixel coordinates, and its distance ahead. */
  const project = (camera, point) => {
    const d = point.map((x, i) => x - camera.eye[i]);
    const ahead = dot(d, camera.forward);
    return { x: WIDTH / 2 + f * dot(d, camera.right) / ahead - 0.5, y: HEIGHT / 2 + f * dot(d, camera.down) / ahead - 0.5, ahead };
  };
  /** The bottom under pixel (x, y): north, east and the distance to it (null above the horizon). */
  const bottomAt = (camera, x, y) => {
    const [u, v] = [(x + 0.5 - WIDTH / 2) / f, (y + 0.5 - HEIGHT / 2) / f];
    const ray = [0, 1, 2].map((i) => camera.forward[i] + u * camera.right[i] + v * camera.down[i]);
    if (ray[2] <= 0) return null;
    const s = (scene.floor_depth_m - camera.eye[2]) / ray[2];
    return { north: camera.eye[0] + s * ray[0], east: camera.eye[1] + s * ray[1], distance: s * Math.hypot(...ray) };
  };
  /**
   * The grid's lines crossing a line of pixels (`at(i)` the pixel coordinates of step i), as
   * fractional steps, nearer than `reach` m; those closer than 5 px to a neighbour are left out
   * (they fade into the bottom's colour, as a texture's mipmaps would).
   */
  const crossings = (camera, at, steps, reach) => {
    const hits = [];
    for (let i = 0; i + 1 < steps; i++) {
      const [a, b] = [bottomAt(camera, ...at(i)), bottomAt(camera, ...at(i + 1))];
      if (!a || !b || a.distance > reach) continue;
      for (const key of ["north", "east"]) {
        const k = Math.floor(Math.max(a[key], b[key]));
        if (k > Math.min(a[key], b[key]) && k <= Math.max(a[key], b[key])) hits.push(i + (k - a[key]) / (b[key] - a[key]));
      }
    }
    hits.sort((p, q) => p - q);
    return hits.filter((h, i) => (i === 0 || h - hits[i - 1] >= 5) && (i + 1 === hits.length || hits[i + 1] - h >= 5));
  };
  /** The dark lines found along a line of pixels: local minima well below their surroundings. */
  const darkLines = (pixels, from, to) => {
    const l = luma(pixels), found = [];
    for (let i = Math.max(from, 3); i < Math.min(to, l.length - 3); i++) {
      if (l[i] < l[i - 1] && l[i] <= l[i + 1] && (l[i - 3] + l[i + 3]) / 2 - l[i] > 12) found.push(i);
    }
    return found;
  };
  const misses = (predicted, found) => predicted.map((p) => Math.min(...found.map((g) => Math.abs(g - p))));

  await command({ command: "freeze" });
  // The grid against the camera's height, down the picture's middle column.
  for (const depth of [58, 56]) {
    const { eye, pose } = await place({ north_m: 0.5, east_m: 0.3, depth_m: depth, heading_deg: 180 }, 30);
    const camera = cameraOf(pose);
    const height = scene.floor_depth_m - camera.eye[2];
    const placedRight = camera.eye.every((x, i) => Math.abs(x - eye[i]) < 1e-6);
    // From a little below the horizon.
    const top = Math.max(Math.ceil(HEIGHT / 2 - f * Math.tan(-pose.tilt_rad)) + 20, 3);
    const predicted = crossings(camera, (i) => [WIDTH / 2, i], HEIGHT, 30).filter((y) => y > top);
    const missed = misses(predicted, darkLines(await column(WIDTH / 2), top, HEIGHT));
    check(`at ${height.toFixed(1)} m above the bottom, the camera on its mount panned ${(pose.pan_rad * 180 / Math.PI).toFixed(1)}° and tilted ${(pose.tilt_rad * 180 / Math.PI).toFixed(1)}° by the joystick, the grid's lines stand where the perspective puts them (${missed.length} lines, each within 1.5 px)`,
      placedRight && missed.length >= 4 && missed.every((m) => m <= 1.5), `eye ${eye} / ${camera.eye}; missed ${missed.map((m) => m.toFixed(1))}`);
    await page.screenshot({ path: join(shots, `pilot-${depth}m.png`) });
  }

  // The heading turns the grid and the pan turns the view: along a row low in the picture both
  // families of lines cross where the heading plus the pan puts them, and not where the heading
  // alone, or the heading 10° off, would.
  {
    const { pose } = await place({ north_m: 0.5, east_m: 0.3, depth_m: 56, heading_deg: 110 }, 30);
    const y = HEIGHT - 60;
    const found = darkLines(await row(y), 0, WIDTH);
    const along = (camera) => crossings(camera, (i) => [i, y], WIDTH, 30);
    const turned = misses(along(cameraOf(pose)), found);
    const unpanned = misses(along(cameraOf(pose, pose.eta[5])), found);
    const headingOff = misses(along(cameraOf(pose, pose.eta[5] + pose.pan_rad + (10 * Math.PI) / 180)), found);
    const off = (m) => m.filter((x) => x > 1.5).length;
    check(`at heading 110° with the camera panned 30° the grid's lines cross a row where the turned view puts them (${turned.length} lines, each within 1.5 px), and ${off(unpanned)} of the ${unpanned.length} the unpanned view, ${off(headingOff)} of the ${headingOff.length} a heading 10° off would draw are not there`,
      turned.length >= 8 && turned.every((m) => m <= 1.5) && off(unpanned) >= unpanned.length / 2 && off(headingOff) >= headingOff.length / 2,
      `found ${found}; missed ${turned.map((m) => m.toFixed(1))}`);
    await page.screenshot({ path: join(shots, "pilot-heading.png") });
  }

  // The fog: beyond the visibility exactly the water's colour, inside it the bottom.
  const { eye, pose } = await place({ north_m: 0.5, east_m: 0.3, depth_m: 58, heading_deg: 180 }, 10);
  const height = scene.floor_depth_m - eye[2];
  const pixels = await column(WIDTH / 2);
  let beyond = 0, beyondWater = 0, inside = 0, insideNot = 0;
  for (let y = 0; y < HEIGHT; y++) {
    const below = Math.atan((y + 0.5 - HEIGHT / 2) / f) - pose.tilt_rad;
    const distance = below > 0 ? height / Math.sin(below) : Infinity;
    if (distance > 10.3) { beyond++; if (same(pixels[y], water)) beyondWater++; }
    if (distance < 8.5) { inside++; if (!same(pixels[y], water)) insideNot++; }
  }
  check("every pixel farther than the 10 m visibility is exactly the water's colour", beyond > 150 && beyondWater === beyond, `${beyondWater}/${beyond}`);
  check("the bottom nearer than the visibility is not", inside > 100 && insideNot === inside, `${insideNot}/${inside}`);
  await page.screenshot({ path: join(shots, "pilot-fog.png") });

  // The wall 25 m north: there when the camera faces it, gone when it looks away (the heading
  // 30° left of the view, the camera being panned 30° right).
  await place({ north_m: 0.5, east_m: 0.3, depth_m: 50, heading_deg: -30 }, 30);
  const facing = (await column(WIDTH / 2))[HEIGHT / 2 - 100];
  await page.screenshot({ path: join(shots, "pilot-wall.png") });
  await place({ north_m: 0.5, east_m: 0.3, depth_m: 50, heading_deg: 150 }, 30);
  const away = (await column(WIDTH / 2))[HEIGHT / 2 - 100];
  check("the wall shows when the camera faces it, and not when it looks away", !same(facing, water) && same(away, water), `${facing} / ${away}`);

  // Infinite visibility: the bottom 100 m away, just below the horizon, is drawn.
  {
    const { pose } = await place({ north_m: 0.5, east_m: 0.3, depth_m: 58, heading_deg: 180 }, null);
    const camera = cameraOf(pose);
    let y = 0;
    while (y < HEIGHT && !(bottomAt(camera, WIDTH / 2, y)?.distance <= 100)) y++;
    const far = (await column(WIDTH / 2))[y];
    const distance = bottomAt(camera, WIDTH / 2, y).distance;
    check(`with an infinite visibility the bottom ${distance.toFixed(0)} m away is drawn`, distance > 90 && !same(far, water), `${far} at row ${y}`);
  }

  // The jacket, the console's glTF model: its south-west leg where the file (scripts/make-jacket.py:
  // a leg's axis from (-10, -10) m about the base's middle on the bottom to (-6, -6) m at the
  // surface 60 m up, 1.2 m across) and the profile's placement put it, and nothing of it when
  // the camera looks away.
  {
    const triangles = await page.evaluate(() => window.pilot.sceneTriangles);
    check("the scene's jacket reached the page from its glTF file: 544 triangles", triangles === 544 && scene.models[0].name === "jacket", `${triangles}`);
    const { pose } = await place({ north_m: 2.5, east_m: 4, depth_m: 50, heading_deg: 60 }, 30);
    const camera = cameraOf(pose);
    const origin = scene.models[0].position_ned_m, y = HEIGHT / 2;
    const legAt = (h) => { const half = 10 - (4 * h) / 60; return [origin[0] - half, origin[1] - half, origin[2] - h]; };
    // A pixel of the row shows the leg when its ray passes the leg's axis within the octagon's
    // inner radius, and may when within its outer one (the ray's distance from the axis line).
    const [foot, along] = [legAt(0), legAt(60).map((x, i) => x - legAt(0)[i])];
    const fromAxis = (x) => {
      const [u, v] = [(x + 0.5 - WIDTH / 2) / f, (y + 0.5 - HEIGHT / 2) / f];
      const ray = [0, 1, 2].map((i) => camera.forward[i] + u * camera.right[i] + v * camera.down[i]);
      const normal = cross(ray, along);
      return Math.abs(dot(foot.map((p, i) => p - camera.eye[i]), normal)) / Math.hypot(...normal);
    };
    const span = (radius) => {
      const inside = [...Array(WIDTH).keys()].filter((x) => fromAxis(x) <= radius);
      return [Math.min(...inside), Math.max(...inside)];
    };
    const [outer, inner] = [span(0.6), span(0.6 * Math.cos(Math.PI / 8))];
    const isRed = (await row(y)).map(red);
    const at = Math.round((inner[0] + inner[1]) / 2);
    let [left, right] = [at, at];
    while (left > 0 && isRed[left - 1]) left--;
    while (right + 1 < WIDTH && isRed[right + 1]) right++;
    const edges = isRed[at] && left >= outer[0] - 1 && left <= inner[0] + 1 && right <= outer[1] + 1 && right >= inner[1] - 1;
    await page.screenshot({ path: join(shots, "pilot-jacket.png") });
    check(`the jacket's south-west leg stands where its file and the profile put it: columns ${left} to ${right} (its octagon, 1.2 m across, predicted from ${outer[0]}..${inner[0]} to ${inner[1]}..${outer[1]})`,
      edges, `${isRed.filter(Boolean).length} red pixels in the row`);
    await settle(1200);
    console.log(`pilot view inside the jacket: ${await page.evaluate(() => window.pilot.fps)} frames/s at ${WIDTH}x${HEIGHT}`);
    await place({ north_m: 2.5, east_m: 4, depth_m: 50, heading_deg: 240 }, 30);
    const reds = await redPixels();
    check("looking away from the jacket, none of it is drawn", reds === 0, `${reds} red pixels`);
  }

  // The instructor's page names the scene's models.
  await page.goto(`${base}/`);
  await page.waitForFunction(() => document.getElementById("scene-models").textContent !== "", null, { timeout: 10000 });
  const listed = await page.evaluate(() => document.getElementById("scene-models").textContent);
  check("the station page names the scene's jacket, its triangles and its place", listed === "in the scene: jacket (544 triangles) at 10 / 20 / 60 m N/E/D", listed);

  // The spectator's views: the vehicle itself, in the middle of the chase camera's picture and
  // somewhere in the fixed spectator's.
  await command({ command: "console_mode" });
  for (const view of ["chase", "spectator"]) {
    await page.goto(`${base}/pilot?overlay=off&view=${view}`);
    await page.waitForFunction(() => window.pilot && window.pilot.frames > 5, null, { timeout: 30000 });
    await settle(500);
    const shown = await page.evaluate(([w, h]) => {
      const rows = window.pilot.pixels(0, 0, w, h);
      let yellow = 0, centre = 0;
      rows.forEach((row, y) => { for (let x = 0; x < w; x++) {
        const [r, g, b] = row.slice(x * 4, x * 4 + 3);
        if (r > 120 && g > 70 && b < 60 && r - b > 90) { yellow++; if (Math.abs(x - w / 2) < 80 && Math.abs(y - h / 2) < 80) centre++; }
      } });
      return { yellow, centre };
    }, [WIDTH, HEIGHT]);
    await page.screenshot({ path: join(shots, `pilot-${view}.png`) });
    const ok = view === "chase" ? shown.centre > 2000 : shown.yellow > 50;
    check(`the ${view} view shows the vehicle${view === "chase" ? " in the middle of the picture" : ""}`, ok, JSON.stringify(shown));
  }
  // The spectator's view is the heaviest picture: the whole jacket, the wall and 2 km of bottom.
  await settle(2500);
  const heavy = await page.evaluate(() => window.pilot.fps);
  const jacketShown = await redPixels();
  console.log(`spectator view (the jacket in sight, ${jacketShown} of its pixels): ${heavy} frames/s at ${WIDTH}x${HEIGHT}`);
} catch (error) {
  check("the pilot's view", false, error.stack);
}
await browser.close();
demo.kill("SIGINT");
await exited;
const failed = results.filter(([, ok]) => !ok).length;
console.log(`test result: ${failed ? "FAILED" : "ok"}. ${results.length - failed} passed; ${failed} failed`);
process.exit(failed ? 1 : 0);
