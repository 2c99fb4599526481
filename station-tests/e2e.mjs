// The instructor station end to end, in headless Chromium (Debian's `chromium`, driven by
// playwright-core): `hilbridge demo --station` with a token and a recording; a wrong token is
// refused; the depth gauge follows the scripted dive; clicking freeze freezes every dial frame
// on the panel bus (checked in the session's bus.log, not on the page); failing the main thruster
// makes the speed fall; a screenshot is kept; Esc stops the rig and the page shows the latch,
// POST /api/estop takes an external button, the reset releases it and arms nothing; the
// recording, station commands and the emergency stop included, replays bit for bit. The page
// speaks in words and one system of units (the cab's, switched to SI, the ocean's inputs with
// it); a dial has no needle until its first value and greys when the views stop. A second
// station debriefs the recording: listed by date, profile and vehicle, scrubbed to a cycle it
// shows that cycle's recorded values, its commands marked, played at 16×.
// Usage: node e2e.mjs HILBRIDGE_BINARY [SCREENSHOT_DIR]
import { spawn, spawnSync } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync, mkdirSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const [binary, shots = "target/station-e2e"] = process.argv.slice(2);
const repo = resolve(dirname(fileURLToPath(import.meta.url)), "..");
const work = mkdtempSync(join(tmpdir(), "hilbridge-station-e2e-"));
const token = "e2e-0123456789abcdef";
writeFileSync(join(work, "token"), `${token}\n`);
const recording = join(work, "session");
const results = [];

function check(name, ok, detail = "") {
  results.push([name, ok]);
  console.log(`test ${name} ... ${ok ? "ok" : `FAILED ${detail}`}`);
}

async function until(what, probe, timeoutMs = 20000) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const value = await probe();
    if (value) return value;
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

