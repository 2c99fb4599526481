// The instructor station's page: builds its gauges from GET /api/channels (ranges, units,
// markings), follows the rig over the /api/live WebSocket, and sends every command through
// POST /api/command (the emergency stop through POST /api/estop, as an external button's).
// It keeps no state of the rig's own: what it shows is the last snapshot (and, in pictures.js,
// the last minutes).
"use strict";

// A view older than this, or a rig whose cycle has not moved for this long, greys every value.
const STALE_MS = 1000;
// The inputs that take a value in the page's units (their defaults in the page are SI).
const INPUT_UNITS = [["current-speed", "m/s"], ["turbulence-intensity", "m/s"], ["place-north", "m"], ["place-east", "m"], ["place-depth", "m"], ["place-speed", "m/s"]];
let channels = null;
let last = null;
let heard = { at: 0, tick: -1, movedAt: 0 };

// Builds every widget from the channels in the page's units (again when the units change).
function build(c) {
  channels = c;
  $("failures").replaceChildren();
  buildWidgets(c);
  c.failures.forEach((name, index) => {
    const button = document.createElement("button");
    button.textContent = `fail ${name.replaceAll("_", " ")}`;
    button.dataset.failure = index;
    button.id = `fail-${name}`;
    button.onclick = () => post("/api/command", { command: button.classList.contains("active") ? "clear_failure" : "set_failure", index });
    $("failures").appendChild(button);
  });
  const rov = c.vehicle_kind === "sub300" || c.vehicle_kind === "bluerov2";
  if (rov) {
    $("normal").textContent = "Run";
    $("freeze").textContent = "Hold";
    $("zero").textContent = "Initial condition";
  }
  for (const id of ["arm", "disarm"]) {
    $(id).disabled = !c.station_may_arm;
    $(id).title = c.station_may_arm ? "" : "this rig's profile does not let the station arm";
  }
  document.querySelectorAll("[data-unit]").forEach((span) => (span.textContent = shown(0, span.dataset.unit)[1]));
  if (last) show(last);
}

// Switches the page's units, the inputs converted with them.
function switchUnits(system) {
  const si = INPUT_UNITS.map(([id, unit]) => Number($(id).value) / factorOf(unit));
  units = system;
  localStorage.setItem(`hilbridge.units.${channels.profile}`, system);
  INPUT_UNITS.forEach(([id, unit], i) => ($(id).value = Number((si[i] * factorOf(unit)).toFixed(2))));
  build(channels);
}

// The mode in the profile's words (its status.mode value table), else the bridge's.
function modeName(mode) {
  const dial = channels.outputs.find((d) => d.quantity === "status.mode");
  const number = { normal: 0, freeze: 1, zero: 2 }[mode];
  return dial?.values.find((v) => v.value === number)?.name ?? mode;
}

/** The models the channel map stands in the pilot's scene, each with its place and size. */
async function showSceneModels() {
  const response = await fetch(withToken("/api/scene"));
  if (!response.ok) return;
  const { models } = await response.json();
  const triangles = (model) => model.parts.reduce((sum, part) => sum + part.indices.length / 3, 0);
  const placed = (m) => `${m.name} (${triangles(m)} triangles) at ${m.position_ned_m.map((x) => x.toFixed(0)).join(" / ")} m N/E/D`;
  $("scene-models").textContent = models.length ? `in the scene: ${models.map(placed).join("; ")}` : "no models in the scene";
}

/** The CIGI host's word on its image generator, for the Pilot's view section. */
function imageGenerator(ig) {
  if (!ig) return "no image generator (run with --cigi to drive one)";
  const heard = ig.last_start
    ? `IG frame ${ig.last_start.ig_frame}, ${ig.lag_frames ?? 0} host frames behind, mode ${ig.last_start.mode.replace("_", " ")}`
    : "no start of frame heard yet";
  const junk = ig.not_understood ? `, ${ig.not_understood} datagrams not understood` : "";
  return `image generator: ${ig.frames_sent} frames sent, ${heard}${junk}`;
}

