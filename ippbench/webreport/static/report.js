// The pages of an ippbench report. Every number shown was computed in Python
// (window.IPPBENCH, assets/data.js); this script only selects, formats and draws.
"use strict";

const D = window.IPPBENCH;

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

// a number as the tables print it: fixed decimals, "-" for a missing value
function fmt(x, digits = 2, signed = false) {
  if (x === null || x === undefined || Number.isNaN(x)) return "-";
  const s = x.toFixed(digits);
  return signed && x >= 0 ? "+" + s : s;
}

function metricName(m) {
  const info = D.metrics[m];
  return info.name + (info.direction > 0 ? " ↑" : " ↓") + (info.scaled ? " ×100" : "");
}

// a table whose columns sort on a click on their header (numbers by value)
function sortableTable(columns, rows, id) {
  const table = el("table", {class: "sortable", id: id || ""});
  const head = el("tr");
  const body = el("tbody");
  let sortCol = -1, ascending = true;
  columns.forEach((c, i) => {
    head.append(el("th", {text: c.title, title: "sort by " + c.title, onclick: () => {
      ascending = sortCol === i ? !ascending : true;
      sortCol = i;
      draw();
    }}));
  });
  function draw() {
    const sorted = rows.slice();
    if (sortCol >= 0) {
      const key = columns[sortCol].sort || columns[sortCol].value;
      sorted.sort((a, b) => {
        const x = key(a), y = key(b);
        const cmp = (typeof x === "number" && typeof y === "number") ? x - y
          : String(x).localeCompare(String(y));
        return ascending ? cmp : -cmp;
      });
    }
    body.replaceChildren(...sorted.map(r => el("tr", {},
      ...columns.map(c => {
        const text = c.show ? c.show(r) : c.value(r);
        return el("td", {class: c.cls || ""},
          c.link ? el("a", {href: c.link(r), title: "this variant's missions", text: text}) : text);
      }))));
    head.querySelectorAll("th").forEach((th, i) => {
      th.dataset.sorted = i === sortCol ? (ascending ? "asc" : "desc") : "";
    });
  }
  table.append(el("thead", {}, head), body);
  draw();
  return table;
}

// ---------------------------------------------------------------------------- Overview
function overview(main) {
  main.append(el("h1", {text: "Overview"}),
    el("p", {text: "Mean (std over root seeds) of each variant per mission cell; accuracy " +
      "×100 as in the paper's tables, replanning time in seconds; n = seeds × missions " +
      "per seed. Click a column to sort."}));
  for (const cell of D.cells) {
    const cols = [
      {title: "variant", value: r => r.key, link: r => "missions.html#" + encodeURIComponent(
        [cell.mission, cell.protocol, r.label, r.formulation].join(" "))},
      {title: "n", value: r => r.n_seeds + " × " + r.n_missions, sort: r => r.n_seeds * r.n_missions},
    ];
    for (const m of cell.metrics) {
      cols.push({title: metricName(m), cls: "num", value: r => r[m + "_mean"],
        show: r => fmt(r[m + "_mean"]) + " (" + fmt(r[m + "_std"]) + ")"});
    }
    cols.push({title: "replanning [s]", cls: "num", value: r => r.replan_time_median_s_mean,
      show: r => fmt(r.replan_time_median_s_mean, 4)});
    cols.push({title: "empty ROI", cls: "num", value: r => r.n_empty_roi});
    main.append(el("h2", {text: cell.mission + " / " + cell.protocol + " (" + cell.feature + ")"}),
      sortableTable(cols, cell.overview, "overview-" + cell.id.replace("/", "-")));
  }
}

// ----------------------------------------------------------------------------- Compare
function missionValues(cell, key, metric) {
  // {"seed/index": value} of one variant in one cell, from the Missions table
  const c = D.missions.columns, ix = n => c.indexOf(n);
  const out = new Map();
  for (const r of D.missions.rows) {
    if (r[ix("mission")] !== cell.mission || r[ix("protocol")] !== cell.protocol) continue;
    if (r[ix("label")] + " (" + r[ix("formulation")] + ")" !== key) continue;
    const v = r[ix(metric)];
    if (v !== null && v !== undefined) out.set(r[ix("seed")] + "/" + r[ix("mission_index")], v);
  }
  return out;
}

