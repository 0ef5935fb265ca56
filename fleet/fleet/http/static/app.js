// The dashboard of `fleet serve --http`: one EventSource on /api/events, no polling.
// State arrives as a `hello` (every task and robot), then `task` (one per change) and `robots`
// (2 Hz). The map is SVG in world metres: x to the right, y up.
"use strict";

// With a bearer token the page is opened once as /?token=...: the answer sets a SameSite=Strict
// cookie that every later request of the page (its fetches, its EventSource) carries.
const SVG = "http://www.w3.org/2000/svg";
const TRAIL = 300;          // poses kept per robot
const PAD = 30;             // px around the shown world box
// In-service switches the operator changed, until a snapshot shows the change: a snapshot taken
// before the change but delivered after it must not flip the switch back.
const pendingService = new Map();
let W = 800, H = 600;       // the map's size in px (its viewBox follows the element)

const state = { fleet: null, tasks: new Map(), robots: [], trails: new Map(), rosTime: 0,
                pick: null, view: null, drawPending: false };

async function api(method, path, body) {
  const headers = { "Content-Type": "application/json" };
  const r = await fetch(path, { method, headers, body: body ? JSON.stringify(body) : undefined });
  const data = await r.json().catch(() => ({}));
  if (!r.ok) {
    const d = data.detail;
    const text = Array.isArray(d)
      ? d.map((e) => `${e.field || e.loc.join(".")}: ${e.msg}`).join("; ")
      : (d || r.statusText);
    throw new Error(`${r.status}: ${text}`);
  }
  return data;
}

// ------------------------------------------------------------------ events
function connect() {
  const link = document.getElementById("link");
  const source = new EventSource("/api/events");
  source.addEventListener("hello", (e) => {
    const d = JSON.parse(e.data);
    state.fleet = d.fleet;
    state.rosTime = d.fleet.ros_time;
    state.tasks = new Map(d.tasks.map((t) => [t.id, t]));
    setRobots(d.robots);
    document.getElementById("mission").textContent = d.fleet.mission;
    fillRobotChoice();
    link.textContent = "live"; link.className = "up";
    document.body.dataset.connected = "1";
    draw();
  });
  source.addEventListener("task", (e) => {
    const t = JSON.parse(e.data);
    state.tasks.set(t.id, t);
    draw();
  });
  source.addEventListener("robots", (e) => {
    const d = JSON.parse(e.data);
    state.rosTime = d.ros_time;
    setRobots(d.robots);
    draw();
  });
  source.onerror = () => {
    link.textContent = "reconnecting…"; link.className = "down";
    document.body.dataset.connected = "";
  };
}

function setRobots(robots) {
  state.robots = robots;
  for (const r of robots) {
    if (!r.pose) continue;
    const trail = state.trails.get(r.name) || [];
    const last = trail[trail.length - 1];
    if (!last || Math.hypot(last[0] - r.pose[0], last[1] - r.pose[1]) > 0.01) trail.push(r.pose);
    if (trail.length > TRAIL) trail.shift();
    state.trails.set(r.name, trail);
  }
}

function draw() {  // at most once per frame
  if (state.drawPending) return;
  state.drawPending = true;
  requestAnimationFrame(() => {
    state.drawPending = false;
    drawMap(); drawRobots(); drawTasks();
    document.getElementById("clock").textContent = `sim time ${state.rosTime.toFixed(1)} s`;
  });
}

// ------------------------------------------------------------------ map
function extent() {  // world box shown: the workspace, else everything known (it only grows)
  let box;
  const ws = state.fleet && state.fleet.workspace;
  if (ws) box = { x0: ws[0], x1: ws[1], y0: ws[2], y1: ws[3] };
  else {
    const pts = [];
    for (const r of state.robots) if (r.pose) pts.push(r.pose);
    for (const t of state.tasks.values()) for (const s of t.stops) pts.push([s.x, s.y]);
    if (state.pick) pts.push(state.pick);
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    box = { x0: Math.min(0, ...xs) - 1, x1: Math.max(0, ...xs) + 1,
            y0: Math.min(0, ...ys) - 1, y1: Math.max(0, ...ys) + 1 };
    const v = state.view;
    if (v) box = { x0: Math.min(v.x0, box.x0), x1: Math.max(v.x1, box.x1),
                   y0: Math.min(v.y0, box.y0), y1: Math.max(v.y1, box.y1) };
  }
  const k = Math.min((W - 2 * PAD) / Math.max(box.x1 - box.x0, 1),
                     (H - 2 * PAD) / Math.max(box.y1 - box.y0, 1));
  state.view = box;
  const cx = (box.x0 + box.x1) / 2, cy = (box.y0 + box.y1) / 2;
  return { k, sx: (x) => W / 2 + (x - cx) * k, sy: (y) => H / 2 - (y - cy) * k,
           wx: (px) => cx + (px - W / 2) / k, wy: (py) => cy - (py - H / 2) / k, box };
}