function show(live) {
  last = live;
  const now = Date.now();
  heard = { at: now, tick: live.tick, movedAt: live.tick !== heard.tick ? now : heard.movedAt };
  $("lifecycle").textContent = live.lifecycle;
  $("lifecycle").className = `badge ${live.lifecycle}`;
  $("mode").textContent = `mode ${modeName(live.mode)}${live.instructor_mode ? " (instructor)" : ""}`;
  $("ready").classList.toggle("on", live.ready_simulate);
  $("recording").hidden = !live.recording;
  $("fault").hidden = !live.fault;
  const recover = live.emergency_stop ? "reset the emergency stop, then re-arm" : "re-arm to recover";
  $("fault").textContent = live.fault ? `FAULT ${live.error_code}: ${live.fault} — ${recover}` : "";
  $("estop-latched").hidden = !live.emergency_stop;
  $("estop").classList.toggle("latched", live.emergency_stop);
  for (const box of $("gauges").children) box.update(live.outputs[box.index]);
  document.querySelectorAll("[data-lamp]").forEach((lamp, i) => lamp.classList.toggle("on", live.lamps[i]));
  [...$("axes").children].forEach((row, i) => row.update(live.axes[i]));
  for (const id of ["normal", "freeze", "zero"]) $(id).classList.toggle("active", live.instructor_mode === id);
  const still = live.mode === "freeze" || !live.ready_simulate;
  $("reposition").disabled = !still;
  $("reposition").title = still ? "" : "freeze first: a vehicle is repositioned only while it does not move";
  document.querySelectorAll("[data-failure]").forEach((b) => b.classList.toggle("active", live.failures.includes(Number(b.dataset.failure))));
  const speed = (m_s) => shown(m_s, "m/s").map((v, i) => (i ? v : format(v))).join(" ");
  const current = live.current ? `current ${speed(live.current.speed_m_s)} towards ${format(live.current.towards_deg)}°` : "no instructor current";
  const turbulence = live.turbulence ? `, turbulence σ ${speed(live.turbulence[0])} over ${live.turbulence[1]} s` : "";
  $("ocean-now").textContent = current + turbulence;
  $("ig-now").textContent = imageGenerator(live.image_generator);
  const rows = [
    ["cycle time p99 / max", `${live.cycle_p99_us} / ${live.cycle_max_us} µs`],
    ["overruns · faults", `${live.overruns} · ${live.faults}`],
    ["commands applied · refused", `${live.commands[0]} · ${live.commands[1]}`],
    ["simulated time", `${format(live.time_s)} s (cycle ${live.tick})`],
    ...live.buses.map((b, i) => [`bus ${channels.buses[i]} (${b.state})`, `rx ${b.rx} · tx ${b.tx} · errors ${b.errors} · dropped ${b.dropped}`]),
  ];
  if (live.missing.length) rows.push(["waiting for", live.missing.join(", ")]);
  $("health").innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("");
  exercise(live.exercise);
  lesson(live.lesson);
  pictures(live);
  greyWhenStale();
}

// Greys every value when no view has come for STALE_MS, or the rig's cycle has stood still
// that long (a view can keep coming from a rig that no longer runs).
function greyWhenStale() {
  const now = Date.now();
  const stale = !last || now - heard.at > STALE_MS || now - heard.movedAt > STALE_MS;
  document.body.classList.toggle("stale", stale);
  $("stale").hidden = !stale || !last;
  if (stale && last) $("stale").textContent = `NO DATA for ${((now - Math.min(heard.at, heard.movedAt)) / 1000).toFixed(0)} s`;
}

