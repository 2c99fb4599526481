// The debrief page: plays one of the station's recordings back from its files, never by
// re-running the rig. GET /api/recordings lists them; GET /api/recordings/NAME gives one's
// channels (named as the live station names them), where each value lies in a row, the
// instructor's commands and the lifecycle's and mode's changes for the timeline. The rows come
// in pieces (GET /api/recordings/NAME/rows) of a minute at 10 Hz, a few kept around the
// playhead and the rest forgotten, so a recording of hours plays in the memory of minutes; a
// stopped playhead shows the exact cycle it is at, read alone.
"use strict";

// The pieces' rate, samples a second, and length, s; how many are kept at once.
const SAMPLES_HZ = 10;
const PIECE_S = 60;
const KEEP_PIECES = 16;
const FRAME_MS = 50;
const LIFECYCLES = ["starting", "ready", "armed", "fault", "parking"];
const MODES = ["normal", "freeze", "zero"];
const BUS_STATES = ["active", "passive", "bus_off", "down"];
const LITTLE_ENDIAN = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;
// What pictures.js reads: the channels, and the moment shown (its current).
let channels = null;
let last = null;
let summary = null;
let pieces = new Map();
let playTick = 0;
let playing = false;
let exact = null;
let asked = 0;

const rate = () => summary.entry.rate_hz;
const stride = () => Math.max(1, Math.round(rate() / SAMPLES_HZ));
const pieceTicks = () => PIECE_S * rate();
const pieceOf = (tick) => Math.floor((tick - summary.first_tick) / pieceTicks());
const intoRecording = (tick) => (tick - summary.first_tick) / rate();

// Seconds as h:mm:ss.s.
function clock(s) {
  const sign = s < 0 ? "−" : "";
  const whole = Math.abs(s);
  const [h, m, sec] = [Math.floor(whole / 3600), Math.floor((whole % 3600) / 60), whole % 60];
  return `${sign}${h}:${String(m).padStart(2, "0")}:${sec.toFixed(1).padStart(4, "0")}`;
}

// A response's bytes as f64s.
async function values(response) {
  const bytes = await response.arrayBuffer();
  if (LITTLE_ENDIAN) return new Float64Array(bytes);
  const view = new DataView(bytes);
  return Float64Array.from({ length: bytes.byteLength / 8 }, (_, i) => view.getFloat64(8 * i, true));
}

async function loadList() {
  const response = await fetch(withToken("/api/recordings"));
  const list = response.ok ? await response.json() : [];
  $("recordings").replaceChildren(...list.map((entry) => {
    const option = document.createElement("option");
    option.value = entry.name;
    const date = entry.started ? entry.started.replace("T", " ").replace("Z", " UTC") : entry.name;
    const kind = entry.vehicle_kind ? ` (${entry.vehicle_kind})` : "";
    const length = entry.error ? "cannot be played" : clock(entry.duration_s);
    option.textContent = `${date} · ${entry.profile} · ${entry.vehicle}${kind} · ${length}${entry.recording_now ? " · recording now" : ""}`;
    option.title = entry.error || entry.name;
    option.disabled = Boolean(entry.error);
    return option;
  }));
  if (!list.length) {
    say("no recordings in the station's folder yet: start one on the live station");
    return;
  }
  const named = new URLSearchParams(location.search).get("recording");
  const first = list.find((e) => !e.error);
  const name = list.some((e) => e.name === named) ? named : first?.name;
  if (name) {
    $("recordings").value = name;
    await openRecording(name);
  }
}

async function openRecording(name) {
  pause();
  pieces = new Map();
  exact = null;
  const response = await fetch(withToken(`/api/recordings/${encodeURIComponent(name)}`));
  if (!response.ok) {
    say(`cannot play ${name}: ${(await response.json().catch(() => ({}))).error || response.status}`);
    return;
  }
  summary = await response.json();
  channels = summary.channels;
  units = localStorage.getItem(`hilbridge.units.${channels.profile}`) || profileUnits(channels);
  $("units").value = units;
  build();
  const params = new URLSearchParams(location.search);
  const tick = Number(params.get("tick"));
  say(`${name}: ${summary.entry.cycles} cycles, ${summary.commands.length} instructor commands`);
  seek(params.has("tick") && Number.isFinite(tick) ? tick : summary.first_tick);
}

// Every widget from the recording's channels, in the page's units.
function build() {
  buildWidgets(channels);
  timeline();
  markList();
}

