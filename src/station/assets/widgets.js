// What both station pages draw with: the token on every request, one system of units for the
// page, the gauges, status fields and motion-axis bars built from GET /api/channels' dials, and
// the emergency stop (the button, Esc or Space, POST /api/estop), which every page offers.
"use strict";

const token = new URLSearchParams(location.search).get("token");
const withToken = (path) => (token ? `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : path);
const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
// The page shows every value in one system of units, chosen once for the page: the cab's (ft,
// kn, ft/min) or SI (m, m/s, m/min); each maps a unit of the other system to its own.
const UNIT_SYSTEMS = {
  cab: { m: ["ft", 1 / 0.3048], "m/s": ["kn", 3600 / 1852], "m/min": ["ft/min", 1 / 0.3048] },
  si: { ft: ["m", 0.3048], kn: ["m/s", 1852 / 3600], "ft/min": ["m/min", 0.3048] },
};
let units = "cab";

// A value in `unit` as the page's units show it: [the value, its unit].
function shown(value, unit) {
  const [to, factor] = UNIT_SYSTEMS[units][unit] || [unit, 1];
  return [value * factor, to];
}

// The factor from `unit` to the page's units (1 for a unit no system converts).
function factorOf(unit) {
  return shown(1, unit)[0];
}

// The profile's own system: the cab's when its dials read in feet or knots, else SI.
function profileUnits(c) {
  return [...c.outputs, ...c.readings].some((d) => d.unit in UNIT_SYSTEMS.si) ? "cab" : "si";
}

function say(text) {
  $("message").textContent = text;
}

async function post(path, body) {
  const response = await fetch(withToken(path), {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
  });
  const reply = await response.json().catch(() => ({}));
  say(response.ok ? `${body.command || body.action}: done` : `refused: ${reply.error || response.status}`);
  return response.ok;
}

function element(tag, attributes = {}, parent = null) {
  const node = document.createElementNS(SVG, tag);
  for (const [key, value] of Object.entries(attributes)) node.setAttribute(key, value);
  if (parent) parent.appendChild(node);
  return node;
}

function niceStep(span) {
  const raw = span / 6;
  const power = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 2.5, 5, 10].map((m) => m * power).find((s) => s >= raw) || raw;
}

// A scale's end as the profile gives it: 1.9, not 1.90.
function bound(value) {
  return String(Number(value.toPrecision(4)));
}

function format(value) {
  if (!Number.isFinite(value)) return "—";
  const magnitude = Math.abs(value);
  return magnitude >= 100 ? value.toFixed(0) : magnitude >= 10 ? value.toFixed(1) : value.toFixed(2);
}

// A 270° dial from low to high (in the page's units) with major ticks and labels, its needle,
// and the value as text; the needle is hidden until the dial's first value.
function gauge(dial, index) {
  const box = document.createElement("div");
  box.className = "gauge waiting";
  box.dataset.quantity = dial.quantity;
  const factor = factorOf(dial.unit);
  const [low, high, unitShown] = [dial.low * factor, dial.high * factor, shown(0, dial.unit)[1]];
  const svg = element("svg", { viewBox: "0 0 150 130", role: "img", "aria-label": dial.label });
  const [cx, cy, r] = [75, 72, 56];
  const angle = (v) => (-225 + (270 * (v - low)) / (high - low)) * (Math.PI / 180);
  const at = (v, radius) => [cx + radius * Math.cos(angle(v)), cy + radius * Math.sin(angle(v))];
  const [x0, y0] = at(low, r);
  const [x1, y1] = at(high, r);
  element("path", { d: `M ${x0} ${y0} A ${r} ${r} 0 1 1 ${x1} ${y1}`, fill: "none", stroke: "#40505f", "stroke-width": 4 }, svg);
  const step = niceStep(high - low);
  for (let v = Math.ceil(low / step) * step; v <= high + step * 1e-9; v += step) {
    const [ax, ay] = at(v, r - 2);
    const [bx, by] = at(v, r - 9);
    element("line", { x1: ax, y1: ay, x2: bx, y2: by, stroke: "#9fb0bf", "stroke-width": 1.5 }, svg);
    const [lx, ly] = at(v, r - 19);
    const label = element("text", { x: lx, y: ly + 3, "text-anchor": "middle", "font-size": 8, fill: "#9fb0bf" }, svg);
    label.textContent = String(Number(v.toPrecision(6)));
  }
  const needle = element("g", { class: "needle" }, svg);
  element("line", { x1: cx, y1: cy, x2: cx, y2: cy - r + 12, stroke: "#ffb020", "stroke-width": 3, "stroke-linecap": "round" }, needle);
  element("circle", { cx, cy, r: 4, fill: "#ffb020" }, needle);
  const text = element("text", { x: cx, y: cy + 34, "text-anchor": "middle", "font-size": 14, fill: "#d8e2ea" }, svg);
  text.textContent = "—";
  const unit = element("text", { x: cx, y: cy + 46, "text-anchor": "middle", "font-size": 9, fill: "#7f8e9b" }, svg);
  unit.textContent = unitShown;
  box.appendChild(svg);
  const label = document.createElement("div");
  label.className = "label";
  label.textContent = dial.label;
  label.title = dial.description;
  box.appendChild(label);
  box.update = (value) => {
    box.classList.toggle("waiting", !Number.isFinite(value));
    if (!Number.isFinite(value)) return;
    const v = value * factor;
    needle.setAttribute("transform", `rotate(${(angle(Math.min(high, Math.max(low, v))) * 180) / Math.PI + 90} ${cx} ${cy})`);
    text.textContent = format(v);
    box.dataset.value = String(value);
  };
  box.index = index;
  return box;
}

// A status field's value in words: its name from the value table (an error code with its
// number), a flag as yes or no, a count as an integer, else the value in the page's units.
function fieldText(dial, named, value) {
  const name = named.get(value);
  if (name !== undefined) return dial.quantity === "status.error_code" ? `${value} ${name}` : name;
  if (dial.unit === "flag") return value ? "yes" : "no";
  if (dial.unit === "count" || dial.unit === "code") return value.toFixed(0);
  const [v, unit] = shown(value, dial.unit);
  return `${format(v)} ${unit}`;
}

function field(dial, index) {
  const box = document.createElement("div");
  box.className = "field waiting";
  box.dataset.quantity = dial.quantity;
  box.title = dial.description;
  box.textContent = `${dial.label}: —`;
  const named = new Map(dial.values.map((v) => [v.value, v.name]));
  box.update = (value) => {
    box.classList.toggle("waiting", !Number.isFinite(value));
    if (!Number.isFinite(value)) return;
    box.textContent = `${dial.label}: ${fieldText(dial, named, value)}`;
    box.dataset.value = String(value);
  };
  box.index = index;
  return box;
}

// A motion axis: its label and range as the profile gives it (0..1.9 m), a bar from low to
// high with neutral marked, and the value; the bar is empty until the first value. The motion
// base is machinery: it stays in the profile's units whatever the page's.
function axisRow(axis) {
  const row = document.createElement("div");
  row.className = "axis waiting";
  row.dataset.quantity = axis.quantity;
  row.title = axis.description;
  const zero = (100 * (axis.neutral - axis.low)) / (axis.high - axis.low);
  row.innerHTML = `<span class="name"></span><span class="bar"><span class="zero" style="left:${zero}%"></span><span class="fill"></span></span><span class="value">—</span>`;
  row.querySelector(".name").textContent = `${axis.label} (${bound(axis.low)}..${bound(axis.high)} ${axis.unit})`;
  row.update = (value) => {
    row.classList.toggle("waiting", !Number.isFinite(value));
    if (!Number.isFinite(value)) return;
    row.querySelector(".fill").style.left = `${(100 * (value - axis.low)) / (axis.high - axis.low)}%`;
    row.querySelector(".value").textContent = `${format(value)} ${axis.unit}`;
    row.dataset.value = String(value);
  };
  return row;
}

// The instruments (gauges; status fields as text), the lamps, the motion axes and the strip
// chart's choices of a session's channels, in the page's units; an empty section hidden.
function buildWidgets(c) {
  const picked = new Set([...$("chart-channels").selectedOptions].map((o) => Number(o.value)));
  for (const id of ["gauges", "lamps", "axes", "chart-channels"]) $(id).replaceChildren();
  $("vehicle").textContent = `${c.vehicle_kind} · ${c.profile} · ${c.rate_hz} Hz`;
  c.outputs.forEach((dial, i) => $("gauges").appendChild(dial.quantity.startsWith("status.") ? field(dial, i) : gauge(dial, i)));
  c.lamps.forEach((lamp) => {
    const box = document.createElement("span");
    box.className = "lampbox";
    box.innerHTML = `<span class="lamp" data-lamp="${lamp.quantity}"></span><span></span>`;
    box.lastChild.textContent = lamp.label;
    box.title = lamp.description;
    $("lamps").appendChild(box);
  });
  c.axes.forEach((axis) => $("axes").appendChild(axisRow(axis)));
  c.readings.forEach((reading, index) => {
    const option = document.createElement("option");
    option.value = index;
    option.textContent = `${reading.label} (${shown(0, reading.unit)[1]})`;
    option.title = reading.description;
    option.selected = picked.size ? picked.has(index) : index < 4;
    $("chart-channels").appendChild(option);
  });
  for (const [list, id] of [[c.lamps, "lamps"], [c.axes, "axes"]]) $(id).closest("section").hidden = list.length === 0;
}

// The emergency stop: at once, no confirmation; `POST /api/estop` is what an external button
// sends too.
function emergencyStop() {
  post("/api/estop", { command: "emergency_stop" });
}

function typing(target) {
  return target instanceof HTMLInputElement || target instanceof HTMLSelectElement || target instanceof HTMLTextAreaElement;
}

// The emergency stop's button and keys: Esc, or Space outside a text field.
function wireEmergencyStop() {
  $("estop").onclick = emergencyStop;
  document.addEventListener("keydown", (event) => {
    if (event.key === "Escape" || (event.key === " " && !typing(event.target))) {
      event.preventDefault();
      emergencyStop();
    }
  });
}