const demo = spawn(resolve(binary), [
  "demo", "--duration-s", "60", "--station", "127.0.0.1:0",
  "--station-token-file", join(work, "token"), "--record", recording,
], { cwd: repo, stdio: ["ignore", "pipe", "pipe"] });
let stderr = "";
demo.stderr.on("data", (chunk) => (stderr += chunk));
demo.stdout.on("data", () => {});
const exited = new Promise((r) => demo.on("exit", (code) => r(code)));
const url = await until("the station's address", () => stderr.match(/instructor station: (http:\/\/\S+)/)?.[1]);
const base = url.replace(/\/\?token=.*$/, "");

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync"],
});
const page = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
page.on("dialog", (dialog) => dialog.accept());
const gauge = (quantity) => page.$eval(`[data-quantity="${quantity}"]`, (e) => Number(e.dataset.value));
const snapshot = async () => (await fetch(`${base}/api/snapshot?token=${token}`)).json();
let frozen = null;
let planned = null;
let lessonStarted = null;
try {
  const refused = await fetch(`${base}/api/channels?token=wrong`);
  const refusedPage = await page.goto(`${base}/?token=wrong`);
  const shown = await page.textContent("body");
  check("a_wrong_token_is_refused", refused.status === 401 && refusedPage.status() === 401 && shown.includes("token is required"),
    `status ${refused.status}, page ${refusedPage.status()}: ${shown}`);

  await waitingAndStale(browser);
  await page.goto(url);
  await page.waitForSelector('[data-quantity="instrument.depth"][data-value]');
  await until("armed", () => page.textContent("#lifecycle").then((t) => t === "armed"));
  await page.selectOption("#lesson-plans", "utnrs-emergencies.toml");
  await page.click("#lesson-start");
  lessonStarted = (await until("the lesson running", async () => (await snapshot()).lesson)).started_tick;
  const depthAtArm = await gauge("instrument.depth");
  const dived = await until("the dive", async () => (await gauge("instrument.depth")) > depthAtArm + 1 && gauge("instrument.depth"));
  check("the_depth_gauge_follows_the_scripted_dive", dived > depthAtArm + 1, `${depthAtArm} → ${dived}`);

  await until("eight seconds in", async () => (await snapshot()).time_s >= 8);
  await page.click("#freeze");
  await until("freeze", () => page.textContent("#mode").then((t) => t.includes("freeze")));
  const frozenFrom = Date.now();
  await until("two seconds frozen", async () => Date.now() > frozenFrom + 2500);
  const frozenTo = Date.now();
  await page.click("#console_mode");
  await until("normal again", () => page.textContent("#mode").then((t) => t.includes("normal")));
  frozen = [frozenFrom, frozenTo];

  await until("fifteen seconds in", async () => (await snapshot()).time_s >= 15);
  const speedBefore = await gauge("instrument.speed_through_water");
  await page.click("#fail-main_thruster");
  await until("the failure set", async () => (await snapshot()).failures.includes(0));
  const slowed = await until("the speed to fall", async () => {
    const speed = await gauge("instrument.speed_through_water");
    return speed < speedBefore - 0.05 && speed;
  }, 12000).catch(() => null);
  check("failing_the_main_thruster_makes_the_speed_fall", slowed !== null, `from ${speedBefore} kn`);

  const lessonNow = (await snapshot()).lesson;
  const listed = await page.$$eval("#lesson-steps li", (items) => items.map((i) => [i.className, i.textContent]));
  check("the_lesson_plans_steps_come_in_order_and_are_shown", lessonNow.steps[1].came_s >= 4 && lessonNow.steps[2].came_s === null
    && lessonNow.next === 2 && (await snapshot()).failures.includes(3) && listed[1][0] === "came" && listed[1][1].startsWith("at 4 s: fail trim pump")
    && listed[2][0] === "next" && (await page.textContent("#lesson-now")).includes("Emergencies on the dive"),
    `${JSON.stringify(lessonNow)} ${JSON.stringify(listed)}`);
  planned = await lastMinutes(browser, snapshot);
  mkdirSync(shots, { recursive: true });
  await page.screenshot({ path: join(shots, "station.png"), fullPage: true });
  check("a_screenshot_is_kept", true);

  await page.keyboard.press("Escape");
  const stopped = await until("the emergency stop", async () => {
    const s = await snapshot();
    return s.emergency_stop && s.lifecycle === "fault" && s;
  });
  await until("the latch shown", () => page.isVisible("#estop-latched"));
  const faultText = await page.textContent("#fault");
  check("escape_stops_the_rig_at_once_and_the_page_shows_the_latch",
    stopped.error_code === 20 && faultText.includes("FAULT 20") && faultText.includes("reset the emergency stop"), faultText);
  const external = await fetch(`${base}/api/estop?token=${token}`, { method: "POST" });
  const unauthorised = await fetch(`${base}/api/estop`, { method: "POST" });
  check("post_api_estop_takes_an_external_button_with_the_token", external.ok && unauthorised.status === 401,
    `${external.status}, without the token ${unauthorised.status}`);
  await page.screenshot({ path: join(shots, "estop.png"), fullPage: true });
  await page.click("#estop-reset");
  const reset = await until("the reset", async () => {
    const s = await snapshot();
    return !s.emergency_stop && s;
  });
  await until("the latch hidden", async () => !(await page.isVisible("#estop-latched")));
  check("the_reset_releases_the_latch_and_arms_nothing", reset.lifecycle === "fault", reset.lifecycle);
  await wordsAndUnits(page, snapshot);
} catch (error) {
  check("the_station_session", false, String(error));
} finally {
  await browser.close();
}

