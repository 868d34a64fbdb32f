// navchain explorer page: polls /api/view every POLL_MS and draws it. Every text from the
// network goes into the page through textContent or setAttribute, never as HTML.
"use strict";

const POLL_MS = 500;
const SVG_NS = "http://www.w3.org/2000/svg";
const COLORS = ["#2563eb", "#dc2626", "#16a34a", "#9333ea", "#ea580c", "#0891b2", "#ca8a04",
  "#db2777", "#4b5563", "#65a30d"];

let selectedHeight = null;
let shownBlockHeight = null;

function byId(id) { return document.getElementById(id); }

function el(tag, attrs, text) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, String(v));
  if (text !== undefined && text !== null) node.textContent = String(text);
  return node;
}

function svg(tag, attrs, text) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, String(v));
  if (text !== undefined && text !== null) node.textContent = String(text);
  return node;
}

function clear(node) { while (node.firstChild) node.removeChild(node.firstChild); }

function color(id) { return COLORS[Number(id) % COLORS.length]; }

function fixed(x, digits) {
  return typeof x === "number" && Number.isFinite(x) ? x.toFixed(digits) : "-";
}

function row(cells, attrs) {
  const tr = el("tr", attrs);
  for (const c of cells) tr.appendChild(el("td", {}, c));
  return tr;
}

function renderSummary(v) {
  const robots = v.robots.length;
  const online = v.robots.filter((r) => r.online === true).length;
  const height = v.final_height === null ? "none yet" : v.final_height;
  byId("summary").textContent =
    `team ${v.team}: final height ${height}, ${robots} robots heard (${online} online)`;
}

function renderMap(v) {
  const map = byId("map");
  clear(map);
  const W = 640, H = 440, margin = 30, strip = 40;
  const placed = v.robots.filter((r) => r.position);
  const points = placed.map((r) => [r.position.x_m, r.position.y_m])
    .concat(v.landmarks.map((l) => [l.x_m, l.y_m]));
  let [minX, maxX, minY, maxY] = [0, 100, 0, 100];
  if (points.length > 0) {
    minX = Math.min(...points.map((p) => p[0])); maxX = Math.max(...points.map((p) => p[0]));
    minY = Math.min(...points.map((p) => p[1])); maxY = Math.max(...points.map((p) => p[1]));
  }
  const span = Math.max(maxX - minX, maxY - minY, 1);
  const scale = Math.min((W - 2 * margin) / span, (H - strip - 2 * margin) / span);
  const sx = (x) => margin + (x - minX) * scale;
  const sy = (y) => H - strip - margin - (y - minY) * scale;
  const at = new Map(placed.map((r) => [r.id, [sx(r.position.x_m), sy(r.position.y_m)]]));
  const lm = new Map(v.landmarks.map((l) => [l.id, [sx(l.x_m), sy(l.y_m)]]));
  const links = svg("g", { class: "links" });
  for (const link of v.links) {
    const a = at.get(link.robot), b = lm.get(link.landmark);
    if (!a || !b) continue;
    links.appendChild(svg("line", { class: "link", x1: a[0], y1: a[1], x2: b[0], y2: b[1] }));
  }
  map.appendChild(links);
  for (const l of v.landmarks) {
    const [x, y] = lm.get(l.id);
    const g = svg("g", { class: "landmark", "data-landmark": `l${l.id}` });
    g.appendChild(svg("rect", { x: x - 3, y: y - 3, width: 6, height: 6 }));
    g.appendChild(svg("text", { x: x + 5, y: y - 4 }, `l${l.id}`));
    g.appendChild(svg("title", {}, `landmark l${l.id}, seen by ${l.seen_by.map((r) => "r" + r).join(", ")}`));
    map.appendChild(g);
  }
  let unplaced = 0;
  for (const r of v.robots) {
    let x, y;
    if (at.has(r.id)) [x, y] = at.get(r.id);
    else { x = margin + unplaced * 70; y = H - 14; unplaced += 1; }
    const g = svg("g", {
      class: r.online === false ? "robot offline" : "robot",
      "data-robot": r.robot,
      "data-placed": at.has(r.id) ? "yes" : "no",
    });
    g.appendChild(svg("circle", { cx: x, cy: y, r: 7, fill: color(r.id), stroke: "#1d2330" }));
    const label = at.has(r.id) ? r.robot : `${r.robot} (no pose)`;
    g.appendChild(svg("text", { x: x + 9, y: y + 4, fill: color(r.id) }, label));
    g.appendChild(svg("title", {}, `${r.robot}: stake ${fixed(r.stake, 2)}, navigability ${fixed(r.navigability, 4)}`));
    map.appendChild(g);
  }
  if (unplaced > 0) {
    map.appendChild(svg("text", { x: margin, y: H - strip + 4, class: "axis-label" },
      "robots that have not reported a pose:"));
  }
}

