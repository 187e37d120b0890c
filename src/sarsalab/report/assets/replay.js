// sarsalab's replay viewer (src/sarsalab/report/replay.py writes the page around it).
// It reads the JSON in #replay-data and draws one frame of one run at a time on #view:
// a robot room (walls, obstacles, goal, the five range rays, the robot; for the catcher
// the target too) or a race-track grid (cells, start and finish lines, the car and its
// velocity).  window.sarsalabReplay.state() reports what was drawn last.
(function () {
  "use strict";
  const data = JSON.parse(document.getElementById("replay-data").textContent);
  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const g = canvas.getContext("2d");
  const PAD = 12;
  const C = {
    floor: "#fbfaf3", wall: "#222222", obstacle: "#4f6d8f", goal: "#2ca02c",
    robot: "#d62728", target: "#7b3fa0", ray: "#ff8c00", hit: "#b35c00",
    trail: "#d62728", future: "#c8c8c8", targetTrail: "#9b6fc0",
    off: "#3a3a3a", track: "#e4e4e4", velocity: "#1f4fb4", start: "#f2c14e", finish: "#2ca02c", crash: "#000000",
  };
  const view = { room: 0, start: 0, frame: 0, timer: null, drawn: null };

  const run = () => data.rooms[view.room].runs[view.start];
  const nFrames = (r) => (data.kind === "robot" ? r.poses.length : r.cells.length);
  const deg = (rad) => (rad * 180) / Math.PI;
  const fmt = (v, k) => (v === null || v === undefined ? "–" : Number(v).toFixed(k));
  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => "&#" + c.charCodeAt(0) + ";");

  // ---------------------------------------------------------------- the robot's room
  function roomFrame(room) {
    const side = Math.min(canvas.width, canvas.height) - 2 * PAD;
    const s = side / room.size;
    return {
      s: s,
      x: (x) => PAD + x * s,
      y: (y) => PAD + (room.size - y) * s,
    };
  }

  function polyline(pts, f, colour, width, dash) {
    if (pts.length < 2) return;
    g.strokeStyle = colour; g.lineWidth = width; g.setLineDash(dash || []);
    g.beginPath();
    g.moveTo(f.x(pts[0][0]), f.y(pts[0][1]));
    for (let i = 1; i < pts.length; i++) g.lineTo(f.x(pts[i][0]), f.y(pts[i][1]));
    g.stroke(); g.setLineDash([]);
  }

  function disc(f, x, y, r, colour) {
    g.fillStyle = colour; g.beginPath();
    g.arc(f.x(x), f.y(y), r, 0, 2 * Math.PI); g.fill();
  }

  function robotBody(f, pose, colour) {
    const r = Math.max(5, 0.45 * f.s);
    const [x, y, h] = pose;
    disc(f, x, y, r, colour);
    g.strokeStyle = "#ffffff"; g.lineWidth = 2; g.beginPath();
    g.moveTo(f.x(x), f.y(y));
    g.lineTo(f.x(x) + r * Math.cos(h), f.y(y) - r * Math.sin(h));
    g.stroke();
  }

  function rays(f, pose, ranges, colour) {
    const [x, y, h] = pose;
    data.ray_angles.forEach((a, i) => {
      const ex = x + ranges[i] * Math.cos(h + a);
      const ey = y + ranges[i] * Math.sin(h + a);
      g.strokeStyle = colour; g.lineWidth = 1; g.beginPath();
      g.moveTo(f.x(x), f.y(y)); g.lineTo(f.x(ex), f.y(ey)); g.stroke();
      g.fillStyle = C.hit; g.fillRect(f.x(ex) - 2, f.y(ey) - 2, 4, 4);
    });
  }

  function drawRobot() {
    const room = data.rooms[view.room];
    const r = run();
    const t = view.frame;
    const f = roomFrame(room);
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, canvas.width, canvas.height);
    g.fillStyle = C.floor; g.fillRect(f.x(0), f.y(room.size), room.size * f.s, room.size * f.s);
    g.fillStyle = C.obstacle;
    room.polygons.forEach((poly) => {
      g.beginPath();
      poly.forEach((p, i) => (i ? g.lineTo(f.x(p[0]), f.y(p[1])) : g.moveTo(f.x(p[0]), f.y(p[1]))));
      g.closePath(); g.fill();
    });
    room.circles.forEach((c) => {
      g.beginPath(); g.arc(f.x(c[0]), f.y(c[1]), c[2] * f.s, 0, 2 * Math.PI); g.fill();
    });
    g.strokeStyle = C.wall; g.lineWidth = 3;
    g.strokeRect(f.x(0), f.y(room.size), room.size * f.s, room.size * f.s);
    // the goal: the room's, or for the catcher the goal the target heads for
    const goal = data.catcher ? r.target_goal[t] : room.goal;
    g.globalAlpha = data.catcher ? 0.45 : 1;
    disc(f, goal[0], goal[1], Math.max(4, data.goal_radius * f.s), C.goal);
    g.globalAlpha = 1;
    // the whole path faintly, the part done so far strongly
    polyline(r.poses, f, C.future, 1, [4, 4]);
    polyline(r.poses.slice(0, t + 1), f, C.trail, 2);
    g.strokeStyle = C.trail; g.lineWidth = 2; g.beginPath();  // the start: a ring
    g.arc(f.x(r.poses[0][0]), f.y(r.poses[0][1]), Math.max(4, 0.35 * f.s), 0, 2 * Math.PI);
    g.stroke();
    if (data.catcher) {
      polyline(r.target.slice(0, t + 1), f, C.targetTrail, 2);
      rays(f, r.target[t], r.target_ranges[t], C.targetTrail);
      robotBody(f, r.target[t], C.target);
    }
    rays(f, r.poses[t], r.ranges[t], C.ray);
    robotBody(f, r.poses[t], C.robot);
    const p = r.poses[t];
    view.drawn = { x: p[0], y: p[1], heading: p[2] };
    if (data.catcher) {
      const q = r.target[t];
      view.drawn.target = { x: q[0], y: q[1], heading: q[2] };
    }
  }

  function robotInfo(r, t) {
    const p = r.poses[t];
    const rows = [
      ["position", fmt(p[0], 2) + ", " + fmt(p[1], 2)],
      ["heading", fmt(deg(p[2]), 1) + "°"],
    ];
    data.ray_angles.forEach((a, i) => {
      const side = a > 0 ? " left" : a < 0 ? " right" : "";  // counter-clockwise positive
      const name = a === 0 ? "range ahead" : "range " + fmt(Math.abs(deg(a)), 0) + "°" + side;
      rows.push([name, fmt(r.ranges[t][i], 2)]);
    });
    rows.push([data.catcher ? "target distance" : "goal distance", fmt(r.goal_distance[t], 2)]);
    rows.push([data.catcher ? "target angle" : "goal angle", fmt(deg(r.goal_angle[t]), 1) + "°"]);
    if (data.catcher) {
      const q = r.target[t];
      rows.push(["target at", fmt(q[0], 2) + ", " + fmt(q[1], 2) + ", " + fmt(deg(q[2]), 1) + "°"]);
    }
    if (t < r.steps) {
      let what = "turn " + fmt(r.turn[t], 1) + "°, move " + fmt(r.move[t], 3);
      if (r.action && r.action[t] !== null) what = data.action_names[r.action[t]];
      rows.push(["next step", what]);
    }
    return rows;
  }

  // ---------------------------------------------------------------- the race track
  function trackFrame() {
    const h = data.rows.length;
    const w = data.rows[0].length;
    const cs = Math.floor(Math.min((640 - 2 * PAD) / w, (640 - 2 * PAD) / h));
    return {
      cs: cs, w: w, h: h,
      // cell (x, y) with y counted from the bottom row, as the track's states are
      x: (x) => PAD + (x + 0.5) * cs,
      y: (y) => PAD + (h - 1 - y + 0.5) * cs,
    };
  }

  function drawTrack() {
    const f = trackFrame();
    const r = run();
    const t = view.frame;
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, canvas.width, canvas.height);
    const colour = { "#": C.off, ".": C.track, S: C.start, F: C.finish };
    data.rows.forEach((row, i) => {
      for (let j = 0; j < row.length; j++) {
        g.fillStyle = colour[row[j]];
        g.fillRect(PAD + j * f.cs, PAD + i * f.cs, f.cs, f.cs);
      }
    });
    g.strokeStyle = "rgba(0,0,0,0.12)"; g.lineWidth = 1;
    for (let i = 0; i <= f.h; i++) {
      g.beginPath(); g.moveTo(PAD, PAD + i * f.cs); g.lineTo(PAD + f.w * f.cs, PAD + i * f.cs); g.stroke();
    }
    for (let j = 0; j <= f.w; j++) {
      g.beginPath(); g.moveTo(PAD + j * f.cs, PAD); g.lineTo(PAD + j * f.cs, PAD + f.h * f.cs); g.stroke();
    }
    // the moves so far (those before the last restart faded); a restart leaves a cross
    // where the car left the track
    let lap = 0;
    for (let k = 0; k < Math.min(t, r.steps); k++) if (r.events[k] === "restart") lap = k + 1;
    for (let k = 0; k < Math.min(t, r.steps); k++) {
      const a = r.cells[k];
      g.globalAlpha = k < lap ? 0.3 : 1;
      if (r.events[k] === "restart") {
        const c = r.crash[k];
        g.strokeStyle = C.trail; g.lineWidth = 2; g.beginPath();
        g.moveTo(f.x(a[0]), f.y(a[1])); g.lineTo(f.x(c[0]), f.y(c[1])); g.stroke();
        const d = f.cs * 0.35;
        g.strokeStyle = C.crash; g.lineWidth = 2; g.beginPath();
        g.moveTo(f.x(c[0]) - d, f.y(c[1]) - d); g.lineTo(f.x(c[0]) + d, f.y(c[1]) + d);
        g.moveTo(f.x(c[0]) - d, f.y(c[1]) + d); g.lineTo(f.x(c[0]) + d, f.y(c[1]) - d);
        g.stroke();
      } else {
        const b = r.cells[k + 1];
        g.strokeStyle = C.trail; g.lineWidth = 2; g.beginPath();
        g.moveTo(f.x(a[0]), f.y(a[1])); g.lineTo(f.x(b[0]), f.y(b[1])); g.stroke();
      }
    }
    g.globalAlpha = 1;
    const c = r.cells[t];
    g.fillStyle = C.robot; g.beginPath();
    g.arc(f.x(c[0]), f.y(c[1]), Math.max(3, f.cs * 0.38), 0, 2 * Math.PI); g.fill();
    if (c[2] || c[3]) {  // the velocity, one cell per unit, dashed
      g.strokeStyle = C.velocity; g.lineWidth = 2; g.setLineDash([4, 3]); g.beginPath();
      g.moveTo(f.x(c[0]), f.y(c[1])); g.lineTo(f.x(c[0] + c[2]), f.y(c[1] + c[3])); g.stroke();
      g.setLineDash([]);
    }
    view.drawn = { x: c[0], y: c[1], vx: c[2], vy: c[3] };
  }

  function trackInfo(r, t) {
    const c = r.cells[t];
    const rows = [
      ["position", c[0] + ", " + c[1]],
      ["velocity", c[2] + ", " + c[3]],
      ["restarts so far", r.events.slice(0, t).filter((e) => e === "restart").length],
    ];
    if (t < r.steps) {
      const a = r.chosen[t];
      const b = r.applied[t];
      rows.push(["acceleration", a[0] + ", " + a[1] + (r.slipped[t] ? " (slipped: " + b[0] + ", " + b[1] + ")" : "")]);
      rows.push(["next step", r.events[t] === "restart" ? "leaves the track at " + r.crash[t].join(", ") + ": back to the start line" : r.events[t]]);
    }
    return rows;
  }

  // ---------------------------------------------------------------- the page
  function outcomeText(r) {
    const what = { goal: data.catcher ? "caught" : "goal", crash: "crash", timeout: "time-out",
      finish: "finish" }[r.outcome];
    if (!what) return "no finish within " + r.steps + " steps";
    return what + " after " + r.steps + " step" + (r.steps === 1 ? "" : "s");
  }

  function legend() {
    const item = (colour, text) => "<span class=\"key\" style=\"background:" + colour + "\"></span>" + esc(text);
    const items = data.kind === "robot"
      ? [[C.robot, data.catcher ? "catcher" : "robot (ring: its start)"], [C.ray, "range rays"],
         [C.obstacle, "obstacles"], [C.goal, data.catcher ? "the target's goal" : "goal"]]
          .concat(data.catcher ? [[C.target, "target"]] : [])
      : [[C.robot, "car"], [C.velocity, "its velocity"], [C.start, "start line"], [C.finish, "finish line"],
         [C.off, "off the track"], [C.crash, "where it left the track (×)"]];
    $("legend").innerHTML = items.map((i) => item(i[0], i[1])).join(" ");
  }

  function draw() {
    const r = run();
    const last = nFrames(r) - 1;
    view.frame = Math.max(0, Math.min(view.frame, last));
    if (data.kind === "robot") drawRobot(); else drawTrack();
    $("frame").max = String(last);
    $("frame").value = String(view.frame);
    $("counter").textContent = "step " + view.frame + " / " + last;
    const out = $("outcome");
    out.textContent = view.frame === last ? outcomeText(r) : "";
    out.className = r.outcome;
    const rows = data.kind === "robot" ? robotInfo(r, view.frame) : trackInfo(r, view.frame);
    $("info").innerHTML = "<p>this run: <span class=\"" + esc(r.outcome) + "\">" + esc(outcomeText(r)) +
      "</span></p><table>" + rows.map((row) => "<tr><td>" + esc(row[0]) + "</td><td>" + esc(row[1]) + "</td></tr>").join("") +
      "</table>";
    $("play").textContent = view.timer ? "pause" : "play";
  }

  function pause() {
    if (view.timer) clearInterval(view.timer);
    view.timer = null;
  }

  function play() {
    pause();
    if (view.frame >= nFrames(run()) - 1) view.frame = 0;
    view.timer = setInterval(() => {
      if (view.frame >= nFrames(run()) - 1) { pause(); draw(); return; }
      view.frame += 1; draw();
    }, 1000 / Number($("speed").value));
    draw();
  }

  function step(k) { pause(); view.frame += k; draw(); }

  function fillStarts() {
    const sel = $("start");
    sel.innerHTML = "";
    data.rooms[view.room].runs.forEach((r, i) => {
      const o = document.createElement("option");
      o.value = String(i); o.textContent = r.label + ": " + outcomeText(r);
      sel.appendChild(o);
    });
    sel.value = String(view.start);
  }

  function select(room, start) {
    pause();
    view.room = Math.max(0, Math.min(room, data.rooms.length - 1));
    view.start = Math.max(0, Math.min(start, data.rooms[view.room].runs.length - 1));
    view.frame = 0;
    $("room").value = String(view.room);
    fillStarts();
    draw();
  }

  data.rooms.forEach((room, i) => {
    const o = document.createElement("option");
    o.value = String(i); o.textContent = room.label;
    $("room").appendChild(o);
  });
  if (data.kind === "racetrack") {
    const f = trackFrame();
    canvas.width = f.w * f.cs + 2 * PAD;
    canvas.height = f.h * f.cs + 2 * PAD;
  }
  $("room").addEventListener("change", (e) => select(Number(e.target.value), 0));
  $("start").addEventListener("change", (e) => select(view.room, Number(e.target.value)));
  $("play").addEventListener("click", () => (view.timer ? (pause(), draw()) : play()));
  $("step").addEventListener("click", () => step(1));
  $("back").addEventListener("click", () => step(-1));
  $("speed").addEventListener("change", () => { if (view.timer) play(); });
  $("frame").addEventListener("input", (e) => { pause(); view.frame = Number(e.target.value); draw(); });
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT") return;
    if (e.key === "ArrowRight") step(1);
    else if (e.key === "ArrowLeft") step(-1);
    else if (e.key === " ") { e.preventDefault(); if (view.timer) { pause(); draw(); } else play(); }
  });

  window.sarsalabReplay = {
    data: data,
    select: select,
    // what the canvas shows now: the run, the frame and the pose drawn
    state: () => Object.assign({
      kind: data.kind, room: view.room, start: view.start, frame: view.frame,
      frames: nFrames(run()), playing: view.timer !== null, outcome: run().outcome,
    }, view.drawn),
  };
  legend();
  select(0, 0);
})();