// A page opened mid-session: its pictures start from the station's history (older than the
// page), the chart pauses and resumes, the cursor reads a moment; the plan view's track, its
// ticks and its frame are kept to compare with the recording.
async function lastMinutes(browser, snapshot) {
  const fresh = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
  const loadedAt = (await snapshot()).tick;
  await fresh.goto(url);
  await fresh.waitForSelector("#plan-track");
  const ticks = async () => (await fresh.getAttribute("#plan-track", "data-ticks")).split(" ").map(Number);
  const first = (await ticks())[0];
  check("a_page_loaded_mid_session_draws_the_last_minutes_at_once", first < loadedAt - 500, `first tick drawn ${first}, page loaded at ${loadedAt}`);
  const chartPoints = () => fresh.$$eval("#chart polyline", (ls) => ls.map((l) => l.getAttribute("points")).join("|"));
  await fresh.click("#chart-pause");
  const held = await chartPoints();
  const pausedTick = (await snapshot()).tick;
  await until("a second paused", async () => (await snapshot()).tick > pausedTick + 100);
  const still = (await chartPoints()) === held;
  await fresh.click("#chart-pause");
  await until("the chart moving again", async () => (await chartPoints()) !== held);
  check("the_strip_chart_pauses_and_resumes", still);
  const box = await fresh.$eval("#chart", (c) => { const r = c.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; });
  await fresh.mouse.move(box[0] + box[2] * 0.95, box[1] + box[3] / 2);
  await fresh.waitForSelector("#cursor-time");
  const cursor = await fresh.textContent("#cursor-time");
  const ago = Number(cursor.match(/at (-?[\d.]+) s/)?.[1]);
  const history = await (await fetch(`${base}/api/history?token=${token}`)).json();
  const depthText = await fresh.textContent('[data-reading="instrument.depth"]');
  const depthShown = Number(depthText.match(/depth (-?[\d.]+) ft/)?.[1]);
  const newest = history.time_s[history.time_s.length - 1];
  const near = history.readings.filter((_, i) => Math.abs(history.time_s[i] - (newest + ago)) < 1).map((r) => r[0]);
  check("the_cursor_reads_the_moment_under_it", Math.abs(ago + 6) < 2 && near.some((d) => Math.abs(d - depthShown) < 0.02 + Math.abs(d) * 0.01),
    `${cursor}; ${depthText}; history near it ${near.slice(0, 3)}`);
  await fresh.screenshot({ path: join(shots, "pictures.png"), fullPage: true });
  const plan = await fresh.$eval("#plan", (svg) => {
    const line = svg.querySelector("#plan-track");
    return {
      ticks: line.dataset.ticks.split(" ").map(Number),
      points: line.getAttribute("points").split(" ").map((p) => p.split(",").map(Number)),
      frame: { north: Number(svg.dataset.north), east: Number(svg.dataset.east), scale: Number(svg.dataset.scale) },
    };
  });
  await fresh.close();
  return plan;
}

// A page whose live view never opens: every dial without a needle; one view given by hand:
// needles and words; then no more views: every value greyed, NO DATA shown.
async function waitingAndStale(browser) {
  const quiet = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
  await quiet.addInitScript(() => {
    window.WebSocket = class {
      constructor() { window.heldSocket = this; }
      close() {}
    };
  });
  await quiet.goto(url);
  await quiet.waitForSelector('[data-quantity="instrument.depth"]');
  const hidden = await quiet.$$eval(".gauge .needle", (ns) => ns.length > 0 && ns.every((n) => getComputedStyle(n).visibility === "hidden"));
  const blank = await quiet.$$eval(".axis .fill", (fs) => fs.length > 0 && fs.every((f) => getComputedStyle(f).visibility === "hidden"));
  check("no_needle_and_no_bar_before_the_first_value", hidden && blank, `needles hidden ${hidden}, bars empty ${blank}`);
  const live = await until("a snapshot", async () => {
    const s = await (await fetch(`${base}/api/snapshot?token=${token}`)).json();
    return s.outputs?.length && s;
  });
  await quiet.evaluate((view) => window.heldSocket.onmessage({ data: JSON.stringify(view) }), live);
  const shown = await quiet.$$eval(".gauge .needle", (ns) => ns.every((n) => getComputedStyle(n).visibility === "visible"));
  const fresh = await quiet.evaluate(() => !document.body.classList.contains("stale"));
  await quiet.waitForSelector("body.stale", { timeout: 5000 }).catch(() => null);
  const greyed = await quiet.evaluate(() => document.body.classList.contains("stale") && Number(getComputedStyle(document.querySelector(".gauge svg")).opacity) < 0.5);
  const badge = await quiet.textContent("#stale");
  mkdirSync(shots, { recursive: true });
  await quiet.screenshot({ path: join(shots, "stale.png"), fullPage: true });
  check("a_view_shows_the_needles_and_no_more_views_grey_them", shown && fresh && greyed && badge.startsWith("NO DATA"),
    `needles ${shown}, fresh ${fresh}, greyed ${greyed}, badge "${badge}"`);
  await quiet.close();
}

