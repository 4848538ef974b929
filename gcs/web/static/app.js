// The gcs web view: draws what the server pushes. No framework, no build step.
// Live: the WebSocket sends the scene, then state updates and events. Replay: the scene, then
// every frame of the flight at once; the slider, play/pause and speed move through it here.
"use strict";

const TRAIL_S = 6;            // seconds of trail behind each vehicle
const LINK_STALE_S = 1.0;     // heard age above this is shown as a warning
const BATTERY_LOW_PCT = 30;
const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get("token");

// What the page knows; also read by the browser test.
const view = window.gcsView = {
  connected: false, scene: null, updates: 0, frames: [], events: [], ended: null,
  replay: null, current: null, drawn: {},
};

function fmt(x, nd = 2, unit = "") {
  return x === null || x === undefined ? "–" : `${x.toFixed(nd)}${unit}`;
}

// -- the map -------------------------------------------------------------------------------------
function frameBounds(scene) {
  if (scene.arena) return { n: scene.arena.north, e: scene.arena.east };
  let n = [-5, 5], e = [-5, 5];
  for (const f of view.frames.slice(-1)) for (const v of f.vehicles) if (v.pos) {
    n = [Math.min(n[0], v.pos[0] - 2), Math.max(n[1], v.pos[0] + 2)];
    e = [Math.min(e[0], v.pos[1] - 2), Math.max(e[1], v.pos[1] + 2)];
  }
  return { n, e };
}

function vehicleClass(v) {
  if (v.failsafe === "landing" || v.failsafe === "dropped") return "alarm";
  if (v.failsafe === "holding" || (v.heard_age_s !== null && v.heard_age_s > LINK_STALE_S)) return "warn";
  return "";
}

const COLOURS = { "": "#1d232b", warn: "#b26a00", alarm: "#c62828" };

