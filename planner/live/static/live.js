// cwc-planner live page: controls from /api/controls, solves through /api/solve, progress and
// history from /api/state (polled), a heartbeat so that the server stops when the page closes.
"use strict";

const AXES = ["x", "y", "z"];
const POLL_MS = 400;
const HEARTBEAT_MS = 2000;
const AUTO_DELAY_MS = 500;
let controls = null;
let autoTimer = null;
let ghosts = [];
let ghostsPending = 0; // ghost requests in flight: the page shows what was asked meanwhile
let ghostsAsked = 0; // the latest ghost request: only its answer is taken
let lastHistory = "";

const $ = (selector) => document.querySelector(selector);

function element(tag, attributes = {}, text = "") {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) node.setAttribute(key, value);
  if (text) node.textContent = text;
  return node;
}

async function call(method, path, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const response = await fetch(path, options);
  const data = await response.json();
  if (!response.ok) throw data;
  return data;
}

function fmt(value, digits = 4) {
  if (value === null || value === undefined) return "–";
  return Number(value).toPrecision(digits);
}

// ------------------------------------------------------------------ controls
function parameterRow(p) {
  const row = element("tr");
  const label = element("td", {}, p.name);
  const cell = element("td");
  let input;
  if (p.choices) {
    input = element("select");
    for (const choice of p.choices) input.append(element("option", { value: choice }, choice));
    input.value = p.value;
  } else {
    input = element("input", { type: "text" });
    input.value = p.value === null ? "None" : Array.isArray(p.value) ? `(${p.value.join(", ")})` : String(p.value);
  }
  input.id = `param-${p.name}`;
  input.dataset.name = p.name;
  input.dataset.kind = "param";
  input.title = `${p.type}, default ${JSON.stringify(p.default)}`;
  cell.append(input);
  const doc = element("td");
  doc.append(element("span", { class: "unit" }, `${p.unit && p.unit !== "-" ? p.unit + ", " : ""}${p.type}`));
  doc.append(element("span", { class: "doc" }, p.meaning.replace(/``/g, "")));
  row.append(label, cell, doc);
  return row;
}

function axisInputs(id, name, point) {
  const span = element("span");
  point.forEach((value, i) => {
    const input = element("input", { type: "text", id: `${id}-${AXES[i]}`, placeholder: "free" });
    input.value = value === null ? "" : String(value);
    input.dataset.name = `${name}.${AXES[i]}`;
    input.dataset.kind = "keyframe";
    input.dataset.original = input.value;
    input.title = `${name}.${AXES[i]} (m)`;
    span.append(input);
  });
  return span;
}

function keyframeBlock(kf) {
  const block = element("div", { class: "keyframe" });
  const extra = kf.posture ? `, posture of ${kf.posture} joints` : "";
  block.append(element("div", { class: "at" }, `#${kf.index} at ${kf.at} (tolerance ${kf.tolerance} m${extra})`));
  const rows = element("table", { class: "fields" });
  if (kf.com) {
    const row = element("tr");
    row.append(element("td", {}, "CoM"));
    const cell = element("td");
    cell.append(axisInputs(`kf-${kf.index}-com`, `keyframes[${kf.index}].com`, kf.com));
    row.append(cell);
    rows.append(row);
  }
  for (const [frame, point] of Object.entries(kf.frames)) {
    const row = element("tr");
    row.append(element("td", {}, frame));
    const cell = element("td");
    cell.append(axisInputs(`kf-${kf.index}-frame-${frame}`, `keyframes[${kf.index}].frames[${frame}]`, point));
    row.append(cell);
    rows.append(row);
  }
  block.append(rows);
  return block;
}

function solverRow(option) {
  const row = element("tr");
  const input = element("input", { type: "text", id: `ipopt-${option.name}` });
  input.value = option.value === null || option.value === undefined ? "" : String(option.value);
  input.dataset.name = `ipopt.${option.name}`;
  input.dataset.kind = "ipopt";
  const cell = element("td");
  cell.append(input);
  row.append(element("td", {}, option.name), cell, element("td", { class: "doc" }, option.meaning));
  return row;
}