// The whole dive's depth, the marks and the playhead, x by cycle.
function timeline() {
  const svg = $("timeline");
  svg.replaceChildren();
  const { first_tick: first, last_tick: end } = summary;
  const x = (tick) => (1000 * (tick - first)) / Math.max(1, end - first);
  const depths = summary.overview.depth_m;
  const [low, high] = depths.length ? [Math.min(...depths), Math.max(...depths)] : [0, 1];
  const y = (d) => 20 + (70 * (d - low)) / Math.max(1e-6, high - low);
  const points = summary.overview.tick.map((tick, i) => `${x(tick).toFixed(1)},${y(depths[i]).toFixed(1)}`).join(" ");
  element("polyline", { points, fill: "none", stroke: "#36c46f", "stroke-width": 1.5, "vector-effect": "non-scaling-stroke" }, svg);
  for (const mark of everyMark()) {
    const line = element("line", { x1: x(mark.tick), y1: mark.kind === "command" ? 0 : 8, x2: x(mark.tick), y2: 100, stroke: mark.colour,
      "stroke-width": 2, "vector-effect": "non-scaling-stroke", class: `mark ${mark.kind}` }, svg);
    element("title", {}, line).textContent = `${clock(intoRecording(mark.tick))} ${mark.text}`;
  }
  element("line", { id: "playhead", x1: 0, y1: 0, x2: 0, y2: 100, stroke: "#f5f5f5", "stroke-width": 2, "vector-effect": "non-scaling-stroke" }, svg);
}

// The commands and the changes in one list, by cycle, each with its colour.
function everyMark() {
  const commands = summary.commands.map((command) => ({ tick: command.tick, kind: "command", text: commandText(command), colour: "#ffd000" }));
  const changes = summary.marks.map((mark) => {
    const colour = mark.text.startsWith("fault") ? "#ff4d4d" : mark.text === "armed" ? "#36c46f" : "#4da6ff";
    return { ...mark, colour };
  });
  return [...commands, ...changes].sort((a, b) => a.tick - b.tick);
}

