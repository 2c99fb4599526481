// The instructor station's pictures of the vehicle's last minutes: GET /api/history at the
// page's load, then each live view, drawn as a strip chart (pausable, a cursor reading the
// values of its moment), a north-up plan view (the track, the heading, the current, the DIS
// contacts) and a depth-time profile, all over the window chosen for the strip chart. The
// debrief draws the same pictures from a recording, its window ending at its playhead.
"use strict";

const KEEP_S = 600;
const MAX_POINTS = 800;
const CHART_COLOURS = ["#ffb020", "#36c46f", "#4da6ff", "#ff4d4d", "#c77dff", "#00d1c1", "#f5f5f5", "#ff8fab"];
const track = [];
let pausedAt = null;
let cursorAt = null;
// The debrief's playhead, simulated s (null on the live page): the window ends there.
let playhead = null;

// The station's history, oldest first, as the track's first samples.
async function loadHistory() {
  const response = await fetch(withToken("/api/history"));
  if (!response.ok) return;
  const h = await response.json();
  h.tick.forEach((tick, i) =>
    remember({ tick, t: h.time_s[i], n: h.north_m[i], e: h.east_m[i], d: h.depth_m[i], h: h.heading_deg[i], r: h.readings[i] }));
}

// Keeps a sample: once a cycle, a rig started again forgets the rest, KEEP_S at most.
function remember(sample) {
  const newest = track[track.length - 1];
  if (newest && newest.tick === sample.tick) return;
  if (newest && newest.tick > sample.tick) track.length = 0;
  track.push(sample);
  while (track[0].t < sample.t - KEEP_S) track.shift();
}

function pictures(live) {
  const p = live.position;
  remember({ tick: live.tick, t: live.time_s, n: p.north_m, e: p.east_m, d: p.depth_m, h: p.heading_deg, r: live.readings });
  if (pausedAt === null) draw();
}

// The window shown: its seconds, its end (now, or where the chart was paused) and its samples.
function shownWindow() {
  const seconds = Number($("chart-window").value);
  const end = playhead ?? pausedAt ?? (track.length ? track[track.length - 1].t : 0);
  const samples = track.filter((s) => s.t >= end - seconds && s.t <= end);
  const stride = Math.max(1, Math.ceil(samples.length / MAX_POINTS));
  const thinned = samples.filter((_, i) => i % stride === 0 || i === samples.length - 1);
  return { seconds, end, samples: thinned, start: end - seconds };
}

// The sample nearest a time.
function at(samples, t) {
  return samples.reduce((best, s) => (Math.abs(s.t - t) < Math.abs(best.t - t) ? s : best), samples[0]);
}

function draw() {
  const w = shownWindow();
  stripChart(w);
  planView(w);
  depthProfile(w);
}

function timeAxis(svg, w, width, height) {
  const step = niceStep(w.seconds);
  for (let ago = 0; ago <= w.seconds + 1e-9; ago += step) {
    const x = (width * (w.seconds - ago)) / w.seconds;
    element("line", { x1: x, y1: 0, x2: x, y2: height, stroke: "#1f2a35" }, svg);
    const label = element("text", { x: Math.min(width - 2, Math.max(2, x)), y: height - 3, "font-size": 10, fill: "#7f8e9b",
      "text-anchor": ago === 0 ? "end" : ago >= w.seconds ? "start" : "middle" }, svg);
    label.textContent = ago === 0 ? endLabel() : `−${Number(ago.toPrecision(4))} s`;
  }
}

// What the window's end is: the debrief's playhead, or now, or where the chart was paused.
function endLabel() {
  if (playhead !== null) return `${format(playhead)} s`;
  return pausedAt === null ? "now" : "paused";
}

