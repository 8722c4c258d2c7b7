// The landing page: the library with each motion's verdict, the robot's state, play and stop.
// Plain JavaScript over the REST API; live through Server-Sent Events. No build step.
"use strict";

const token = new URLSearchParams(location.search).get("token");
const headers = token ? { Authorization: `Bearer ${token}` } : {};
const withToken = (url) => (token ? `${url}${url.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : url);
const $ = (id) => document.getElementById(id);

let robot = null; // the last robot summary, or null without a link
let motions = [];

async function api(method, path, body) {
  const response = await fetch(path, {
    method,
    headers: { ...headers, ...(body ? { "Content-Type": "application/json" } : {}) },
    body: body ? JSON.stringify(body) : undefined,
  });
  const data = response.status === 204 ? null : await response.json().catch(() => null);
  if (!response.ok) {
    const detail = data && data.detail;
    throw new Error(typeof detail === "string" ? detail : `${method} ${path}: ${response.status}`);
  }
  return data;
}

function say(text) {
  $("robot-message").textContent = text;
}

function verdict(entry) {
  if (!entry.approved) return ["rejected", "not approved"];
  if (entry.warnings) return ["warned", `approved, ${entry.warnings} warning${entry.warnings > 1 ? "s" : ""}`];
  return ["approved", "approved"];
}

function renderMotions() {
  const body = $("motions");
  body.replaceChildren();
  if (!motions.length) {
    body.innerHTML = '<tr><td colspan="5">The library is empty.</td></tr>';
    return;
  }
  for (const entry of motions) {
    const row = document.createElement("tr");
    row.dataset.name = entry.name;
    const [kind, text] = verdict(entry);
    const cells = [
      ["name", entry.name + (entry.loop ? " ⟳" : "")],
      ["duration", `${entry.duration_s.toFixed(2)} s`],
      [`verdict ${kind}`, text],
      ["description", entry.description],
    ];
    for (const [cls, value] of cells) {
      const cell = document.createElement("td");
      cell.className = cls;
      cell.textContent = value;
      row.append(cell);
    }
    const play = document.createElement("button");
    play.type = "button";
    play.textContent = "Play";
    play.setAttribute("aria-label", `Play ${entry.name}`);
    const why = !entry.approved ? "not approved by its review"
      : !robot || !robot.connected ? "no robot connected" : "";
    play.disabled = Boolean(why);
    play.title = why || `Play ${entry.name} on the robot`;
    play.addEventListener("click", () => playMotion(entry));
    const cell = document.createElement("td");
    cell.append(play);
    row.append(cell);
    body.append(row);
  }
}

async function loadMotions() {
  try {
    motions = await api("GET", "/api/motions");
    renderMotions();
  } catch (error) {
    $("motions").innerHTML = "";
    say(`Could not load the library: ${error.message}`);
  }
}

async function playMotion(entry) {
  try {
    await api("POST", "/api/robot/play", { name: entry.name, sha256: entry.sha256 });
    say(`Playing ${entry.name}.`);
  } catch (error) {
    say(`Not played: ${error.message}`);
  }
}

const FIRMWARES = { c: "the C firmware core", python: "the Python reference firmware" };

function renderRobot(summary) {
  robot = summary;
  const state = summary ? summary.state : "none";
  const twin = summary && summary.twin_firmware ? ` (${FIRMWARES[summary.twin_firmware]})` : "";
  const warning = summary && summary.warning ? `; warning: ${summary.warning}` : "";
  const calibration = summary && summary.calibration ? `; ${summary.calibration}` : "";
  $("robot-connection").textContent = !summary ? "no robot link"
    : summary.connected ? `${summary.url}${twin}${calibration}${warning}`
    : `disconnected${summary.error ? `: ${summary.error}` : ""}${warning}`;
  $("robot-state").textContent = state;
  $("robot-state").dataset.state = state;
  $("robot-motion").textContent = summary && summary.motion ? summary.motion : "–";
  $("robot-buffer").textContent = summary && summary.buffer_ms != null
    ? `${summary.buffer_ms.toFixed(0)} ms queued` : "–";
  $("stop").disabled = $("estop").disabled = !summary || !summary.connected;
}

async function loadRobot() {
  try {
    renderRobot(await api("GET", "/api/robot"));
  } catch {
    renderRobot(null);
  }
  renderMotions();
}

function listen() {
  const library = new EventSource(withToken("/api/events"));
  library.addEventListener("motion", loadMotions);
  const live = new EventSource(withToken("/api/robot/telemetry?rate_hz=10"));
  let last = 0;
  live.addEventListener("robot", (event) => {
    const summary = JSON.parse(event.data);
    const changed = !robot || robot.connected !== summary.connected;
    renderRobot(summary);
    const now = performance.now();
    if (changed || now - last > 1000) { // play buttons follow the connection
      last = now;
      renderMotions();
    }
  });
  live.onerror = () => {}; // EventSource reconnects by itself; the last state stays shown
}

async function start() {
  $("stop").addEventListener("click", () => api("POST", "/api/robot/stop").then(() => say("Stopping."), (e) => say(e.message)));
  $("estop").addEventListener("click", () => api("POST", "/api/robot/estop").then(() => say("E-stop: holding."), (e) => say(e.message)));
  try {
    const info = await api("GET", "/api/info");
    $("footer").textContent = `ixi-studio ${info.versions.ixi_studio} · robot profile ${info.profile.name} ${info.profile.fingerprint.slice(0, 12)} · plant ${info.plant} · library ${info.library.folder}`;
    if (info.editor_url) {
      $("editor-link").href = info.editor_url;
      $("editor-link").hidden = false;
    }
  } catch (error) {
    $("footer").textContent = `The service did not answer: ${error.message}`;
  }
  await loadRobot();
  await loadMotions();
  listen();
}

start();
