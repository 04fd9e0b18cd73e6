// pcan-service's page: a map of every submap and a query view, over the public HTTP API.

import { allSubmaps, ApiError, getBytes, getJson, hasKey, mapPath, postForm, setKey } from "./api.js";
import { CloudView } from "./cloudview.js";
import { categoryColour, rampColours, rampCss } from "./colours.js";
import { MapView } from "./mapview.js";
import { decodeXyz, flatten, localFormat, take, transform } from "./parse.js";

const $ = (sel) => document.querySelector(sel);
// map: the picked map's name; maps: the pages of /v1/maps loaded so far, of mapsTotal
const state = {
  config: null,
  map: null,
  maps: [],
  mapsTotal: 0,
  mapsPaged: 0,
  mapsReady: Promise.resolve(),
  examplePicked: false, // the user chose an example (not the page's preselection)
  submaps: [],
  byId: new Map(),
  last: null,
};
const QUERY_COLOUR = "#ff922b";
const MAP_PAGE = 100; // maps per /v1/maps page (its default limit)
const MORE_MAPS = " more"; // the picker's "load the next page" entry: no map name has a space
const SUBMAP_COLOUR = "#74c0fc";

function notice(text) {
  const el = $("#notice");
  el.textContent = text || "";
  el.hidden = !text;
}

function fmt(v, digits = 3) {
  return v === null || v === undefined ? "–" : Number(v).toFixed(digits);
}

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v;
    else node.setAttribute(k, v);
  }
  node.append(...children);
  return node;
}

/** A failed call: a key problem opens the key field, anything else is shown as a notice. */
function failed(err, what) {
  if (err instanceof ApiError && (err.status === 401 || err.status === 403)) {
    $("#key-form").hidden = false;
    notice(`${what}: ${err.message} — enter a read key above`);
  } else {
    notice(`${what}: ${err.message}`);
  }
}

// --- tabs ----------------------------------------------------------------------------------------
function showView(name) {
  for (const tab of document.querySelectorAll(".tab")) {
    tab.setAttribute("aria-selected", String(tab.dataset.view === name));
  }
  $("#view-map").hidden = name !== "map";
  $("#view-query").hidden = name !== "query";
  if (name === "map") map.draw();
  history.replaceState(null, "", name === "map" ? location.pathname : `${location.pathname}#query`);
}

// --- map view ------------------------------------------------------------------------------------
const map = new MapView($("#map-canvas"), $("#map-tip"), { onSelect: showSubmap });
const submapView = new CloudView($("#submap-view"), "click a point on the map");

function category(s, by) {
  return by === "run" ? s.run || "(no run)" : (s.tags && s.tags.map) || "(no map tag)";
}

function colourMap() {
  const by = $("#colour-by").value;
  const counts = new Map();
  for (const s of state.submaps) {
    const c = category(s, by);
    counts.set(c, (counts.get(c) || 0) + 1);
  }
  const names = [...counts.keys()].sort();
  const colour = new Map(names.map((n, i) => [n, categoryColour(i)]));
  const placed = state.submaps.filter(
    (s) => s.position.northing !== null && s.position.easting !== null,
  );
  const items = placed.map((s) => ({
    x: s.position.easting,
    y: s.position.northing,
    colour: colour.get(category(s, by)),
    submap: s,
  }));
  map.setItems(items);
  queryMap.items = items;
  queryMap.draw();
  const legend = $("#map-legend");
  legend.replaceChildren(
    ...names.map((n) => {
      const dot = el("i", { class: "swatch" });
      dot.style.background = colour.get(n);
      return el("li", {}, dot, `${n} (${counts.get(n)})`);
    }),
  );
  legend.hidden = names.length === 0;
  const unplaced = state.submaps.length - placed.length;
  $("#map-count").textContent =
    `${state.submaps.length} submaps` + (unplaced ? `, ${unplaced} without a position` : "");
}