function compare(main) {
  const keys = [...new Set(D.cells.flatMap(c => c.variants.map(v => v.key)))];
  const metrics = [...new Set(D.cells.flatMap(c => c.metrics))];
  const select = (id, options, value, label) => {
    const s = el("select", {id: id});
    options.forEach(o => s.append(el("option", {value: o, text: label ? label(o) : o})));
    s.value = value;
    s.addEventListener("change", draw);
    return s;
  };
  const selA = select("compare-a", keys, keys[0]);
  const selB = select("compare-b", keys, keys[1] || keys[0]);
  const selM = select("compare-metric", metrics, metrics[0], metricName);
  const out = el("div", {id: "compare-out"});
  main.append(el("h1", {text: "Compare"}),
    el("p", {text: "Paired differences A − B on the same missions (same terrain, start and " +
      "noise), ×100, with 95 % bootstrap intervals stratified by root seed, and P(A > B) " +
      "over the pairs (ties ½): ippbench.aggregate.paired_difference, as ippbench tables " +
      "computes it."}),
    el("div", {class: "controls"}, el("label", {text: "A "}, selA), el("label", {text: " B "}, selB),
      el("label", {text: " metric "}, selM)), out);
  function draw() {
    const a = selA.value, b = selB.value, m = selM.value;
    out.replaceChildren();
    if (a === b) { out.append(el("p", {class: "note", text: "Choose two different variants."})); return; }
    const rows = [], shown = [];
    for (const cell of D.cells) {
      const res = ((cell.pairs[a] || {})[b] || {})[m];
      if (res) { rows.push([cell, res]); shown.push(cell); continue; }
      const why = cell.left_out.includes(a) || cell.left_out.includes(b)
        ? "more variants than the report compares; ippbench tables --compare gives it"
        : "not both ran here" + (cell.metrics.includes(m) ? "" : " (or the metric does not apply)");
      rows.push([cell, null, why]);
    }
    const table = el("table", {id: "pairs"});
    table.append(el("thead", {}, el("tr", {}, ...["cell", "pairs", "A − B [95 % CI]",
      "seed std of A − B", "P(A > B) [95 % CI]"].map(t => el("th", {text: t})))));
    const body = el("tbody");
    for (const [cell, res, why] of rows) {
      if (!res) {
        body.append(el("tr", {"data-cell": cell.id}, el("td", {text: cell.id}),
          el("td", {colspan: "4", class: "note", text: why})));
        continue;
      }
      const pairs = res.n + (res.n_unscored ? " (+" + res.n_unscored + " empty ROI)" : "");
      body.append(el("tr", {"data-cell": cell.id},
        el("td", {text: cell.id}), el("td", {class: "num n", text: pairs}),
        el("td", {class: "num"}, el("span", {class: "mean", text: fmt(res.mean, 2, true)}), " [",
          el("span", {class: "lo", text: fmt(res.lo, 2, true)}), ", ",
          el("span", {class: "hi", text: fmt(res.hi, 2, true)}), "]"),
        el("td", {class: "num seed-std", text: fmt(res.seed_std)}),
        el("td", {class: "num"}, el("span", {class: "poi", text: fmt(res.poi)}), " [",
          el("span", {class: "poi-lo", text: fmt(res.poi_lo)}), ", ",
          el("span", {class: "poi-hi", text: fmt(res.poi_hi)}), "]")));
    }
    table.append(body);
    out.append(el("h2", {text: a + " − " + b + ", " + metricName(m)}), table);
    const scale = D.metrics[m].scaled ? 100 : 1;
    for (const cell of shown) {
      const va = missionValues(cell, a, m), vb = missionValues(cell, b, m);
      const both = [...va.keys()].filter(k => vb.has(k));
      const x = both.map(k => vb.get(k) * scale), y = both.map(k => va.get(k) * scale);
      const lo = Math.min(...x, ...y), hi = Math.max(...x, ...y);
      const box = el("div", {class: "pair-plots"});
      const scatter = el("div", {class: "plot half", id: "scatter-" + cell.id.replace("/", "-")});
      const dist = el("div", {class: "plot half", id: "dist-" + cell.id.replace("/", "-")});
      box.append(scatter, dist);
      out.append(el("h3", {text: cell.id}), box);
      Plotly.newPlot(scatter, [
        {x: x, y: y, text: both.map(k => "seed/mission " + k), mode: "markers", type: "scatter",
         name: "one mission", marker: {size: 6, opacity: 0.7}},
        {x: [lo, hi], y: [lo, hi], mode: "lines", name: "A = B", line: {dash: "dot", color: "#888"}},
      ], {title: {text: "per mission: A vs B"}, xaxis: {title: {text: "B: " + b}},
          yaxis: {title: {text: "A: " + a}}, margin: {t: 40, r: 10}, legend: {orientation: "h", y: -0.25}},
        {displaylogo: false, responsive: true});
      Plotly.newPlot(dist, [
        {y: y, type: "box", name: "A", boxmean: true},
        {y: x, type: "box", name: "B", boxmean: true},
        {y: both.map((k, i) => y[i] - x[i]), type: "box", name: "A − B", boxmean: true},
      ], {title: {text: "distributions over missions"}, yaxis: {title: {text: metricName(m)}},
          margin: {t: 40, r: 10}, showlegend: false}, {displaylogo: false, responsive: true});
    }
  }
  draw();
}