// The lesson plan running: each step in words, those that came greyed with their time, the
// next one lit, and the last message that came shown above them.
function lesson(view) {
  $("lesson-start").disabled = Boolean(view && view.next !== null);
  $("lesson-stop").disabled = !view;
  if (!view) {
    $("lesson-now").textContent = "no plan running";
    $("lesson-steps").replaceChildren();
    return;
  }
  const said = view.steps.filter((s) => s.came_s !== null && s.message).pop();
  const state = view.next === null ? "finished" : `step ${view.next + 1} of ${view.steps.length} next`;
  $("lesson-now").textContent = `${view.name}: ${format(view.elapsed_s)} s in, ${state}${said ? ` — ${said.message}` : ""}`;
  const items = $("lesson-steps").children;
  if (items.length !== view.steps.length) {
    $("lesson-steps").replaceChildren(...view.steps.map(() => document.createElement("li")));
  }
  view.steps.forEach((step, i) => {
    const item = items[i];
    item.className = step.came_s !== null ? "came" : i === view.next ? "next" : "";
    item.textContent = step.came_s !== null ? `${step.text} (came at ${format(step.came_s)} s)` : step.text;
  });
}

async function loadLessons() {
  const response = await fetch(withToken("/api/lessons"));
  const plans = response.ok ? await response.json() : [];
  $("lesson-plans").replaceChildren(...plans.map((plan) => {
    const option = document.createElement("option");
    option.value = plan.file;
    option.textContent = plan.error ? `${plan.name} (cannot run here)` : `${plan.name} (${plan.steps} steps)`;
    option.title = plan.error || plan.description;
    option.disabled = Boolean(plan.error);
    return option;
  }));
  $("lesson-section").hidden = plans.length === 0;
}

const FORCES = ["other", "friendly", "opposing", "neutral"];