function renderRobots(v) {
  const body = byId("robots").querySelector("tbody");
  clear(body);
  for (const r of v.robots) {
    const pose = r.position ? `${fixed(r.position.x_m, 1)}, ${fixed(r.position.y_m, 1)}` : "none";
    const lms = (r.landmarks || []).map((l) => `l${l.id}`);
    const shown = lms.length > 8 ? lms.slice(0, 8).join(" ") + ` +${lms.length - 8}` : lms.join(" ");
    const online = r.online === null || r.online === undefined ? "?" : (r.online ? "yes" : "no");
    const tr = row([
      r.robot, online, r.finalized_height ?? "-", fixed(r.stake, 2), fixed(r.navigability, 5),
      pose, `${lms.length}: ${shown}`, r.assist ? r.assist.cosigned : "-",
      r.telemetry_age_ms === undefined ? "no telemetry" : `${(r.telemetry_age_ms / 1000).toFixed(1)} s`,
    ], { "data-robot": r.robot });
    tr.firstChild.style.color = color(r.id);
    body.appendChild(tr);
  }
}

function kindsText(kinds) {
  if (!kinds) return "body not heard";
  const parts = Object.entries(kinds).map(([k, n]) => `${n} ${k}`);
  return parts.length ? parts.join(", ") : "empty";
}

function renderBlocks(v) {
  const body = byId("blocks").querySelector("tbody");
  clear(body);
  for (const b of v.blocks) {
    const tr = row([
      b.height, b.round, b.proposer === null ? "?" : `r${b.proposer}`, b.txs ?? "?",
      kindsText(b.kinds), b.hash.slice(0, 16),
      b.total_power > 0 ? `${(100 * b.power / b.total_power).toFixed(0)}%` : "-",
    ], { "data-height": b.height, "data-txs": b.txs ?? 0 });
    if (b.height === selectedHeight) tr.classList.add("selected");
    tr.addEventListener("click", () => { selectedHeight = b.height; showBlock(b.height); });
    body.appendChild(tr);
  }
}

function txText(t) {
  switch (t.kind) {
    case "Observe":
      return `tick ${t.tick}: sees ` +
        (t.recognitions.length ? t.recognitions.map((r) => `l${r.landmark} (${(r.quality_bps / 10000).toFixed(2)})`).join(", ") : "nothing");
    case "Assist":
      return `r${t.helper} helped r${t.helped} on ` + t.landmarks.map((l) => `l${l}`).join(", ");
    case "NavOutcome": {
      const via = t.chain.length ? "via " + t.chain.map((r) => `r${r}`).join(" ") : "direct";
      if (t.success) return `r${t.robot} reached l${t.goal} ${via}`;
      let s = `r${t.robot} failed to reach l${t.goal} ${via}, at hop ${t.failed_hop}`;
      if (t.contradicted) s += `: r${t.contradicted.claimant} claimed l${t.contradicted.landmark} falsely`;
      return s;
    }
    case "Evidence":
      return `r${t.reporter} reports r${t.offender} for equivocating at height ${t.equivocation_height}, round ${t.equivocation_round}`;
    default:
      return JSON.stringify(t);
  }
}