function draw(state, trail) {
  const scene = view.scene, canvas = $("map");
  const w = canvas.clientWidth, h = canvas.clientHeight, dpr = window.devicePixelRatio || 1;
  canvas.width = w * dpr; canvas.height = h * dpr;
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  const b = frameBounds(scene), pad = 24;
  const s = Math.min((w - 2 * pad) / (b.e[1] - b.e[0]), (h - 2 * pad) / (b.n[1] - b.n[0]));
  const ox = (w - s * (b.e[1] - b.e[0])) / 2, oy = (h - s * (b.n[1] - b.n[0])) / 2;
  const X = (ne) => ox + s * (ne[1] - b.e[0]);   // east to the right
  const Y = (ne) => oy + s * (b.n[1] - ne[0]);   // north up
  if (scene.arena) {
    g.strokeStyle = "#1d232b"; g.lineWidth = 1.5;
    g.strokeRect(X([b.n[1], b.e[0]]), Y([b.n[1], b.e[0]]), s * (b.e[1] - b.e[0]), s * (b.n[1] - b.n[0]));
  }
  // scale bar and north arrow
  g.fillStyle = "#66707c"; g.strokeStyle = "#66707c"; g.lineWidth = 2; g.font = "12px system-ui";
  g.beginPath(); g.moveTo(8, h - 8); g.lineTo(8 + s, h - 8); g.stroke();
  g.fillText("1 m", 12 + s, h - 4); g.fillText("N ↑", 8, 16);
  for (const o of scene.obstacles) {
    g.beginPath(); g.arc(X(o.center), Y(o.center), o.radius * s, 0, 2 * Math.PI);
    g.fillStyle = "#aeb4bb"; g.fill();
    if (o.kind === "sphere") { g.setLineDash([3, 3]); g.stroke(); g.setLineDash([]); }
  }
  if (scene.path.length) {
    g.strokeStyle = "#7d8a99"; g.lineWidth = 1.5; g.setLineDash([6, 4]); g.beginPath();
    scene.path.forEach((p, i) => (i ? g.lineTo(X(p), Y(p)) : g.moveTo(X(p), Y(p))));
    g.stroke(); g.setLineDash([]);
    for (const p of scene.path) { g.beginPath(); g.arc(X(p), Y(p), 3, 0, 2 * Math.PI); g.fillStyle = "#7d8a99"; g.fill(); }
  }
  if (!state) return;
  // trails
  for (const name of scene.vehicles) {
    g.strokeStyle = "rgba(29,35,43,0.35)"; g.lineWidth = 1.5; g.beginPath();
    let started = false;
    for (const f of trail) {
      const v = f.vehicles.find((u) => u.name === name);
      if (!v || !v.pos) { started = false; continue; }
      if (started) g.lineTo(X(v.pos), Y(v.pos)); else { g.moveTo(X(v.pos), Y(v.pos)); started = true; }
    }
    g.stroke();
  }
  if (state.leader) {
    const lx = X(state.leader), ly = Y(state.leader);
    g.strokeStyle = "#1d232b"; g.lineWidth = 1.5; g.beginPath();
    g.moveTo(lx, ly - 8); g.lineTo(lx + 8, ly); g.lineTo(lx, ly + 8); g.lineTo(lx - 8, ly); g.closePath(); g.stroke();
    g.fillStyle = "#66707c"; g.fillText("leader", lx - 44, ly + 18);
  }
  const byName = Object.fromEntries(state.vehicles.map((v) => [v.name, v]));
  if (state.nearest) {
    const [a, c] = state.nearest.pair.map((n) => byName[n]);
    if (a && c && a.pos && c.pos) {
      const below = state.nearest.m < scene.hard_min_m;
      g.strokeStyle = below ? COLOURS.alarm : "#66707c"; g.lineWidth = below ? 2.5 : 1; g.setLineDash([2, 3]);
      g.beginPath(); g.moveTo(X(a.pos), Y(a.pos)); g.lineTo(X(c.pos), Y(c.pos)); g.stroke(); g.setLineDash([]);
      g.fillStyle = below ? COLOURS.alarm : "#66707c";
      g.fillText(`${state.nearest.m.toFixed(2)} m`, (X(a.pos) + X(c.pos)) / 2 + 6, (Y(a.pos) + Y(c.pos)) / 2 - 6);
    }
  }
  view.drawn = {};
  for (const v of state.vehicles) {
    if (!v.pos) continue;
    const x = X(v.pos), y = Y(v.pos), col = COLOURS[vehicleClass(v)];
    view.drawn[v.name] = [x, y];
    g.strokeStyle = col; g.lineWidth = 1; g.beginPath();
    g.arc(x, y, (scene.hard_min_m / 2) * s, 0, 2 * Math.PI); g.stroke();
    g.fillStyle = col; g.beginPath(); g.arc(x, y, 5, 0, 2 * Math.PI); g.fill();
    if (v.setpoint) {
      const tx = X([v.pos[0] + v.setpoint[0], v.pos[1] + v.setpoint[1]]);
      const ty = Y([v.pos[0] + v.setpoint[0], v.pos[1] + v.setpoint[1]]);
      g.strokeStyle = col; g.lineWidth = 2; g.beginPath(); g.moveTo(x, y); g.lineTo(tx, ty); g.stroke();
      const ang = Math.atan2(ty - y, tx - x);
      if (Math.hypot(tx - x, ty - y) > 4) {
        g.beginPath(); g.moveTo(tx, ty);
        g.lineTo(tx - 7 * Math.cos(ang - 0.4), ty - 7 * Math.sin(ang - 0.4));
        g.lineTo(tx - 7 * Math.cos(ang + 0.4), ty - 7 * Math.sin(ang + 0.4)); g.closePath(); g.fill();
      }
    }
    g.fillStyle = col; g.font = "13px system-ui";
    g.fillText(v.name, x + 8, y - 8);
  }
}

// -- the panels ----------------------------------------------------------------------------------
function cell(text, cls = "") { const td = document.createElement("td"); td.textContent = text; if (cls) td.className = cls; return td; }