// The words (value names, labels, ranges) and the units: the cab's by default, SI when
// switched (the motion base in the profile's own, the machine's, in both); a current typed in
// knots reaches the rig in m/s.
async function wordsAndUnits(page, snapshot) {
  const text = (quantity) => page.textContent(`[data-quantity="${quantity}"]`);
  const unit = (quantity) => page.$eval(`[data-quantity="${quantity}"] svg text:last-of-type`, (t) => t.textContent);
  const cab = {
    mode: await text("status.mode"), realtime: await text("status.realtime"), error: await text("status.error_code"),
    leg: await text("motion.actuator_1"), depth: await unit("instrument.depth"), ocean: await page.textContent('[data-unit="m/s"]'),
  };
  check("status_fields_and_channels_read_in_words",
    /^mode: (normal|sink\/freeze|zero)$/.test(cab.mode) && cab.realtime === "real time: timeshared" && cab.error === "error: 20 emergency stop"
      && cab.leg.startsWith("leg 1 (0..1.9 m)"), JSON.stringify(cab));
  await page.fill("#current-speed", "2");
  await page.fill("#current-towards", "45");
  await page.click("#set-current");
  const current = await until("the current", async () => (await snapshot()).current);
  check("a_current_typed_in_knots_reaches_the_rig_in_metres_per_second",
    cab.ocean === "kn" && Math.abs(current.speed_m_s - 2 * 1852 / 3600) < 1e-6, `${cab.ocean}: ${JSON.stringify(current)}`);
  const start = (await (await fetch(`${base}/api/channels?token=${token}`)).json()).start;
  await page.click("#place-start");
  const form = Object.fromEntries(await Promise.all(["north", "east", "depth", "heading", "speed"].map(async (k) => [k, Number(await page.inputValue(`#place-${k}`))])));
  check("the_vehicles_start_fills_the_reposition_form_in_the_pages_units",
    Math.abs(form.depth - start.depth_m / 0.3048) < 0.05 && Math.abs(form.north - start.north_m / 0.3048) < 0.05
      && Math.abs(form.heading - start.heading_deg) < 0.5 && Math.abs(form.speed - start.speed_m_s * 3600 / 1852) < 0.005,
    `${JSON.stringify(form)} for ${JSON.stringify(start)}`);
  await page.selectOption("#units", "si");
  const si = {
    leg: await text("motion.actuator_1"), depth: await unit("instrument.depth"), ocean: await page.textContent('[data-unit="m/s"]'),
    speed: await page.inputValue("#current-speed"), now: await page.textContent("#ocean-now"),
    traces: await page.$$eval("#chart polyline", (ls) => ls.filter((l) => l.getAttribute("points").split(" ").length > 10).length),
  };
  await page.screenshot({ path: join(shots, "station-si.png"), fullPage: true });
  check("switched_to_si_every_value_and_input_is_in_metres",
    cab.depth === "ft" && si.depth === "m" && si.leg.startsWith("leg 1 (0..1.9 m)") && si.ocean === "m/s"
      && si.speed === "1.03" && si.now.startsWith("current 1.03 m/s towards 45.0°") && si.traces === 4, JSON.stringify(si));
}