function el(tag, attrs, parent) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function drawMap() {
  const svg = document.getElementById("map");
  W = svg.clientWidth || W;
  H = svg.clientHeight || H;
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  const m = extent();
  state.map = m;
  svg.replaceChildren();
  const grid = el("g", {}, svg);
  const step = m.k < 12 ? 5 : 1;  // metres between grid lines
  const x0 = Math.floor(m.wx(0) / step) * step, y0 = Math.floor(m.wy(H) / step) * step;
  for (let x = x0; m.sx(x) <= W; x += step) {
    el("line", { class: x === 0 ? "axis" : "grid", x1: m.sx(x), x2: m.sx(x), y1: 0, y2: H }, grid);
    el("text", { x: m.sx(x) + 3, y: H - 4 }, grid).textContent = `${x}`;
  }
  for (let y = y0; m.sy(y) >= 0; y += step) {
    el("line", { class: y === 0 ? "axis" : "grid", y1: m.sy(y), y2: m.sy(y), x1: 0, x2: W }, grid);
    el("text", { x: 4, y: m.sy(y) - 3 }, grid).textContent = `${y}`;
  }
  const ws = state.fleet && state.fleet.workspace;
  if (ws) el("rect", { class: "bounds", x: m.sx(ws[0]), y: m.sy(ws[3]),
                       width: (ws[1] - ws[0]) * m.k, height: (ws[3] - ws[2]) * m.k }, svg);
  const palette = (state.fleet && state.fleet.palette) || ["#4aa3ff"];
  state.robots.forEach((r, i) => {
    const color = palette[i % palette.length];
    const trail = state.trails.get(r.name) || [];
    if (trail.length > 1)
      el("polyline", { class: "trail", stroke: color,
                       points: trail.map((p) => `${m.sx(p[0])},${m.sy(p[1])}`).join(" ") }, svg);
    // Plan: the current goal, then the queued stops, in order.
    const plan = [r.current, ...r.queue].map((id) => state.tasks.get(id)).filter(Boolean);
    const stops = plan.flatMap((t) => t.stops.slice(t.stop_index));
    if (r.pose && stops.length) {
      const pts = [r.pose, ...stops.map((s) => [s.x, s.y])];
      el("polyline", { class: "plan", stroke: color,
                       points: pts.map((p) => `${m.sx(p[0])},${m.sy(p[1])}`).join(" ") }, svg);
      stops.forEach((s, k) => {
        el("circle", { cx: m.sx(s.x), cy: m.sy(s.y), r: k === 0 ? 6 : 4, fill: "none",
                       stroke: color, "stroke-width": 2 }, svg);
      });
    }
  });
  state.robots.forEach((r) => {
    if (!r.pose) return;
    const [x, y, yaw] = r.pose;
    const [len, wid] = state.fleet.footprint;
    const g = el("g", { class: "robot", id: `robot-${r.name}`, "data-x": x.toFixed(3),
                        "data-y": y.toFixed(3), "data-state": r.state,
                        transform: `translate(${m.sx(x)},${m.sy(y)})` }, svg);
    const color = (state.fleet.state_colors || {})[r.state] || "#cccccc";
    // The footprint at scale (at least 20 px long, so it stays visible on a large workspace).
    const s = Math.max(m.k, 20 / len);
    const body = el("g", { transform: `rotate(${(-yaw * 180) / Math.PI})` }, g);
    el("rect", { x: (-len / 2) * s, y: (-wid / 2) * s, width: len * s, height: wid * s, rx: 2,
                 fill: color, stroke: r.in_service ? "#0b0f14" : "#ff6b6b",
                 "stroke-width": r.in_service ? 1 : 2 }, body);
    el("line", { x1: 0, y1: 0, x2: len * s * 0.9, y2: 0, stroke: "#0b0f14",
                 "stroke-width": 2 }, body);
    const label = el("text", { x: 10, y: -10 }, g);
    label.textContent = r.name;
  });
  if (state.pick)
    el("circle", { class: "pick", cx: m.sx(state.pick[0]), cy: m.sy(state.pick[1]), r: 8 }, svg);
}

function pickOnMap(event) {
  const svg = document.getElementById("map");
  const p = new DOMPoint(event.clientX, event.clientY).matrixTransform(svg.getScreenCTM().inverse());
  const m = state.map;
  if (!m) return;
  state.pick = [m.wx(p.x), m.wy(p.y)];
  document.getElementById("stop-x").value = state.pick[0].toFixed(2);
  document.getElementById("stop-y").value = state.pick[1].toFixed(2);
  draw();
}

// ------------------------------------------------------------------ tables
// Rows are kept and updated in place (keyed by id), so a button or switch under the pointer is
// never replaced between a press and its release.
const BADGE = { queued: "#8b97a6", sending: "#00bfd9", running: "#1acc33", succeeded: "#6fdc8c",
                interrupted: "#e0c040" };

function setBadge(span, text, color) {
  if (span.textContent !== text) span.textContent = text;
  span.style.background = color;
}

function fmtTime(rosTime) {
  return rosTime == null ? "" : `${Math.max(0, rosTime - state.rosTime).toFixed(0)} s`;
}