async function showBlock(height) {
  const info = byId("block-info");
  const body = byId("txs").querySelector("tbody");
  byId("block-title").textContent = `Block ${height}`;
  try {
    const r = await fetch(`/api/block/${encodeURIComponent(height)}`, { cache: "no-store" });
    const b = await r.json();
    clear(body);
    if (!r.ok) { info.textContent = b.message || `error ${r.status}`; return; }
    shownBlockHeight = height;
    const voters = (b.voters || []).map((id) => `r${id}`).join(" ");
    info.textContent = `hash ${b.hash}, round ${b.round}, proposer ` +
      `${b.proposer === null ? "?" : "r" + b.proposer}, timestamp ${b.timestamp ?? "?"}, ` +
      `precommits from ${voters || "?"} (seen via ${b.via})`;
    if (b.transactions === null) { info.textContent += "; its body was not heard"; return; }
    b.transactions.forEach((t, i) => {
      body.appendChild(row([i, t.kind, `r${t.author}`, t.nonce, txText(t), t.id.slice(0, 16)],
        { "data-tx": t.id, "data-kind": t.kind }));
    });
    if (b.txs > b.transactions.length) {
      body.appendChild(row(["", "", "", "", `and ${b.txs - b.transactions.length} more`, ""]));
    }
    for (const tr of byId("blocks").querySelectorAll("tbody tr")) {
      tr.classList.toggle("selected", Number(tr.getAttribute("data-height")) === height);
    }
  } catch (e) {
    info.textContent = `cannot load block ${height}: ${e}`;
  }
}

function renderChart(id, v, field, digits) {
  const chart = byId(id);
  clear(chart);
  const W = 640, H = 220, left = 56, right = 70, top = 10, bottom = 24;
  const points = v.history;
  const robots = v.robots.map((r) => r.robot);
  chart.appendChild(svg("line", { class: "axis", x1: left, y1: H - bottom, x2: W - right, y2: H - bottom }));
  chart.appendChild(svg("line", { class: "axis", x1: left, y1: top, x2: left, y2: H - bottom }));
  if (points.length === 0) {
    chart.appendChild(svg("text", { x: left + 10, y: H / 2, class: "axis-label" }, "no telemetry yet"));
    return;
  }
  const values = points.flatMap((p) => Object.values(p[field]));
  const minH = points[0].height, maxH = points[points.length - 1].height;
  let minV = Math.min(...values), maxV = Math.max(...values);
  if (maxV - minV < 1e-9) { minV -= 1; maxV += 1; }
  const sx = (h) => left + (maxH === minH ? 0.5 : (h - minH) / (maxH - minH)) * (W - left - right);
  const sy = (x) => H - bottom - (x - minV) / (maxV - minV) * (H - top - bottom);
  chart.appendChild(svg("text", { x: 2, y: top + 8, class: "axis-label" }, maxV.toFixed(digits)));
  chart.appendChild(svg("text", { x: 2, y: H - bottom, class: "axis-label" }, minV.toFixed(digits)));
  chart.appendChild(svg("text", { x: left, y: H - 6, class: "axis-label" }, `height ${minH}`));
  chart.appendChild(svg("text", { x: W - right - 60, y: H - 6, class: "axis-label" }, `height ${maxH}`));
  robots.forEach((name, i) => {
    const line = points.filter((p) => name in p[field]).map((p) => `${sx(p.height)},${sy(p[field][name])}`);
    if (line.length === 0) return;
    const id = Number(name.slice(1));
    chart.appendChild(svg("polyline", { points: line.join(" "), fill: "none", stroke: color(id), "stroke-width": 1.5, "data-series": name }));
    chart.appendChild(svg("text", { x: W - right + 6, y: top + 10 + 11 * i, fill: color(id), class: "legend" }, name));
  });
}

function renderCounters(v) {
  const body = byId("counters").querySelector("tbody");
  clear(body);
  for (const [k, n] of Object.entries(v.counters)) body.appendChild(row([k.replaceAll("_", " "), n]));
}

function render(v) {
  renderSummary(v);
  renderMap(v);
  renderRobots(v);
  renderBlocks(v);
  renderChart("stakes", v, "stakes", 1);
  renderChart("navigability", v, "navigability", 4);
  renderCounters(v);
}

async function poll() {
  const status = byId("connection");
  try {
    const r = await fetch("/api/view", { cache: "no-store" });
    if (!r.ok) throw new Error(`HTTP ${r.status}`);
    render(await r.json());
    status.textContent = `live: updated ${new Date().toLocaleTimeString()}`;
  } catch (e) {
    status.textContent = `explorer unreachable: ${e}`;
  } finally {
    setTimeout(poll, POLL_MS);
  }
}

document.addEventListener("DOMContentLoaded", poll);