function panels(state) {
  $("clock").textContent = `t = ${fmt(state.t, 1, " s")}`;
  $("phase").textContent = state.abort ? `${state.phase} – ${state.abort}` : state.phase;
  $("phase").className = state.abort ? "alarm" : "";
  $("s-state").textContent = state.state ? `${state.state} (${state.state_name})` : "– (no decision yet)";
  // Before the first decision no gains are in use; without a Q-table they are the fixed ones.
  $("s-gains").textContent = state.state
    ? `${state.action || "fixed"}: k_coh ${fmt(state.k_coh, 3)}, k_rep ${fmt(state.k_rep, 3)}` : "–";
  const near = $("s-nearest");
  if (state.nearest) {
    const below = state.nearest.m < view.scene.hard_min_m;
    near.textContent = `${state.nearest.pair.join("–")} ${state.nearest.m.toFixed(2)} m (hard minimum ${view.scene.hard_min_m} m)`;
    near.className = below ? "alarm" : "";
  } else { near.textContent = "–"; near.className = ""; }
  const lp = state.loop;
  const latency = lp && lp.latency_ms === undefined ? "latency not recorded" : `latency ${fmt(lp && lp.latency_ms, 2, " ms")}`;
  $("s-loop").textContent = lp ? `${fmt(lp.rate_hz, 1)} Hz of ${lp.target_hz} Hz, ${latency}` : "–";
  $("s-loop").className = lp && lp.rate_hz !== null && lp.rate_hz < 0.8 * lp.target_hz && state.phase !== "done" ? "warn" : "";
  const body = $("vehicles").tBodies[0];
  body.replaceChildren();
  for (const v of state.vehicles) {
    const tr = document.createElement("tr"); tr.dataset.vehicle = v.name;
    // Not heard for a while: mode, arming, altitude and battery are the last known, not now.
    const stale = v.heard_age_s !== null && v.heard_age_s > LINK_STALE_S ? "stale" : "";
    tr.append(cell(v.name, vehicleClass(v)), cell(v.mode, stale),
      cell(v.armed === null ? "–" : v.armed ? "armed" : "disarmed", stale),
      cell(v.pos ? fmt(v.pos[2], 2, " m") : "–", stale),
      cell(v.battery_pct === null ? "–" : `${v.battery_pct.toFixed(0)}%`,
        v.battery_pct !== null && v.battery_pct < BATTERY_LOW_PCT ? "warn" : stale),
      cell(v.heard_age_s === null ? "–" : `${fmt(v.heard_age_s, 1, " s")} / ${fmt(v.loss_pct, 1, "%")}`,
        stale ? "warn" : ""),
      cell(v.failsafe === "flying" ? "ok" : v.failsafe, v.failsafe === "flying" ? "" : vehicleClass(v) || "warn"));
    body.append(tr);
  }
}

function eventClass(e) {
  if (e.kind === "failsafe") return "alarm";
  if (e.kind === "statustext" && /^(EMERGENCY|ALERT|CRITICAL|ERROR)/.test(e.text)) return "alarm";
  if (e.kind === "statustext" && /^WARNING/.test(e.text)) return "warn";
  return "";
}

function showEvents(events) {
  const ol = $("events");
  ol.replaceChildren();
  for (const e of events.slice(-200).reverse()) {
    const li = document.createElement("li");
    const t = document.createElement("span"); t.className = "t"; t.textContent = `[${fmt(e.t, 1)}] `;
    li.append(t, `${e.who}: ${e.text}`);
    li.className = eventClass(e);
    ol.append(li);
  }
}

function render(state, trail) {
  view.current = state;
  if (state) panels(state);
  draw(state, trail);
}

// -- live ----------------------------------------------------------------------------------------
function onScene(msg) {
  view.scene = msg;
  $("title").textContent = msg.title;
  $("kind").textContent = msg.mode === "replay" ? "REPLAY" : "LIVE";
  document.title = `${msg.title} – gcs`;
  $("land").hidden = !msg.land_all;
  if (msg.mode === "live" && !view.current) $("phase").textContent = "waiting for the control loop (connecting, preflight)";
  render(null, []);
}

function onUpdate(msg) {
  view.updates += 1;
  if (msg.events && msg.events.length) { view.events.push(...msg.events); showEvents(view.events); }
  if (msg.state) {
    const last = view.frames[view.frames.length - 1];
    if (!last || last.t !== msg.state.t) view.frames.push(msg.state);
    while (view.frames.length && view.frames[0].t < msg.state.t - TRAIL_S) view.frames.shift();
    render(msg.state, view.frames);
  }
  if (msg.ended) {
    view.ended = msg.ended;
    $("conn").textContent = `flight ended: ${msg.ended.outcome}`;
    if (msg.ended.error) {  // why, in full, where the operator reads the rest
      view.events.push({ id: -1, t: view.current ? view.current.t : null, who: "gcs", kind: "failsafe", text: msg.ended.error });
      showEvents(view.events);
    }
    $("conn").className = msg.ended.ok === false ? "conn bad" : "conn";
    $("land").hidden = true;
  }
}

