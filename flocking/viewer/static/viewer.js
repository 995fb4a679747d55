// pavnav live viewer: draws the frames streamed by flocking.viewer on a canvas. No dependencies.
"use strict";
(() => {
  const HEADER = 32, MAGIC = 0x31465650, PAUSED = 1, FINISHED = 2;
  const canvas = document.getElementById("map"), ctx = canvas.getContext("2d");
  const $ = (id) => document.getElementById(id);
  const palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
                   "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94", "#f7b6d2"];
  const S = {  // everything the page knows, readable by tests as window.pavnav
    scene: null, status: null, frame: null, view: { cx: 0, cy: 0, scale: 1 }, follow: null,
    drawn: 0, received: 0, fps: 0, rxfps: 0, costs: { frame: 0, draw: 0 }, connected: false, errors: [],
    trails: new Map(), trailTime: -Infinity, lead: 0, gap: 0, dirty: true, staticKey: "",
  };
  window.pavnav = S;
  let ws = null, lastMark = performance.now(), drawnMark = 0, rxMark = 0;

  function toScreen(x, y) {
    const v = S.view;
    return [canvas.width / 2 + (x - v.cx) * v.scale, canvas.height / 2 - (y - v.cy) * v.scale];
  }
  function toWorld(px, py) {
    const v = S.view;
    return [v.cx + (px - canvas.width / 2) / v.scale, v.cy - (py - canvas.height / 2) / v.scale];
  }
  S.toScreen = toScreen; S.toWorld = toWorld;

  function bounds() {
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    const add = (x, y) => { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); };
    for (const key of ["zones", "margins", "routes"]) for (const r of S.scene[key]) for (const p of r) add(p[0], p[1]);
    const f = S.frame;
    if (f) for (let k = 0; k < f.n; k++) add(f.pos[2 * k], f.pos[2 * k + 1]);
    if (!isFinite(x0)) return [-1, -1, 1, 1];
    return [x0, y0, x1, y1];
  }
  function resetView() {
    const [x0, y0, x1, y1] = bounds();
    const w = Math.max(x1 - x0, 1), h = Math.max(y1 - y0, 1);
    S.view = { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, scale: 0.9 * Math.min(canvas.width / w, canvas.height / h) };
    S.follow = null; showFollow(); S.dirty = true;
  }
  S.resetView = resetView;

  function resize() {
    canvas.width = canvas.clientWidth; canvas.height = canvas.clientHeight; S.dirty = true; S.staticKey = "";
  }

  function parse(buf) {
    const head = new DataView(buf, 0, HEADER);
    if (head.getUint32(0, true) !== MAGIC) throw new Error("not a frame");
    const n = head.getUint32(4, true);
    const f = {
      n, seq: head.getUint32(8, true), step: head.getUint32(12, true), time: head.getFloat64(16, true),
      flags: head.getUint32(24, true),
      ids: new Int32Array(buf, HEADER, n), labels: new Int32Array(buf, HEADER + 4 * n, n),
      pos: new Float32Array(buf, HEADER + 8 * n, 2 * n), vel: new Float32Array(buf, HEADER + 16 * n, 2 * n),
      acc: new Float32Array(buf, HEADER + 24 * n, 2 * n), index: new Map(), arrived: performance.now(),
    };
    for (let k = 0; k < n; k++) f.index.set(f.ids[k], k);
    return f;
  }
  const TRAIL_EVERY = 1.0;  // seconds of simulated time between two points of a trail
  function trailLength(n) { return n > 3000 ? 4 : 12; }
  function addTrails(f) {  // a point per agent every TRAIL_EVERY simulated seconds, the last few kept
    if (f.time < S.trailTime) { S.trails.clear(); S.trailTime = -Infinity; }
    if (f.time - S.trailTime < TRAIL_EVERY) return;
    if (f.time - S.trailTime > 2 * trailLength(f.n) * TRAIL_EVERY) S.trails.clear();  // a jump: start anew
    S.trailTime = f.time;
    const keep = trailLength(f.n), seen = new Set();
    for (let k = 0; k < f.n; k++) {
      const id = f.ids[k];
      let t = S.trails.get(id);
      if (!t) { t = []; S.trails.set(id, t); }
      t.push(f.pos[2 * k], f.pos[2 * k + 1]);
      if (t.length > 2 * keep) t.splice(0, t.length - 2 * keep);
      seen.add(id);
    }
    if (S.trails.size > f.n) for (const id of S.trails.keys()) if (!seen.has(id)) S.trails.delete(id);
  }
  function onFrame(buf) {
    const t0 = performance.now(), f = parse(buf);
    if (S.frame && f.time > S.frame.time) S.gap = f.time - S.frame.time;
    S.frame = f; S.received++; addTrails(f); S.dirty = true;
    if (!S.viewSet && S.scene) { resetView(); S.viewSet = true; }
    S.costs.frame = performance.now() - t0;
    send("ack", f.seq);
  }
  function fmt(x, unit, digits = 1) { return x === null || x === undefined ? "-" : `${x.toFixed(digits)} ${unit}`; }
  function onStatus(st) {
    S.status = st;
    $("title").textContent = `pavnav: ${st.name || st.kind}`;
    $("play").textContent = st.paused ? "play" : "pause";
    for (const b of document.querySelectorAll("button.speed")) b.classList.toggle("active", String(st.speed) === b.dataset.speed);
    $("m-time").textContent = `${st.time.toFixed(2)} s` + (st.finished && st.kind === "live" ? " (ended)" : "");
    $("m-flying").textContent = `${st.flying} / ${st.arrived} of ${st.agents}`;
    $("m-minsep").textContent = fmt(st.min_separation, "m");
    $("m-losses").textContent = st.losses_now === null ? `${st.losses}` : `${st.losses} (${st.losses_now} now)`;
    $("m-flocks").textContent = `${st.flocks} (${st.isolated})`;
    $("m-rt").textContent = st.realtime_factor === null ? "-" : `${st.realtime_factor.toFixed(2)} x`;
    if (st.error) $("conn").textContent = `simulation stopped: ${st.error}`;
    if (st.kind === "replay") {
      $("replay").hidden = false;
      const s = $("slider");
      s.max = st.frames - 1;
      if (document.activeElement !== s) s.value = st.frame;
      $("frameno").textContent = `frame ${st.frame} / ${st.frames - 1}`;
    }
    S.dirty = true;
  }
  function send(cmd, value) {
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(value === undefined ? { cmd } : { cmd, value }));
  }
  S.send = send;
  S.socket = () => ws;

  function connect() {
    ws = new WebSocket(`ws://${location.host}/ws`);
    ws.binaryType = "arraybuffer";
    ws.onopen = () => { send("hello", { acks: true }); S.connected = true; $("conn").textContent = "connected"; $("conn").className = ""; };
    ws.onclose = () => {
      S.connected = false; $("conn").textContent = "disconnected: retrying"; $("conn").className = "down";
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") {
        const msg = JSON.parse(ev.data);
        if (msg.type === "status") onStatus(msg); else if (msg.type === "error") S.errors.push(msg.message);
      } else onFrame(ev.data);
    };
  }

  // -- drawing ------------------------------------------------------------------------------------
  const layer = document.createElement("canvas"), lctx = layer.getContext("2d");
  function ring(c, r) {
    if (!r.length) return;
    let [x, y] = toScreen(r[0][0], r[0][1]);
    c.moveTo(x, y);
    for (let k = 1; k < r.length; k++) { [x, y] = toScreen(r[k][0], r[k][1]); c.lineTo(x, y); }
    c.closePath();
  }
  function polyline(c, r) {
    if (!r.length) return;
    let [x, y] = toScreen(r[0][0], r[0][1]);
    c.moveTo(x, y);
    for (let k = 1; k < r.length; k++) { [x, y] = toScreen(r[k][0], r[k][1]); c.lineTo(x, y); }
  }
  function drawStatic() {  // zones, margins and routes: redrawn only when the view changes
    const v = S.view, key = `${v.cx},${v.cy},${v.scale},${canvas.width},${canvas.height}`;
    if (key === S.staticKey) return;
    S.staticKey = key;
    layer.width = canvas.width; layer.height = canvas.height;
    lctx.clearRect(0, 0, layer.width, layer.height);
    const sc = S.scene;
    if (sc.routes.length <= 3000) {
      lctx.strokeStyle = "rgba(0, 0, 0, 0.18)"; lctx.lineWidth = 1; lctx.beginPath();
      for (const r of sc.routes) polyline(lctx, r);
      lctx.stroke();
    }
    lctx.setLineDash([6, 4]); lctx.strokeStyle = "rgba(214, 39, 40, 0.8)"; lctx.lineWidth = 1; lctx.beginPath();
    for (const r of sc.margins) ring(lctx, r);
    lctx.stroke(); lctx.setLineDash([]);
    lctx.fillStyle = "rgba(214, 39, 40, 0.35)"; lctx.strokeStyle = "rgb(214, 39, 40)"; lctx.lineWidth = 1.5;
    lctx.beginPath();
    for (const r of sc.zones) ring(lctx, r);
    lctx.fill("evenodd"); lctx.stroke();
  }
  // Agents and trails are rasterised into one pixel buffer and blitted: filling thousands of small
  // canvas paths costs far more in a software-rendered canvas (10,000 triangles: about 50 ms one path
  // each, 600 ms in one path) than writing their pixels (a few ms).
  const agentLayer = document.createElement("canvas"), actx = agentLayer.getContext("2d");
  let img = null, u32 = null;
  function abgr(hex, alpha) {
    const v = parseInt(hex.slice(1), 16);
    return ((alpha << 24) | ((v & 0xff) << 16) | (v & 0xff00) | (v >> 16)) >>> 0;
  }
  const paletteU32 = palette.map((c) => abgr(c, 255)), greyU32 = abgr("#777777", 255), trailU32 = abgr("#000000", 80);
  function line(x0, y0, x1, y1, c, w, h) {  // Bresenham, clipped pixel by pixel
    x0 |= 0; y0 |= 0; x1 |= 0; y1 |= 0;
    const dx = Math.abs(x1 - x0), dy = -Math.abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    if (dx - dy > 4000) return;
    let err = dx + dy;
    for (;;) {
      if (x0 >= 0 && x0 < w && y0 >= 0 && y0 < h) u32[y0 * w + x0] = c;
      if (x0 === x1 && y0 === y1) return;
      const e2 = 2 * err;
      if (e2 >= dy) { err += dy; x0 += sx; }
      if (e2 <= dx) { err += dx; y0 += sy; }
    }
  }
  function triangle(ax_, ay_, bx, by, cx, cy, c, w, h) {  // pixel centres inside the triangle
    const x0 = Math.max(0, Math.floor(Math.min(ax_, bx, cx))), x1 = Math.min(w - 1, Math.ceil(Math.max(ax_, bx, cx)));
    const y0 = Math.max(0, Math.floor(Math.min(ay_, by, cy))), y1 = Math.min(h - 1, Math.ceil(Math.max(ay_, by, cy)));
    const area = (bx - ax_) * (cy - ay_) - (by - ay_) * (cx - ax_), sign = area < 0 ? -1 : 1;
    for (let y = y0; y <= y1; y++) {
      const py = y + 0.5;
      for (let x = x0; x <= x1; x++) {
        const px = x + 0.5;
        if (sign * ((bx - ax_) * (py - ay_) - (by - ay_) * (px - ax_)) >= 0 &&
            sign * ((cx - bx) * (py - by) - (cy - by) * (px - bx)) >= 0 &&
            sign * ((ax_ - cx) * (py - cy) - (ay_ - cy) * (px - cx)) >= 0) u32[y * w + x] = c;
      }
    }
  }
  function drawAgents(f) {
    const w = canvas.width, h = canvas.height, v = S.view, hw = w / 2, hh = h / 2;
    if (!img || img.width !== w || img.height !== h) {
      agentLayer.width = w; agentLayer.height = h;
      img = actx.createImageData(w, h); u32 = new Uint32Array(img.data.buffer);
    }
    u32.fill(0);
    for (const t of S.trails.values()) {
      for (let k = 2; k < t.length; k += 2) {
        line(hw + (t[k - 2] - v.cx) * v.scale, hh - (t[k - 1] - v.cy) * v.scale,
             hw + (t[k] - v.cx) * v.scale, hh - (t[k + 1] - v.cy) * v.scale, trailU32, w, h);
      }
    }
    const size = f.n > 3000 ? 3 : 5;
    for (let k = 0; k < f.n; k++) {
      const x = hw + (ax(k) - v.cx) * v.scale, y = hh - (ay(k) - v.cy) * v.scale;
      if (x < -20 || y < -20 || x > w + 20 || y > h + 20) continue;
      const vx = f.vel[2 * k], vy = -f.vel[2 * k + 1], s = Math.hypot(vx, vy);
      const ux = s > 0 ? vx / s : 1, uy = s > 0 ? vy / s : 0, label = f.labels[k];
      const c = label < 0 ? greyU32 : paletteU32[(label * 7) % palette.length];
      triangle(x + 2 * size * ux, y + 2 * size * uy, x - size * ux - size * uy, y - size * uy + size * ux,
               x - size * ux + size * uy, y - size * uy - size * ux, c, w, h);
    }
    actx.putImageData(img, 0, 0);
    ctx.drawImage(agentLayer, 0, 0);
  }
  function followedIndex() {
    if (S.follow === null || !S.frame) return -1;
    const k = S.frame.index.get(S.follow);
    return k === undefined ? -1 : k;
  }
  // Between two frames the agents are drawn where their velocity takes them (dead reckoning), at most one
  // frame interval ahead, so that motion stays smooth when frames come slower than the display refreshes.
  function lead(now) {
    const st = S.status, f = S.frame;
    if (!st || !f || st.paused || st.finished || st.speed === "max") return 0;
    return Math.min(((now - f.arrived) / 1000) * st.speed, S.gap || S.scene.dt);
  }
  const ax = (k) => S.frame.pos[2 * k] + S.frame.vel[2 * k] * S.lead;
  const ay = (k) => S.frame.pos[2 * k + 1] + S.frame.vel[2 * k + 1] * S.lead;
  function draw(now) {
    const f = S.frame;
    if (!S.scene) return;
    const t0 = performance.now();
    S.lead = lead(now);
    const fk = followedIndex();
    if (fk >= 0) { S.view.cx = ax(fk); S.view.cy = ay(fk); }
    drawStatic();
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.drawImage(layer, 0, 0);
    if (!f) return;
    drawAgents(f);
    if (fk >= 0) drawFollowed(fk);
    drawScale();
    S.drawn++;
    S.costs.draw = performance.now() - t0;
    if (now - lastMark >= 1000) {
      S.fps = (1000 * (S.drawn - drawnMark)) / (now - lastMark);
      S.rxfps = (1000 * (S.received - rxMark)) / (now - lastMark);
      lastMark = now; drawnMark = S.drawn; rxMark = S.received;
      $("m-fps").textContent = `${S.fps.toFixed(1)} (${S.rxfps.toFixed(1)})`;
    }
  }
  function drawScale() {  // a bar of a round length, bottom left
    const want = 120 / S.view.scale, unit = Math.pow(10, Math.floor(Math.log10(want)));
    const len = [5, 2, 1].map((m) => m * unit).find((l) => l <= want) || unit, px = len * S.view.scale;
    const x = 12, y = canvas.height - 14;
    ctx.strokeStyle = "#333"; ctx.lineWidth = 2; ctx.beginPath();
    ctx.moveTo(x, y - 4); ctx.lineTo(x, y); ctx.lineTo(x + px, y); ctx.lineTo(x + px, y - 4); ctx.stroke();
    ctx.fillStyle = "#333"; ctx.font = "12px sans-serif";
    ctx.fillText(len >= 1000 ? `${len / 1000} km` : `${len} m`, x + px + 6, y);
  }
  function neighbours(k) {
    const f = S.frame, r = S.scene.flock_radius, x = f.pos[2 * k], y = f.pos[2 * k + 1], out = [];
    for (let j = 0; j < f.n; j++) if (j !== k && Math.hypot(f.pos[2 * j] - x, f.pos[2 * j + 1] - y) < r) out.push(j);
    return out;
  }
  function drawFollowed(k) {
    const f = S.frame, [x, y] = toScreen(ax(k), ay(k));
    const route = S.scene.routes[S.scene.ids.indexOf(S.follow)];
    if (route) {
      ctx.strokeStyle = "#1f3fbf"; ctx.lineWidth = 2.5; ctx.beginPath(); polyline(ctx, route);
      ctx.stroke();
    }
    const near = neighbours(k);
    ctx.strokeStyle = "rgba(31, 63, 191, 0.6)"; ctx.lineWidth = 1; ctx.beginPath();
    for (const j of near) { const [a, b] = toScreen(ax(j), ay(j)); ctx.moveTo(x, y); ctx.lineTo(a, b); }
    ctx.stroke();
    ctx.strokeStyle = "#1f3fbf"; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(x, y, 11, 0, 2 * Math.PI); ctx.stroke();
    const speed = Math.hypot(f.vel[2 * k], f.vel[2 * k + 1]), acc = Math.hypot(f.acc[2 * k], f.acc[2 * k + 1]);
    S.followInfo = { id: S.follow, x: ax(k), y: ay(k), speed, acceleration: acc,
                     neighbours: near.map((j) => f.ids[j]) };
    $("f-info").textContent = `speed ${speed.toFixed(1)} m/s, acceleration ${acc.toFixed(2)} m/s², ` +
      `${near.length} neighbours within ${S.scene.flock_radius.toFixed(0)} m` +
      (near.length ? `: ${near.slice(0, 8).map((j) => f.ids[j]).join(", ")}${near.length > 8 ? ", ..." : ""}` : "");
  }
  function showFollow() {
    $("follow").hidden = S.follow === null;
    if (S.follow !== null) $("f-id").textContent = `following PAV ${S.follow}`;
  }
  function loop(now) {
    const moving = S.frame && S.scene && S.lead < (S.gap || S.scene.dt) && lead(now) > 0;
    if (S.dirty || S.follow !== null || moving) { S.dirty = false; draw(now); }
    requestAnimationFrame(loop);
  }

  // -- input ----------------------------------------------------------------------------------------
  let drag = null;
  canvas.addEventListener("mousedown", (e) => { drag = { x: e.offsetX, y: e.offsetY, moved: false }; });
  canvas.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
    if (drag.moved) {
      S.follow = null; showFollow();
      S.view.cx -= dx / S.view.scale; S.view.cy += dy / S.view.scale;
      drag.x = e.offsetX; drag.y = e.offsetY; S.dirty = true;
    }
  });
  canvas.addEventListener("mouseup", (e) => {
    if (drag && !drag.moved) pick(e.offsetX, e.offsetY);
    drag = null;
  });
  function pick(px, py) {  // follow the PAV nearest the click, within 12 pixels
    const f = S.frame;
    if (!f) return;
    let best = -1, bestD = 12;
    for (let k = 0; k < f.n; k++) {
      const [x, y] = toScreen(ax(k), ay(k)), d = Math.hypot(x - px, y - py);
      if (d < bestD) { best = k; bestD = d; }
    }
    S.follow = best >= 0 ? f.ids[best] : null; showFollow(); S.dirty = true;
  }
  S.pick = pick;
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const [wx, wy] = toWorld(e.offsetX, e.offsetY), k = Math.exp(-e.deltaY * 0.0015);
    S.view.scale *= k;
    if (S.follow === null) { S.view.cx = wx - (wx - S.view.cx) / k; S.view.cy = wy - (wy - S.view.cy) / k; }
    S.dirty = true;
  }, { passive: false });
  $("play").onclick = () => send(S.status && S.status.paused ? "play" : "pause");
  $("step").onclick = () => send("step");
  for (const b of document.querySelectorAll("button.speed")) b.onclick = () => send("speed", b.dataset.speed === "max" ? "max" : Number(b.dataset.speed));
  $("reset").onclick = resetView;
  $("unfollow").onclick = () => { S.follow = null; showFollow(); S.dirty = true; };
  $("slider").addEventListener("input", (e) => send("seek", Number(e.target.value)));
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT") return;
    if (e.key === " ") { e.preventDefault(); $("play").click(); } else if (e.key === "s") send("step");
    else if (e.key === "r") resetView();
  });
  window.addEventListener("resize", resize);

  resize();
  fetch("scene").then((r) => r.json()).then((scene) => {
    S.scene = scene;
    if (S.frame) { resetView(); S.viewSet = true; }
    connect();
    requestAnimationFrame(loop);
  });
})();
