// The curve editor and dope sheet: a motion's six channels as curves over time, coloured per
// sample by feasibility, with keys to drag in time and value, bezier handles, snapping,
// selection, copy/paste and undo; the soundtrack's waveform and beat grid, and playback with
// the sound. Plain JavaScript over the REST API (no build step):
//   GET  /api/motions/NAME           the ixi-motion/2 document (degrees), its sha256 as the ETag
//   GET  /api/motions/NAME/samples   the samples in file units and a class per sample
//   PUT  /api/motions/NAME           save, If-Match the version it started from (409: conflict)
//   GET  /api/events                 library changes: follow edits made elsewhere
//   GET  /api/motions/NAME/soundtrack[/analysis]   the sound for <audio>; its waveform and beat
// Test hook: window.__curves (state, keyScreenPosition, handleScreenPosition, play, ...).

const CHANNELS = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"];
const LABELS = { x_mm: "x mm", y_mm: "y mm", z_mm: "z mm", roll_deg: "roll °", pitch_deg: "pitch °", yaw_deg: "yaw °" };
const MIN_SPAN = { x_mm: 4, y_mm: 4, z_mm: 4, roll_deg: 10, pitch_deg: 10, yaw_deg: 10 };
const CLASS_COLOURS = ["#22a046", "#f0a000", "#dc1e1e"]; // feasible, caution, infeasible
const SELECTED = "#f08c00";
const PLAYHEAD = "#2b6cb0";
const GUTTER = 86, RULER_H = 24, DOPE_ROW = 16, DOPE_ROWS = 7, HIT_PX = 7, SNAP_PX = 8;
const SAVE_EVERY_MS = 100, MIN_GAP_S = 0.005, MAX_DURATION_S = 600;
const WAVE_H = 56, WAVE_BINS = 8000, WAVE_COLOUR = "#6741d9", BEAT_LINE = "rgba(43, 108, 176, 0.16)";
const MIN_BEAT_PX = 4; // beats closer than this on the screen are not drawn: a grey wash says nothing
const AUDIO_WAIT_MS = 1500; // the playhead waits this long for the sound to start, then runs without it
const POINTS_PER_COLUMN = 2, MIN_POINTS = 1000, MAX_POINTS = 4000; // samples asked for: see samplePoints