async function loadMap() {
  if (!state.map) return;
  try {
    const { items, total } = await allSubmaps(state.map, 20000, (n, t) => {
      $("#map-count").textContent = `loading ${n} of ${t}…`;
    });
    if (state.loading !== state.map) return; // another map was picked meanwhile
    state.submaps = items;
    state.byId = new Map(items.map((s) => [s.id, s]));
    colourMap();
    if (total > items.length) {
      $("#map-count").textContent += ` (showing the first ${items.length} of ${total})`;
    }
  } catch (err) {
    failed(err, "could not list the submaps");
  }
}

function metaRows(dl, rows) {
  dl.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, k), el("dd", {}, v)]));
}

async function showSubmap(s) {
  $("#submap-title").textContent = s.id;
  const tags = Object.entries(s.tags || {}).map(([k, v]) => `${k}=${v}`).join(", ");
  metaRows($("#submap-meta"), [
    ["run", s.run || "–"],
    ["position", `N ${fmt(s.position.northing, 1)}, E ${fmt(s.position.easting, 1)}`],
    ["timestamp", s.timestamp || "–"],
    ["tags", tags || "–"],
    ["model", s.model_sha.slice(0, 12)],
  ]);
  $("#submap-note").textContent = "";
  if (!s.has_cloud) {
    submapView.clear();
    submapView.message("no cloud stored for this submap");
    return;
  }
  submapView.message("loading…");
  try {
    const cloud = await getJson(`${mapPath(state.map)}/submaps/${encodeURIComponent(s.id)}/cloud?frame=auto`);
    const pts = flatten(cloud.points);
    submapView.show(
      [{ positions: pts, colours: heightColours(pts), size: 2 }],
      `${cloud.count} points · ${cloud.frame === "metric" ? "metres" : "normalised"}`,
    );
    $("#submap-note").textContent =
      cloud.frame === "metric"
        ? "The kept points in metres, in the submap's own frame, coloured by height."
        : "The normalised cloud the descriptor was made from (no metric cloud stored), coloured by height.";
  } catch (err) {
    submapView.message("");
    failed(err, `could not load the cloud of ${s.id}`);
  }
}

function heightColours(xyz) {
  const z = new Float32Array(xyz.length / 3);
  for (let i = 0; i < z.length; i++) z[i] = xyz[3 * i + 2];
  const sorted = Float32Array.from(z).sort();
  const lo = sorted[Math.floor(0.02 * (sorted.length - 1))];
  const hi = sorted[Math.floor(0.98 * (sorted.length - 1))];
  return rampColours(z, lo, hi);
}

// --- query view ----------------------------------------------------------------------------------
const queryView = new CloudView($("#query-view"), "query a cloud to see its attention");
const queryMap = new MapView($("#query-map"), $("#query-map-tip"), {
  onSelect(s) {
    const i = state.last ? state.last.answer.matches.findIndex((m) => m.submap.id === s.id) : -1;
    if (i >= 0) showOverlay(i);
  },
});
const overlayView = new CloudView($("#overlay-view"), "the query on its match, by the returned pose");

function fillQueryForm(config) {
  const sel = $("#example");
  const groups = new Map();
  for (const e of config.examples) {
    if (!groups.has(e.group)) {
      const label = e.group === "oxford" ? "Oxford RobotCar (2015-11-13)" : "synthetic town (run_04)";
      groups.set(e.group, el("optgroup", { label }));
    }
    groups.get(e.group).appendChild(el("option", { value: e.name }, e.name.split("/").pop()));
  }
  sel.append(...groups.values());
  const formats = $("#format");
  formats.append(...config.formats.map((f) => el("option", { value: f }, f)));
  $("#top-k").max = String(config.max_top_k);
  if (config.examples.length) sel.value = config.examples[0].name;
  exampleChanged();
}

function selectedExample() {
  const name = $("#example").value;
  return state.config.examples.find((e) => e.name === name) || null;
}

