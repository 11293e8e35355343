// The stickles replay viewer: decodes the inline data (codec.py) and draws the
// stickles in 3D with a perspective camera on a plain canvas 2D context.
"use strict";
(() => {
  const DATA = JSON.parse(
    document.querySelector('script[type="application/json"]').textContent
  );
  const NV = DATA.body.n_vertices;
  const SEGMENTS = DATA.body.segments;
  const HEAD = DATA.body.head;
  const FPS = DATA.world.fps;
  const LOCKED = !DATA.world.rotation;
  const THEME = LOCKED
    ? { bg: "#c7342a", grid: "rgba(50,0,0,0.25)", major: "rgba(50,0,0,0.45)",
        ink: "#1d1d1d", best: "#1747d1", shadow: "rgba(50,0,0,0.18)",
        hover: "rgba(255,255,255,0.7)" }
    : { bg: "#f1d64a", grid: "rgba(70,50,0,0.22)", major: "rgba(70,50,0,0.42)",
        ink: "#1d1d1d", best: "#1747d1", shadow: "rgba(70,50,0,0.16)",
        hover: "rgba(255,255,255,0.8)" };
  // The camera's constants, from camera.py (the page's data carries them).
  const NEAR = DATA.camera.near;
  const HEIGHT_M = DATA.camera.height; // m, a standing stickle's height
  const FRAME = DATA.camera.frame; // a framed point's offset from the centre
  const YAW = DATA.camera.yaw;
  const PITCH = DATA.camera.pitch;
  const STICK_M = 0.03; // drawn thickness of a bone at 1 m depth scale
  const FOLLOW_DIST = 10; // m, the camera's distance when it starts following

  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const ctx = canvas.getContext("2d");
  const ui = {
    play: $("play"), speed: $("speed"), scrub: $("scrub"), clock: $("clock"),
    gen: $("gen"), list: $("list"), overlay: $("overlay"), tip: $("tip"),
    free: $("free"), notice: $("notice"),
  };

  // lead: the camera rides along the leading group (the default view).
  const state = {
    gen: 0, t: 0, playing: true, speed: 1, follow: -1, hover: -1, lead: true,
    width: 1, height: 1, dirty: true,
  };
  const cam = { target: [0, 0, 0], yaw: YAW, pitch: PITCH,
                dist: 20, fov: DATA.camera.fov };
  let view = null; // eye, basis and focal length of the last draw
  let hits = []; // per stickle: projected segments [x1, y1, x2, y2, ...]
  const decoded = [];

  // ---- decoding (the format is described in codec.py) ----
  async function inflate(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream()
      .pipeThrough(new DecompressionStream("deflate"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }

  function decodeScene(sc, bytes) {
    const T = sc.frames + 1;
    const count = sc.n * 3 * NV * T;
    if (bytes.length !== 2 * count) {
      throw new Error(
        `scene ${sc.label}: ${bytes.length} bytes, expected ${2 * count}`);
    }
    const out = new Float32Array(count);
    let k = 0;
    for (let s = 0; s < sc.n; s++) {
      for (let c = 0; c < 3; c++) {
        const off = sc.offsets_mm[s][c];
        const step = sc.step_mm[s];
        for (let v = 0; v < NV; v++) {
          let q = 0;
          for (let f = 0; f < T; f++, k++) {
            const d = ((bytes[k] | (bytes[k + count] << 8)) << 16) >> 16;
            q = ((q + d) << 16) >> 16;
            out[((s * T + f) * NV + v) * 3 + c] = (q * step + off) / 1000;
          }
        }
      }
    }
    return out;
  }

  // ---- scene access ----
  const scene = () => DATA.scenes[state.gen];
  const frameOf = () => Math.min(Math.floor(state.t), scene().frames);

  function vertexOf(gen, s, f, v) {
    const P = decoded[gen];
    const i = ((s * (DATA.scenes[gen].frames + 1) + f) * NV + v) * 3;
    return [P[i], P[i + 1], P[i + 2]];
  }
  const vertex = (s, f, v) => vertexOf(state.gen, s, f, v);

  // The default camera's target at frame f: the leading group's track that
  // camera.py's lead_track computes, stored in millimetres.
  function leadTarget(gen, f) {
    const sc = DATA.scenes[gen];
    const k = 2 * Math.min(f, sc.lead_mm.length / 2 - 1);
    return [sc.lead_mm[k] / 1000, sc.lead_mm[k + 1] / 1000, 0];
  }

  const nameOf = (sc, s) => `${sc.id_prefix}${sc.ids[s]}`;

  // ---- camera ----
  function setupView() {
    const cp = Math.cos(cam.pitch), sp = Math.sin(cam.pitch);
    const back = [cp * Math.cos(cam.yaw), cp * Math.sin(cam.yaw), sp];
    const eye = cam.target.map((x, i) => x + cam.dist * back[i]);
    const f = back.map((x) => -x);
    const r = [-Math.sin(cam.yaw), Math.cos(cam.yaw), 0];
    const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2],
               r[0] * f[1] - r[1] * f[0]];
    const focal = state.height / 2 / Math.tan(cam.fov / 2);
    view = { eye, f, r, u, focal };
  }

  function toCamera(p) {
    const d = [p[0] - view.eye[0], p[1] - view.eye[1], p[2] - view.eye[2]];
    const dot = (a) => a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
    return [dot(view.r), dot(view.u), dot(view.f)];
  }

  function toScreen(c) {
    return [state.width / 2 + (view.focal * c[0]) / c[2],
            state.height / 2 - (view.focal * c[1]) / c[2]];
  }

  // The segment a-b (camera coordinates) clipped to the near plane, on screen.
  function clipped(a, b) {
    if (a[2] < NEAR && b[2] < NEAR) return null;
    const cut = (p, q) => {
      const s = (NEAR - p[2]) / (q[2] - p[2]);
      return [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), NEAR];
    };
    if (a[2] < NEAR) a = cut(a, b);
    else if (b[2] < NEAR) b = cut(b, a);
    return [...toScreen(a), ...toScreen(b)];
  }

  function line(a, b, style, width) {
    const s = clipped(toCamera(a), toCamera(b));
    if (!s) return null;
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(s[0], s[1]);
    ctx.lineTo(s[2], s[3]);
    ctx.stroke();
    return s;
  }

  function fits(box, dist) {
    const saved = cam.dist;
    cam.dist = dist;
    setupView();
    cam.dist = saved;
    for (const x of [box[0], box[1]]) {
      for (const y of [box[2], box[3]]) {
        for (const z of [0, HEIGHT_M]) {
          const c = toCamera([x, y, z]);
          if (c[2] < NEAR) return false;
          const s = toScreen(c);
          if (Math.abs(s[0] - state.width / 2) > FRAME * state.width) return false;
          if (Math.abs(s[1] - state.height / 2) > FRAME * state.height) return false;
        }
      }
    }
    return true;
  }

  // The default view: from the side, at the distance that frames the leading
  // group's box (camera.py's lead_camera), riding along with it.
  function leadView() {
    const [hx, hy] = scene().lead_half;
    const box = [-hx, hx, -hy, hy];
    cam.yaw = YAW;
    cam.pitch = PITCH;
    cam.target = [0, 0, 0];
    let lo = 0.5, hi = 2000;
    for (let i = 0; i < 40; i++) {
      const mid = Math.sqrt(lo * hi);
      if (fits(box, mid)) hi = mid; else lo = mid;
    }
    cam.dist = hi;
    state.lead = true;
  }

  // ---- drawing ----
  function gridStep(extent) {
    for (const g of [1, 2, 5, 10, 20, 50]) if (extent / g <= 120) return g;
    return 100;
  }

  function drawFloor() {
    const [x0, x1, y0, y1] = DATA.bounds;
    const g = gridStep(Math.max(x1 - x0, y1 - y0));
    for (let x = Math.ceil(x0 / g) * g; x <= x1; x += g) {
      const major = x === 0 || Math.round(x / g) % 5 === 0;
      line([x, y0, 0], [x, y1, 0], major ? THEME.major : THEME.grid, x === 0 ? 2 : 1);
    }
    for (let y = Math.ceil(y0 / g) * g; y <= y1; y += g) {
      const major = y === 0 || Math.round(y / g) % 5 === 0;
      line([x0, y, 0], [x1, y, 0], major ? THEME.major : THEME.grid, y === 0 ? 2 : 1);
    }
    ctx.fillStyle = THEME.ink;
    ctx.font = "12px system-ui, sans-serif";
    ctx.textAlign = "center";
    // Metre labels along the near edge of the framed box (camera.py's
    // label_row): every grid line when each gets its pixels, else every fifth.
    const sc = scene();
    const px = DATA.camera.label_px;
    const every = (2 * sc.lead_half[0] / g) * px <= state.width ? g : 5 * g;
    const inset = DATA.camera.label_inset;
    const y = leadTarget(state.gen, frameOf())[1] - sc.lead_half[1] + inset;
    for (let x = Math.ceil(x0 / every) * every; x <= x1; x += every) {
      label([x, y, 0], `${x} m`);
    }
  }

  // A compass in the corner: which way +X (the score direction) points on screen.
  function drawCompass() {
    const dx = view.r[0], dy = -view.u[0];
    const n = Math.hypot(dx, dy) || 1;
    const [ux, uy] = [dx / n, dy / n];
    const [cx, cy, L] = [state.width - 70, state.height - 45, 26];
    ctx.strokeStyle = THEME.ink;
    ctx.fillStyle = THEME.ink;
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(cx - ux * L, cy - uy * L);
    ctx.lineTo(cx + ux * L, cy + uy * L);
    for (const side of [1, -1]) {
      ctx.moveTo(cx + ux * L, cy + uy * L);
      ctx.lineTo(cx + ux * (L - 9) - side * uy * 6, cy + uy * (L - 9) + side * ux * 6);
    }
    ctx.stroke();
    ctx.font = "bold 13px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText("+X", cx + ux * (L + 14), cy + uy * (L + 14) + 4);
  }

  function label(p, text) {
    const c = toCamera(p);
    if (c[2] < NEAR) return;
    const s = toScreen(c);
    ctx.fillText(text, s[0], s[1]);
  }

  function drawShadow(s, f) {
    for (const [a, b] of SEGMENTS) {
      const pa = vertex(s, f, a), pb = vertex(s, f, b);
      line([pa[0], pa[1], 0], [pb[0], pb[1], 0], THEME.shadow, 2);
    }
  }

  function drawTrail(s, f, style) {
    ctx.strokeStyle = style;
    ctx.lineWidth = 2;
    ctx.beginPath();
    let open = false;
    for (let k = 0; k <= f; k += 2) {
      const p = vertex(s, k, 0);
      const c = toCamera([p[0], p[1], 0]);
      if (c[2] < NEAR) { open = false; continue; }
      const q = toScreen(c);
      if (open) ctx.lineTo(q[0], q[1]); else ctx.moveTo(q[0], q[1]);
      open = true;
    }
    ctx.stroke();
  }

  function widthAt(p, scale) {
    const depth = Math.max(toCamera(p)[2], NEAR);
    return Math.min(Math.max((scale * STICK_M * view.focal) / depth, 1), 9);
  }

  function drawStickle(s, f, style, scale) {
    const segs = [];
    for (const [a, b] of SEGMENTS) {
      const pa = vertex(s, f, a), pb = vertex(s, f, b);
      let end = pb;
      const head = HEAD && HEAD[0] === a && HEAD[1] === b;
      if (head) end = pa.map((x, i) => x + 0.2 * (pb[i] - x));
      const mid = pa.map((x, i) => (x + end[i]) / 2);
      const sc = line(pa, end, style, widthAt(mid, scale));
      if (sc) segs.push(...sc);
      if (head) drawHead(pa, pb, style, scale);
    }
    hits[s] = segs;
  }

  // A downward triangle and the stickle's name above the followed stickle.
  function drawMarker(s, f) {
    let top = vertex(s, f, 0);
    for (let v = 1; v < NV; v++) {
      const p = vertex(s, f, v);
      if (p[2] > top[2]) top = p;
    }
    const c = toCamera([top[0], top[1], top[2] + 0.25]);
    if (c[2] < NEAR) return;
    const [x, y] = toScreen(c);
    ctx.fillStyle = THEME.ink;
    ctx.beginPath();
    ctx.moveTo(x - 6, y - 10);
    ctx.lineTo(x + 6, y - 10);
    ctx.lineTo(x, y);
    ctx.closePath();
    ctx.fill();
    ctx.font = "bold 14px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText(nameOf(scene(), s), x, y - 14);
  }

  function drawHead(pa, pb, style, scale) {
    const centre = pa.map((x, i) => x + 0.6 * (pb[i] - x));
    const radius = 0.4 * Math.hypot(pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]);
    const c = toCamera(centre);
    if (c[2] < NEAR + radius) return;
    const q = toScreen(c);
    ctx.strokeStyle = style;
    ctx.lineWidth = widthAt(centre, scale);
    ctx.beginPath();
    ctx.arc(q[0], q[1], (radius * view.focal) / c[2], 0, 2 * Math.PI);
    ctx.stroke();
  }

  function draw() {
    state.dirty = false;
    const sc = scene();
    const f = frameOf();
    if (state.follow >= 0) {
      const p = vertex(state.follow, f, 0);
      cam.target = [p[0], p[1], 0.4];
    } else if (state.lead) {
      cam.target = leadTarget(state.gen, f);
    }
    setupView();
    ctx.setTransform(devicePixelRatio, 0, 0, devicePixelRatio, 0, 0);
    ctx.fillStyle = THEME.bg;
    ctx.fillRect(0, 0, state.width, state.height);
    ctx.lineCap = "round";
    drawFloor();
    for (let s = 0; s < sc.n; s++) drawShadow(s, f);
    drawTrail(sc.best, f, THEME.best);
    if (state.follow >= 0 && state.follow !== sc.best) {
      drawTrail(state.follow, f, THEME.ink);
    }
    // Far to near, then the hovered (with a glow), the followed and the best on top.
    const special = new Set([sc.best, state.follow, state.hover]);
    const order = [];
    for (let s = 0; s < sc.n; s++) {
      if (!special.has(s)) order.push([toCamera(vertex(s, f, 0))[2], s]);
    }
    order.sort((a, b) => b[0] - a[0]);
    hits = [];
    for (const [, s] of order) drawStickle(s, f, THEME.ink, 1);
    if (state.hover >= 0) {
      drawStickle(state.hover, f, THEME.hover, 3);
      if (state.hover !== sc.best) drawStickle(state.hover, f, THEME.ink, 1);
    }
    if (state.follow >= 0 && state.follow !== sc.best) {
      drawStickle(state.follow, f, THEME.ink, 1.4);
    }
    drawStickle(sc.best, f, THEME.best, 1.5);
    if (state.follow >= 0) drawMarker(state.follow, f);
    drawCompass();
    updateText(f);
  }

  function updateText(f) {
    const sc = scene();
    const t = f / FPS;
    ui.clock.textContent =
      `t = ${t.toFixed(2)} s · frame ${f} / ${sc.frames}`;
    ui.scrub.max = String(sc.frames);
    ui.scrub.value = String(f);
    const best = sc.best;
    let text = `${sc.label} · best ${nameOf(sc, best)} ${sc.scores[best].toFixed(2)} m`;
    if (state.follow >= 0) {
      text += `\nfollowing ${nameOf(sc, state.follow)}`;
    }
    ui.overlay.textContent = text;
    ui.play.textContent = state.playing ? "Pause" : "Play";
  }

  // ---- the side list ----
  function rankOf(sc) {
    const order = [...Array(sc.n).keys()].sort((a, b) => sc.scores[b] - sc.scores[a]);
    const rank = new Array(sc.n);
    order.forEach((s, r) => { rank[s] = r + 1; });
    return { order, rank };
  }

  function buildList() {
    const sc = scene();
    ui.list.textContent = "";
    for (const s of rankOf(sc).order) {
      const li = document.createElement("li");
      li.dataset.index = String(s);
      const name = document.createElement("span");
      const rank = ui.list.children.length + 1;
      name.textContent = `${rank}. ${nameOf(sc, s)}${s === sc.best ? " ★" : ""}`;
      const score = document.createElement("span");
      score.textContent = `${sc.scores[s].toFixed(2)} m`;
      li.append(name, score);
      li.addEventListener("click", () => follow(state.follow === s ? -1 : s));
      li.addEventListener("mouseenter", () => setHover(s));
      li.addEventListener("mouseleave", () => setHover(-1));
      ui.list.append(li);
    }
    markList();
  }

  function markList() {
    const sc = scene();
    for (const li of ui.list.children) {
      const s = Number(li.dataset.index);
      li.classList.toggle("best", s === sc.best);
      li.classList.toggle("followed", s === state.follow);
      li.classList.toggle("hover", s === state.hover);
    }
  }

  // ---- actions (also the test hook) ----
  function setFrame(n) {
    state.t = Math.max(0, Math.min(Math.round(n), scene().frames));
    draw();
  }

  function setGeneration(i) {
    state.gen = Math.max(0, Math.min(i, DATA.scenes.length - 1));
    ui.gen.value = String(state.gen);
    state.t = Math.min(state.t, scene().frames);
    state.follow = -1;
    state.hover = -1;
    buildList();
    leadView();
    draw();
  }

  // Follow stickle s with the camera (-1: stop following, the camera stays).
  function follow(s) {
    state.follow = Number.isInteger(s) && s >= 0 && s < scene().n ? s : -1;
    if (state.follow >= 0) {
      state.lead = false;
      cam.dist = Math.min(cam.dist, FOLLOW_DIST);
    }
    markList();
    draw();
  }

  function resetView() {
    follow(-1);
    leadView();
    draw();
  }

  function setHover(s) {
    if (s === state.hover) return;
    state.hover = s;
    markList();
    state.dirty = true;
  }

  function setPlaying(on) {
    state.playing = on;
    if (on && frameOf() >= scene().frames) state.t = 0;
    state.dirty = true;
    updateText(frameOf());
  }

  // ---- input ----
  function nearestStickle(x, y) {
    let best = -1, bestD = 10;
    hits.forEach((segs, s) => {
      for (let i = 0; i < segs.length; i += 4) {
        const d = distToSegment(x, y, segs[i], segs[i + 1], segs[i + 2], segs[i + 3]);
        if (d < bestD) { bestD = d; best = s; }
      }
    });
    return best;
  }

  function distToSegment(px, py, ax, ay, bx, by) {
    const ex = bx - ax, ey = by - ay;
    const ee = ex * ex + ey * ey;
    const along = ee > 0 ? ((px - ax) * ex + (py - ay) * ey) / ee : 0;
    const s = Math.max(0, Math.min(1, along));
    return Math.hypot(px - ax - s * ex, py - ay - s * ey);
  }

  function showTip(x, y) {
    const s = state.hover;
    if (s < 0) { ui.tip.hidden = true; return; }
    const sc = scene();
    ui.tip.textContent =
      `${nameOf(sc, s)} · ${sc.scores[s].toFixed(2)} m · rank ${rankOf(sc).rank[s]}`;
    ui.tip.style.left = `${x + 14}px`;
    ui.tip.style.top = `${y + 10}px`;
    ui.tip.hidden = false;
  }

  function orbit(dx, dy) {
    cam.yaw -= dx * 0.008;
    cam.pitch = Math.max(0.03, Math.min(1.52, cam.pitch + dy * 0.008));
  }

  function pan(dx, dy) {
    state.lead = false;
    if (state.follow >= 0) {
      state.follow = -1;
      markList();
    }
    setupView();
    const k = cam.dist / view.focal;
    cam.target = cam.target.map((x, i) => x - view.r[i] * dx * k + view.u[i] * dy * k);
  }

  function zoom(factor) {
    cam.dist = Math.max(0.5, Math.min(3000, cam.dist * factor));
  }

  const pointers = new Map();
  let drag = null;

  function position(e) {
    const r = canvas.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top];
  }

  function pinchOf() {
    const [a, b] = [...pointers.values()];
    return { d: Math.hypot(a[0] - b[0], a[1] - b[1]) || 1,
             m: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2] };
  }

  canvas.addEventListener("pointerdown", (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, position(e));
    canvas.classList.add("dragging");
    if (pointers.size === 1) {
      const panning = e.button === 1 || e.button === 2 || e.shiftKey;
      drag = { mode: panning ? "pan" : "orbit", moved: 0 };
    } else if (pointers.size === 2) {
      drag = { mode: "pinch", moved: 99, ...pinchOf() };
    }
  });

  canvas.addEventListener("pointermove", (e) => {
    const p = position(e);
    if (!pointers.has(e.pointerId)) {
      setHover(nearestStickle(p[0], p[1]));
      showTip(p[0], p[1]);
      return;
    }
    const last = pointers.get(e.pointerId);
    pointers.set(e.pointerId, p);
    if (!drag) return;
    const dx = p[0] - last[0], dy = p[1] - last[1];
    if (drag.mode === "pinch" && pointers.size === 2) {
      const now = pinchOf();
      zoom(drag.d / now.d);
      pan(now.m[0] - drag.m[0], now.m[1] - drag.m[1]);
      Object.assign(drag, now);
    } else if (drag.mode === "orbit") {
      orbit(dx, dy);
    } else if (drag.mode === "pan") {
      pan(dx, dy);
    }
    drag.moved += Math.abs(dx) + Math.abs(dy);
    state.dirty = true;
  });

  function release(e) {
    if (!pointers.has(e.pointerId)) return;
    const p = position(e);
    pointers.delete(e.pointerId);
    if (drag && drag.mode !== "pinch" && drag.moved < 5 && e.type === "pointerup") {
      const s = nearestStickle(p[0], p[1]);
      if (s >= 0) follow(s);
    }
    if (pointers.size === 0) {
      drag = null;
      canvas.classList.remove("dragging");
    } else if (pointers.size === 1) {
      drag = { mode: "orbit", moved: 99 };
    }
  }
  canvas.addEventListener("pointerup", release);
  canvas.addEventListener("pointercancel", release);
  canvas.addEventListener("pointerleave", () => {
    if (pointers.size === 0) { setHover(-1); ui.tip.hidden = true; }
  });
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
    zoom(Math.exp(e.deltaY * lines * 0.0015));
    state.dirty = true;
  }, { passive: false });

  document.addEventListener("keydown", (e) => {
    const tag = e.target.tagName;
    if (tag === "INPUT" || tag === "SELECT") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!state.playing); }
    else if (e.key === "Escape") resetView();
    else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      setPlaying(false);
      setFrame(frameOf() + (e.key === "ArrowRight" ? 1 : -1));
    }
  });

  ui.play.addEventListener("click", () => setPlaying(!state.playing));
  ui.speed.addEventListener("change", () => { state.speed = Number(ui.speed.value); });
  ui.scrub.addEventListener("input", () => {
    const n = Number(ui.scrub.value); // read before setPlaying redraws the scrubber
    setPlaying(false);
    setFrame(n);
  });
  ui.gen.addEventListener("change", () => setGeneration(Number(ui.gen.value)));
  ui.free.addEventListener("click", resetView);

  function resize() {
    const r = canvas.getBoundingClientRect();
    state.width = Math.max(1, r.width);
    state.height = Math.max(1, r.height);
    canvas.width = Math.round(state.width * devicePixelRatio);
    canvas.height = Math.round(state.height * devicePixelRatio);
    state.dirty = true;
  }

  let last = null;
  function tick(now) {
    if (state.playing && last !== null) {
      state.t += ((now - last) / 1000) * FPS * state.speed;
      if (state.t > scene().frames) state.t = 0;
      state.dirty = true;
    }
    last = now;
    if (state.dirty) draw();
    requestAnimationFrame(tick);
  }

  // The URL fragment (README): gen=G (a generation number), frame=F,
  // play=1, follow=ID (a stickle's id as the list shows it). A value the
  // replay does not hold is named in a notice, not silently replaced.
  function applyHash() {
    const h = new URLSearchParams(location.hash.slice(1));
    const notes = [];
    if (h.has("gen")) {
      const want = h.get("gen");
      const i = DATA.scenes.findIndex((sc) => String(sc.generation) === want);
      if (i >= 0) setGeneration(i);
      else {
        const held = DATA.scenes.map((sc) => sc.generation)
          .filter((g) => g !== null);
        notes.push(`no generation ${want} in this replay` +
          (held.length ? ` (it holds ${held.join(", ")})` : "") +
          `: showing ${scene().label}`);
      }
    }
    if (h.has("frame")) {
      setPlaying(h.get("play") === "1");
      setFrame(Number(h.get("frame")) || 0);
    }
    if (h.has("follow")) {
      const want = h.get("follow");
      const s = scene().ids.findIndex((id) => String(id) === want);
      if (s >= 0) follow(s);
      else notes.push(`no stickle ${want} in ${scene().label}: not following`);
    }
    ui.notice.textContent = notes.join("\n");
    ui.notice.hidden = notes.length === 0;
  }

  async function start() {
    document.body.classList.toggle("locked", LOCKED);
    $("title").textContent = DATA.title;
    $("world").textContent = `${DATA.world.name} world: ` +
      (LOCKED ? "torso locked (red)" : "torso rotates (yellow)") +
      ` · ${FPS} fps · body ${DATA.body.name}`;
    DATA.scenes.forEach((sc, i) => ui.gen.add(new Option(sc.label, String(i))));
    $("genbox").hidden = DATA.scenes.length < 2;
    ui.overlay.textContent = "decoding…";
    for (const sc of DATA.scenes) {
      decoded.push(decodeScene(sc, await inflate(sc.positions)));
    }
    resize();
    new ResizeObserver(resize).observe(canvas);
    buildList();
    leadView();
    applyHash();
    window.addEventListener("hashchange", applyHash);
    draw();
    window.stickles.ready = true;
    document.body.dataset.ready = "1";
    requestAnimationFrame(tick);
  }

  window.stickles = {
    ready: false,
    decoded,
    setFrame: (n) => { setPlaying(false); setFrame(n); },
    setGeneration,
    follow,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    state: () => ({ gen: state.gen, frame: frameOf(), playing: state.playing,
                    follow: state.follow, hover: state.hover, lead: state.lead,
                    camera: { ...cam, target: [...cam.target] } }),
  };

  start().catch((err) => {
    ui.overlay.textContent = `cannot show the replay: ${err.message}`;
    console.error(err);
  });
})();
