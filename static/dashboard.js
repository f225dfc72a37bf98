// Researcher dashboard: Fig. 7 (grouped bars, 95% CI error bars), the table beside it, progress.
// People and model participants (legible study simulate) are never mixed: the bars are the
// people's; the model's predicted Fig. 7 is a separate series (open diamonds, dashed CI) and table.
"use strict";

const token = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);
const COLORS = ["#3b6ea8", "#e39a36", "#5a9e5a", "#9a5aa6", "#888"];
const fmt = (x, d = 3) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));

async function api(path) {
  const response = await fetch(path, { headers: { Authorization: `Bearer ${token}` } });
  const data = await response.json().catch(() => ({}));
  if (!response.ok) throw new Error(data.detail || `request failed (${response.status})`);
  return data;
}

function cell(row, text) { const td = document.createElement("td"); td.textContent = text; row.appendChild(td); }

function drawChart(result, simulated) {
  const svg = $("chart");
  const W = +svg.getAttribute("width"), H = +svg.getAttribute("height");
  const m = { l: 48, r: 10, t: 16, b: 48 };
  const ns = "http://www.w3.org/2000/svg";
  svg.replaceChildren();
  const el = (tag, attrs, text) => {
    const e = document.createElementNS(ns, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    svg.appendChild(e);
    return e;
  };
  const y = (v) => m.t + (H - m.t - m.b) * (1 - Math.max(0, Math.min(1, v)));
  for (let v = 0; v <= 1.0001; v += 0.2) {
    el("line", { x1: m.l, x2: W - m.r, y1: y(v), y2: y(v), stroke: "#ddd" });
    el("text", { x: m.l - 6, y: y(v) + 4, "text-anchor": "end", "font-size": 11 }, v.toFixed(1));
  }
  el("text", { x: 12, y: m.t + (H - m.t - m.b) / 2, transform: `rotate(-90 12 ${m.t + (H - m.t - m.b) / 2})`,
               "text-anchor": "middle", "font-size": 12 }, "score");
  const groups = result.planners, views = result.viewpoints;
  const gw = (W - m.l - m.r) / groups.length, bw = (gw * 0.7) / views.length;
  groups.forEach((planner, gi) => {
    el("text", { x: m.l + gw * (gi + 0.5), y: H - m.b + 16, "text-anchor": "middle", "font-size": 12 }, planner);
    views.forEach((view, vi) => {
      const c = result.conditions.find((d) => d.planner === planner && d.viewpoint === view);
      const x = m.l + gw * gi + gw * 0.15 + bw * vi;
      if (c && c.mean !== null) {
        // A mean of 0 is a result, not a missing bar: drawn at least 2 px tall, outlined.
        const height = Math.max(2, y(0) - y(c.mean));
        el("rect", { x, y: y(0) - height, width: bw - 2, height, fill: COLORS[vi % COLORS.length],
                     stroke: "#333", "stroke-width": 0.5, "data-planner": planner, "data-viewpoint": view,
                     "data-mean": c.mean });
        if (c.ci_low !== null) {
          const cx = x + (bw - 2) / 2;
          el("line", { x1: cx, x2: cx, y1: y(c.ci_low), y2: y(c.ci_high), stroke: "#000" });
          el("line", { x1: cx - 4, x2: cx + 4, y1: y(c.ci_low), y2: y(c.ci_low), stroke: "#000" });
          el("line", { x1: cx - 4, x2: cx + 4, y1: y(c.ci_high), y2: y(c.ci_high), stroke: "#000" });
        }
      }
      const s = simulated && simulated.conditions.find((d) => d.planner === planner && d.viewpoint === view);
      if (s && s.mean !== null) {  // the model's prediction, beside the people's bar
        const cx = x + (bw - 2) / 2 + Math.min(8, bw / 4);
        if (s.ci_low !== null) {
          el("line", { x1: cx, x2: cx, y1: y(s.ci_low), y2: y(s.ci_high), stroke: "#c0392b", "stroke-dasharray": "3 2" });
        }
        const cy = y(s.mean);
        el("polygon", { points: `${cx},${cy - 5} ${cx + 5},${cy} ${cx},${cy + 5} ${cx - 5},${cy}`, fill: "#fff",
                        stroke: "#c0392b", "stroke-width": 1.5, "data-simulated-planner": planner,
                        "data-simulated-viewpoint": view, "data-simulated-mean": s.mean });
      }
    });
  });
  views.forEach((view, vi) => {
    el("rect", { x: m.l + vi * 90, y: H - 18, width: 12, height: 12, fill: COLORS[vi % COLORS.length] });
    el("text", { x: m.l + vi * 90 + 16, y: H - 8, "font-size": 12 }, `${view} view`);
  });
  if (simulated && simulated.progress.participants > 0) {
    const lx = m.l + views.length * 90 + 6, ly = H - 12;
    el("polygon", { points: `${lx},${ly - 5} ${lx + 5},${ly} ${lx},${ly + 5} ${lx - 5},${ly}`, fill: "#fff",
                    stroke: "#c0392b", "stroke-width": 1.5 });
    el("text", { x: lx + 10, y: H - 8, "font-size": 12 }, "model participants (simulated)");
  }
}

// The model's predicted scores, in a table of their own below the people's.
function fillSimulated(simulated) {
  let box = $("simulated");
  if (!box) {
    box = document.createElement("div");
    box.id = "simulated";
    box.innerHTML = "<h3>Model participants (simulated; not in the people's figures)</h3><p class=\"muted\"></p>" +
      "<table><thead><tr><th>planner</th><th>viewpoint</th><th>n</th><th>mean</th><th>SD</th><th>95% CI</th>" +
      "<th>accuracy</th></tr></thead><tbody></tbody></table>";
    $("conditions").after(box);
  }
  const p = simulated.progress;
  box.hidden = p.participants === 0;
  box.querySelector("p").textContent = `${p.participants} model participants, ${p.completed} completed, ` +
    `${p.counted} counted (legible study simulate).`;
  const body = box.querySelector("tbody");
  body.replaceChildren();
  for (const c of simulated.conditions) {
    const row = document.createElement("tr");
    cell(row, c.planner); cell(row, c.viewpoint); cell(row, c.n); cell(row, fmt(c.mean)); cell(row, fmt(c.sd));
    cell(row, c.ci_low === null ? "–" : `[${fmt(c.ci_low)}, ${fmt(c.ci_high)}]`);
    cell(row, c.accuracy === null ? "–" : `${Math.round(100 * c.accuracy)}%`);
    body.appendChild(row);
  }
}

function fillTables(result) {
  const body = $("conditions").querySelector("tbody");
  body.replaceChildren();
  for (const c of result.conditions) {
    const row = document.createElement("tr");
    cell(row, c.planner); cell(row, c.viewpoint); cell(row, c.n); cell(row, fmt(c.mean)); cell(row, fmt(c.sd));
    cell(row, c.ci_low === null ? "–" : `[${fmt(c.ci_low)}, ${fmt(c.ci_high)}]`);
    cell(row, c.accuracy === null ? "–" : `${Math.round(100 * c.accuracy)}%`);
    body.appendChild(row);
  }
  $("ci-method").textContent = `CI: ${result.ci_method}.`;
  const k = result.counting;
  $("counting").textContent = "Counted: " + (k.include_partial ? "all participants" : "completed participants only") +
    (k.exclude_failed_attention ? "; not those who failed the attention check" : "") +
    (k.exclude_replayed ? "; not trials whose video was started twice" : "") +
    (k.exclude_implausible_timing ? "; not trials with implausible timing" : "") + ".";
  const p = result.progress;
  $("progress").textContent = `${p.participants} participants, ${p.consented} consented, ${p.completed} completed, ` +
    `${p.counted} counted; ${p.trials_answered} of ${p.trials_total} trials answered; ${p.excluded} excluded ` +
    `(attention check); ${p.flagged_trials} flagged trials.` +
    (!result.populations.simulated ? "" : result.population === "all"
      ? ` Counted here with the people: ${result.populations.simulated} model participants (simulated; the study ` +
        "file sets include_simulated)."
      : ` Not counted here: ${result.populations.simulated} model participants (simulated).`);
  const people = $("participants").querySelector("tbody");
  people.replaceChildren();
  for (const person of result.participants) {
    const row = document.createElement("tr");
    cell(row, person.participant_id.slice(0, 8)); cell(row, person.prolific_pid || "–"); cell(row, person.sequence);
    cell(row, `${person.answered}/${person.total}`); cell(row, fmt(person.mean_score));
    cell(row, person.attention_passed === null ? "–" : person.attention_passed ? "passed" : "failed");
    cell(row, person.completed ? "yes" : "no");
    cell(row, person.replayed_trials); cell(row, person.implausible_trials);
    cell(row, person.exclusion ? `no (${person.exclusion})` : "yes");
    people.appendChild(row);
  }
  const flagged = $("flagged").querySelector("tbody");
  flagged.replaceChildren();
  for (const f of result.flagged_trials) {
    const row = document.createElement("tr");
    cell(row, f.participant_id.slice(0, 8)); cell(row, f.trial_id.slice(0, 8)); cell(row, f.position);
    cell(row, f.plays); cell(row, f.implausible_timing ? "yes" : "no"); cell(row, fmt(f.t_pause));
    cell(row, f.excluded ? `no (${f.excluded})` : "yes");
    flagged.appendChild(row);
  }
  const missing = result.missing_planners;
  $("missing").hidden = missing.length === 0;
  $("missing").textContent = missing.length
    ? "No clips yet for: " + missing.map((m) => `${m.planner} (${m.hint})`).join("; ") + ". Then restart `legible serve`."
    : "";
}

async function load() {
  const slug = $("study").value;
  if (!slug) return;
  const q = `?token=${encodeURIComponent(token)}`;
  $("csv").href = `/api/researcher/studies/${slug}/export.csv${q}`;
  $("json").href = `/api/researcher/studies/${slug}/export.json${q}`;
  const [result, simulated] = await Promise.all([
    api(`/api/researcher/studies/${slug}/results`),
    api(`/api/researcher/studies/${slug}/results?participants=simulated`),
  ]);
  drawChart(result, simulated);
  fillTables(result);
  fillSimulated(simulated);
}

async function init() {
  const studies = await api("/api/researcher/studies");
  for (const s of studies) $("study").appendChild(new Option(`${s.title} (${s.slug})`, s.slug));
  $("study").onchange = () => load().catch(fail);
  $("refresh").onclick = () => load().catch(fail);
  await load();
  setInterval(() => load().catch(fail), 10000);
}

function fail(err) { $("error").textContent = err.message; $("error").hidden = false; }
init().catch(fail);