function stripChart(w) {
  const picked = [...$("chart-channels").selectedOptions].slice(0, 8).map((o) => Number(o.value));
  const svg = $("chart");
  svg.replaceChildren();
  timeAxis(svg, w, 800, 240);
  const legend = [];
  const moment = cursorAt !== null && w.samples.length ? at(w.samples, cursorAt) : w.samples[w.samples.length - 1];
  picked.forEach((channel, k) => {
    const values = w.samples.map((s) => s.r[channel]).filter(Number.isFinite);
    let [low, high] = values.length ? [Math.min(...values), Math.max(...values)] : [0, 1];
    if (high - low < 1e-9) [low, high] = [low - 1, high + 1];
    const band = 240 / picked.length;
    const points = w.samples
      .filter((s) => Number.isFinite(s.r[channel]))
      .map((s) => `${((800 * (s.t - w.start)) / w.seconds).toFixed(1)},${(band * (k + 1) - 4 - ((band - 8) * (s.r[channel] - low)) / (high - low)).toFixed(1)}`)
      .join(" ");
    element("polyline", { points, fill: "none", stroke: CHART_COLOURS[k], "stroke-width": 1.5 }, svg);
    const reading = channels.readings[channel];
    const [value, unit] = shown(moment ? moment.r[channel] : NaN, reading.unit);
    legend.push(`<span style="color:${CHART_COLOURS[k]}" data-reading="${reading.quantity}">${reading.label} ${format(value)} ${unit}</span>`);
  });
  if (cursorAt !== null && moment) {
    const x = (800 * (moment.t - w.start)) / w.seconds;
    element("line", { id: "chart-cursor", x1: x, y1: 0, x2: x, y2: 240, stroke: "#f5f5f5", "stroke-dasharray": "3 3" }, svg);
    legend.unshift(`<span id="cursor-time">at ${format(moment.t - w.end)} s (simulated ${format(moment.t)} s)</span>`);
  }
  $("chart-legend").innerHTML = legend.join("");
}

// North up: east to the right, north up, the view fitted to the track and the contacts.
function planView(w) {
  const svg = $("plan");
  svg.replaceChildren();
  const contacts = last?.exercise?.contacts ?? [];
  const points = [...w.samples.map((s) => [s.n, s.e]), ...contacts.map((c) => [c.ned_m[0], c.ned_m[1]])].filter(([n, e]) => Number.isFinite(n) && Number.isFinite(e));
  if (!points.length) return;
  const [ns, es] = [points.map((p) => p[0]), points.map((p) => p[1])];
  const [cn, ce] = [(Math.min(...ns) + Math.max(...ns)) / 2, (Math.min(...es) + Math.max(...es)) / 2];
  const span = Math.max(20, 1.15 * Math.max(Math.max(...ns) - Math.min(...ns), Math.max(...es) - Math.min(...es)));
  const scale = 380 / span;
  const xy = (n, e) => [200 + (e - ce) * scale, 200 - (n - cn) * scale];
  Object.assign(svg.dataset, { north: cn, east: ce, scale });
  scaleBar(svg, span, scale);
  const drawn = w.samples.filter((s) => Number.isFinite(s.n) && Number.isFinite(s.e));
  const line = element("polyline", { id: "plan-track", fill: "none", stroke: "#4da6ff", "stroke-width": 2,
    points: drawn.map((s) => xy(s.n, s.e).map((v) => v.toFixed(2)).join(",")).join(" ") }, svg);
  line.dataset.ticks = drawn.map((s) => s.tick).join(" ");
  const now = drawn[drawn.length - 1];
  if (now) {
    const [x, y] = xy(now.n, now.e);
    element("path", { id: "plan-vehicle", d: "M 0 -12 L 7 8 L 0 4 L -7 8 Z", fill: "#ffb020", transform: `translate(${x} ${y}) rotate(${now.h})` }, svg);
  }
  contacts.forEach((c) => {
    const [x, y] = xy(c.ned_m[0], c.ned_m[1]);
    element("path", { d: "M 0 -6 L 6 0 L 0 6 L -6 0 Z", fill: "none", stroke: "#ff4d4d", "stroke-width": 2, transform: `translate(${x} ${y})` }, svg);
    const label = element("text", { x: x + 8, y: y + 4, "font-size": 11, fill: "#ff8fab" }, svg);
    label.textContent = c.marking || c.id;
  });
  currentArrow(svg);
  element("text", { x: 200, y: 14, "text-anchor": "middle", "font-size": 12, fill: "#9fb0bf" }, svg).textContent = "N ↑";
}