// ------------------------------------------------------------------------------ Curves
function curves(main) {
  const keys = [...new Set(D.cells.flatMap(c => c.curves.map(k => k.key)))];
  const shown = new Set(keys);
  const toggles = el("div", {class: "controls", id: "curve-toggles"});
  keys.forEach((k, i) => {
    const box = el("input", {type: "checkbox", id: "toggle-" + i, "data-key": k});
    box.checked = true;
    box.addEventListener("change", () => {
      box.checked ? shown.add(k) : shown.delete(k);
      for (const div of main.querySelectorAll(".curve-plot")) {
        const vis = div.data.map(t => shown.has(t.meta) ? true : false);
        Plotly.restyle(div, {visible: vis});
      }
    });
    toggles.append(el("label", {}, box, " " + k));
  });
  main.append(el("h1", {text: "Curves"}),
    el("p", {text: "Unc. (normalised, lower is better) over the budget used: the mean over " +
      "missions with its 95 % bootstrap band (missions resampled within their root seed). " +
      "Tick a variant on or off for every cell, or click a legend entry for one plot."}),
    toggles);
  const palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                   "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
  for (const cell of D.cells) {
    const div = el("div", {class: "plot curve-plot", id: "curves-" + cell.id.replace("/", "-")});
    main.append(el("h2", {text: cell.mission + " / " + cell.protocol}), div);
    const traces = [];
    for (const c of cell.curves) {
      const colour = palette[keys.indexOf(c.key) % palette.length];
      traces.push({x: c.budget_s.concat(c.budget_s.slice().reverse()),
        y: c.hi.concat(c.lo.slice().reverse()), fill: "toself", fillcolor: colour + "33",
        line: {width: 0}, hoverinfo: "skip", showlegend: false, legendgroup: c.key,
        meta: c.key, type: "scatter", name: c.name + " band"});
      traces.push({x: c.budget_s, y: c.mean, mode: "lines", line: {color: colour, width: 2},
        name: c.name + " (n=" + c.n + ")", legendgroup: c.key, meta: c.key, type: "scatter"});
    }
    Plotly.newPlot(div, traces, {xaxis: {title: {text: "budget used [s]"}},
      yaxis: {title: {text: "Unc. (lower is better)"}}, margin: {t: 20},
      legend: {orientation: "v", x: 1.02, y: 1}}, {displaylogo: false, responsive: true});
  }
}

// ---------------------------------------------------------------------------- Missions
function drawnText() {
  const seed = " of every run of root seed " + D.panel_seed;
  return D.n_panels === 0 ? "No panels were drawn (--panels 0)"
    : D.n_panels === 1 ? "Panels were drawn for mission 0" + seed
    : "Panels were drawn for missions 0 to " + (D.n_panels - 1) + seed;
}