function connect() {
  const q = token ? `?token=${encodeURIComponent(token)}` : "";
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws${q}`);
  ws.onopen = () => { view.connected = true; $("conn").textContent = "connected"; $("conn").className = "conn"; };
  ws.onmessage = (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.type === "scene") onScene(msg);
    else if (msg.type === "update") onUpdate(msg);
    else if (msg.type === "replay") startReplay(msg);
  };
  ws.onclose = () => {
    view.connected = false;
    if (view.ended || view.replay) return;
    $("conn").textContent = "disconnected: retrying"; $("conn").className = "conn bad";
    setTimeout(connect, 2000);
  };
}

// -- Land all ------------------------------------------------------------------------------------
$("land-ask").onclick = () => { $("land-confirm").hidden = false; $("land-ask").hidden = true; };
$("land-no").onclick = () => { $("land-confirm").hidden = true; $("land-ask").hidden = false; };
$("land-yes").onclick = async () => {
  $("land-confirm").hidden = true; $("land-ask").hidden = false;
  const q = token ? `?token=${encodeURIComponent(token)}` : "";
  try {
    const r = await fetch(`land-all${q}`, { method: "POST", headers: { "X-GCS-Command": "land-all" } });
    const body = await r.json();
    $("land-result").textContent = body.message; $("land-result").className = body.ok ? "" : "warn";
  } catch (err) {
    $("land-result").textContent = `not sent: ${err}`; $("land-result").className = "alarm";
  }
};

// -- replay --------------------------------------------------------------------------------------
function startReplay(msg) {
  const frames = msg.frames;
  view.replay = { frames, events: msg.events, playing: false, t: 0, speed: 1 };
  $("conn").textContent = msg.notes && msg.notes.length ? `recorded flight (${msg.notes.join("; ")})` : "recorded flight";
  $("replay").hidden = false;
  const end = frames.length ? frames[frames.length - 1].t : 0;
  const scrub = $("scrub");
  scrub.min = frames.length ? frames[0].t : 0; scrub.max = end; scrub.value = scrub.min;
  view.replay.t = Number(scrub.min);
  const show = () => {
    const t = view.replay.t;
    let lo = 0, hi = frames.length - 1;           // last frame at or before t
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (frames[mid].t <= t) lo = mid; else hi = mid - 1; }
    const state = frames[lo] || null;
    const trail = frames.slice(0, lo + 1).filter((f) => f.t >= t - TRAIL_S);
    $("rtime").textContent = `${fmt(t, 1, " s")} / ${fmt(end, 1, " s")}`;
    scrub.value = t;
    // At the end, the events after the last control tick (landing) are shown too.
    showEvents(t >= end ? msg.events : msg.events.filter((e) => e.t <= t));
    render(state, trail);
  };
  scrub.oninput = () => { view.replay.t = Number(scrub.value); show(); };
  $("rspeed").onchange = () => { view.replay.speed = Number($("rspeed").value); };
  let lastWall = null;
  const tick = (wall) => {
    if (!view.replay.playing) { lastWall = null; return; }
    if (lastWall !== null) view.replay.t = Math.min(end, view.replay.t + view.replay.speed * (wall - lastWall) / 1000);
    lastWall = wall;
    show();
    if (view.replay.t >= end) { view.replay.playing = false; $("play").textContent = "Play"; return; }
    requestAnimationFrame(tick);
  };
  $("play").onclick = () => {
    view.replay.playing = !view.replay.playing;
    $("play").textContent = view.replay.playing ? "Pause" : "Play";
    if (view.replay.playing) {
      if (view.replay.t >= end) view.replay.t = Number(scrub.min);
      requestAnimationFrame(tick);
    }
  };
  view.replay.show = show;
  show();
}

window.addEventListener("resize", () => render(view.current, view.replay ? [] : view.frames));
connect();