function exampleChanged() {
  const ex = selectedExample();
  $("#file").disabled = Boolean(ex);
  // an example belongs to one demo map: query that map
  if (ex && ex.map && ex.map !== state.map && state.maps.some((m) => m.name === ex.map)) {
    pickMap(ex.map);
  }
  if (ex) {
    $("#format").value = ex.format;
    if (ex.northing !== null) {
      $("#northing").value = ex.northing;
      $("#easting").value = ex.easting;
    }
  }
}

function priorToggled() {
  const on = $("#use-prior").checked;
  for (const id of ["#northing", "#easting", "#radius"]) $(id).disabled = !on;
}

async function runQuery(event) {
  event.preventDefault();
  notice("");
  await state.mapsReady; // the map a query goes to comes from /v1/maps
  if (!state.map) {
    notice("no map to query: /v1/maps listed none");
    return;
  }
  const ex = selectedExample();
  let bytes;
  let filename;
  if (ex) {
    bytes = await getBytes(ex.url).catch((err) => failed(err, "could not load the example"));
    filename = ex.name.split("/").pop();
  } else {
    const file = $("#file").files[0];
    if (!file) {
      notice("pick an example or choose a file");
      return;
    }
    bytes = await file.arrayBuffer();
    filename = file.name;
  }
  if (!bytes) return;
  const format = $("#format").value;
  const form = new FormData();
  form.append("file", new Blob([bytes]), filename);
  if (format) form.append("format", format);
  form.append("top_k", $("#top-k").value || "5");
  form.append("verify", $("#verify").value);
  form.append("attention", "points");
  const prior = $("#use-prior").checked;
  if (prior) {
    form.append("northing", $("#northing").value);
    form.append("easting", $("#easting").value);
    form.append("radius_m", $("#radius").value);
  }
  $("#run-query").disabled = true;
  $("#query-status").textContent = "querying…";
  try {
    const t0 = performance.now();
    const answer = await postForm(`${mapPath(state.map)}/query`, form);
    const ms = performance.now() - t0;
    $("#query-status").textContent = `answered in ${Math.round(ms)} ms`;
    const local = localFormat(format, filename);
    const xyz = local ? decodeXyz(bytes, local) : null;
    state.last = { answer, xyz, filename, prior };
    showAnswer(answer);
    const labels = new Map(answer.matches.map((m) => [m.submap.id, `#${m.rank}`]));
    const where = prior
      ? { x: Number($("#easting").value), y: Number($("#northing").value), label: "prior" }
      : ex && ex.northing !== null
        ? { x: ex.easting, y: ex.northing, label: "recorded position" }
        : null;
    map.setHighlights(labels, where);
    queryMap.setHighlights(labels, where);
    queryMap.fitHighlights();
  } catch (err) {
    $("#query-status").textContent = "";
    failed(err, "the query failed");
  } finally {
    $("#run-query").disabled = false;
  }
}

function qualityLine(q) {
  if (!q) return [];
  const parts = [
    `${q.kept_points} kept points`,
    `filler ${Math.round(100 * q.filler_share)} %`,
    `voxel ${fmt(q.voxel_m, 2)} m`,
  ];
  if (q.extent_m) parts.push(`extent ${q.extent_m.map((x) => x.toFixed(1)).join(" × ")} m`);
  if (q.rank !== null && q.rank !== undefined) parts.push(`rank ${q.rank}`);
  if (q.scatter !== null && q.scatter !== undefined) parts.push(`scatter ${fmt(q.scatter, 3)}`);
  parts.push(`${q.outside_crop} outside the crop`);
  return [el("span", { class: "muted" }, "query quality: " + parts.join(" · "))];
}

