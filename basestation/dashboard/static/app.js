// The gaitevo dashboard's page: the runs table, one run live (Server-Sent Events from the dashboard
// server), several runs compared. Everything shown from the network goes into the document as text
// (textContent, never as markup); plots are uPlot (static/vendor/, MIT).
"use strict";

const KINDS = [
  { kind: "completed", label: "completed walk", color: "#1a7f37" },
  { kind: "cut", label: "cut walk (hopeless, time, course)", color: "#d08700" },
  { kind: "failed", label: "fall, lost or diverged", color: "#cf222e" },
];
const RENDER_MS = 250; // a watched run's page is redrawn at most this often (the run's pace is not the page's)
const COLORS = ["#0969da", "#cf222e", "#1a7f37", "#8250df", "#d08700", "#57606a", "#bf3989"];

const $ = (id) => document.getElementById(id);

function el(tag, text, cls) {
  const node = document.createElement(tag);
  if (text !== undefined && text !== null) node.textContent = String(text);
  if (cls) node.className = cls;
  return node;
}

function row(cells, numeric = []) {
  const tr = document.createElement("tr");
  cells.forEach((cell, k) => {
    const td = cell instanceof Node ? cell : el("td", cell, numeric.includes(k) ? "num" : "");
    if (cell instanceof Node && cell.tagName !== "TD") {
      const wrap = el("td");
      wrap.appendChild(cell);
      tr.appendChild(wrap);
    } else {
      tr.appendChild(td);
    }
  });
  return tr;
}

function fill(tbody, rows) {
  tbody.replaceChildren(...rows);
}

const cm = (m_s) => (m_s === null || m_s === undefined ? "-" : `${(100 * m_s).toFixed(1)} cm/s`);
const num = (v) => (v === null || v === undefined ? "-" : Number(v).toPrecision(4));

function duration(s) {
  if (s === null || s === undefined) return "-";
  if (s < 60) return `${s.toFixed(1)} s`;
  const m = Math.floor(s / 60);
  return m < 60 ? `${m} min ${Math.round(s % 60)} s` : `${Math.floor(m / 60)} h ${m % 60} min`;
}

// ----- routing

let view = null; // the open view's close(), if any