function buildControls(data) {
  controls = data;
  $("#title").textContent = `planner live: ${data.problem}`;
  $("#subtitle").textContent = data.title;
  const params = $("#parameters tbody");
  data.parameters.forEach((p) => params.append(parameterRow(p)));
  const keyframes = $("#keyframes");
  data.keyframes.forEach((kf) => keyframes.append(keyframeBlock(kf)));
  const solver = $("#solver tbody");
  data.solver.forEach((option) => solver.append(solverRow(option)));
  if (data.viewer) $("#viewer").src = data.viewer;
  $("#save-dir").textContent = `(relative to ${data.save_dir})`;
  $("#save-path").placeholder = `live-${data.problem}-ID.npz`;
  for (const input of document.querySelectorAll("[data-kind]")) {
    input.addEventListener("input", () => {
      if (input.dataset.kind === "keyframe") input.classList.toggle("edited", input.value !== input.dataset.original);
    });
    input.addEventListener("change", () => {
      if (!$("#auto").checked) return;
      clearTimeout(autoTimer);
      autoTimer = setTimeout(solve, AUTO_DELAY_MS);
    });
  }
}

// Edited keyframe targets only: the others follow the parameters (a new step length moves the
// landing target), as the problem's build() sets them.
function request() {
  const body = { params: {}, keyframes: {}, ipopt: {} };
  for (const input of document.querySelectorAll("[data-kind=param]")) body.params[input.dataset.name] = input.value;
  for (const input of document.querySelectorAll("[data-kind=ipopt]")) {
    body.ipopt[input.dataset.name.slice("ipopt.".length)] = input.value;
  }
  for (const kf of controls.keyframes) {
    const read = (id) => AXES.map((axis) => $(`#${CSS.escape(`${id}-${axis}`)}`).value);
    const edited = (id) => AXES.some((axis) => $(`#${CSS.escape(`${id}-${axis}`)}`).classList.contains("edited"));
    const targets = { frames: {} };
    if (kf.com && edited(`kf-${kf.index}-com`)) targets.com = read(`kf-${kf.index}-com`);
    for (const frame of Object.keys(kf.frames)) {
      const id = `kf-${kf.index}-frame-${frame}`;
      if (edited(id)) targets.frames[frame] = read(id);
    }
    if (targets.com || Object.keys(targets.frames).length) body.keyframes[String(kf.index)] = targets;
  }
  return body;
}

function showError(error) {
  for (const bad of document.querySelectorAll(".bad")) bad.classList.remove("bad");
  const box = $("#error");
  if (!error) {
    box.hidden = true;
    box.textContent = "";
    return;
  }
  box.hidden = false;
  const name = error.name ? ` (${error.name})` : "";
  box.textContent = `${error.kind || "error"}${name}: ${error.error}`;
  if (error.name) {
    for (const input of document.querySelectorAll("[data-name]")) {
      const field = input.dataset.name;
      if (error.name === field || error.name.startsWith(field + ".") || field.startsWith(error.name + ".")
          || error.name.startsWith(field + "_")) {
        input.classList.add("bad");
      }
    }
  }
}

async function solve() {
  try {
    await call("POST", "/api/solve", request());
    showError(null);
  } catch (error) {
    showError(error);
  }
  poll();
}

// ------------------------------------------------------------------ state
function plotCom(shown) {
  const svg = $("#com-plot");
  const com = shown ? shown.com : [];
  svg.dataset.com = JSON.stringify(com);
  svg.replaceChildren();
  if (com.length < 2) return;
  const t0 = com[0][0], t1 = com[com.length - 1][0];
  const values = com.flatMap((c) => [c[1], c[2]]);
  const lo = Math.min(...values), hi = Math.max(...values);
  const sx = (t) => 5 + 410 * (t - t0) / (t1 - t0 || 1);
  const sy = (v) => 145 - 140 * (v - lo) / (hi - lo || 1);
  [[1, "#1f77b4"], [2, "#d62728"]].forEach(([axis, colour]) => {
    const points = com.map((c) => `${sx(c[0]).toFixed(1)},${sy(c[axis]).toFixed(1)}`).join(" ");
    const line = document.createElementNS("http://www.w3.org/2000/svg", "polyline");
    line.setAttribute("points", points);
    line.setAttribute("fill", "none");
    line.setAttribute("stroke", colour);
    line.setAttribute("stroke-width", "1.5");
    line.setAttribute("vector-effect", "non-scaling-stroke");
    svg.append(line);
  });
}

function margins(row) {
  return Object.entries(row.margins).map(([foot, m]) => `${foot.replace("_foot", "")} ${fmt(m, 3)}`).join(", ");
}

