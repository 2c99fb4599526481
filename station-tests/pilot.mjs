// The pilot's view end to end, in headless Chromium with software WebGL2 (SwiftShader):
// `hilbridge demo --vehicle sub300 --station` and its /pilot page at 1280 x 720. Frozen and
// repositioned by the station, the page's own pixels are measured against the camera's
// geometry: the bottom's grid lines stand at the rows the perspective of the camera's height
// and the joystick's tilt puts them (at two heights), every pixel farther than the visibility is exactly the water's
// colour and the bottom nearer than it is not, the wall shows when the vehicle faces it and not
// when it turns away, and an infinite visibility shows the far bottom. Running, the page's frame
// rate and the age of the pose on screen are measured; the chase and spectator views show the
// vehicle. Screenshots are kept.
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
  const tilt = await page.evaluate(() => window.pilot.pose.tilt_rad * 180 / Math.PI);
  check("the demo's camera joystick tilted the view 20° down (half deflection for 2 s at 20°/s)", Math.abs(tilt + 20) < 0.5, tilt);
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
  const same = (pixel, colour) => pixel.every((v, i) => v === colour[i]);
  const f = HEIGHT / 2 / Math.tan(0.8726646259971648 / 2);

  await command({ command: "freeze" });
  // The grid against the camera's height: east-west lines at whole metres north.
  for (const depth of [58, 56]) {
    const { eye, pose } = await place({ north_m: 0.5, east_m: 0.3, depth_m: depth, heading_deg: 180 }, 30);
    const height = scene.floor_depth_m - eye[2];
    const down = -pose.tilt_rad;
    const pixels = await column(WIDTH / 2);
    const luma = pixels.map(([r, g, b]) => 0.3 * r + 0.59 * g + 0.11 * b);
    // From a little below the horizon (above the picture's middle, the camera tilted down).
    const top = Math.max(Math.ceil(HEIGHT / 2 - f * Math.tan(down)) + 20, 3);
    const found = [];
    for (let y = top; y < HEIGHT - 3; y++) {
      const around = (luma[y - 3] + luma[y + 3]) / 2;
      if (luma[y] < luma[y - 1] && luma[y] <= luma[y + 1] && around - luma[y] > 12) found.push(y);
    }
    const predicted = [];
    for (let n = Math.ceil(-eye[0]); n < 60; n++) {
      const distance = n - -eye[0];
      if (distance <= 0) continue;
      const y = HEIGHT / 2 + f * Math.tan(Math.atan(height / distance) - down) - 0.5;
      if (y > top && y < HEIGHT - 3) predicted.push(y);
    }
    // Lines closer than 5 px apart fade into the bottom's colour (as a texture's mipmaps would).
    const apart = predicted.filter((y, i) => i === 0 || predicted[i - 1] - y >= 5);
    const misses = apart.map((y) => Math.min(...found.map((g) => Math.abs(g - y))));
    check(`at ${height.toFixed(1)} m above the bottom, the camera tilted ${(down * 180 / Math.PI).toFixed(1)}° down by the joystick, the grid's lines stand where the perspective puts them (${misses.length} lines, each within 1.5 px)`,
      misses.length >= 4 && misses.every((m) => m <= 1.5), `predicted ${predicted.map((y) => y.toFixed(1))} found ${found}`);
    await page.screenshot({ path: join(shots, `pilot-${depth}m.png`) });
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

  // The wall 25 m north: there facing it, gone facing away.
  await place({ north_m: 0.5, east_m: 0.3, depth_m: 50, heading_deg: 0 }, 30);
  const facing = (await column(WIDTH / 2))[HEIGHT / 2 - 100];
  await page.screenshot({ path: join(shots, "pilot-wall.png") });
  await place({ north_m: 0.5, east_m: 0.3, depth_m: 50, heading_deg: 180 }, 30);
  const away = (await column(WIDTH / 2))[HEIGHT / 2 - 100];
  check("the wall shows when the vehicle faces it, and not when it turns away", !same(facing, water) && same(away, water), `${facing} / ${away}`);

  // Infinite visibility: the far bottom near the horizon is drawn.
  await place({ north_m: 0.5, east_m: 0.3, depth_m: 58, heading_deg: 180 }, null);
  const far = (await column(WIDTH / 2))[HEIGHT / 2 + 8];
  check("with an infinite visibility the bottom 100 m away is drawn", !same(far, water), `${far}`);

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
} catch (error) {
  check("the pilot's view", false, error.stack);
}
await browser.close();
demo.kill("SIGINT");
await exited;
const failed = results.filter(([, ok]) => !ok).length;
console.log(`test result: ${failed ? "FAILED" : "ok"}. ${results.length - failed} passed; ${failed} failed`);
process.exit(failed ? 1 : 0);