function markList() {
  const text = (value) => String(value).replace(/[&<>"]/g, (c) => `&#${c.charCodeAt(0)};`);
  const rows = everyMark().map((m) =>
    `<tr data-tick="${m.tick}" class="${m.kind}"><td>${clock(intoRecording(m.tick))}</td><td style="color:${m.colour}">${m.kind}</td><td>${text(m.text)}</td></tr>`);
  const left = summary.marks_left_off ? `<tr><td colspan="3">${summary.marks_left_off} more changes not listed</td></tr>` : "";
  $("marks").innerHTML = rows.join("") + left;
  $("marks").querySelectorAll("tr[data-tick]").forEach((row) => (row.onclick = () => {
    pause();
    seek(Number(row.dataset.tick));
  }));
}

function modeName(value) {
  const dial = channels.outputs.find((d) => d.quantity === "status.mode");
  return dial?.values.find((v) => v.value === value)?.name ?? MODES[value] ?? String(value);
}

const failureName = (index) => (channels.failures[index] ?? `failure ${index}`).replaceAll("_", " ");

// A command in words, in the page's units.
function commandText(command) {
  const speed = (m_s) => shown(m_s, "m/s").map((v, i) => (i ? v : format(v))).join(" ");
  const metres = (m) => shown(m, "m").map((v, i) => (i ? v : format(v))).join(" ");
  switch (command.command) {
    case "emergency_stop": return "EMERGENCY STOP";
    case "reset_emergency_stop": return "emergency stop reset";
    case "normal": case "freeze": case "zero": return `instructor holds mode ${modeName(MODES.indexOf(command.command))}`;
    case "console_mode": return "mode given back to the console";
    case "set_current": return `current ${speed(command.speed_m_s)} towards ${format(command.towards_deg)}°`;
    case "clear_current": return "current cleared";
    case "set_turbulence": return `turbulence σ ${speed(command.intensity_m_s)} over ${command.time_scale_s} s`;
    case "clear_turbulence": return "turbulence calmed";
    case "reposition": return `reposition to ${metres(command.north_m)} N, ${metres(command.east_m)} E, ${metres(command.depth_m)} deep, heading ${format(command.heading_deg)}°${command.speed_m_s ? ` at ${speed(command.speed_m_s)}` : ""}`;
    case "set_failure": return `fail ${failureName(command.index)}`;
    case "clear_failure": return `clear ${failureName(command.index)}`;
    default: return command.command.replaceAll("_", " ");
  }
}

// What the instructor had set by cycle `tick`: the commands before it, folded.
function instructorAt(tick) {
  const state = { mode: null, current: null, turbulence: null, failures: new Set(), estop: false, given: 0 };
  for (const command of summary.commands) {
    if (command.tick > tick) break;
    state.given += 1;
    switch (command.command) {
      case "normal": case "freeze": case "zero": state.mode = command.command; break;
      case "console_mode": state.mode = null; break;
      case "set_current": state.current = { speed_m_s: command.speed_m_s, towards_deg: command.towards_deg }; break;
      case "clear_current": state.current = null; break;
      case "set_turbulence": state.turbulence = command; break;
      case "clear_turbulence": state.turbulence = null; break;
      case "set_failure": state.failures.add(command.index); break;
      case "clear_failure": state.failures.delete(command.index); break;
      case "emergency_stop": state.estop = true; break;
      case "reset_emergency_stop": state.estop = false; break;
    }
  }
  return state;
}

// The piece holding `index`, asked for once.
async function load(index) {
  const opened = summary;
  pieces.set(index, { samples: null });
  const from = summary.first_tick + index * pieceTicks();
  const count = Math.ceil(pieceTicks() / stride());
  const response = await fetch(withToken(`/api/recordings/${encodeURIComponent(summary.entry.name)}/rows?from_tick=${from}&count=${count}&every=${stride()}`));
  if (!response.ok || summary !== opened) {
    if (summary === opened) pieces.delete(index);
    return;
  }
  const data = await values(response);
  if (summary !== opened) return;
  const c = summary.columns;
  const samples = [];
  for (let i = 0; (i + 1) * c.width <= data.length; i += 1) {
    const row = data.subarray(i * c.width, (i + 1) * c.width);
    if (row[c.tick] >= from + pieceTicks()) break;
    samples.push({ tick: row[c.tick], t: row[c.tick] / rate(), n: row[c.north], e: row[c.east], d: row[c.down],
      h: (((row[c.yaw] * 180) / Math.PI) % 360 + 360) % 360, r: c.readings.map((k) => row[k]), row });
  }
  pieces.set(index, { samples });
  if (!playing) render();
}

// Asks for the pieces the window and the next seconds of play need, and forgets the farthest
// beyond KEEP_PIECES.
function fetchPieces() {
  const windowTicks = Number($("chart-window").value) * rate();
  const ahead = (playing ? Number($("speed").value) * 10 : 0) * rate();
  const [from, to] = [pieceOf(Math.max(summary.first_tick, playTick - windowTicks)), pieceOf(Math.min(summary.last_tick, playTick + ahead))];
  for (let index = from; index <= to; index += 1) if (!pieces.has(index)) load(index);
  const near = pieceOf(playTick);
  const far = [...pieces.keys()].filter((k) => k < from || k > to).sort((a, b) => Math.abs(b - near) - Math.abs(a - near));
  while (pieces.size > KEEP_PIECES && far.length) pieces.delete(far.shift());
}

// The samples of the loaded pieces up to the playhead, over the chart's window.
function windowSamples() {
  const windowTicks = Number($("chart-window").value) * rate();
  const samples = [];
  for (let index = pieceOf(playTick - windowTicks); index <= pieceOf(playTick); index += 1) {
    for (const s of pieces.get(index)?.samples ?? []) if (s.tick <= playTick && s.tick >= playTick - windowTicks) samples.push(s);
  }
  return samples;
}

function show(row) {
  const c = summary.columns;
  for (const box of $("gauges").children) box.update(row[c.outputs[box.index]]);
  document.querySelectorAll("[data-lamp]").forEach((lamp, i) => lamp.classList.toggle("on", row[c.lamps[i]] !== 0));
  [...$("axes").children].forEach((axis, i) => axis.update(row[c.axes[i]]));
  const lifecycle = LIFECYCLES[row[c.lifecycle]] ?? "unknown";
  $("lifecycle").textContent = lifecycle;
  $("lifecycle").className = `badge ${lifecycle}`;
  const instructor = instructorAt(row[c.tick]);
  $("mode").textContent = `mode ${modeName(row[c.mode])}${instructor.mode ? " (instructor)" : ""}`;
  const code = row[c.error_code];
  const named = summary.error_codes.find((e) => e.value === code)?.name ?? "unknown";
  $("fault").hidden = lifecycle !== "fault";
  $("fault").textContent = lifecycle === "fault" ? `FAULT ${code}: ${named}` : "";
  const speed = (m_s) => shown(m_s, "m/s").map((v, i) => (i ? v : format(v))).join(" ");
  const settings = [
    ["mode held", instructor.mode ? modeName(MODES.indexOf(instructor.mode)) : "the console's"],
    ["current", instructor.current ? `${speed(instructor.current.speed_m_s)} towards ${format(instructor.current.towards_deg)}°` : "none set"],
    ["turbulence", instructor.turbulence ? `σ ${speed(instructor.turbulence.intensity_m_s)} over ${instructor.turbulence.time_scale_s} s` : "calm"],
    ["failures", instructor.failures.size ? [...instructor.failures].map(failureName).join(", ") : "none"],
    ["emergency stop", instructor.estop ? "latched" : "not latched"],
    ["commands so far", `${instructor.given} of ${summary.commands.length}`],
  ];
  $("instructor").innerHTML = settings.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("");
  $("instructor").dataset.failures = [...instructor.failures].join(" ");
  $("health").innerHTML = c.buses.map((k, i) => `<tr><td>bus ${channels.buses[i]}</td><td>${BUS_STATES[row[k]] ?? row[k]}</td></tr>`).join("");
  last = { current: instructor.current, exercise: null };
  $("clock").dataset.tick = String(row[c.tick]);
}

// The nearest sample at or before the playhead among the loaded pieces.
function sampleAt(tick) {
  for (let index = pieceOf(tick); index >= pieceOf(tick) - 1; index -= 1) {
    const samples = pieces.get(index)?.samples ?? [];
    for (let i = samples.length - 1; i >= 0; i -= 1) if (samples[i].tick <= tick) return samples[i];
  }
  return null;
}

function render() {
  if (!summary) return;
  fetchPieces();
  const row = exact && exact[summary.columns.tick] === Math.round(playTick) ? exact : sampleAt(playTick)?.row;
  if (row) show(row);
  track.length = 0;
  track.push(...windowSamples());
  playhead = playTick / rate();
  draw();
  const { first_tick: first, last_tick: end } = summary;
  const x = (1000 * (playTick - first)) / Math.max(1, end - first);
  $("playhead").setAttribute("x1", x);
  $("playhead").setAttribute("x2", x);
  $("clock").textContent = `${clock(intoRecording(playTick))} of ${clock(intoRecording(end))} · cycle ${Math.round(playTick)}${playing ? ` · playing ${$("speed").value}×` : ""}`;
  if (document.activeElement !== $("goto")) $("goto").value = intoRecording(playTick).toFixed(2);
}

// The playhead to `tick`; stopped there, the exact cycle is read.
function seek(tick) {
  if (!summary) return;
  playTick = Math.min(summary.last_tick, Math.max(summary.first_tick, tick));
  render();
  if (!playing) readExact();
}

async function readExact() {
  const tick = Math.round(playTick);
  const mine = (asked += 1);
  const response = await fetch(withToken(`/api/recordings/${encodeURIComponent(summary.entry.name)}/rows?from_tick=${tick}&count=1`));
  if (!response.ok || mine !== asked || playing) return;
  const row = await values(response);
  if (row.length !== summary.columns.width || mine !== asked || playing) return;
  playTick = row[summary.columns.tick];
  exact = row;
  render();
}

function play() {
  if (!summary) return;
  if (playTick >= summary.last_tick) playTick = summary.first_tick;
  playing = true;
  exact = null;
  $("play").textContent = "Pause";
  $("play").classList.add("active");
}

function pause() {
  if (!playing) return;
  playing = false;
  $("play").textContent = "Play";
  $("play").classList.remove("active");
  if (summary) seek(playTick);
}

function wire() {
  wireEmergencyStop();
  $("live-link").href = withToken("/");
  $("recordings").onchange = () => openRecording($("recordings").value);
  $("play").onclick = () => (playing ? pause() : play());
  const jump = (ticks) => () => seek(Math.round(playTick) + ticks);
  $("back").onclick = () => summary && seek(playTick - 10 * rate());
  $("forward").onclick = () => summary && seek(playTick + 10 * rate());
  $("step-back").onclick = jump(-1);
  $("step-forward").onclick = jump(1);
  $("goto").onchange = () => {
    if (!summary) return;
    pause();
    seek(summary.first_tick + Number($("goto").value) * rate());
  };
  $("units").onchange = () => {
    units = $("units").value;
    localStorage.setItem(`hilbridge.units.${channels.profile}`, units);
    build();
    render();
  };
  wirePictures();
  $("chart-pause").hidden = true;
  $("chart-window").onchange = render;
  $("chart-channels").onchange = render;
  const line = $("timeline");
  const toTick = (event) => {
    const box = line.getBoundingClientRect();
    return summary.first_tick + ((event.clientX - box.left) / box.width) * (summary.last_tick - summary.first_tick);
  };
  line.onpointerdown = (event) => {
    if (!summary) return;
    pause();
    line.setPointerCapture(event.pointerId);
    seek(toTick(event));
  };
  line.onpointermove = (event) => {
    if (summary && line.hasPointerCapture(event.pointerId)) seek(toTick(event));
  };
  let before = performance.now();
  setInterval(() => {
    const now = performance.now();
    if (playing && summary) {
      playTick = Math.min(summary.last_tick, playTick + ((now - before) / 1000) * Number($("speed").value) * rate());
      render();
      if (playTick >= summary.last_tick) pause();
    }
    before = now;
  }, FRAME_MS);
}

document.addEventListener("DOMContentLoaded", () => {
  wire();
  loadList();
});