function route() {
  if (view) view();
  view = null;
  for (const id of ["runs-view", "run-view", "compare-view"]) $(id).hidden = true;
  const hash = location.hash.replace(/^#\/?/, "");
  const [what, arg] = [hash.split("/")[0], decodeURIComponent(hash.split("/").slice(1).join("/"))];
  if (what === "run" && arg) view = openRun(arg);
  else if (what === "compare" && arg) view = openCompare(arg.split(","));
  else view = openRuns();
}

// ----- the runs table

function openRuns() {
  $("runs-view").hidden = false;
  $("where").textContent = "";
  let stopped = false;
  const selected = new Set();
  async function load() {
    const response = await fetch("/api/runs");
    const runs = await response.json();
    if (stopped) return;
    fill(
      $("runs").tBodies[0],
      runs.map((r) => {
        const box = el("input");
        box.type = "checkbox";
        box.checked = selected.has(r.run_id);
        box.addEventListener("change", () => (box.checked ? selected.add(r.run_id) : selected.delete(r.run_id)));
        const link = el("a", r.run_id);
        link.href = `#/run/${encodeURIComponent(r.run_id)}`;
        const tr = row(
          [box, link, el("td", r.status, `status-${r.status}`), r.robot ?? "-", r.strategy ?? "-", r.seed ?? "-",
            r.evaluations, cm(r.best_speed_m_s), duration(r.wall_time_s)],
          [5, 6, 7, 8],
        );
        tr.dataset.run = r.run_id;
        return tr;
      }),
    );
  }
  $("compare-button").onclick = () => {
    if (selected.size) location.hash = `#/compare/${[...selected].map(encodeURIComponent).join(",")}`;
  };
  load();
  const timer = setInterval(load, 2000);
  return () => {
    stopped = true;
    clearInterval(timer);
  };
}

// ----- one run

function openRun(runId) {
  $("run-view").hidden = false;
  $("where").textContent = `/ ${runId}`;
  $("run-title").textContent = runId;
  let data = null; // the latest snapshot, kept up to date by the messages
  let plot = null;
  let drawn = -1;
  let pending = false;

  const source = new EventSource(`/api/runs/${encodeURIComponent(runId)}/stream`);
  source.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type === "snapshot") {
      data = message;
      const columns = message.points;
      data.points = Array.from({ length: columns.count }, (_, i) => {
        const point = { i };
        for (const name of Object.keys(columns)) if (name !== "count") point[name] = columns[name][i];
        return point;
      });
      data.genRows = new Map(message.generations.map((g) => [g.generation, g]));
    } else if (!data) {
      return;
    } else if (message.type === "outcome") {
      data.points[message.point.i] = message.point;
      data.genRows.set(message.generation.generation, message.generation);
      data.run = message.run;
      if (message.best) data.best = message.best;
    } else if (message.type === "state") {
      for (const key of ["run", "summary", "files", "log", "best", "replay", "agents", "notes"]) data[key] = message[key];
    }
    if (!pending) {  // at most one redraw per RENDER_MS, however fast results come
      pending = true;
      setTimeout(() => requestAnimationFrame(render), message.type === "snapshot" ? 0 : RENDER_MS);
    }
  };

  function render() {
    pending = false;
    if (!data) return;
    renderFacts();
    if (drawn !== data.points.length) renderChart();
    renderAgents();
    renderBest();
    renderEvents();
    renderSummary();
    renderReplay();
    document.body.dataset.ready = "1";
  }

  function renderFacts() {
    const r = data.run;
    const c = data.config;
    const budget = [c.generations && `${c.generations} generations`, c.evaluations && `${c.evaluations} evaluations`];
    $("run-facts").replaceChildren(
      el("span", r.status, `status-${r.status}`),
      el("span", ` · ${r.strategy ?? "?"} on ${r.robot ?? "?"} (${r.gait_kind ?? "?"} gait, fitness ${c.fitness ?? "?"}), ` +
        `seed ${r.seed ?? "?"} · ${r.evaluations} evaluations (budget ${budget.filter(Boolean).join(" or ") || "?"}) · ` +
        `best ${cm(r.best_speed_m_s)} · wall time ${duration(r.wall_time_s)}`),
    );
  }

  // x of an evaluation: its generation, spread over the generation's width
  function chartData() {
    const points = data.points.filter(Boolean);
    const counts = new Map();
    for (const p of points) counts.set(p.generation, Math.max(counts.get(p.generation) ?? 0, p.k + 1));
    const entries = [];
    for (const p of points) {
      if (p.kind === "error") continue;
      const width = Math.max(data.config.population ?? 0, counts.get(p.generation));
      const x = p.generation + ((p.k + 0.5) / width - 0.5) * 0.8;
      entries.push({ x, series: 3 + KINDS.findIndex((k) => k.kind === p.kind), y: 100 * p.speed_m_s, p });
    }
    for (const g of data.genRows.values()) {
      entries.push({ x: g.generation, series: 1, y: 100 * g.best_speed_m_s });
      entries.push({ x: g.generation, series: 2, y: 100 * g.mean_speed_m_s, merge: true });
    }
    entries.sort((a, b) => a.x - b.x || (a.merge ? 1 : 0) - (b.merge ? 1 : 0));
    const columns = [[], [], [], ...KINDS.map(() => [])];
    const at = [];
    for (const e of entries) {
      if (e.merge && columns[0].length && columns[0][columns[0].length - 1] === e.x) {
        columns[2][columns[2].length - 1] = e.y;
        continue;
      }
      columns[0].push(e.x);
      columns.forEach((col, s) => s > 0 && col.push(s === e.series ? e.y : null));
      at.push(e.p ? { p: e.p, x: e.x, y: e.y } : null);
    }
    return { columns, at };
  }

  let at = [];
  function renderChart() {
    const built = chartData();
    at = built.at;
    drawn = data.points.length;
    $("chart").dataset.points = String(data.points.filter((p) => p && p.kind !== "error").length);
    $("chart").dataset.generations = String(data.genRows.size);
    if (plot) {
      plot.setData(built.columns);
      return;
    }
    const lines = { spanGaps: true, points: { show: false } };
    plot = new uPlot(
      {
        width: Math.min(900, window.innerWidth - 420),
        height: 360,
        scales: { x: { time: false } },
        axes: [{ label: "generation", incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000] }, { label: "speed (cm/s)" }],
        cursor: { points: { size: 9 } },
        legend: { live: false },
        series: [
          { label: "generation" },
          { label: "best", stroke: "#0969da", width: 2, ...lines },
          { label: "mean", stroke: "#57606a", dash: [6, 4], ...lines },
          ...KINDS.map((k) => ({
            label: k.label, stroke: k.color, fill: k.color, paths: () => null,
            points: { show: true, size: 5, stroke: k.color, fill: k.color },
          })),
        ],
        hooks: { setCursor: [showHover] },
      },
      built.columns,
      $("chart"),
    );
  }

  // the evaluation nearest the cursor on the canvas, among those near its x
  function nearest(u) {
    const idx = u.cursor.idx;
    if (idx === null || idx === undefined) return null;
    let best = null;
    let bestDistance = Infinity;
    for (let k = Math.max(0, idx - 60); k < Math.min(at.length, idx + 60); k++) {
      if (!at[k]) continue;
      const dx = u.valToPos(at[k].x, "x") - u.cursor.left;
      const dy = u.valToPos(at[k].y, "y") - u.cursor.top;
      if (dx * dx + dy * dy < bestDistance) [best, bestDistance] = [at[k].p, dx * dx + dy * dy];
    }
    return best;
  }

  function showHover(u) {
    const p = nearest(u);
    if (!p) return;
    const lines = [
      `${p.candidate_id} (attempt ${p.attempt}) by ${p.agent_id}`,
      `${p.kind}${p.cut_reason ? `: ${p.cut_reason}` : ""}${p.fell ? ", fell" : ""}`,
      `speed ${cm(p.speed_m_s)}, true speed ${cm(p.true_speed_m_s)}`,
      "",
      ...data.param_names.map((name, k) => `${name} = ${num(p.params[k])}`),
    ];
    $("hover").textContent = lines.join("\n");
  }

  function renderAgents() {
    fill(
      $("agents").tBodies[0],
      data.agents.map((a) => {
        const holds = a.holds.map((h) => `${h.candidate_id} for ${h.for_s.toFixed(1)} s`).join(", ") || "-";
        const tr = row(
          [a.agent_id, a.host || "-", holds, a.evaluations, a.evaluations_per_s.toFixed(2),
            `${a.last_seen_s.toFixed(1)} s ago`, duration(a.alive_s)],
          [3, 4],
        );
        tr.dataset.agent = a.agent_id;
        return tr;
      }),
    );
  }

  function renderBest() {
    const best = data.best;
    $("best-facts").textContent = best
      ? `${best.candidate_id}: ${cm(best.speed_m_s)} (true ${cm(best.true_speed_m_s)})`
      : "no walk yet";
    fill(
      $("best").tBodies[0],
      (best ? best.parameters : []).map((p) => {
        const bar = el("span", null, "bar");
        if (p.low !== undefined && p.high > p.low) {
          const mark = el("span");
          mark.style.left = `${(100 * (p.value - p.low)) / (p.high - p.low)}%`;
          bar.appendChild(mark);
        }
        const bounds = p.low === undefined ? "-" : `[${num(p.low)}, ${num(p.high)}]`;
        return row([p.name, num(p.value), p.unit ?? "", bounds, bar], [1]);
      }),
    );
  }

  function renderEvents() {
    $("notes").replaceChildren(...data.notes.slice().reverse().map((n) => el("li", `${n.at} ${n.text}`)));
    $("log").replaceChildren(...data.log.slice(-30).reverse().map((line) => el("li", line)));
  }

  function renderSummary() {
    const summary = data.summary;
    $("summary").hidden = !summary;
    if (!summary) return;
    const shown = ["evaluations", "generations", "initial_speed_m_s", "best_speed_m_s", "best_true_speed_m_s",
      "best_candidate_id", "wall_time_s", "evaluations_per_s", "walking_time_s", "cut_reasons", "redispatched",
      "rejected_messages"];
    fill(
      $("summary-table").tBodies[0],
      shown.filter((k) => k in summary).map((k) => {
        const v = summary[k];
        const text = k.endsWith("_m_s") ? cm(v) : typeof v === "object" && v !== null ? JSON.stringify(v) : v;
        return row([k, text]);
      }),
    );
    $("files").replaceChildren(
      ...data.files.map((name) => {
        const a = el("a", name);
        a.href = `/runs/${encodeURIComponent(runId)}/${encodeURIComponent(name)}`;
        return a;
      }),
    );
  }

  // the final replay: its walks as they come, then (run finished) each re-walked gait's mean and sd
  function renderReplay() {
    const gaits = data.summary?.replay?.gaits ?? [];
    $("replay").hidden = !data.replay.length && !gaits.length;
    const sd = (mean, spread) => `${cm(mean)}${spread === null || spread === undefined ? "" : ` ± ${cm(spread)}`}`;
    const kept = data.summary?.replay?.best_rank;
    fill(
      $("replay-gaits").tBodies[0],
      gaits.map((g) => row([g.rank === kept ? `${g.rank} (kept)` : g.rank, g.trials, g.completed, g.fell,
        sd(g.speed_mean_m_s, g.speed_sd_m_s), sd(g.true_speed_mean_m_s, g.true_speed_sd_m_s)], [1, 2, 3])),
    );
    $("replay-gaits").hidden = !gaits.length;
    fill(
      $("replay-walks").tBodies[0],
      data.replay.map((w) => {
        const tr = row([w.candidate_id, w.agent_id, `${w.kind}${w.cut_reason ? `: ${w.cut_reason}` : ""}`,
          cm(w.speed_m_s), cm(w.true_speed_m_s)]);
        tr.dataset.walk = w.candidate_id;
        return tr;
      }),
    );
  }

  return () => {
    source.close();
    if (plot) plot.destroy();
    document.body.dataset.ready = "";
  };
}

