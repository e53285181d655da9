// ribbon dashboard: fills the page from the JSON API and polls it, so the
// tables follow a running campaign without reloading. No dependencies.
"use strict";

const view = document.body.dataset.view;
const campaign = document.body.dataset.campaign;
const enc = encodeURIComponent;

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v; else if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
  }
  for (const c of children.flat()) e.append(c instanceof Node ? c : document.createTextNode(c == null ? "" : String(c)));
  return e;
}

// A number with 4 significant digits, plain when short.
function num(x) {
  if (x === null || x === undefined) return "";
  if (typeof x !== "number") return String(x);
  if (x === 0 || Number.isInteger(x) && Math.abs(x) < 1e6) return String(x);
  const a = Math.abs(x);
  return a >= 1e-3 && a < 1e6 ? String(Number(x.toPrecision(4))) : x.toExponential(3);
}

function duration(s) {
  if (s === null || s === undefined || !isFinite(s)) return "unknown";
  if (s < 60) return s.toFixed(1) + " s";
  const t = Math.round(s), h = Math.floor(t / 3600), m = Math.floor(t / 60) % 60, sec = t % 60;
  if (h >= 24) return Math.floor(h / 24) + "d " + String(h % 24).padStart(2, "0") + "h";
  if (h > 0) return h + "h " + String(m).padStart(2, "0") + "m";
  return m + "m " + String(sec).padStart(2, "0") + "s";
}

async function api(path) {
  const r = await fetch(path, { cache: "no-store" });
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || r.statusText);
  return body;
}

function table(headers, rows, numeric) {
  return el("table", {},
    el("thead", {}, el("tr", {}, headers.map((h, i) => el("th", { class: numeric[i] ? "num" : "" }, h)))),
    el("tbody", {}, rows.map(r => el("tr", {}, r.map((c, i) => el("td", { class: numeric[i] ? "num" : (c && c.cls) || "" }, c && c.node ? c.node : c))))));
}

function fill(id, node) {
  const target = document.getElementById(id);
  if (target) target.replaceChildren(node);
}

function emptyNote(text) { return el("p", { class: "empty" }, text); }
function shortId(id) { return el("span", { class: "id", title: id }, id.slice(0, 12)); }
function bar(frac) { return el("span", { class: "bar" }, el("span", { style: "width:" + Math.round(100 * Math.min(1, frac || 0)) + "%" })); }

function campaignsTable(d) {
  if (!d.campaigns.length) return emptyNote("no campaigns yet: `ribbon enqueue SWEEP` or `ribbon run SWEEP`");
  return table(["campaign", "total", "queued", "running", "done", "failed", "progress", "jobs/h", "mean job", "ETA"],
    d.campaigns.map(c => {
      const n = c.counts;
      return [{ node: el("a", { href: "/campaign/" + enc(c.name) }, c.name) }, n.total, n.queued, n.running, n.done, n.failed,
        { node: bar(n.total ? (n.done + n.failed) / n.total : 0) },
        num(c.jobs_per_hour), c.mean_job_s == null ? "" : duration(c.mean_job_s),
        c.eta_s === 0 ? "done" : c.eta_s == null ? "unknown" : duration(c.eta_s)];
    }), [false, true, true, true, true, true, false, true, true, true]);
}

function runningTable(d) {
  if (!d.jobs.length) return emptyNote("no job is running");
  const now = Date.now() / 1000;
  return table(["job", "campaigns", "worker", "h/W", "T", "1/eps", "step", "alpha", "branch", "progress", "running for", "lease"],
    d.jobs.map(j => {
      const r = j.running || {};
      const pct = r.progress == null ? "" : " " + Math.round(100 * r.progress) + "% of ~" + r.expected_steps;
      return [{ node: shortId(j.id) }, j.campaigns.join(", "), r.worker || "", num(j.h_over_w), num(j.tension), num(j.inv_eps),
        r.step == null ? "setting up" : r.step, num(r.alpha), r.branch || "",
        { node: el("span", {}, bar(r.progress), pct) },
        r.started_at ? duration(now - r.started_at) : "", r.lease_expired ? "expired" : "held"];
    }), [false, false, false, true, true, true, true, true, false, false, true, false]);
}

function failedTable(d) {
  if (!d.jobs.length) return emptyNote("no failed jobs");
  const note = d.total > d.jobs.length ? el("p", { class: "hint" }, "latest " + d.jobs.length + " of " + d.total) : "";
  return el("div", {}, note, table(["job", "campaigns", "h/W", "T", "1/eps", "attempts", "class", "reason"],
    d.jobs.map(j => [{ node: shortId(j.id) }, j.campaigns.join(", "), num(j.h_over_w), num(j.tension), num(j.inv_eps),
      j.attempts, j.failure_class || "", { node: j.last_error || "", cls: "reason" }]),
    [false, false, true, true, true, true, false, false]));
}

function summary(s) {
  const n = s.counts;
  const eta = s.eta_s === 0 ? "nothing left to run" : s.eta_s == null ? "unknown until a job finishes" : duration(s.eta_s);
  return el("p", {},
    ["queued", "running", "done", "failed"].map(k => el("span", { class: "pill s-" + k }, n[k] + " " + k)), " of " + n.total + " jobs · ",
    s.jobs_per_hour == null ? "no finished jobs yet" : num(s.jobs_per_hour) + " jobs/h (mean " + duration(s.mean_job_s) + ")",
    " · ETA " + eta);
}