function keyedRows(body, items, idOf, create, update) {
  items.forEach((item, i) => {
    let row = document.getElementById(idOf(item));
    if (!row) {
      row = body.insertRow();
      row.id = idOf(item);
      create(row, item);
    }
    update(row, item);
    if (body.rows[i] !== row) body.insertBefore(row, body.rows[i] || null);
  });
  while (body.rows.length > items.length) body.deleteRow(-1);
}

function newCells(row, n) {
  for (let k = 0; k < n; k++) row.insertCell();
  return row.cells;
}

function drawRobots() {
  const colors = (state.fleet && state.fleet.state_colors) || {};
  keyedRows(document.querySelector("#robots tbody"), state.robots, (r) => `robot-row-${r.name}`,
    (row, r) => {
      const c = newCells(row, 6);
      c[0].textContent = r.name;
      c[1].appendChild(document.createElement("span")).className = "state";
      const box = c[5].appendChild(document.createElement("input"));
      box.type = "checkbox";
      box.className = "service";
      box.dataset.robot = r.name;
      box.addEventListener("change", () => setService(r.name, box.checked));
    },
    (row, r) => {
      const c = row.cells;
      setBadge(c[1].firstChild, r.state, colors[r.state] || "#cccccc");
      c[2].textContent = r.pose ? `${r.pose[0].toFixed(2)}, ${r.pose[1].toFixed(2)}` : "";
      c[3].textContent = String(r.queue.length + (r.current ? 1 : 0));
      c[4].textContent = fmtTime(r.predicted_finish);
      const box = c[5].firstChild;
      if (pendingService.get(r.name) === r.in_service) pendingService.delete(r.name);
      box.checked = pendingService.has(r.name) ? pendingService.get(r.name) : r.in_service;
      box.title = r.in_service ? "take out of service" : "put back into service";
    });
}

function drawTasks() {
  const tasks = [...state.tasks.values()].reverse();  // newest first
  keyedRows(document.querySelector("#tasks tbody"), tasks, (t) => `task-${t.id}`,
    (row, t) => {
      const c = newCells(row, 8);
      c[0].textContent = t.id.length > 12 ? t.id.slice(0, 8) : t.id;
      c[0].title = t.id;
      c[1].textContent = t.source;
      c[2].appendChild(document.createElement("span")).className = "state";
      const button = c[7].appendChild(document.createElement("button"));
      button.className = "cancel";
      button.dataset.task = t.id;
      button.textContent = "cancel";
      button.addEventListener("click", () => cancelTask(t.id, button));
    },
    (row, t) => {
      const c = row.cells;
      row.dataset.state = t.state;
      row.className = t.ended ? "ended" : "";
      setBadge(c[2].firstChild, t.state, BADGE[t.state] || "#ff8a80");
      c[3].textContent = t.robot || (t.pinned ? `${t.pinned} (pinned)` : "any");
      const s = t.stops[t.stop_index];
      // A task of several stops shows which one; a priority and a deadline show when set.
      const which = t.stops.length > 1 ? `${t.stop_index + 1}/${t.stops.length} ` : "";
      c[4].textContent = s ? `${which}(${s.x.toFixed(2)}, ${s.y.toFixed(2)}, `
                             + `${s.final_heading.toFixed(2)})` : "";
      const due = t.deadline ? ` (due ${fmtTime(t.deadline)})` : "";
      const prio = t.priority ? ` p${t.priority}` : "";
      c[5].textContent = t.ended ? "" : fmtTime(t.eta) + due + prio;
      c[6].textContent = t.ended ? t.message : "";
      if (t.ended) c[7].firstChild.disabled = true;
    });
}

function fillRobotChoice() {
  const select = document.getElementById("stop-robot");
  select.replaceChildren(new Option("any", ""));
  for (const r of state.robots) select.appendChild(new Option(r.name, r.name));
}

// ------------------------------------------------------------------ actions
async function submitTask(event) {
  event.preventDefault();
  const error = document.getElementById("submit-error");
  error.textContent = "";
  const robot = document.getElementById("stop-robot").value;
  const body = {
    stops: [{ x: Number(document.getElementById("stop-x").value),
              y: Number(document.getElementById("stop-y").value),
              final_heading: Number(document.getElementById("stop-heading").value || 0) }],
    robot: robot || null,
  };
  try {
    const { id } = await api("POST", "/api/tasks", body);
    document.body.dataset.lastTask = id;
    state.pick = null;
  } catch (e) {
    error.textContent = e.message;
  }
}

async function cancelTask(id, button) {
  button.disabled = true;
  try { await api("POST", `/api/tasks/${id}/cancel`); }
  catch (e) { document.getElementById("submit-error").textContent = e.message; }
}

async function setService(name, on) {
  pendingService.set(name, on);
  try { await api("POST", `/api/robots/${name}/${on ? "in_service" : "out_of_service"}`); }
  catch (e) {
    pendingService.delete(name);
    document.getElementById("submit-error").textContent = e.message;
  }
}

document.getElementById("submit").addEventListener("submit", submitTask);
document.getElementById("map").addEventListener("click", pickOnMap);
document.getElementById("map").addEventListener("dblclick", (event) => {  // pick and send
  pickOnMap(event);
  document.getElementById("submit").requestSubmit();
});
connect();