function showAnswer(answer) {
  $("#answer").hidden = false;
  const v = answer.verification;
  const badge = el("span", { class: `badge ${v.status}`, id: "verification-status" }, v.status);
  const conf =
    answer.confidence === null ? "–" : `${Math.round(100 * answer.confidence)} %`;
  const summary = [
    el("span", {}, "verification ", badge),
    el(
      "span",
      { id: "confidence", title: "probability that the first match is the right place (calibrated)" },
      `confidence ${conf}`,
    ),
  ];
  if (v.status !== "off" && v.status !== "unavailable") {
    summary.push(el("span", { class: "muted" }, `${v.verified} of ${v.checked} checked verified`));
  }
  if (v.detail) summary.push(el("span", { class: "muted" }, v.detail));
  const total = Object.values(answer.timings_ms).reduce((a, b) => a + b, 0);
  summary.push(
    el("span", { class: "muted" }, `${answer.preprocess.input_points} input points · ${Math.round(total)} ms server`),
  );
  $("#answer-summary").replaceChildren(...summary);
  $("#query-quality").replaceChildren(...qualityLine(answer.query_quality));

  const rows = answer.matches.map((m, i) => {
    const s = m.submap;
    const verified =
      m.verified === true ? el("span", { class: "yes" }, "yes") : m.verified === false ? el("span", { class: "no" }, "no") : "–";
    const t = m.pose ? m.pose.translation.map((x) => x.toFixed(1)).join(", ") : "–";
    const where = el("small", { class: "muted" }, `${s.map} · ${s.run || "no run"}`);
    const tr = el(
      "tr",
      { "data-index": String(i) },
      el("td", { class: "num" }, String(m.rank)),
      el("td", { class: "id" }, el("span", { class: "sid" }, s.id), el("br"), where),
      el("td", { class: "num" }, fmt(m.distance, 4)),
      el("td", { class: "num" }, fmt(m.distance_m, 1)),
      el("td", {}, verified),
      el("td", { class: "num" }, fmt(m.score, 2)),
      el("td", { class: "num" }, fmt(m.tight_score, 2)),
      el("td", { class: "num" }, m.pose ? m.pose.yaw_deg.toFixed(1) : "–"),
      el("td", { class: "num" }, t),
    );
    tr.addEventListener("click", () => showOverlay(i));
    return tr;
  });
  $("#matches tbody").replaceChildren(...rows);
  if (!rows.length) $("#matches tbody").append(el("tr", {}, el("td", { colspan: "9" }, "no matches")));

  // the query cloud coloured by attention
  const att = answer.attention;
  if (att && att.points) {
    const lo = Math.min(...att.values);
    const hi = Math.max(...att.values);
    queryView.show(
      [{ positions: flatten(att.points), colours: rampColours(att.values, lo, hi), size: 2.5 }],
      `${att.count} kept points (normalised)`,
    );
    const bar = $("#attention-bar");
    bar.hidden = false;
    const [loEl, gradient, hiEl] = bar.children;
    // a model without trained attention (the demo's attention is switched off) weights all alike
    const flat = hi === lo;
    loEl.textContent = flat
      ? `attention ${lo.toExponential(2)} at every point: this model weights no point above another`
      : `attention ${lo.toExponential(2)}`;
    gradient.hidden = flat;
    gradient.style.background = rampCss();
    hiEl.textContent = flat ? "" : hi.toExponential(2);
  }
  if (answer.matches.length) showOverlay(0);
  else overlayView.clear();
}