function missions(main) {
  const cols = D.missions.columns;
  const ix = n => cols.indexOf(n);
  const filter = el("input", {type: "search", id: "mission-filter",
    placeholder: "filter: e.g. discrete static greedy (all words must match)"});
  const info = el("p", {class: "note", id: "mission-count"});
  const table = el("table", {id: "missions-table"});
  const panel = el("div", {id: "panel"});
  const limit = 500;
  main.append(el("h1", {text: "Missions"}),
    el("p", {text: "One row per finished mission and variant (accuracy ×100). Click a row " +
      "to see the mission's panels for every variant that flew it: ground truth, map, " +
      "unified belief p_I and the flown path over the map's uncertainty. " + drawnText() +
      " (rows marked ▣)."}),
    el("div", {class: "controls"}, filter), info, panel, table);
  const shownCols = cols.filter(c => c !== "planner");
  table.append(el("thead", {}, el("tr", {}, ...shownCols.map(c =>
    el("th", {text: D.metrics[c] ? metricName(c) : c})))));
  const body = el("tbody");
  table.append(body);
  function cellText(r, c) {
    const v = r[ix(c)];
    if (D.metrics[c]) return fmt(v === null ? null : v * (D.metrics[c].scaled ? 100 : 1),
      D.metrics[c].scaled ? 2 : 4);
    return v === null ? "-" : String(v);
  }
  function draw() {
    const words = filter.value.toLowerCase().split(/\s+/).filter(w => w);
    const match = D.missions.rows.filter(r => {
      const text = shownCols.map(c => String(r[ix(c)])).join(" ").toLowerCase();
      return words.every(w => text.includes(w));
    });
    info.textContent = match.length + " of " + D.missions.rows.length + " missions" +
      (match.length > limit ? " (first " + limit + " shown; filter to see others)" : "");
    body.replaceChildren(...match.slice(0, limit).map(r => {
      const id = [r[ix("mission")], r[ix("protocol")], r[ix("seed")], r[ix("mission_index")]].join("/");
      const tr = el("tr", {class: "mission-row" + (D.panels[id] ? " has-panel" : ""),
        "data-mission": id, onclick: () => openPanel(id)},
        ...shownCols.map(c => el("td", {text: cellText(r, c)})));
      return tr;
    }));
  }
  function openPanel(id) {
    panel.replaceChildren(el("h2", {text: "mission " + id}));
    const drawn = D.panels[id];
    if (!drawn) {
      const index = id.split("/")[3];
      panel.append(el("p", {class: "note", text: "No panel was drawn for this mission " +
        "(" + drawnText() + "). Draw it with: " +
        "ippbench plot " + D.source.join(" ") + " --mission-index " + index +
        " (every run's mission " + index + ")."}));
    } else {
      const row = el("div", {class: "panels"});
      for (const p of drawn) {
        row.append(el("figure", {}, el("img", {src: p.file, alt: "panel of " + p.key + ", mission " + id}),
          el("figcaption", {text: p.key})));
      }
      panel.append(row);
    }
    panel.scrollIntoView();
  }
  filter.addEventListener("input", draw);
  // the Overview links a variant here with its cell and label as the filter
  if (location.hash) filter.value = decodeURIComponent(location.hash.slice(1));
  draw();
}

// -------------------------------------------------------------------------- Provenance
function provenance(main) {
  const P = D.provenance;
  const git = g => g ? (g.commit || "?").slice(0, 12) + (g.dirty ? " (dirty)" : "") : "-";
  main.append(el("h1", {text: "Provenance"}),
    el("p", {}, "This report: ", el("code", {text: P.command || "ippbench report"}),
      " at " + P.generated_utc + ", ippbench " + P.code.ippbench + ", commit " + git(P.code.git) +
      ", Plotly " + P.plotly + "."),
    el("p", {text: "Every run directory it read: the commands that ran it, the code and " +
      "library versions it recorded, its config hash and the SHA-256 of its files."}));
  const cols = [
    {title: "run directory", value: r => r.dir},
    {title: "variant", value: r => r.key},
    {title: "cell", value: r => r.mission + "/" + r.protocol},
    {title: "seed", value: r => r.seed},
    {title: "missions", value: r => r.n_missions},
    {title: "config hash", value: r => r.config_hash},
    {title: "planner id", value: r => r.planner_id},
    {title: "ippbench", value: r => (r.ippbench || "-") + " " + git(r.git)},
  ];
  main.append(sortableTable(cols, P.runs, "runs-table"));
  for (const r of P.runs) {
    const libs = Object.entries(r.libraries || {}).map(([k, v]) => k + " " + v).join(", ");
    const sha = Object.entries(r.sha256).map(([k, v]) => el("li", {}, k + ": ", el("code", {text: v})));
    main.append(el("details", {class: "run"}, el("summary", {text: r.dir}),
      el("p", {text: "planner parameters: " + r.planner_params}),
      el("p", {text: "formulation " + r.formulation_id + ": " + r.formulation_params}),
      el("p", {text: "Python " + (r.python || "-") + "; " + libs}),
      el("p", {text: "commands:"}), el("ul", {}, ...r.commands.map(c => el("li", {}, el("code", {text: c})))),
      el("p", {text: "SHA-256:"}), el("ul", {}, ...sha)));
  }
}

document.addEventListener("DOMContentLoaded", () => {
  const main = document.getElementById("main");
  main.replaceChildren();
  const page = document.body.dataset.page;
  ({index: overview, compare: compare, curves: curves, missions: missions,
    provenance: provenance})[page](main);
  document.body.dataset.ready = "1";
});