function scaleBar(svg, span, scale) {
  const [spanShown, unit] = shown(span, "m");
  const step = niceStep(spanShown);
  const pixels = (step / factorOf("m")) * scale;
  element("line", { x1: 12, y1: 388, x2: 12 + pixels, y2: 388, stroke: "#d8e2ea", "stroke-width": 2 }, svg);
  element("text", { x: 12, y: 381, "font-size": 11, fill: "#d8e2ea" }, svg).textContent = `${Number(step.toPrecision(4))} ${unit}`;
}

function currentArrow(svg) {
  const current = last?.current;
  const text = element("text", { x: 388, y: 20, "text-anchor": "end", "font-size": 11, fill: "#00d1c1" }, svg);
  if (!current) {
    text.textContent = "no current";
    return;
  }
  const [speed, unit] = shown(current.speed_m_s, "m/s");
  text.textContent = `current ${format(speed)} ${unit}`;
  element("path", { id: "plan-current", d: "M 0 -16 L 6 -4 L 2 -4 L 2 16 L -2 16 L -2 -4 L -6 -4 Z", fill: "#00d1c1",
    transform: `translate(368 48) rotate(${current.towards_deg})` }, svg);
}

// Depth against time, deeper down, over the strip chart's window.
function depthProfile(w) {
  const svg = $("depth-profile");
  svg.replaceChildren();
  timeAxis(svg, w, 800, 400);
  const drawn = w.samples.filter((s) => Number.isFinite(s.d));
  if (!drawn.length) return;
  const depths = drawn.map((s) => shown(s.d, "m")[0]);
  let [low, high] = [Math.min(...depths), Math.max(...depths)];
  if (high - low < 1) [low, high] = [low - 0.5, high + 0.5];
  const y = (d) => 16 + (360 * (d - low)) / (high - low);
  const unit = shown(0, "m")[1];
  const step = niceStep(high - low);
  for (let d = Math.ceil(low / step) * step; d <= high + 1e-9; d += step) {
    element("line", { x1: 0, y1: y(d), x2: 800, y2: y(d), stroke: "#1f2a35" }, svg);
    element("text", { x: 4, y: y(d) - 2, "font-size": 10, fill: "#7f8e9b" }, svg).textContent = `${Number(d.toPrecision(6))} ${unit}`;
  }
  const points = drawn.map((s, i) => `${((800 * (s.t - w.start)) / w.seconds).toFixed(1)},${y(depths[i]).toFixed(1)}`).join(" ");
  element("polyline", { id: "depth-line", points, fill: "none", stroke: "#36c46f", "stroke-width": 2 }, svg);
}

function wirePictures() {
  $("chart-pause").onclick = () => {
    pausedAt = pausedAt === null && track.length ? track[track.length - 1].t : null;
    $("chart-pause").textContent = pausedAt === null ? "Pause" : "Resume";
    $("chart-pause").classList.toggle("active", pausedAt !== null);
    draw();
  };
  $("chart-window").onchange = draw;
  $("chart-channels").onchange = draw;
  const chart = $("chart");
  chart.onmousemove = (event) => {
    const box = chart.getBoundingClientRect();
    const w = shownWindow();
    cursorAt = w.start + (w.seconds * (event.clientX - box.left)) / box.width;
    draw();
  };
  chart.onmouseleave = () => {
    cursorAt = null;
    draw();
  };
}
