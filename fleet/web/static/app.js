// mtusp live: draws the fleet from the server's Server-Sent Events (fleet/livewire.py).
// One snapshot, then deltas; the state is window.mtuspLive (also read by the tests).
"use strict";

const COLOURS = ["#1e88e5", "#e53935", "#43a047", "#fb8c00", "#8e24aa", "#00acc1", "#c0ca33", "#6d4c41",
                 "#d81b60", "#3949ab", "#00897b", "#f4511e"];
const live = window.mtuspLive = {
  seq: -1, map: null, vehicles: [], rovers: {}, routes: {}, tracks: {}, seen: null, seenCount: 0,
  planVersion: null, planReason: "", coverage: null, outcome: null, log: [], frames: 0, drawnRovers: 0,
  connected: false, messages: 0, replay: null, closed: [],
};
const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
let grid = null;       // an offscreen canvas, one pixel a cell: free, walls, seen tinted by owner
let gridImage = null;
let scale = 1;
let dirty = true;
let boxing = false, boxFrom = null, boxTo = null;

function colour(i) { return COLOURS[i % COLOURS.length]; }
function rgb(hex) { return [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16)); }

function b64bytes(text) {
  const raw = atob(text), out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}

function paintCell(cell) {
  const m = live.map, p = cell * 4, d = gridImage.data;
  const free = (m.free[cell >> 3] >> (7 - (cell & 7))) & 1;
  const owner = live.seen[cell];
  let c = free ? [250, 250, 250] : [55, 60, 66];
  if (free && owner > 0) {
    const o = rgb(colour(owner - 1));
    c = [0, 1, 2].map((k) => Math.round(0.62 * 255 + 0.38 * o[k]));
  }
  d[p] = c[0]; d[p + 1] = c[1]; d[p + 2] = c[2]; d[p + 3] = 255;
}

function takeSnapshot(s) {
  const m = s.map;
  live.map = { width: m.width, height: m.height, res: m.resolution_m, origin: m.origin_m, name: m.name,
               free: b64bytes(m.free) };
  live.seen = b64bytes(s.seen);
  live.seenCount = live.seen.reduce((n, v) => n + (v > 0 ? 1 : 0), 0);
  live.vehicles = s.vehicles; live.rovers = {}; live.tracks = {};
  for (const r of s.rovers) live.rovers[r.vehicle] = r;
  for (const [v, pts] of Object.entries(s.tracks)) live.tracks[v] = pts;
  live.routes = s.routes; live.log = s.log.slice();
  grid = document.createElement("canvas");
  grid.width = m.width; grid.height = m.height;
  gridImage = grid.getContext("2d").createImageData(m.width, m.height);
  for (let cell = 0; cell < m.width * m.height; cell++) paintCell(cell);
  grid.getContext("2d").putImageData(gridImage, 0, 0);
  document.getElementById("map-name").textContent = m.name;
  resize();
  common(s);
  renderLog(true);
}

function takeDelta(d) {
  live.vehicles = d.vehicles;
  for (const r of d.rovers) live.rovers[r.vehicle] = r;
  for (const [v, t] of Object.entries(d.tracks)) {
    const track = live.tracks[v] = live.tracks[v] || [];
    track.length = Math.min(track.length, t.from);
    track.push(...t.points);
  }
  if (d.routes) live.routes = d.routes;
  if (d.seen.length) {
    for (let i = 0; i < d.seen.length; i += 2) {
      if (!live.seen[d.seen[i]]) live.seenCount++;
      live.seen[d.seen[i]] = d.seen[i + 1] + 1;
      paintCell(d.seen[i]);
    }
    grid.getContext("2d").putImageData(gridImage, 0, 0);
  }
  live.log.push(...d.log);
  if (live.log.length > 500) live.log.splice(0, live.log.length - 500);
  common(d);
  renderLog(false, d.log);
}

function common(x) {
  live.seq = x.seq; live.planVersion = x.plan_version; live.planReason = x.plan_reason;
  live.coverage = x.coverage; live.outcome = x.outcome;
  document.getElementById("plan").textContent =
    x.plan_version == null ? "no plan yet" : `plan v${x.plan_version} (${x.plan_reason})`;
  document.getElementById("coverage").textContent =
    x.coverage == null ? "" : `seen ${(100 * x.coverage).toFixed(1)} %`;
  document.getElementById("outcome").textContent = x.outcome ? `run over: ${x.outcome}` : "";
  renderTable();
  dirty = true;
}

// --- drawing ---------------------------------------------------------------------------------
function resize() {
  if (!live.map) return;
  const box = document.getElementById("view").getBoundingClientRect();
  const side = Math.max(200, Math.min(box.width - 4, window.innerHeight - 70));
  scale = side / Math.max(live.map.width, live.map.height);
  canvas.width = Math.round(live.map.width * scale);
  canvas.height = Math.round(live.map.height * scale);
  dirty = true;
}

function toPx(x, y) {
  const m = live.map;
  return [(x - m.origin[0]) / m.res * scale, (m.height - (y - m.origin[1]) / m.res) * scale];
}