function historyRow(row, shownId) {
  const tr = element("tr", { "data-id": row.id, class: `${row.outcome}${row.id === shownId ? " shown" : ""}` });
  const pick = element("input", { type: "checkbox", class: "ghost", "data-id": row.id });
  pick.checked = ghosts.includes(row.id);
  pick.disabled = !row.saved;
  pick.addEventListener("change", () => toggleGhost(row.id, pick.checked));
  const first = element("td");
  first.append(pick);
  const outcome = row.message ? `${row.outcome}: ${row.status}` : `${row.outcome}${row.status ? ": " + row.status : ""}`;
  const cells = [row.id, row.changes, outcome, row.start || "–", row.iterations ?? "–", fmt(row.duration),
                 fmt(row.objective), margins(row) || "–", fmt(row.solve_time, 3)];
  const names = ["id", "changes", "outcome", "start", "iterations", "duration", "objective", "margins", "solve"];
  tr.append(first, ...cells.map((c, i) => {
    const attributes = { class: names[i] };
    if (i === 2 && row.message) attributes.title = row.message;
    return element("td", attributes, String(c));
  }));
  const save = element("button", { type: "button", class: "save", "data-id": row.id }, "save");
  save.disabled = !row.saved;
  save.addEventListener("click", () => saveEntry(row.id));
  const last = element("td");
  last.append(save);
  tr.append(last);
  return tr;
}

async function toggleGhost(id, on) {
  let next = ghosts.filter((g) => g !== id);
  if (on) next = [...next, id].slice(-2);
  ghosts = next;
  ghostsPending++;
  const asked = ++ghostsAsked;
  try {
    const answer = await call("POST", "/api/ghosts", { ids: next });
    if (asked === ghostsAsked) ghosts = answer.ghosts;
    showError(null);
  } catch (error) {
    showError(error);
  } finally {
    ghostsPending--;
  }
  lastHistory = "";
  poll();
}

async function saveEntry(id) {
  const path = $("#save-path").value.trim() || `live-${controls.problem}-${id}.npz`;
  try {
    const saved = await call("POST", "/api/save", { id, path });
    $("#saved").textContent = `saved ${saved.path}`;
    showError(null);
  } catch (error) {
    showError(error);
  }
}

function showState(state) {
  const running = state.running;
  const history = state.history;
  if (running) {
    const last = running.iterations[running.iterations.length - 1];
    const it = last ? `iteration ${last.iteration}${last.restoration ? "r" : ""}  inf_pr ${fmt(last.inf_pr, 3)}  `
      + `inf_du ${fmt(last.inf_du, 3)}  objective ${fmt(last.objective, 6)}` : "";
    $("#progress").textContent = `solve #${running.id}: ${running.stage}  ${it}  ${running.elapsed.toFixed(1)} s`;
  } else {
    $("#progress").textContent = "idle";
  }
  const done = history.filter((h) => h.outcome !== "running");
  const latest = done[done.length - 1];
  const status = $("#status");
  status.className = latest ? latest.outcome : "";
  if (latest) {
    const head = `#${latest.id} ${latest.outcome}${latest.status ? " (" + latest.status + ")" : ""}`;
    const numbers = latest.iterations !== null && latest.outcome !== "refused"
      ? `, ${latest.iterations} iterations${latest.start ? ", " + latest.start : ""}`
        + `${latest.solver === "kept" ? " (Ipopt kept)" : ""}, solve ${fmt(latest.solve_time, 3)} s,`
        + ` wall ${fmt(latest.wall_time, 3)} s, T ${fmt(latest.duration)} s, CWC margin ${margins(latest) || "–"}`
      : "";
    status.textContent = head + numbers + (latest.message ? `\n${latest.message}` : "");
  }
  $("#scene").classList.toggle("stale", state.stale);
  $("#stale-note").hidden = !state.stale;
  if (!ghostsPending) ghosts = state.ghosts;
  const key = JSON.stringify([history, ghosts, state.shown && state.shown.id]);
  if (key !== lastHistory) {
    lastHistory = key;
    const body = $("#history tbody");
    body.replaceChildren(...history.slice().reverse().map((row) => historyRow(row, state.shown && state.shown.id)));
    plotCom(state.shown);
  }
}

async function poll() {
  try {
    showState(await call("GET", "/api/state"));
  } catch (error) {
    $("#progress").textContent = `server unreachable (${error.error || error})`;
  }
}

async function start() {
  buildControls(await call("GET", "/api/controls"));
  $("#solve").addEventListener("click", solve);
  $("#cancel").addEventListener("click", async () => { await call("POST", "/api/cancel", {}); poll(); });
  $("#reset").addEventListener("click", () => {
    for (const input of document.querySelectorAll("[data-kind=keyframe]")) {
      input.value = input.dataset.original;
      input.classList.remove("edited");
    }
  });
  const beat = () => call("POST", "/api/heartbeat", {}).catch(() => {});
  beat();
  setInterval(beat, HEARTBEAT_MS);
  setInterval(poll, POLL_MS);
  poll();
}

start();