async function showOverlay(i) {
  const { answer, xyz, filename } = state.last;
  const m = answer.matches[i];
  for (const tr of document.querySelectorAll("#matches tbody tr")) {
    tr.classList.toggle("selected", tr.dataset.index === String(i));
  }
  $("#overlay-title").textContent = `Overlay on #${m.rank} ${m.submap.id}`;
  const note = $("#overlay-note");
  overlayView.message("loading…");
  try {
    const id = encodeURIComponent(m.submap.id);
    const att = answer.attention;
    if (m.pose && xyz && att && att.input_index) {
      const cloud = await getJson(`${mapPath(state.map)}/submaps/${id}/cloud?frame=metric`);
      const moved = transform(take(xyz, att.input_index), m.pose.matrix);
      overlayView.show(
        [
          { positions: flatten(cloud.points), colour: SUBMAP_COLOUR, size: 2, name: "submap" },
          { positions: moved, colour: QUERY_COLOUR, size: 2, name: "query, moved by the pose" },
        ],
        `metres · yaw ${m.pose.yaw_deg.toFixed(1)}° · score ${fmt(m.score, 2)}`,
      );
      note.textContent = m.verified
        ? "Verified: the query's kept points lie on the submap after the returned pose."
        : answer.verification.status === "ambiguous"
          ? "Aligned, but not verified: another far-away candidate aligned too, so neither is taken."
          : "Aligned but not verified: too few query points land on the submap.";
      return;
    }
    if (!m.submap.has_cloud) {
      overlayView.clear();
      overlayView.message("no cloud stored for this submap");
      note.textContent = "";
      return;
    }
    const cloud = await getJson(`${mapPath(state.map)}/submaps/${id}/cloud?frame=auto`);
    const layers = [{ positions: flatten(cloud.points), colour: SUBMAP_COLOUR, size: 2, name: "submap" }];
    if (cloud.frame === "normalised" && att && att.points) {
      layers.push({ positions: flatten(att.points), colour: QUERY_COLOUR, size: 2, name: "query (not aligned)" });
    }
    overlayView.show(layers, `${cloud.frame === "metric" ? "metres" : "normalised"} · no pose`);
    const why =
      answer.verification.status === "unavailable"
        ? "the query is a prepared (normalised) cloud with no metric frame"
        : answer.verification.status === "unverifiable"
          ? `the query was refused before alignment (${answer.verification.detail})`
          : answer.verification.status === "off"
            ? "verification was off"
            : m.pose
              ? `the page cannot read ${filename} to place its points (bin and npy only)`
              : "this match was not aligned (no metric cloud, or beyond verify_top)";
    note.textContent = `No overlay by pose: ${why}. Both clouds as stored, not aligned.`;
  } catch (err) {
    overlayView.message("");
    failed(err, `could not load the cloud of ${m.submap.id}`);
  }
}

// --- the map picker: scopes the map view, the 3-D view and queries ------------------------------
function pickMap(name) {
  if (name === state.map) return;
  state.map = name;
  state.loading = name;
  $("#map-pick").value = name;
  // the last answer was another map's
  state.last = null;
  $("#answer").hidden = true;
  map.setHighlights(new Map(), null);
  queryMap.setHighlights(new Map(), null);
  overlayView.clear();
  $("#overlay-title").textContent = "Overlay";
  $("#overlay-note").textContent = "";
  submapView.clear();
  submapView.message("click a point on the map");
  $("#submap-title").textContent = "Submap";
  $("#submap-meta").replaceChildren(el("dt", {}, "—"), el("dd", {}, "click a point on the map"));
  const url = new URL(location.href);
  url.searchParams.set("map", name);
  history.replaceState(null, "", url);
  loadMap();
}

async function loadMapPage() {
  // mapsPaged: maps listed page by page (a map named in the address may be added beside them)
  const page = await getJson(`/v1/maps?limit=${MAP_PAGE}&offset=${state.mapsPaged}`);
  const known = new Set(state.maps.map((m) => m.name));
  state.maps.push(...page.items.filter((m) => !known.has(m.name)));
  state.mapsTotal = page.total;
  state.mapsPaged += page.items.length;
}

function renderMapPicker() {
  const sel = $("#map-pick");
  const options = state.maps.map((m) => el("option", { value: m.name }, `${m.name} (${m.count})`));
  const rest = state.mapsTotal - state.mapsPaged;
  if (rest > 0) {
    const next = Math.min(MAP_PAGE, rest);
    options.push(el("option", { value: MORE_MAPS }, `… next ${next} of ${rest} more, by name`));
  }
  sel.replaceChildren(...options);
  if (state.map) sel.value = state.map;
  const total = state.maps.reduce((a, m) => a + m.count, 0);
  sel.title = `${state.mapsTotal} maps; the ${state.maps.length} listed hold ${total} submaps`;
}