const token = new URLSearchParams(location.search).get("token");
const authHeaders = token ? { Authorization: `Bearer ${token}` } : {};
const withToken = (url) => (token ? `${url}${url.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : url);
const $ = (id) => document.getElementById(id);
const clone = (value) => JSON.parse(JSON.stringify(value));
const round = (value, step) => Number((Math.round(value / step) * step).toFixed(10)); // no 1.5010000000000001

const S = {
  name: new URLSearchParams(location.search).get("motion") || "",
  doc: null, sha: null, samples: null, known: new Set(), eventSha: null,
  selection: new Set(), active: null, playhead: 0, view: { t0: 0, t1: 1 }, ranges: {},
  drag: null, undo: [], redo: [], clipboard: null,
  saving: false, pending: false, lastSaveAt: 0, saveTimer: null, status: "", error: "", samplesSeq: 0, drawnVertices: 0,
  sound: { key: null, analysis: null, error: "", columns: 0, peak: 1 },
  play: { on: false, audio: "none", t0: 0, at: 0, requestedAt: 0, raf: 0 },
};
const canvas = $("curves");
const onScreen = canvas.getContext("2d");
// Everything but the playhead is drawn on a layer off the screen, so that playing (or moving
// the playhead) only copies it and draws one line: the curves take far longer than a frame to
// draw where the browser renders in software.
const layer = document.createElement("canvas");
const ctx = layer.getContext("2d");
// The curves have a layer of their own, drawn again only when the samples, the view, the
// ranges or the size change: a drag's moves redraw the keys over the same curves.
const curvesLayer = document.createElement("canvas");
const cctx = curvesLayer.getContext("2d");
let curvesKey = null;

// ---------------------------------------------------------------- the API

async function api(method, path, { body, headers = {} } = {}) {
  const response = await fetch(path, {
    method,
    headers: { ...authHeaders, ...headers, ...(body ? { "Content-Type": "application/json" } : {}) },
    body: body ? JSON.stringify(body) : undefined,
  });
  const data = await response.json().catch(() => null);
  return { status: response.status, ok: response.ok, data, etag: response.headers.get("ETag") };
}

function detailOf(answer) {
  const detail = answer.data && answer.data.detail;
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) return detail.map((e) => `${(e.loc || []).join(".")}: ${e.msg}`).join("; ");
  return `status ${answer.status}`;
}

function say(text, kind = "") {
  S.status = text;
  $("status").textContent = text;
  $("status").title = text;
  $("status").dataset.kind = kind;
}

async function load() {
  // The samples are asked for at once: the service computes them while the motion comes.
  const early = askSamples().catch(() => null);
  const answer = await api("GET", `/api/motions/${encodeURIComponent(S.name)}`);
  if (!answer.ok) { S.error = detailOf(answer); say(`Cannot open ${S.name}: ${S.error}`, "error"); return; }
  S.doc = answer.data;
  S.sha = answer.etag.replaceAll('"', "");
  S.known.add(S.sha);
  S.selection = new Set([...S.selection].filter((k) => k < S.doc.keyframes.length));
  $("motion-name").textContent = S.name;
  fitView();
  say("Loaded.");
  followSoundtrack();
  await fetchSamples(early);
}

function samplePoints() {
  // The curves are drawn a pixel column at a time (drawCurve): more than two points a column
  // of the whole motion's width would only be parsed, not seen. A thinned point carries the
  // worst class of the samples it stands for, so no red sample is lost.
  const columns = (size().w - GUTTER - 12) * (window.devicePixelRatio || 1);
  return Math.round(Math.max(MIN_POINTS, Math.min(MAX_POINTS, POINTS_PER_COLUMN * columns)));
}

function askSamples() {
  const review = $("with-review").checked ? "&review=true" : "";
  return api("GET", `/api/motions/${encodeURIComponent(S.name)}/samples?max_points=${samplePoints()}${review}`);
}

async function fetchSamples(asked = null) {
  // ``asked``: a request sent before the version it should be of was known (load's).
  const want = S.sha;
  const answer = await (asked || askSamples());
  const current = answer && answer.ok && answer.data.sha256 === S.sha;
  if (asked && !current && want === S.sha) return fetchSamples(); // another version: ask again
  if (!current || want !== S.sha) return; // a later one follows
  S.samples = answer.data;
  S.samplesSeq += 1;
  if (!S.drag) fitRanges();
  draw();
}

// ---------------------------------------------------------------- the soundtrack

function soundtrack() { return (S.doc && S.doc.soundtrack) || null; }
function soundOffset() { const track = soundtrack(); return track ? track.offset_s || 0 : 0; }

function followSoundtrack() {
  // The analysis costs the service a pass over the sound: ask again only when the reference
  // changes (an import, a new tempo or offset), not after every edit of the keys.
  const track = soundtrack(), key = track ? JSON.stringify(track) : null;
  if (key === S.sound.key) return;
  S.sound = { key, analysis: null, error: "", columns: 0, peak: 1 };
  const audio = $("sound");
  if (S.play.on) pause();
  if (!track) { audio.removeAttribute("src"); audio.load(); draw(); return; }
  // The version in the URL: a new import is a new file under the same name, never a cached one.
  audio.src = withToken(`/api/motions/${encodeURIComponent(S.name)}/soundtrack?v=${S.sha}`);
  fetchAnalysis(key);
}

async function fetchAnalysis(key) {
  const answer = await api("GET", `/api/motions/${encodeURIComponent(S.name)}/soundtrack/analysis?bins=${WAVE_BINS}`);
  if (S.sound.key !== key) return; // the soundtrack changed meanwhile: a later one follows
  if (answer.ok) {
    const wave = answer.data.waveform;
    S.sound.analysis = answer.data;
    S.sound.peak = Math.max(1e-6, ...wave.max.map(Math.abs), ...wave.min.map(Math.abs));
  } else { S.sound.error = detailOf(answer); say(`No waveform: ${S.sound.error}`, "warn"); }
  draw();
}

function beatGrid() {
  // The analysis knows the beat's phase in the sound; without it (a sound the studio cannot
  // read) the tempo alone is drawn, its first beat at the sound's start.
  const track = soundtrack(), a = S.sound.analysis;
  if (!track) return null;
  if (a) return { period: 60 / a.tempo_bpm, phase: a.beat_offset_s, tempo: a.tempo_bpm };
  if (!track.tempo_bpm) return null;
  const period = 60 / track.tempo_bpm;
  return { period, phase: (((-soundOffset()) % period) + period) % period, tempo: track.tempo_bpm };
}

function beats(t0 = 0, t1 = duration()) {
  // The beats phase + k·period in [max(0, t0), t1], in the motion's time.
  const grid = beatGrid(), out = [];
  if (!grid) return out;
  for (let k = Math.ceil((Math.max(0, t0) - grid.phase) / grid.period - 1e-9); out.length < 5000; k++) {
    const t = grid.phase + k * grid.period;
    if (t > t1 + 1e-9) break;
    if (t >= 0) out.push(t);
  }
  return out;
}

// ---------------------------------------------------------------- playback

function togglePlay() { if (S.play.on) pause(); else play(); }

function play() {
  if (!S.doc || S.play.on) return;
  if (S.playhead >= duration() - 1e-3) S.playhead = 0; // at the end: play from the start
  const now = performance.now();
  S.play = { on: true, audio: "none", t0: S.playhead, at: now, requestedAt: now, raf: 0 };
  syncAudio(S.playhead);
  S.play.raf = requestAnimationFrame(tick);
  updateControls();
}

function pause() {
  const p = S.play;
  cancelAnimationFrame(p.raf);
  p.on = false;
  if (p.audio === "playing" || p.audio === "starting") p.audio = "paused";
  $("sound").pause();
  updateControls(); draw();
}

function syncAudio(t) {
  // The sound to the playhead's place in it (sound time = motion time + offset_s).
  const audio = $("sound"), p = S.play;
  if (!soundtrack() || !audio.getAttribute("src")) { p.audio = "none"; return; }
  const at = t + soundOffset(), end = Number.isFinite(audio.duration) ? audio.duration : Infinity;
  if (at < 0 || at >= end) { audio.pause(); p.audio = at < 0 ? "waiting" : "ended"; return; }
  audio.currentTime = at;
  if (!audio.paused) return; // playing already: the seek is enough
  p.audio = "starting"; p.requestedAt = performance.now();
  audio.play().then(() => { if (S.play === p && p.on) p.audio = "playing"; }, (error) => refused(p, error));
}

function refused(p, error) {
  if (S.play !== p || !p.on || error.name === "AbortError") return; // paused meanwhile
  p.t0 = S.playhead; p.at = performance.now(); // the clock takes over where the playhead is
  if (error.name === "NotAllowedError") {
    p.audio = "refused";
    say("The browser refused to play the sound (autoplay): the playhead runs without it; click Play to hear it.", "warn");
  } else {
    p.audio = "error";
    say(`The sound cannot be played: ${error.message || error.name}`, "error");
  }
}

function tick(now) {
  const p = S.play, audio = $("sound");
  if (!p.on) return;
  let t;
  if (p.audio === "playing" && !audio.paused && !audio.ended) {
    // The sound is the clock while it plays: the playhead follows it, and the clock is kept
    // on it so that it goes on from there when the sound ends.
    t = audio.currentTime - soundOffset(); p.t0 = t; p.at = now;
  } else if (p.audio === "starting" && now - p.requestedAt < AUDIO_WAIT_MS) {
    t = p.t0; p.at = now; // hold still until the sound starts, so that both start together
  } else {
    if (p.audio === "playing") p.audio = "ended";
    t = p.t0 + (now - p.at) / 1000;
  }
  if (p.audio === "waiting" && t + soundOffset() >= 0) syncAudio(t);
  if (t >= duration()) {
    if (!S.doc.loop) { S.playhead = duration(); pause(); return; }
    t = 0; p.t0 = 0; p.at = now; syncAudio(0);
  }
  S.playhead = t;
  present();
  p.raf = requestAnimationFrame(tick);
}

function seek(t) {
  S.playhead = Math.max(0, Math.min(duration(), t));
  const p = S.play;
  if (p.on) {
    p.t0 = S.playhead; p.at = performance.now();
    if (p.audio !== "refused" && p.audio !== "error") syncAudio(S.playhead); // asked once a play
  }
  present();
}

// ---------------------------------------------------------------- saving

function scheduleSave(now = false) {
  S.pending = true;
  if (S.saving) return; // saved when the one in flight returns
  clearTimeout(S.saveTimer);
  const wait = now ? 0 : Math.max(0, S.lastSaveAt + SAVE_EVERY_MS - performance.now());
  if (wait === 0) save(); // sent now, before the caller redraws (tens of ms in software)
  else S.saveTimer = setTimeout(save, wait);
}

async function save() {
  if (!S.pending || S.saving) return;
  S.pending = false;
  S.saving = true;
  S.lastSaveAt = performance.now();
  say("Saving…", "busy");
  const answer = await api("PUT", `/api/motions/${encodeURIComponent(S.name)}`,
    { body: S.doc, headers: { "If-Match": `"${S.sha}"` } });
  S.saving = false;
  if (answer.ok) {
    S.sha = answer.data.sha256;
    S.known.add(S.sha);
    S.error = "";
    say(S.pending ? "Saving…" : "Saved.", S.pending ? "busy" : "");
    fetchSamples();
  } else {
    S.error = detailOf(answer);
    S.pending = false;
    say(answer.status === 409 ? "Changed elsewhere: reloaded." : `Not saved: ${S.error}`, "error");
    await load();
  }
  if (S.pending) scheduleSave();
  else followLibrary();
  updateControls();
}

function listen() {
  const events = new EventSource(withToken("/api/events"));
  events.addEventListener("motion", (event) => {
    const change = JSON.parse(event.data);
    if (change.name !== S.name) return;
    if (change.sha256 === null) { say("Deleted from the library.", "error"); return; }
    S.eventSha = change.sha256;
    followLibrary();
  });
}

function followLibrary() {
  // Our own saves come back as events too: only an unknown version is someone else's edit.
  if (S.saving || S.pending || S.drag || !S.eventSha || S.known.has(S.eventSha)) return;
  S.undo = []; S.redo = [];
  S.eventSha = null;
  load().then(() => say("Changed in the library: reloaded."));
}

// ---------------------------------------------------------------- edits and history

function beginEdit() {
  S.undo.push(clone(S.doc));
  if (S.undo.length > 200) S.undo.shift();
  S.redo = [];
}

function commit(now = false) {
  scheduleSave(now);
  updateControls();
  draw();
}

function undo(redo = false) {
  const [from, to] = redo ? [S.redo, S.undo] : [S.undo, S.redo];
  if (!from.length) return;
  to.push(clone(S.doc));
  S.doc = from.pop();
  S.selection = new Set([...S.selection].filter((k) => k < S.doc.keyframes.length));
  commit(true);
}

function keyframes() { return S.doc.keyframes; }
function duration() { const k = keyframes(); return k[k.length - 1].t_s; }

function setValue(k, ch, value) {
  const frames = keyframes();
  frames[k][ch] = value;
  // A loop ends where it starts: its first and last keys are one pose.
  if (S.doc.loop && (k === 0 || k === frames.length - 1)) frames[k === 0 ? frames.length - 1 : 0][ch] = value;
}

function validTimes(times) {
  if (times[0] !== 0 || times[times.length - 1] > MAX_DURATION_S) return false;
  for (let i = 1; i < times.length; i++) if (!(times[i] - times[i - 1] >= MIN_GAP_S - 1e-9)) return false;
  return true;
}

function applyTimes(times) {
  if (!validTimes(times)) return false;
  keyframes().forEach((frame, i) => { frame.t_s = round(times[i], 1e-4); });
  return true;
}

function deleteSelection() {
  const last = keyframes().length - 1;
  const doomed = [...S.selection].filter((k) => k !== 0 && !(S.doc.loop && k === last));
  if (!doomed.length || keyframes().length - doomed.length < 2) { say("Keep the first key and at least two.", "error"); return; }
  beginEdit();
  S.doc.keyframes = keyframes().filter((_, i) => !doomed.includes(i));
  S.selection.clear();
  commit(true);
}

function copyPose() {
  const k = firstSelected();
  if (k === null) return;
  S.clipboard = Object.fromEntries(CHANNELS.map((ch) => [ch, keyframes()[k][ch]]));
  say(`Copied the pose of key ${k}.`);
}

function pastePose() {
  if (!S.clipboard) return;
  beginEdit();
  const frames = keyframes();
  let k = frames.findIndex((f) => Math.abs(f.t_s - S.playhead) < 1e-3);
  if (k < 0) {
    const after = frames.findIndex((f) => f.t_s > S.playhead);
    const at = after < 0 ? frames.length : after;
    const before = frames[Math.max(0, at - 1)];
    frames.splice(at, 0, { ...clone(before), t_s: round(S.playhead, 1e-4), handles: undefined });
    delete frames[at].handles;
    k = at;
  }
  CHANNELS.forEach((ch) => setValue(k, ch, S.clipboard[ch]));
  S.selection = new Set([k]);
  commit(true);
}

function setInterpolation(kind) {
  if (!S.selection.size) return;
  beginEdit();
  S.selection.forEach((k) => { keyframes()[k].interpolation = kind; });
  commit(true);
}

function autoHandles() {
  beginEdit();
  S.selection.forEach((k) => { delete keyframes()[k].handles; });
  commit(true);
}

function scaleSelection(factor) {
  const chosen = [...S.selection].sort((a, b) => a - b);
  if (chosen.length < 2 || !(factor > 0)) return;
  const origin = keyframes()[chosen[0]].t_s;
  const times = keyframes().map((f, i) => (S.selection.has(i) ? origin + (f.t_s - origin) * factor : f.t_s));
  beginEdit();
  if (!applyTimes(times)) { S.undo.pop(); say("That scale would reorder keys.", "error"); return; }
  commit(true);
}

function firstSelected() {
  return S.selection.size ? Math.min(...S.selection) : null;
}

// ---------------------------------------------------------------- geometry of the canvas

// The canvas's size, read once a draw: clientWidth is a layout read, and the geometry below
// (xOf, yOf, ...) asks for it for every point (it cost 90 % of a redraw).
let sized = null;
function size() { return sized || { w: canvas.clientWidth, h: canvas.clientHeight }; }
function withSize(fn) {
  const outer = sized;
  sized = outer || { w: canvas.clientWidth, h: canvas.clientHeight };
  try { fn(); } finally { sized = outer; }
}
function dopeTop() { return RULER_H; }
function lanesTop() { return RULER_H + DOPE_ROW * DOPE_ROWS + 6; }
function waveHeight() { return S.sound.analysis ? WAVE_H : 0; }
function laneHeight() { return Math.max(40, (size().h - lanesTop() - waveHeight()) / CHANNELS.length); }
function waveTop() { return lanesTop() + CHANNELS.length * laneHeight(); }
function laneTop(ch) { return lanesTop() + CHANNELS.indexOf(ch) * laneHeight(); }
function pxPerS() { return (size().w - GUTTER - 12) / (S.view.t1 - S.view.t0); }
function xOf(t) { return GUTTER + (t - S.view.t0) * pxPerS(); }
function tOf(x) { return S.view.t0 + (x - GUTTER) / pxPerS(); }

function yOf(ch, value) {
  const [lo, hi] = S.ranges[ch] || [-1, 1];
  const top = laneTop(ch) + 6, bottom = laneTop(ch) + laneHeight() - 6;
  return bottom - ((value - lo) / (hi - lo)) * (bottom - top);
}

function unitsPerPixel(ch) {
  const [lo, hi] = S.ranges[ch] || [-1, 1];
  return (hi - lo) / (laneHeight() - 12);
}

function fitView() {
  const d = duration();
  S.view = { t0: -0.03 * d, t1: 1.03 * d };
}

function fitRanges() {
  for (const ch of CHANNELS) {
    const values = keyframes().map((f) => f[ch]).concat(S.samples ? S.samples.channels[ch] : []);
    let lo = Math.min(...values), hi = Math.max(...values);
    const mid = (lo + hi) / 2, span = Math.max(hi - lo, MIN_SPAN[ch]) * 1.15;
    S.ranges[ch] = [mid - span / 2, mid + span / 2];
  }
}

function dopeRowY(row) { return dopeTop() + row * DOPE_ROW + DOPE_ROW / 2; }

function channelAt(y) {
  if (y < lanesTop()) return null;
  return CHANNELS[Math.min(CHANNELS.length - 1, Math.floor((y - lanesTop()) / laneHeight()))];
}

// ---------------------------------------------------------------- handles of bezier keys

function handleSides(k) {
  const frames = keyframes();
  const sides = [];
  if (k > 0 && frames[k - 1].interpolation === "bezier") sides.push("in");
  if (k < frames.length - 1 && frames[k].interpolation === "bezier") sides.push("out");
  return sides;
}

function sampledValue(ch, t) {
  const s = S.samples;
  if (!s) return null;
  let i = s.t_s.findIndex((x) => x >= t);
  if (i < 0) i = s.t_s.length - 1;
  if (i === 0) return s.channels[ch][0];
  const [t0, t1] = [s.t_s[i - 1], s.t_s[i]];
  const u = t1 > t0 ? (t - t0) / (t1 - t0) : 0;
  return s.channels[ch][i - 1] * (1 - u) + s.channels[ch][i] * u;
}

function handleOf(k, ch, side) {
  // A given handle as the file has it; an absent (auto) one as the curve leaves the key.
  const frames = keyframes();
  const given = frames[k].handles && frames[k].handles[ch] && frames[k].handles[ch][side];
  if (given) return { ...given, given: true };
  const h = side === "out" ? frames[k + 1].t_s - frames[k].t_s : frames[k - 1].t_s - frames[k].t_s;
  const dt = h / 3, probe = Math.sign(dt) * Math.min(Math.abs(dt), 0.01);
  const there = sampledValue(ch, frames[k].t_s + probe);
  const slope = there === null ? 0 : (there - frames[k][ch]) / probe;
  return { dt_s: dt, dvalue: slope * dt, given: false };
}

function setHandle(k, ch, side, dt, dvalue) {
  const frame = keyframes()[k];
  frame.handles = frame.handles || {};
  frame.handles[ch] = frame.handles[ch] || {};
  frame.handles[ch][side] = { dt_s: round(dt, 1e-4), dvalue: round(dvalue, 1e-4) };
}

function handleScreen(k, ch, side) {
  const frame = keyframes()[k], hd = handleOf(k, ch, side);
  const dx = hd.dt_s * pxPerS(), dy = yOf(ch, frame[ch] + hd.dvalue) - yOf(ch, frame[ch]);
  const length = Math.hypot(dx, dy), shown = Math.min(1, 60 / Math.max(length, 1e-9)); // drawn at most 60 px long
  return { x: xOf(frame.t_s) + dx * shown, y: yOf(ch, frame[ch]) + dy * shown, shown };
}

// ---------------------------------------------------------------- drawing

function draw() { withSize(drawAll); }

function drawAll() {
  const { w, h } = size();
  const dpr = window.devicePixelRatio || 1;
  for (const c of [canvas, layer, curvesLayer]) {
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    }
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  if (S.doc) {
    drawLanes();
    drawWaveform();
    drawBeatGrid();
    drawRuler();
    drawDopeSheet();
    drawCurves();
    CHANNELS.forEach(drawKeys);
    drawHandles();
    drawBox();
  }
  present();
}

function present() { withSize(presentLayer); }

function presentLayer() {
  // The layer as drawn last, and the playhead over it.
  const dpr = window.devicePixelRatio || 1;
  onScreen.setTransform(1, 0, 0, 1, 0, 0);
  onScreen.clearRect(0, 0, canvas.width, canvas.height);
  onScreen.drawImage(layer, 0, 0);
  onScreen.setTransform(dpr, 0, 0, dpr, 0, 0);
  if (S.doc) drawPlayhead(onScreen);
}

function niceStep(pixelsPerUnit, minPx) {
  const raw = minPx / pixelsPerUnit, p = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
}

function drawRuler() {
  const { w } = size();
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, RULER_H);
  ctx.strokeStyle = "#d9dee6"; ctx.beginPath(); ctx.moveTo(0, RULER_H - 0.5); ctx.lineTo(w, RULER_H - 0.5); ctx.stroke();
  ctx.fillStyle = "#5b6575"; ctx.font = "11px system-ui, sans-serif"; ctx.textAlign = "center";
  const step = niceStep(pxPerS(), 60);
  for (let t = Math.ceil(S.view.t0 / step) * step; t <= S.view.t1; t += step) {
    const x = xOf(t);
    if (x < GUTTER) continue;
    ctx.fillRect(x, RULER_H - 7, 1, 7);
    ctx.fillText(`${+t.toFixed(3)} s`, x, 13);
  }
  ctx.fillStyle = "#9aa3b0";
  for (const t of visibleBeats()) ctx.fillRect(xOf(t), RULER_H - 4, 1, 4);
}

function visibleBeats() {
  const grid = beatGrid();
  if (!grid || grid.period * pxPerS() < MIN_BEAT_PX) return [];
  return beats(S.view.t0, S.view.t1);
}

function drawBeatGrid() {
  const bottom = waveTop() + waveHeight();
  ctx.strokeStyle = BEAT_LINE; ctx.lineWidth = 1; ctx.beginPath();
  for (const t of visibleBeats()) {
    const x = Math.round(xOf(t)) + 0.5;
    if (x < GUTTER) continue;
    ctx.moveTo(x, lanesTop()); ctx.lineTo(x, bottom);
  }
  ctx.stroke();
}

function drawWaveform() {
  // One column a pixel: the lowest and highest sample of the bins under it, in the motion's
  // time (a bin at s seconds of the sound is at s − offset_s), scaled to the sound's peak.
  const a = S.sound.analysis;
  S.sound.columns = 0;
  if (!a) return;
  const { w } = size(), top = waveTop(), mid = top + WAVE_H / 2, wave = a.waveform, n = wave.times_s.length;
  ctx.fillStyle = "#fbfaff"; ctx.fillRect(0, top, w, WAVE_H);
  ctx.strokeStyle = "#d9dee6"; ctx.beginPath(); ctx.moveTo(0, top + 0.5); ctx.lineTo(w, top + 0.5); ctx.stroke();
  ctx.fillStyle = "#1d2430"; ctx.font = "11px system-ui, sans-serif"; ctx.textAlign = "left";
  ctx.fillText("sound", 8, top + 16);
  ctx.fillStyle = "#5b6575"; ctx.fillText(`${+a.tempo_bpm.toFixed(1)} BPM`, 8, top + 30);
  if (!n) return;
  const scale = (WAVE_H / 2 - 4) / S.sound.peak, half = n > 1 ? (wave.times_s[1] - wave.times_s[0]) / 2 : a.sound.duration_s / 2;
  const shift = soundOffset();
  let column = null, lo = 0, hi = 0;
  const flush = () => {
    if (column === null) return;
    ctx.rect(column, mid - hi * scale, 1, Math.max(1, (hi - lo) * scale));
    S.sound.columns += 1;
  };
  ctx.beginPath();
  for (let i = 0; i < n; i++) {
    const t = wave.times_s[i] - shift;
    const x0 = Math.max(GUTTER, Math.floor(xOf(t - half))), x1 = Math.min(w, Math.max(x0 + 1, Math.ceil(xOf(t + half))));
    for (let x = x0; x < x1; x++) {
      if (x !== column) { flush(); column = x; lo = wave.min[i]; hi = wave.max[i]; }
      else { lo = Math.min(lo, wave.min[i]); hi = Math.max(hi, wave.max[i]); }
    }
  }
  flush();
  ctx.fillStyle = WAVE_COLOUR; ctx.fill(); // one path: a rectangle a column is slow in software
}

function drawDopeSheet() {
  const { w } = size();
  ctx.fillStyle = "#fbfcfd"; ctx.fillRect(0, dopeTop(), w, DOPE_ROW * DOPE_ROWS);
  ctx.font = "11px system-ui, sans-serif"; ctx.textAlign = "left";
  ["keys", ...CHANNELS].forEach((row, r) => {
    const y = dopeRowY(r);
    ctx.fillStyle = "#5b6575"; ctx.fillText(r === 0 ? "keys" : LABELS[row], 8, y + 4);
    ctx.strokeStyle = "#eef0f4"; ctx.beginPath(); ctx.moveTo(GUTTER, y + DOPE_ROW / 2); ctx.lineTo(w, y + DOPE_ROW / 2); ctx.stroke();
    keyframes().forEach((f, k) => diamond(xOf(f.t_s), y, r === 0 ? 6 : 4.5, S.selection.has(k)));
  });
}

function diamond(x, y, r, selected) {
  ctx.beginPath();
  ctx.moveTo(x, y - r); ctx.lineTo(x + r, y); ctx.lineTo(x, y + r); ctx.lineTo(x - r, y); ctx.closePath();
  ctx.fillStyle = selected ? SELECTED : "#e9ecf1"; ctx.fill();
  ctx.strokeStyle = selected ? "#a35a00" : "#5b6575"; ctx.lineWidth = 1; ctx.stroke();
}

function drawLanes() {
  const { w } = size();
  ctx.font = "11px system-ui, sans-serif";
  CHANNELS.forEach((ch, i) => {
    const top = laneTop(ch), hgt = laneHeight();
    ctx.fillStyle = i % 2 ? "#f4f6f9" : "#ffffff"; ctx.fillRect(0, top, w, hgt);
    ctx.fillStyle = "#1d2430"; ctx.textAlign = "left"; ctx.fillText(LABELS[ch], 8, top + 16);
    const [lo, hi] = S.ranges[ch] || [-1, 1];
    ctx.fillStyle = "#5b6575"; ctx.textAlign = "right";
    ctx.fillText(hi.toFixed(1), GUTTER - 6, top + 12); ctx.fillText(lo.toFixed(1), GUTTER - 6, top + hgt - 4);
    if (lo < 0 && hi > 0) {
      ctx.strokeStyle = "#d9dee6"; ctx.beginPath();
      ctx.moveTo(GUTTER, yOf(ch, 0)); ctx.lineTo(w, yOf(ch, 0)); ctx.stroke();
    }
  });
}

function drawCurves() {
  const { w, h } = size(), dpr = window.devicePixelRatio || 1;
  const key = JSON.stringify([S.samplesSeq, w, h, dpr, S.view, S.ranges, waveHeight()]);
  if (key !== curvesKey) {
    curvesKey = key;
    cctx.setTransform(1, 0, 0, 1, 0, 0);
    cctx.clearRect(0, 0, curvesLayer.width, curvesLayer.height);
    cctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    S.drawnVertices = 0;
    CHANNELS.forEach(drawCurve);
  }
  ctx.save(); ctx.setTransform(1, 0, 0, 1, 0, 0); ctx.drawImage(curvesLayer, 0, 0); ctx.restore();
}

function drawCurve(ch) {
  // The curve decimated to the canvas's pixel columns (device pixels): per column its first,
  // lowest, highest and last sample, in their order, so that the line through them covers the
  // pixels that a line through every sample would; each column coloured by the worst class
  // among its samples, so that a single red sample still shows. One path a class (a column's
  // vertices and the segment to the next column), red drawn last, on top.
  const s = S.samples;
  if (!s || !s.t_s.length) return;
  const { vx, vy, starts, classes } = envelope(ch);
  S.drawnVertices += vx.length;
  cctx.lineWidth = 2;
  cctx.save(); cctx.beginPath(); cctx.rect(GUTTER, laneTop(ch), size().w, laneHeight()); cctx.clip();
  cctx.lineJoin = "round"; cctx.lineCap = "round"; // a one-column red run shows as a dot, not a sliver
  for (let kind = 0; kind < CLASS_COLOURS.length; kind++) {
    cctx.beginPath(); cctx.strokeStyle = CLASS_COLOURS[kind];
    let any = false;
    for (let c = 0; c < classes.length; c++) {
      if (classes[c] !== kind) continue;
      const from = starts[c], to = c + 1 < classes.length ? starts[c + 1] : vx.length - 1;
      if (c === 0 || classes[c - 1] !== kind) cctx.moveTo(vx[from], vy[from]);
      for (let j = from + 1; j <= to; j++) cctx.lineTo(vx[j], vy[j]);
      any = true;
    }
    if (any) cctx.stroke();
  }
  cctx.restore();
}

function envelope(ch) {
  // The vertices (vx, vy, CSS pixels) of drawCurve's line, the index of each column's first
  // vertex (starts) and the column's class. A point off the view's either side is kept as it
  // is (the lane's clip cuts it), the nearest one only.
  const s = S.samples, t = s.t_s, values = s.channels[ch], kinds = s.classes, n = t.length;
  const dpr = window.devicePixelRatio || 1, scale = pxPerS() * dpr, t0 = S.view.t0;
  const columns = Math.ceil((size().w - GUTTER) * dpr);
  const [lo, hi] = S.ranges[ch] || [-1, 1];
  const top = laneTop(ch) + 6, bottom = laneTop(ch) + laneHeight() - 6, k = (bottom - top) / (hi - lo);
  const vx = [], vy = [], starts = [], classes = [];
  const vertex = (x, y) => {
    if (vx.length > starts[starts.length - 1] && vx[vx.length - 1] === x && vy[vy.length - 1] === y) return;
    vx.push(x); vy.push(y);
  };
  const single = (i) => { starts.push(vx.length); classes.push(kinds[i]); vx.push(GUTTER + (t[i] - t0) * scale / dpr); vy.push(bottom - (values[i] - lo) * k); };
  let i = 0;
  while (i + 1 < n && (t[i + 1] - t0) * scale < 0) i++; // the last point left of the view
  if ((t[i] - t0) * scale < 0) single(i++);
  while (i < n) {
    const column = Math.floor((t[i] - t0) * scale);
    if (column >= columns) { single(i); break; } // the first point right of the view
    const x = GUTTER + (column + 0.5) / dpr;
    let first = bottom - (values[i] - lo) * k, last = first, low = first, high = first, lowAt = i, highAt = i, worst = kinds[i];
    for (i++; i < n && Math.floor((t[i] - t0) * scale) === column; i++) {
      const y = bottom - (values[i] - lo) * k;
      if (y < low) { low = y; lowAt = i; }
      if (y > high) { high = y; highAt = i; }
      if (kinds[i] > worst) worst = kinds[i];
      last = y;
    }
    starts.push(vx.length); classes.push(worst);
    vertex(x, first);
    if (lowAt < highAt) { vertex(x, low); vertex(x, high); } else { vertex(x, high); vertex(x, low); }
    vertex(x, last);
  }
  return { vx, vy, starts, classes };
}

function drawKeys(ch) {
  keyframes().forEach((f, k) => {
    ctx.beginPath(); ctx.arc(xOf(f.t_s), yOf(ch, f[ch]), 4, 0, 2 * Math.PI);
    ctx.fillStyle = S.selection.has(k) ? SELECTED : "#ffffff"; ctx.fill();
    ctx.strokeStyle = "#1d2430"; ctx.lineWidth = 1.2; ctx.stroke();
  });
}

function drawHandles() {
  const k = S.active;
  if (k === null || k >= keyframes().length) return;
  for (const side of handleSides(k)) {
    for (const ch of CHANNELS) {
      const f = keyframes()[k], end = handleScreen(k, ch, side), given = handleOf(k, ch, side).given;
      ctx.strokeStyle = "#7a8596"; ctx.lineWidth = 1; ctx.beginPath();
      ctx.moveTo(xOf(f.t_s), yOf(ch, f[ch])); ctx.lineTo(end.x, end.y); ctx.stroke();
      ctx.beginPath(); ctx.arc(end.x, end.y, 3.5, 0, 2 * Math.PI);
      ctx.fillStyle = given ? "#7a3fc0" : "#ffffff"; ctx.fill(); ctx.strokeStyle = "#7a3fc0"; ctx.stroke();
    }
  }
}

function drawPlayhead(c) {
  const x = xOf(S.playhead);
  c.strokeStyle = PLAYHEAD; c.lineWidth = 1.5;
  c.beginPath(); c.moveTo(x, 0); c.lineTo(x, size().h); c.stroke();
  c.fillStyle = PLAYHEAD; c.beginPath(); c.moveTo(x - 5, 0); c.lineTo(x + 5, 0); c.lineTo(x, 8); c.fill();
}

function drawBox() {
  const d = S.drag;
  if (!d || d.kind !== "box") return;
  ctx.setLineDash([4, 3]); ctx.strokeStyle = PLAYHEAD; ctx.lineWidth = 1;
  ctx.strokeRect(Math.min(d.x0, d.x1), Math.min(d.y0, d.y1), Math.abs(d.x1 - d.x0), Math.abs(d.y1 - d.y0));
  ctx.setLineDash([]);
}

// ---------------------------------------------------------------- hit testing

function hitAt(x, y) {
  if (y < RULER_H || (waveHeight() && y >= waveTop())) return { kind: "ruler" }; // the strip scrubs too
  if (S.active !== null && S.active < keyframes().length) {
    for (const side of handleSides(S.active)) for (const ch of CHANNELS) {
      const p = handleScreen(S.active, ch, side);
      if (Math.hypot(p.x - x, p.y - y) <= HIT_PX) return { kind: "handle", k: S.active, ch, side };
    }
  }
  const frames = keyframes();
  if (y < lanesTop()) {
    const k = nearestKey((f) => Math.abs(xOf(f.t_s) - x));
    return k === null ? { kind: "empty" } : { kind: "key", k, ch: null };
  }
  const ch = channelAt(y);
  const k = nearestKey((f) => Math.hypot(xOf(f.t_s) - x, yOf(ch, f[ch]) - y));
  return k === null || frames.length === 0 ? { kind: "empty" } : { kind: "key", k, ch };
}

function nearestKey(distance) {
  let best = null, bestD = HIT_PX;
  keyframes().forEach((f, k) => { const d = distance(f); if (d <= bestD) { best = k; bestD = d; } });
  return best;
}

// ---------------------------------------------------------------- mouse gestures

function pointer(event) {
  const rect = canvas.getBoundingClientRect();
  return { x: event.clientX - rect.left, y: event.clientY - rect.top };
}

function onDown(event) {
  if (!S.doc || event.button !== 0) return;
  canvas.focus();
  const { x, y } = pointer(event);
  const hit = hitAt(x, y);
  if (hit.kind === "ruler") { S.drag = { kind: "scrub" }; movePlayhead(x); return; }
  if (hit.kind === "handle") { beginEdit(); S.drag = { kind: "handle", ...hit }; return; }
  if (hit.kind === "empty") {
    if (!event.shiftKey) S.selection.clear();
    S.drag = { kind: "box", x0: x, y0: y, x1: x, y1: y, base: new Set(S.selection) };
    updateControls(); draw(); return;
  }
  selectOnDown(hit.k, event.shiftKey);
  beginEdit();
  S.drag = { kind: "key", k: hit.k, ch: hit.ch, x0: x, y0: y, scale: event.altKey,
             orig: clone(keyframes()), moved: false };
  updateControls(); draw();
}

function selectOnDown(k, shift) {
  if (shift) { if (S.selection.has(k)) S.selection.delete(k); else S.selection.add(k); }
  else if (!S.selection.has(k)) S.selection = new Set([k]);
  S.active = S.selection.has(k) ? k : firstSelected();
}

function onMove(event) {
  const d = S.drag;
  if (!d) return;
  const { x, y } = pointer(event);
  if (d.kind === "scrub") { movePlayhead(x); return; } // the playhead only: no redraw
  if (d.kind === "box") { d.x1 = x; d.y1 = y; boxSelect(d); }
  else if (d.kind === "handle") dragHandle(d, x, y);
  else if (d.kind === "key") dragKey(d, x, y, event.shiftKey);
  draw();
}

function onUp() {
  const d = S.drag;
  S.drag = null;
  let drawn = false;
  if (d && (d.kind === "key" || d.kind === "handle")) {
    if (d.kind === "key" && !d.moved) S.undo.pop(); // a click, not an edit
    else { fitRanges(); commit(true); drawn = true; } // commit draws
  }
  updateControls();
  if (!drawn) draw();
  followLibrary();
}

function movePlayhead(x) {
  seek(tOf(x));
}

function boxSelect(d) {
  const [xa, xb] = [Math.min(d.x0, d.x1), Math.max(d.x0, d.x1)];
  const [ya, yb] = [Math.min(d.y0, d.y1), Math.max(d.y0, d.y1)];
  const inBox = (px, py) => px >= xa && px <= xb && py >= ya && py <= yb;
  S.selection = new Set(d.base);
  keyframes().forEach((f, k) => {
    const x = xOf(f.t_s);
    const dope = [0, ...CHANNELS.map((_, i) => i + 1)].some((r) => inBox(x, dopeRowY(r)));
    if (dope || CHANNELS.some((ch) => inBox(x, yOf(ch, f[ch])))) S.selection.add(k);
  });
  S.active = firstSelected();
  updateControls();
}

function dragKey(d, x, y, lockAxis) {
  let dx = x - d.x0, dy = y - d.y0;
  if (lockAxis) { if (Math.abs(dx) > Math.abs(dy)) dy = 0; else dx = 0; }
  if (d.ch === null) dy = 0; // the dope sheet moves keys in time only
  if (dx === 0 && dy === 0 && !d.moved) return;
  d.moved = true;
  S.doc.keyframes = clone(d.orig);
  moveTimes(d, dx);
  if (d.ch !== null && dy !== 0) {
    const dv = -dy * unitsPerPixel(d.ch);
    S.selection.forEach((k) => setValue(k, d.ch, round(d.orig[k][d.ch] + dv, 1e-3)));
  }
  scheduleSave();
}

function moveTimes(d, dx) {
  if (dx === 0) return;
  const orig = d.orig.map((f) => f.t_s), t = orig[d.k] + dx / pxPerS();
  const target = $("snap").checked ? snapped(t) : t;
  let times;
  if (d.scale) {
    const first = orig[firstSelected()];
    if (d.k === firstSelected()) return;
    const factor = (target - first) / (orig[d.k] - first);
    times = orig.map((v, i) => (S.selection.has(i) ? first + (v - first) * factor : v));
  } else {
    const dt = clampShift(orig, target - orig[d.k]);
    times = orig.map((v, i) => (S.selection.has(i) && i > 0 ? v + dt : v));
  }
  applyTimes(times);
}

function clampShift(orig, dt) {
  // Keys keep their order: a moved key stops MIN_GAP_S short of an unmoved neighbour.
  let lo = -Infinity, hi = MAX_DURATION_S;
  S.selection.forEach((i) => {
    if (i === 0) return;
    if (!S.selection.has(i - 1) || i - 1 === 0) lo = Math.max(lo, orig[i - 1] + MIN_GAP_S - orig[i]);
    if (i + 1 < orig.length && !S.selection.has(i + 1)) hi = Math.min(hi, orig[i + 1] - MIN_GAP_S - orig[i]);
  });
  return Math.max(lo, Math.min(hi, dt));
}

function snapped(t) {
  const others = keyframes().filter((_, i) => !S.selection.has(i)).map((f) => f.t_s);
  let best = t, bestPx = SNAP_PX;
  const near = SNAP_PX / pxPerS();
  for (const c of [...others, S.playhead, ...beats(t - near, t + near)]) {
    const px = Math.abs(c - t) * pxPerS();
    if (px < bestPx) { best = c; bestPx = px; }
  }
  return best;
}

function dragHandle(d, x, y) {
  const frame = keyframes()[d.k], frames = keyframes();
  const shown = handleScreen(d.k, d.ch, d.side).shown || 1;
  let dt = (tOf(x) - frame.t_s) / shown;
  const dvalue = ((yOf(d.ch, frame[d.ch]) - y) * unitsPerPixel(d.ch)) / shown;
  const limit = d.side === "out" ? frames[d.k + 1].t_s - frame.t_s : frame.t_s - frames[d.k - 1].t_s;
  dt = d.side === "out" ? Math.min(limit, Math.max(1e-3, dt)) : Math.max(-limit, Math.min(-1e-3, dt));
  setHandle(d.k, d.ch, d.side, dt, dvalue);
  scheduleSave();
}

function onWheel(event) {
  if (!S.doc) return;
  event.preventDefault();
  const { x } = pointer(event), at = tOf(x), f = Math.exp(event.deltaY * 0.001);
  S.view = { t0: at - (at - S.view.t0) * f, t1: at + (S.view.t1 - at) * f };
  draw();
}

// ---------------------------------------------------------------- keys and controls

function onKey(event) {
  if (!S.doc || event.target.tagName === "INPUT" || event.target.tagName === "SELECT") return;
  const mod = event.ctrlKey || event.metaKey, key = event.key.toLowerCase();
  if (key === " " && event.target.tagName === "BUTTON") return; // the button's own click
  if (key === " " && !mod) togglePlay();
  else if (mod && key === "z") undo(event.shiftKey);
  else if (mod && key === "y") undo(true);
  else if (mod && key === "c") copyPose();
  else if (mod && key === "v") pastePose();
  else if (mod && key === "a") { S.selection = new Set(keyframes().map((_, i) => i)); S.active = 0; }
  else if (key === "delete" || key === "backspace") deleteSelection();
  else if (key === "home") seek(0);
  else if (key === "f") { fitView(); fitRanges(); }
  else return;
  event.preventDefault();
  updateControls(); draw();
}

function updateControls() {
  const some = S.selection.size > 0;
  $("interpolation").disabled = !some;
  if (some) $("interpolation").value = keyframes()[firstSelected()].interpolation;
  $("auto-handles").disabled = !some;
  $("apply-scale").disabled = S.selection.size < 2;
  $("undo").disabled = !S.undo.length;
  $("redo").disabled = !S.redo.length;
  $("play").textContent = S.play.on ? "Pause" : "Play";
  $("play").setAttribute("aria-pressed", String(S.play.on));
}

function wire() {
  canvas.addEventListener("mousedown", onDown);
  window.addEventListener("mousemove", onMove);
  window.addEventListener("mouseup", onUp);
  canvas.addEventListener("wheel", onWheel, { passive: false });
  window.addEventListener("keydown", onKey);
  window.addEventListener("resize", draw);
  $("interpolation").addEventListener("change", (e) => setInterpolation(e.target.value));
  $("auto-handles").addEventListener("click", autoHandles);
  $("apply-scale").addEventListener("click", () => scaleSelection(Number($("scale").value)));
  $("undo").addEventListener("click", () => undo(false));
  $("redo").addEventListener("click", () => undo(true));
  $("with-review").addEventListener("change", () => fetchSamples());
  $("play").addEventListener("click", () => { togglePlay(); canvas.focus(); }); // Space: not the button again
}

// ---------------------------------------------------------------- the test hook

function screen(x, y) {
  const rect = canvas.getBoundingClientRect();
  return { x: rect.left + x, y: rect.top + y };
}

window.__curves = {
  state: () => ({
    name: S.name, sha: S.sha, samplesSha: S.samples && S.samples.sha256,
    settled: !S.saving && !S.pending && !S.drag && S.samples !== null && S.samples.sha256 === S.sha,
    saving: S.saving, pending: S.pending, dragging: S.drag !== null, error: S.error, status: S.status,
    counts: S.samples && S.samples.counts, playhead: S.playhead,
    points: S.samples && S.samples.t_s.length, vertices: S.drawnVertices,
    selection: [...S.selection].sort((a, b) => a - b), active: S.active,
    keyframes: S.doc && clone(S.doc.keyframes), undo: S.undo.length, redo: S.redo.length,
    playing: S.play.on, audio: S.play.audio, soundTime: $("sound").currentTime,
    sound: { loaded: S.sound.analysis !== null, error: S.sound.error, columns: S.sound.columns,
             colour: WAVE_COLOUR, tempo: beatGrid() && beatGrid().tempo },
  }),
  waveformBox: () => (waveHeight() ? { ...screen(GUTTER, waveTop()), width: size().w - GUTTER, height: WAVE_H } : null),
  beats: () => (S.doc ? beats(0, duration()) : []),
  play, pause,
  keyScreenPosition: (k, ch = null) =>
    screen(xOf(keyframes()[k].t_s), ch === null ? dopeRowY(0) : yOf(ch, keyframes()[k][ch])),
  handleScreenPosition: (k, ch, side) => { const p = handleScreen(k, ch, side); return { ...screen(p.x, p.y), shown: p.shown }; },
  handle: (k, ch, side) => handleOf(k, ch, side),
  screenPosition: (t, ch, value) => screen(xOf(t), ch === null ? dopeRowY(0) : yOf(ch, value)),
  unitsPerPixel, pixelsPerSecond: pxPerS,
  setPlayhead: seek,
  select: (ks) => { S.selection = new Set(ks); S.active = firstSelected(); updateControls(); draw(); },
  redraw: () => { curvesKey = null; draw(); }, // everything, the curves too (benchmarks/bench_curves.py)
};

wire();
new ResizeObserver(draw).observe(canvas);
if (!S.name) say("Name a motion: /curves?motion=NAME", "error");
else { listen(); load(); }