const code = await exited;
check("the_demo_exits_cleanly", code === 0, `exit ${code}: ${stderr.slice(-400)}`);

if (frozen) {
  const margin = 300;
  const panel = readFileSync(join(recording, "bus.log"), "utf8")
    .split("\n")
    .map((line) => line.match(/^\((\d+)\.(\d+)\) panel (\S+)#(\S*)$/))
    .filter(Boolean)
    .map(([, s, us, id, data]) => ({ ms: Number(s) * 1000 + Number(us) / 1000, id, data }))
    .filter((f) => f.ms > frozen[0] + margin && f.ms < frozen[1] - margin);
  // The dial frames: the panel's messages that carry no status field (the bridge's heartbeat,
  // with its cycle counter, goes on counting in freeze).
  const map = JSON.parse(spawnSync(resolve(binary), ["map", "show", "hw-profiles/utnrs-cab.toml", "--json"],
    { cwd: repo, encoding: "utf8" }).stdout);
  const hexId = (m) => (m.id.Standard ?? m.id.Extended).toString(16).toUpperCase().padStart(3, "0");
  const statusIds = new Set(map.outputs.filter((o) => o.quantity.startsWith("status."))
    .map((o) => hexId(map.messages[map.signals[o.signal].message])));
  const dials = panel.filter((f) => !statusIds.has(f.id));
  const byId = new Map();
  for (const frame of dials) byId.set(frame.id, (byId.get(frame.id) || new Set()).add(frame.data));
  const moving = [...byId].filter(([, payloads]) => payloads.size > 1).map(([id]) => id);
  check("freeze_holds_every_dial_frame_on_the_panel_bus", dials.length > 50 && byId.size >= 3 && moving.length === 0,
    `${dials.length} frames of ${byId.size} dial messages, changing ids: ${moving.join(" ")}`);
}

// The recording's cycles.bin: its magic line, its JSON header, then rows of little-endian f64.
function recordedRows(dir) {
  const bytes = readFileSync(join(dir, "cycles.bin"));
  const firstLine = bytes.indexOf(10);
  const secondLine = bytes.indexOf(10, firstLine + 1);
  const header = JSON.parse(bytes.subarray(firstLine + 1, secondLine).toString("utf8"));
  const columns = header.layout.columns;
  const rows = new Map();
  const body = bytes.subarray(secondLine + 1);
  const view = new DataView(body.buffer, body.byteOffset, body.byteLength);
  const width = columns.length * 8;
  for (let offset = 0; offset + width <= body.byteLength; offset += width) {
    const row = columns.map((_, i) => view.getFloat64(offset + i * 8, true));
    rows.set(row[columns.indexOf("tick")], row);
  }
  return { columns, rows };
}

if (planned) {
  const { columns, rows } = recordedRows(recording);
  const [north, east] = [columns.indexOf("state.north_m"), columns.indexOf("state.east_m")];
  const { frame } = planned;
  const misses = [];
  planned.ticks.forEach((tick, i) => {
    const row = rows.get(tick);
    if (!row && tick === 0) return; // the rig before its first cycle, which no row records
    const [x, y] = planned.points[i];
    const expected = row && [200 + (row[east] - frame.east) * frame.scale, 200 - (row[north] - frame.north) * frame.scale];
    if (!expected || Math.abs(expected[0] - x) > 0.01 || Math.abs(expected[1] - y) > 0.01) misses.push(`${tick}: drawn ${x},${y}, recorded ${expected}`);
  });
  check("the_plan_views_track_is_the_recorded_positions", planned.ticks.length > 100 && misses.length === 0,
    `${planned.ticks.length} points, ${misses.length} off: ${misses.slice(0, 3).join("; ")}`);
}

const replay = spawnSync(resolve(binary), ["replay", recording], { cwd: repo, encoding: "utf8" });
check("the_session_with_station_commands_replays_bit_for_bit",
  replay.status === 0 && replay.stdout.includes("every cycle row identical"), replay.stdout + replay.stderr);
const commands = readFileSync(join(recording, "commands.log"), "utf8");
const trimPump = commands.split("\n").filter(Boolean).map((line) => JSON.parse(line))
  .find((c) => c.command === "set_failure" && c.index === 3);
check("the_lesson_plans_failure_comes_at_its_time_and_is_recorded",
  lessonStarted !== null && trimPump && trimPump.tick - lessonStarted >= 400 && trimPump.tick - lessonStarted <= 480,
  `started at cycle ${lessonStarted}, trim pump failed at ${trimPump?.tick}`);
check("the_station_commands_are_in_the_recording",
  commands.includes("freeze") && commands.includes("set_failure") && commands.includes("emergency_stop")
    && commands.includes("reset_emergency_stop"), commands);

await debrief();
rmSync(work, { recursive: true, force: true });
const failed = results.filter(([, ok]) => !ok).length;
console.log(`test result: ${failed ? "FAILED" : "ok"}. ${results.length - failed} passed; ${failed} failed`);
process.exit(failed ? 1 : 0);

// The debrief, on a second station whose folder holds the recording: the list's words, a
// scrub by the go-to field to a cycle mid-freeze and to one after the emergency stop (every
// gauge, axis and lamp the recorded row's, the lifecycle and fault the row's), the timeline's
// marks against commands.log, a click on the timeline, and play at 16×.
async function debrief() {
  const second = spawn(resolve(binary), ["demo", "--duration-s", "600", "--station", "127.0.0.1:0",
    "--station-token-file", join(work, "token"), "--station-recordings", work], { cwd: repo, stdio: ["ignore", "pipe", "pipe"] });
  let said = "";
  second.stderr.on("data", (chunk) => (said += chunk));
  second.stdout.on("data", () => {});
  const ended = new Promise((r) => second.on("exit", (code) => r(code)));
  try {
    const address = (await until("the second station", () => said.match(/instructor station: (http:\/\/\S+)/)?.[1])).replace(/\/\?token=.*$/, "");
    const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args: ["--no-sandbox", "--disable-gpu"] });
    const view = await browser.newPage({ viewport: { width: 1400, height: 1500 } });
    await view.goto(`${address}/debrief?token=${token}`);
    const option = await until("the recording listed", () => view.$eval("#recordings option", (o) => o.textContent).catch(() => null));
    check("the_debrief_lists_the_recording_by_date_profile_and_vehicle",
      /^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC · utnrs-cab\.toml · utnrs\.toml \(utnrs\) · 0:0[01]:\d\d\.\d$/.test(option), option);
    const { columns, rows } = recordedRows(recording);
    const ticks = [...rows.keys()];
    const first = ticks[0];
    const logged = readFileSync(join(recording, "commands.log"), "utf8").split("\n").filter(Boolean).map((l) => JSON.parse(l));
    const freeze = logged.find((c) => c.command === "freeze");
    const estop = logged.find((c) => c.command === "emergency_stop");
    const LIFECYCLES = ["starting", "ready", "armed", "fault", "parking"];
    const scrubbedTo = async (tick) => {
      await view.fill("#goto", String((tick - first) / 100));
      await view.press("#goto", "Enter");
      await until(`cycle ${tick} shown`, () => view.$eval("#clock", (e, wanted) => Number(e.dataset.tick) === wanted, tick));
      const shown = await view.evaluate(() => ({
        values: Object.fromEntries([...document.querySelectorAll("#gauges [data-quantity], #axes [data-quantity]")].map((e) => [e.dataset.quantity, Number(e.dataset.value)])),
        lamps: [...document.querySelectorAll("[data-lamp]")].map((l) => [l.dataset.lamp, l.classList.contains("on")]),
        lifecycle: document.getElementById("lifecycle").textContent,
        fault: document.getElementById("fault").hidden ? null : document.getElementById("fault").textContent,
      }));
      const row = rows.get(tick);
      const off = Object.entries(shown.values).filter(([q, v]) => {
        const c = columns.indexOf(`output.${q}`) >= 0 ? columns.indexOf(`output.${q}`) : columns.indexOf(`axis.${q}`);
        return !(c >= 0 && v === row[c]);
      });
      const lampsOff = shown.lamps.filter(([q, on]) => on !== (row[columns.indexOf(`lamp.${q}`)] !== 0));
      return { shown, off, lampsOff, lifecycleRow: LIFECYCLES[row[columns.indexOf("lifecycle")]] };
    };
    const frozenAt = await scrubbedTo(freeze.tick + 150);
    check("the_debrief_scrubbed_to_a_cycle_shows_that_cycles_recorded_values",
      Object.keys(frozenAt.shown.values).length >= 20 && frozenAt.off.length === 0 && frozenAt.lampsOff.length === 0
        && frozenAt.shown.lifecycle === frozenAt.lifecycleRow,
      JSON.stringify({ off: frozenAt.off.slice(0, 4), lamps: frozenAt.lampsOff, lifecycle: frozenAt.shown.lifecycle }));
    await view.screenshot({ path: join(shots, "station-debrief.png"), fullPage: true });
    const stopped = await scrubbedTo(estop.tick + 20);
    check("the_debrief_after_the_emergency_stop_shows_the_fault_as_recorded",
      stopped.off.length === 0 && stopped.shown.lifecycle === "fault" && stopped.lifecycleRow === "fault"
        && stopped.shown.fault === "FAULT 20: emergency stop", JSON.stringify(stopped.shown.fault));
    const marks = await view.$$eval("#timeline line.mark.command", (lines) => lines.map((l) => l.textContent));
    const listed = await view.$$eval("#marks tr.command", (trs) => trs.map((tr) => tr.textContent));
    const instructor = logged.filter((c) => c.command !== "set_nearest_contact" && c.command !== "clear_contacts");
    check("the_debrief_marks_each_instructor_command_on_its_timeline",
      marks.length === instructor.length && listed.some((t) => t.includes("EMERGENCY STOP")) && listed.some((t) => t.includes("fail trim pump")),
      `${marks.length} marks for ${instructor.length} commands: ${listed.join(" | ")}`);
    const box = await view.$eval("#timeline", (e) => { const b = e.getBoundingClientRect(); return [b.left, b.top, b.width, b.height]; });
    await view.mouse.click(box[0] + box[2] / 2, box[1] + box[3] / 2);
    const last = ticks[ticks.length - 1];
    const middle = await until("a click on the timeline", () => view.$eval("#clock", (e) => Number(e.dataset.tick)).then((t) => (Number.isFinite(t) ? t : null)));
    check("a_click_on_the_timeline_goes_to_its_time", Math.abs(middle - (first + last) / 2) < (last - first) * 0.02, `${middle} of ${first}..${last}`);
    await view.selectOption("#speed", "16");
    const before = await view.$eval("#clock", (e) => Number(e.dataset.tick));
    const started = Date.now();
    await view.click("#play");
    await new Promise((r) => setTimeout(r, 1000));
    const after = await view.$eval("#clock", (e) => Number(e.dataset.tick));
    const rateSeen = (after - before) / ((Date.now() - started) / 1000) / 100;
    check("the_debrief_plays_at_16x", after > before && rateSeen > 10 && rateSeen < 20, `${before} → ${after}: ${rateSeen.toFixed(1)}×`);
    await browser.close();
  } catch (error) {
    check("the_debrief", false, String(error));
  } finally {
    second.kill("SIGINT");
    await ended;
  }
}