// ----- several runs compared

function openCompare(runIds) {
  $("compare-view").hidden = false;
  $("where").textContent = "/ compare";
  let plot = null;
  fetch(`/api/compare?${runIds.map((r) => `run=${encodeURIComponent(r)}`).join("&")}`)
    .then((response) => response.json())
    .then((curves) => {
      const length = Math.max(0, ...curves.map((c) => c.best_m_s.length));
      const x = Array.from({ length }, (_, k) => k + 1);
      const ys = curves.map((c) => x.map((_, k) => (k < c.best_m_s.length && c.best_m_s[k] !== null ? 100 * c.best_m_s[k] : null)));
      plot = new uPlot(
        {
          width: Math.min(1000, window.innerWidth - 40),
          height: 420,
          scales: { x: { time: false } },
          axes: [{ label: "evaluations" }, { label: "best walk so far (cm/s)" }],
          series: [
            { label: "evaluations" },
            ...curves.map((c, k) => ({
              label: `${c.run.run_id} (${c.run.strategy}, seed ${c.run.seed})`,
              stroke: COLORS[k % COLORS.length],
              width: 2,
              points: { show: false },
            })),
          ],
        },
        [x, ...ys],
        $("compare-chart"),
      );
      $("compare-chart").dataset.series = String(curves.length);
      document.body.dataset.ready = "1";
    });
  return () => {
    if (plot) plot.destroy();
    $("compare-chart").replaceChildren();
    document.body.dataset.ready = "";
  };
}

window.addEventListener("hashchange", route);
route();