// The results table: sortable headings, one filter per column, kept across polls.
const results = { columns: [], rows: [], sort: null, desc: false, filters: {} };

function matches(value, f) {
  f = f.trim();
  if (!f) return true;
  const m = f.match(/^(<=|>=|<|>|=)?\s*(-?[\d.]+(?:e-?\d+)?)$/i);
  if (m && typeof value === "number") {
    const x = parseFloat(m[2]);
    switch (m[1]) { case "<": return value < x; case "<=": return value <= x; case ">": return value > x; case ">=": return value >= x; default: return Math.abs(value - x) <= 1e-12 * Math.max(1, Math.abs(x)); }
  }
  return String(value ?? "").toLowerCase().includes(f.toLowerCase());
}

function drawResults() {
  const host = document.getElementById("results");
  if (!host) return;
  if (!results.rows.length) { host.replaceChildren(emptyNote("no finished samples yet")); results.thead = null; return; }
  if (!results.thead) {
    results.thead = el("thead", {},
      el("tr", {}, results.columns.map(c => el("th", { class: "sort", title: c, "data-col": c, onclick: () => { results.desc = results.sort === c ? !results.desc : false; results.sort = c; drawResults(); } }, c))),
      el("tr", {}, results.columns.map(c => el("th", {}, el("input", { class: "filter", placeholder: "filter", oninput: e => { results.filters[c] = e.target.value; drawBody(); } })))));
    results.tbody = el("tbody");
    host.replaceChildren(el("p", { class: "hint", id: "results-count" }), el("div", { class: "scroll" }, el("table", { class: "results" }, results.thead, results.tbody)));
  }
  for (const th of results.thead.rows[0].cells) {
    const c = th.dataset.col;
    // A zero-width space after each underscore lets long names wrap there.
    th.textContent = c.replaceAll("_", "_\u200b") + (c === results.sort ? (results.desc ? " ▼" : " ▲") : "");
  }
  drawBody();
}

function drawBody() {
  let rows = results.rows.filter(r => results.columns.every(c => matches(r[c], results.filters[c] || "")));
  if (results.sort) {
    const c = results.sort, s = results.desc ? -1 : 1;
    rows = rows.slice().sort((a, b) => (a[c] == null) - (b[c] == null) || (a[c] < b[c] ? -s : a[c] > b[c] ? s : 0));
  }
  results.tbody.replaceChildren(...rows.map(r => el("tr", {}, results.columns.map(c =>
    el("td", { class: typeof r[c] === "number" ? "num" : "" }, c === "job_id" ? shortId(r[c]) : num(r[c]))))));
  document.getElementById("results-count").textContent = rows.length + " of " + results.rows.length + " finished samples";
}

let figuresAt = null;
function drawFigures(d) {
  if (d.state !== "ok") { fill("figures", emptyNote((d.state === "error" ? "no figures: " : "") + (d.message || ""))); figuresAt = null; return; }
  if (figuresAt === d.generated_at) return;
  figuresAt = d.generated_at;
  const v = "?v=" + d.generated_at;
  fill("figures", el("div", {},
    el("p", { class: "hint" }, "drawn from " + d.samples + " finished samples at " + new Date(d.generated_at * 1000).toLocaleTimeString() +
      (d.stale ? " (new samples since; redrawn shortly)" : "") + " · ", el("a", { href: d.report + v }, "report page")),
    el("div", { class: "figures" }, d.figures.map(f => el("figure", {}, el("a", { href: f.svg + v }, el("img", { src: f.png + v, alt: f.title })), el("figcaption", {}, el("b", {}, f.title), " ", f.caption))))));
}

function stamp(ok, msg) {
  const u = document.getElementById("updated");
  u.textContent = ok ? "updated " + new Date().toLocaleTimeString() : "update failed: " + msg;
  u.classList.toggle("stale", !ok);
}

async function poll(every, task) {
  try { await task(); stamp(true); } catch (e) { stamp(false, e.message); }
  setTimeout(() => poll(every, task), every);
}

if (view === "index") {
  poll(2000, async () => {
    const [c, r, f] = await Promise.all([api("/api/campaigns"), api("/api/jobs?state=running"), api("/api/jobs?state=failed&limit=50")]);
    fill("campaigns", campaignsTable(c)); fill("running", runningTable(r)); fill("failed", failedTable(f));
  });
} else if (view === "campaign") {
  const q = "campaign=" + enc(campaign);
  poll(2000, async () => {
    const [s, r, f] = await Promise.all([api("/api/status?" + q), api("/api/jobs?state=running&" + q), api("/api/jobs?state=failed&limit=50&" + q)]);
    fill("summary", summary(s)); fill("running", runningTable(r)); fill("failed", failedTable(f));
  });
  poll(5000, async () => {
    const d = await api("/api/results?" + q);
    if (JSON.stringify(d.columns) !== JSON.stringify(results.columns)) results.thead = null;
    results.columns = d.columns; results.rows = d.rows; drawResults();
  });
  poll(15000, async () => drawFigures(await api("/api/figures?" + q)));
}