function exercise(board) {
  $("exercise-section").hidden = !board;
  if (!board) return;
  const s = board.stats;
  const own = board.own ? `own ${board.own.latitude_deg.toFixed(6)}°, ${board.own.longitude_deg.toFixed(6)}°` : "own position not yet known";
  $("exercise-own").textContent = `${own} · sent ${s.sent} (errors ${s.send_errors}) · heard ${s.reports} reports, ${s.malformed} not DIS`;
  const [metres, speeds] = [shown(0, "m")[1], shown(0, "m/s")[1]];
  const [distance, speed] = [(m) => format(shown(m, "m")[0]), (m_s) => format(shown(m_s, "m/s")[0])];
  const head = `<tr><th>entity</th><th>marking</th><th>type</th><th>force</th><th>range ${metres}</th><th>bearing°</th><th>depth ${metres}</th><th>heading°</th><th>speed ${speeds}</th><th>age s</th></tr>`;
  const text = (value) => String(value).replace(/[&<>"]/g, (c) => `&#${c.charCodeAt(0)};`);
  const rows = board.contacts.map((c) =>
    `<tr data-entity="${text(c.id)}"><td>${text(c.id)}</td><td>${text(c.marking)}</td><td>${text(c.entity_type)}</td><td>${FORCES[c.force] ?? c.force}</td>` +
    `<td>${distance(c.range_m)}</td><td>${format(c.bearing_deg)}</td><td>${distance(c.ned_m[2])}</td><td>${format(c.heading_deg)}</td>` +
    `<td>${speed(c.speed_m_s)}</td><td>${c.age_s.toFixed(1)}${c.frozen ? " (frozen)" : ""}</td></tr>`);
  $("exercise").innerHTML = head + (rows.length ? rows.join("") : `<tr><td colspan="10">no other entity heard</td></tr>`);
}

function connect() {
  const socket = new WebSocket(withToken(`ws://${location.host}/api/live`));
  socket.onmessage = (event) => show(JSON.parse(event.data));
  socket.onclose = () => {
    $("lifecycle").textContent = "disconnected";
    greyWhenStale();
    setTimeout(connect, 1000);
  };
}

function wire() {
  wireEmergencyStop();
  $("debrief-link").href = withToken("/debrief");
  $("estop-reset").onclick = () => {
    if (confirm($("estop-reset").dataset.confirm)) post("/api/command", { command: "reset_emergency_stop" });
  };
  document.querySelectorAll("[data-command]").forEach((button) => {
    button.onclick = () => post("/api/command", { command: button.dataset.command });
  });
  for (const id of ["arm", "disarm"]) {
    $(id).onclick = () => {
      if (confirm($(id).dataset.confirm)) post("/api/command", { command: id });
    };
  }
  const metresPerSecond = (id) => Number($(id).value) / factorOf("m/s");
  const showPilot = () => {
    const view = $("pilot-view").value;
    $("pilot-thumbnail").src = withToken(`/pilot?overlay=off&fps=10&view=${view}`);
    $("pilot-open").href = withToken(`/pilot?view=${view}`);
  };
  $("pilot-view").onchange = showPilot;
  showPilot();
  showSceneModels();
  $("set-visibility").onclick = () => post("/api/command", { command: "set_visibility", visibility_m: Number($("visibility").value) });
  $("infinite-visibility").onclick = () => post("/api/command", { command: "set_visibility" });
  $("set-field-of-view").onclick = () =>
    post("/api/command", { command: "set_field_of_view", field_of_view_deg: Number($("field-of-view").value) });
  $("set-current").onclick = () =>
    post("/api/command", { command: "set_current", speed_m_s: metresPerSecond("current-speed"), towards_deg: Number($("current-towards").value) });
  $("set-turbulence").onclick = () =>
    post("/api/command", {
      command: "set_turbulence",
      intensity_m_s: metresPerSecond("turbulence-intensity"),
      time_scale_s: Number($("turbulence-time").value),
      seed: Number($("turbulence-seed").value),
    });
  $("units").onchange = () => switchUnits($("units").value);
  wirePictures();
  setInterval(greyWhenStale, 250);
  const metres = (id) => Number($(id).value) / factorOf("m");
  $("reposition").onclick = () =>
    post("/api/command", {
      command: "reposition",
      north_m: metres("place-north"),
      east_m: metres("place-east"),
      depth_m: metres("place-depth"),
      heading_deg: Number($("place-heading").value),
      speed_m_s: Number($("place-speed").value) / factorOf("m/s"),
    });
  // The form filled from a place: the vehicle's now, or its profile's start.
  const placeFrom = (p) => {
    [["place-north", p.north_m], ["place-east", p.east_m], ["place-depth", p.depth_m]].forEach(([id, m]) => ($(id).value = (m * factorOf("m")).toFixed(1)));
    $("place-heading").value = p.heading_deg.toFixed(0);
    $("place-speed").value = Math.max(0, p.speed_m_s * factorOf("m/s")).toFixed(2);
  };
  $("place-here").onclick = () => last && placeFrom(last.position);
  $("place-start").onclick = () => placeFrom(channels.start);
  $("lesson-start").onclick = () => post("/api/lesson", { action: "start", file: $("lesson-plans").value });
  $("lesson-stop").onclick = () => post("/api/lesson", { action: "stop" });
  $("record-start").onclick = () => post("/api/recording", { action: "start" });
  $("record-stop").onclick = () => post("/api/recording", { action: "stop" });
}

async function start() {
  wire();
  const response = await fetch(withToken("/api/channels"));
  if (!response.ok) {
    say(`the station refused: ${(await response.json().catch(() => ({}))).error || response.status}`);
    $("lifecycle").textContent = "refused";
    return;
  }
  const c = await response.json();
  units = localStorage.getItem(`hilbridge.units.${c.profile}`) || profileUnits(c);
  $("units").value = units;
  INPUT_UNITS.forEach(([id, unit]) => ($(id).value = Number((Number($(id).value) * factorOf(unit)).toFixed(2))));
  build(c);
  await Promise.all([loadHistory(), loadLessons()]);
  connect();
}

// Both scripts have run by then (pictures.js after this one).
document.addEventListener("DOMContentLoaded", start);