async function loadMoreMaps() {
  try {
    await loadMapPage();
  } catch (err) {
    failed(err, "could not list more maps");
  }
  renderMapPicker();
}

async function loadMaps() {
  state.maps = [];
  state.mapsPaged = 0;
  try {
    await loadMapPage();
  } catch (err) {
    failed(err, "could not list the maps");
    return;
  }
  const asked = new URL(location.href).searchParams.get("map");
  if (asked && !state.maps.some((m) => m.name === asked)) {
    // a map past the first page, named in the address: ask for it alone
    try {
      state.maps.push(await getJson(mapPath(asked)));
    } catch (err) {
      if (!(err instanceof ApiError && err.status === 404)) failed(err, `could not read map ${asked}`);
    }
  }
  renderMapPicker();
  const names = state.maps.map((m) => m.name);
  // an example the user picked while the maps loaded names its map
  const ex = selectedExample();
  const picked = state.examplePicked && ex && ex.map ? ex.map : null;
  const start =
    [asked, picked, state.config.default_map].find((n) => n && names.includes(n)) ||
    (state.maps.find((m) => m.count > 0) || state.maps[0] || {}).name;
  // the preselected example: one of the start map's, if it has any
  if (!state.examplePicked && ex && ex.map && ex.map !== start) {
    const own = state.config.examples.find((e) => e.map === start);
    $("#example").value = own ? own.name : "";
    exampleChanged();
  }
  if (start) pickMap(start);
}

// --- start ---------------------------------------------------------------------------------------
async function loadInfo() {
  try {
    const info = await getJson("/v1/info");
    const sha = (info.model.sha256 || "").slice(0, 12);
    $("#info").textContent = `${info.model.variant} model ${sha} · ${info.index.count} submaps · ${info.index.kind} index`;
  } catch (err) {
    failed(err, "could not read /v1/info");
  }
}

function startReads() {
  loadInfo();
  state.mapsReady = loadMaps();
}

async function start() {
  for (const tab of document.querySelectorAll(".tab")) {
    tab.addEventListener("click", () => showView(tab.dataset.view));
  }
  $("#colour-by").addEventListener("change", colourMap);
  $("#map-pick").addEventListener("change", () => {
    const value = $("#map-pick").value;
    if (value === MORE_MAPS) loadMoreMaps();
    else pickMap(value);
  });
  $("#map-fit").addEventListener("click", () => map.fit());
  $("#example").addEventListener("change", () => {
    state.examplePicked = true;
    exampleChanged();
  });
  $("#use-prior").addEventListener("change", priorToggled);
  $("#query-form").addEventListener("submit", runQuery);
  $("#key-form").addEventListener("submit", (e) => {
    e.preventDefault();
    setKey($("#key").value);
    $("#key").value = "";
    notice("");
    startReads();
  });
  if (location.hash === "#query") showView("query");
  try {
    state.config = await getJson("/ui/config.json");
  } catch (err) {
    notice(`could not read the page's settings: ${err.message}`);
    return;
  }
  fillQueryForm(state.config);
  if (state.config.read_key_required) {
    $("#key-form").hidden = false;
    if (!hasKey()) {
      notice("This service needs a read key for maps and queries: enter it above.");
      return;
    }
  }
  startReads();
}

// for tests and the curious: where a submap is drawn on the map, in page pixels
window.pcanPage = {
  mapPoint(id) {
    const item = map.items.find((p) => p.submap.id === id);
    if (!item) return null;
    const [x, y] = map.toScreen(item.x, item.y);
    const r = map.canvas.getBoundingClientRect();
    return { x: r.left + x, y: r.top + y };
  },
};

start();