function toMap(px, py) {
  const m = live.map;
  return [m.origin[0] + px / scale * m.res, m.origin[1] + (m.height - py / scale) * m.res];
}

function polyline(pts, first) {
  ctx.beginPath();
  let started = false;
  if (first) { ctx.moveTo(...toPx(...first)); started = true; }
  for (const p of pts) {
    const [x, y] = toPx(p[0], p[1]);
    if (started) ctx.lineTo(x, y); else { ctx.moveTo(x, y); started = true; }
  }
  ctx.stroke();
}

function draw() {
  requestAnimationFrame(draw);
  if (!dirty || !live.map) return;
  dirty = false;
  live.frames++;
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(grid, 0, 0, canvas.width, canvas.height);
  let drawn = 0;
  for (const v of live.vehicles) {
    const r = live.rovers[v];
    if (!r) continue;
    const c = colour(r.index);
    ctx.strokeStyle = c; ctx.lineWidth = 1.5; ctx.setLineDash([]);
    if (live.tracks[v] && live.tracks[v].length > 1) polyline(live.tracks[v]);
    if (r.x_m == null) continue;
    const route = (live.routes[v] || []).slice(Math.max(0, r.reached + 1));
    if (route.length && r.state !== "lost" && r.state !== "done") {
      ctx.lineWidth = 1; ctx.setLineDash([5, 4]);
      polyline(route, [r.x_m, r.y_m]);
      ctx.setLineDash([]);
    }
    drawRover(r, c);
    drawn++;
  }
  live.drawnRovers = drawn;
  for (const area of live.closed) {   // the areas closed from this page
    ctx.strokeStyle = "#b71c1c"; ctx.fillStyle = "rgba(183, 28, 28, 0.18)"; ctx.lineWidth = 2;
    ctx.beginPath();
    area.polygon.forEach((p, i) => (i ? ctx.lineTo(...toPx(...p)) : ctx.moveTo(...toPx(...p))));
    ctx.closePath(); ctx.fill(); ctx.stroke();
    const [x, y] = toPx(...area.polygon[3]);
    ctx.fillStyle = "#b71c1c"; ctx.font = "11px sans-serif"; ctx.fillText(area.id, x + 3, y + 12);
  }
  if (boxing && boxFrom && boxTo) {
    ctx.strokeStyle = "#b71c1c"; ctx.lineWidth = 2; ctx.setLineDash([6, 3]);
    ctx.strokeRect(boxFrom[0], boxFrom[1], boxTo[0] - boxFrom[0], boxTo[1] - boxFrom[1]);
    ctx.setLineDash([]);
  }
}

function drawRover(r, c) {
  const [x, y] = toPx(r.x_m, r.y_m);
  const rad = Math.max(4, (r.radius_m || 0) / live.map.res * scale);
  ctx.fillStyle = r.state === "lost" ? "#9e9e9e" : c;
  ctx.strokeStyle = "#000"; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.arc(x, y, rad, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  if (r.yaw_deg != null) {   // the heading in the map frame: counter-clockwise from x
    const a = r.yaw_deg * Math.PI / 180, len = rad + 8;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x + len * Math.cos(a), y - len * Math.sin(a)); ctx.stroke();
  }
  if (r.state === "lost" || r.state === "stalled" || r.state === "held") {
    ctx.fillStyle = "#000"; ctx.font = "11px sans-serif";
    ctx.fillText(r.state, x + rad + 2, y - rad - 2);
  }
}

// --- the side table and the log ----------------------------------------------------------------
function renderTable() {
  const body = document.querySelector("#rovers tbody");
  const ticked = new Set(selected());
  body.innerHTML = "";
  for (const v of [...live.vehicles].sort()) {
    const r = live.rovers[v];
    if (!r) continue;
    const tr = document.createElement("tr");
    const battery = r.battery_pct != null ? `${Math.round(r.battery_pct)} %` : (r.battery_v != null ? `${r.battery_v.toFixed(1)} V` : "-");
    const progress = r.waypoints ? `${Math.round(100 * r.progress)} % (${r.reached + 1}/${r.waypoints})` : "-";
    tr.innerHTML = `<td class="swatch"><input type="checkbox" value="${v}"${ticked.has(v) ? " checked" : ""}>` +
      `<span style="background:${colour(r.index)}"></span></td><td>${v}</td>` +
      `<td class="state-${r.state}" title="${r.detail || ""}">${r.state}</td><td>${r.mode || "-"}</td>` +
      `<td>${battery}</td><td>${progress}</td>`;
    body.appendChild(tr);
  }
}

function renderLog(whole, added) {
  const ol = document.getElementById("log");
  const lines = whole ? live.log : added;
  if (whole) ol.innerHTML = "";
  for (const ln of lines) {
    const li = document.createElement("li");
    li.textContent = `${new Date(ln.time_ns / 1e6).toLocaleTimeString()} ${ln.text}`;
    ol.appendChild(li);
  }
  while (ol.children.length > 500) ol.removeChild(ol.firstChild);
  if (lines.length) ol.scrollTop = ol.scrollHeight;
}

