// The participant's page: consent -> instructions -> trials -> questionnaire -> completion.

// The server keeps all state, so a reload resumes where the participant left off.
"use strict";

// Study texts come from TOML, wrapped at ~100 columns: a blank line starts a paragraph, a single
// line break is just wrapping (the page shows the text with white-space: pre-line).
function prose(text) {
  return (text || "").trim().split(/\n\s*\n/).map((p) => p.replace(/\s*\n\s*/g, " ")).join("\n\n");
}

const slug = decodeURIComponent(location.pathname.split("/").filter(Boolean)[1] || "");
const query = new URLSearchParams(location.search);
const storeKey = `legible:${slug}:participant`;
const $ = (id) => document.getElementById(id);
let state = null;
let trial = null;

async function api(method, path, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  for (let attempt = 0; ; attempt++) {
    let response;
    try {
      response = await fetch(path, options);
    } catch (err) {  // network hiccup: retry; answers are idempotent on the server
      if (attempt < 4) { await new Promise((r) => setTimeout(r, 500 * (attempt + 1))); continue; }
      throw new Error("The server cannot be reached. Please check your connection and reload the page.");
    }
    const data = await response.json().catch(() => ({}));
    if (!response.ok) throw new Error(data.detail || `request failed (${response.status})`);
    return data;
  }
}

function show(id) {
  for (const page of document.querySelectorAll(".page")) page.hidden = page.id !== id;
}

function fail(err) {
  $("error").textContent = err.message || String(err);
  $("error").hidden = false;
}

async function start() {
  const info = await api("GET", `/api/studies/${encodeURIComponent(slug)}`);
  document.title = info.title;
  $("title").textContent = info.title;
  $("consent-text").textContent = prose(info.consent);
  $("instructions-text").textContent = prose(info.instructions);
  $("end-text").textContent = prose(info.end_text);
  buildQuestions(info.questionnaire);
  const body = { participant_id: localStorage.getItem(storeKey) || null };
  for (const key of ["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"]) if (query.get(key)) body[key] = query.get(key);
  state = await api("POST", `/api/studies/${encodeURIComponent(slug)}/sessions`, body);
  localStorage.setItem(storeKey, state.participant_id);
  route();
}

function route() {
  const stage = state.stage;
  if (stage === "consent") show("consent");
  else if (stage === "trials") {
    if (state.answered === 0 && !sessionStorage.getItem(storeKey + ":instructed")) show("instructions");
    else nextTrial().catch(fail);
  } else if (stage === "questionnaire") show("questionnaire");
  else if (stage === "complete") finish().catch(fail);
  else if (stage === "done") done(state);
}

const base = () => `/api/sessions/${encodeURIComponent(state.participant_id)}`;

$("consent-yes").onclick = async () => {
  try { state = await api("POST", `${base()}/consent`); route(); } catch (err) { fail(err); }
};
$("instructions-ok").onclick = () => {
  sessionStorage.setItem(storeKey + ":instructed", "1");
  nextTrial().catch(fail);
};

// ------------------------------------------------------------------ a trial
let playStart = null;
let pausedAt = null;     // media time at the pause
let reactionMs = null;   // wall-clock ms from playback start to the pause
let locked = false;

async function nextTrial() {
  trial = await api("GET", `${base()}/trial`);
  pausedAt = reactionMs = playStart = null;
  locked = false;
  show("trial");
  $("trial-label").textContent = trial.practice
    ? "Practice video (not scored)"
    : `Video ${trial.position} of ${trial.total}`;
  $("choose").hidden = true;
  $("pause").disabled = true;
  const video = $("video");
  video.controls = false;
  video.src = trial.video_url;
  video.load();
  $("overlay").hidden = false;
}

$("play").onclick = async () => {
  const video = $("video");
  $("overlay").hidden = true;
  try { await video.play(); } catch (err) { fail(err); return; }
  playStart = performance.now();
  $("pause").disabled = false;
  $("pause").focus();
};

function pauseNow() {
  const video = $("video");
  if (playStart === null || pausedAt !== null || video.ended) return;
  video.pause();
  pausedAt = video.currentTime;
  reactionMs = performance.now() - playStart;
  askChoice();
}

$("pause").onclick = pauseNow;
document.addEventListener("keydown", (event) => {
  if (event.code === "Space" && !$("trial").hidden) { event.preventDefault(); pauseNow(); }
});
$("video").addEventListener("ended", () => { if (pausedAt === null) askChoice(); });
// No seeking: a participant who tries is put back where the clip was.
$("video").addEventListener("seeking", () => {
  const video = $("video");
  if (pausedAt !== null && Math.abs(video.currentTime - pausedAt) > 0.01) video.currentTime = pausedAt;
});

function askChoice() {
  $("pause").disabled = true;
  const box = $("choices");
  box.replaceChildren();
  for (const color of trial.choices) {
    const button = document.createElement("button");
    button.className = `choice ${color}`;
    button.dataset.choice = color;
    button.textContent = `The ${color} object`;
    button.onclick = () => submit(color);
    box.appendChild(button);
  }
  $("choose").hidden = false;
}

async function submit(guess) {
  if (locked) return;
  locked = true;
  for (const b of $("choices").querySelectorAll("button")) b.disabled = true;
  const paused = pausedAt !== null;
  try {
    await api("POST", `${base()}/trials/${encodeURIComponent(trial.trial_id)}/answer`, {
      paused, t_pause: paused ? pausedAt : null, guess, reaction_time_ms: paused ? reactionMs : null,
    });
    state = await api("GET", base());
    route();
  } catch (err) { fail(err); }
}

// ------------------------------------------------------------------ questionnaire, end
function buildQuestions(questions) {
  const form = $("questions");
  for (const q of questions) {
    const label = document.createElement("label");
    label.textContent = q.label + (q.required ? " *" : "");
    const select = document.createElement("select");
    select.name = q.id;
    select.appendChild(new Option("—", ""));
    for (const option of q.options) select.appendChild(new Option(option, option));
    label.appendChild(select);
    form.appendChild(label);
  }
}

$("questions-submit").onclick = async () => {
  const answers = {};
  for (const select of $("questions").querySelectorAll("select")) if (select.value) answers[select.name] = select.value;
  try { state = await api("POST", `${base()}/questionnaire`, { answers }); route(); } catch (err) { fail(err); }
};

async function finish() {
  state = await api("POST", `${base()}/complete`);  // committed on the server before we go on
  done(state);
}

function done(result) {
  show("done");
  $("code").textContent = result.completion_code;
  if (result.end_text) $("end-text").textContent = prose(result.end_text);
  if (result.redirect_url) {
    $("redirect-note").hidden = false;
    setTimeout(() => { location.href = result.redirect_url; }, 1500);
  }
}

start().catch(fail);