// --- commands ----------------------------------------------------------------------------------
function selected() {
  return [...document.querySelectorAll("#rovers input[type=checkbox]:checked")].map((e) => e.value);
}

async function command(body) {
  const answer = document.getElementById("answer");
  answer.textContent = `${body.action}: sent, waiting for the coordinator`;
  try {
    const res = await fetch("command", { method: "POST", headers: { "Content-Type": "application/json" },
                                         body: JSON.stringify(body) });
    const reply = await res.json();
    answer.textContent = (reply.ok ? "" : `${body.action} refused: `) + reply.message;
    const id = reply.ok && body.action === "close" && /closed (\S+?):/.exec(reply.message);
    if (id) { live.closed.push({ id: id[1], polygon: body.polygon_m }); dirty = true; }
  } catch (err) {
    answer.textContent = `${body.action}: no answer (${err})`;
  }
}

for (const b of document.querySelectorAll("button[data-action]")) {
  b.addEventListener("click", () => {
    const action = b.dataset.action;
    if (action === "abort" && !confirm("Abort the run? Every rover holds and the run ends.")) return;
    const forSome = document.querySelector("input[name=target]:checked").value === "selected";
    command({ action, vehicles: action === "abort" || !forSome ? [] : selected() });
  });
}

document.getElementById("close-area").addEventListener("click", (e) => {
  boxing = !boxing; boxFrom = boxTo = null;
  e.target.classList.toggle("on", boxing);
  canvas.classList.toggle("boxing", boxing);
});

function at(ev) {
  const b = canvas.getBoundingClientRect();
  return [(ev.clientX - b.left) * canvas.width / b.width, (ev.clientY - b.top) * canvas.height / b.height];
}
canvas.addEventListener("mousedown", (ev) => { if (boxing) { boxFrom = boxTo = at(ev); dirty = true; } });
canvas.addEventListener("mousemove", (ev) => { if (boxing && boxFrom) { boxTo = at(ev); dirty = true; } });
canvas.addEventListener("mouseup", (ev) => {
  if (!boxing || !boxFrom) return;
  const [x0, y0] = toMap(...boxFrom), [x1, y1] = toMap(...at(ev));
  boxing = false; boxFrom = boxTo = null; dirty = true;
  document.getElementById("close-area").classList.remove("on");
  canvas.classList.remove("boxing");
  const lo = [Math.min(x0, x1), Math.min(y0, y1)], hi = [Math.max(x0, x1), Math.max(y0, y1)];
  if (hi[0] - lo[0] < live.map.res || hi[1] - lo[1] < live.map.res) return;
  command({ action: "close", vehicles: [], polygon_m: [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]] });
});

// --- a replay (mtusp log play --web): play, speed, time ----------------------------------------
let sliding = false;
function takeReplay(r) {
  live.replay = r;
  const bar = document.getElementById("replay");
  if (bar.hidden) {
    bar.hidden = false;
    document.getElementById("commands").hidden = true;
    const speed = document.getElementById("speed");
    for (const s of r.speeds) speed.add(new Option(`${s}x`, s, false, s === r.speed));
    document.getElementById("time").max = r.span_s;
  }
  document.getElementById("play").textContent = r.playing ? "pause" : "play";
  if (!sliding) document.getElementById("time").value = r.t_s;
  document.getElementById("clock").textContent = `${r.t_s.toFixed(1)} / ${r.span_s.toFixed(1)} s`;
}

async function replay(body) {
  const res = await fetch("replay", { method: "POST", headers: { "Content-Type": "application/json" },
                                      body: JSON.stringify(body) });
  if (res.ok) takeReplay(await res.json());
}
document.getElementById("play").addEventListener("click", () => replay({ play: !(live.replay && live.replay.playing) }));
document.getElementById("speed").addEventListener("change", (e) => replay({ speed: Number(e.target.value) }));
const slider = document.getElementById("time");
slider.addEventListener("input", () => { sliding = true; });
slider.addEventListener("change", () => { sliding = false; replay({ seek_s: Number(slider.value) }); });

// --- the stream --------------------------------------------------------------------------------
function connect() {
  const link = document.getElementById("link");
  const es = new EventSource("stream");
  es.addEventListener("snapshot", (ev) => { live.messages++; takeSnapshot(JSON.parse(ev.data)); });
  es.addEventListener("delta", (ev) => { live.messages++; takeDelta(JSON.parse(ev.data)); });
  es.addEventListener("replay", (ev) => takeReplay(JSON.parse(ev.data)));
  es.onopen = () => { live.connected = true; link.textContent = "live"; link.className = "up"; };
  es.onerror = () => {
    live.connected = false;
    link.textContent = live.map ? "not connected: the last state is kept" : "not connected";
    link.className = "down";
  };
}

window.addEventListener("resize", resize);
connect();
requestAnimationFrame(draw);
