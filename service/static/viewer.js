// ScanCloud live viewer. Polls the REST API of the service that serves this page about once a
// second and draws with plotly.js (served from the plotly PyPI package, see docs/viewer.md):
//   GET /v1/surveys                                 the survey picker
//   GET /v1/surveys/{id}/points?after=<id>          only the points newer than the last one seen
//   GET /v1/surveys/{id}/ascans?cart=&after_seq=    the carts' paths, only the new A-scans
//   GET /v1/surveys/{id}/analyses?after_id=<id>     the newest analysis (never a 404 when none)
//   GET /v1/surveys/{id}/carts/{cart}/bscan?format=png   the latest traces of one cart
"use strict";

(() => {
  const POLL_MS = 1000;
  const MAX_POINTS = 200_000; // points drawn at most: the newest are kept, older ones dropped
  const POINT_PAGE = 20_000; // points per request
  const MAX_PAGES = 10; // requests per list per poll; the rest comes next poll
  const ASCAN_PAGE = 100_000;
  const MAX_PATH_VERTICES = 20_000; // per cart; a longer path keeps every 2nd, 4th, ... A-scan
  const BSCAN_TRACES = 512; // the newest traces of the cart in the B-scan
  const BSCAN_EVERY_MS = 2000;
  const SURVEYS_EVERY_MS = 10_000;
  const CART_COLOURS = ["#e377c2", "#ff7f0e", "#2ca02c", "#17becf", "#8c564b", "#bcbd22"];
  const PLOT_CONFIG = { responsive: true, displaylogo: false };

  const $ = (id) => document.getElementById(id);
  const fmt = new Intl.NumberFormat("en");

  class HttpError extends Error {
    constructor(status, message) {
      super(`HTTP ${status}: ${message}`);
      this.status = status;
    }
  }

  // A service with a read token: open the page as /viewer?survey=ID#token=<read token>. The
  // token stays in the fragment (never sent in a URL) and in this tab's session storage.
  const TOKEN = (() => {
    const given = new URLSearchParams(location.hash.slice(1)).get("token");
    if (given) sessionStorage.setItem("scancloud-token", given);
    return given || sessionStorage.getItem("scancloud-token");
  })();
  const AUTH = TOKEN ? { Authorization: `Bearer ${TOKEN}` } : {};

  async function fetchOk(url) {
    const r = await fetch(url, { cache: "no-store", headers: AUTH });
    if (!r.ok) {
      let message = r.statusText;
      try {
        message = (await r.json()).message ?? message;
      } catch {
        // not our JSON error body: keep the status text
      }
      throw new HttpError(r.status, message);
    }
    return r;
  }

  const getJson = async (url) => (await fetchOk(url)).json();

  function url(path, params = {}) {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(params)) if (v !== null && v !== undefined) q.set(k, v);
    const qs = q.toString();
    return qs ? `${path}?${qs}` : path;
  }

  // All items of a paged list from `cursor` on, following next_cursor (`maxPages` at most);
  // returns the items and the cursor to go on from (null when the list was read to its end).
  async function readPages(path, params, cursorParam, cursor, maxPages = MAX_PAGES) {
    const items = [];
    for (let page = 0; page < maxPages; page++) {
      const body = await getJson(url(path, { ...params, [cursorParam]: cursor }));
      for (const item of body.items) items.push(item);
      if (body.next_cursor === null || body.next_cursor === undefined) return { items, more: null };
      cursor = body.next_cursor;
    }
    return { items, more: cursor };
  }

  // --- state of the survey shown -------------------------------------------------------------

  function newView(survey) {
    return {
      survey, // SurveyPublic
      base: `/v1/surveys/${encodeURIComponent(survey.id)}`,
      after: null, // points cursor: id of the newest point fetched
      fetched: 0, // points fetched in all (drawn: the newest MAX_POINTS of them)
      pts: { x: [], y: [], depth: [], amp: [] },
      extent: { x: [survey.x_min_m, survey.x_max_m], y: [survey.y_min_m, survey.y_max_m], depth: 0 },
      carts: new Map(), // cart -> path {x, y, stride, n, lastSeq, firstSeq, lastT, last, timing}
      cartsInPoints: new Set(),
      analysis: null,
      analysisAfter: 0,
      bscan: { key: "", at: 0 },
      dirty: { cloud: true, classes: true },
    };
  }

  let surveys = [];
  let view = null;
  let surveysAt = 0;

  function appendPoints(v, items) {
    const p = v.pts;
    for (const it of items) {
      p.x.push(it.x_m);
      p.y.push(it.y_m);
      p.depth.push(it.depth_m);
      p.amp.push(it.amplitude);
      v.extent.depth = Math.max(v.extent.depth, it.depth_m);
      v.extent.x = [Math.min(v.extent.x[0], it.x_m), Math.max(v.extent.x[1], it.x_m)];
      v.extent.y = [Math.min(v.extent.y[0], it.y_m), Math.max(v.extent.y[1], it.y_m)];
      v.cartsInPoints.add(it.cart);
    }
    const excess = p.x.length - MAX_POINTS;
    if (excess > 0) for (const a of Object.values(p)) a.splice(0, excess);
    v.fetched += items.length;
    if (items.length) {
      v.after = items[items.length - 1].id;
      v.dirty.cloud = true;
    }
  }

  function cartPath(v, cart) {
    let c = v.carts.get(cart);
    if (!c) {
      c = { x: [], y: [], stride: 1, n: 0, lastSeq: -1, firstSeq: null, lastT: -Infinity };
      c.last = null;
      c.timing = null;
      v.carts.set(cart, c);
    }
    return c;
  }

  function appendAscans(v, items) {
    for (const a of items) {
      const c = cartPath(v, a.cart);
      if (a.seq <= c.lastSeq) continue;
      if (c.n % c.stride === 0) {
        c.x.push(a.x_m);
        c.y.push(a.y_m);
      }
      c.n += 1;
      if (c.x.length > MAX_PATH_VERTICES) {
        c.x = c.x.filter((_, i) => i % 2 === 0);
        c.y = c.y.filter((_, i) => i % 2 === 0);
        c.stride *= 2;
      }
      c.firstSeq ??= a.seq;
      c.lastSeq = a.seq;
      c.lastT = a.t_s;
      c.last = { x: a.x_m, y: a.y_m };
      v.dirty.cloud = true;
    }
  }

  // --- polling -------------------------------------------------------------------------------

  async function pollPoints(v) {
    const params = { limit: POINT_PAGE };
    const { items } = await readPages(`${v.base}/points`, params, "after", v.after);
    appendPoints(v, items);
  }

  // The A-scan index is in (cart, seq) order: each known cart is asked for its new A-scans;
  // the last one's cursor also brings carts that sort after it. Carts first seen in the points
  // are asked for from their start.
  async function pollAscans(v) {
    const known = [...v.carts.keys()].sort();
    const asks = [];
    const path = `${v.base}/ascans`;
    const params = { limit: ASCAN_PAGE };
    if (!known.length) asks.push(readPages(path, params, "cursor", null));
    known.slice(0, -1).forEach((cart) => {
      const since = { ...params, cart, after_seq: v.carts.get(cart).lastSeq };
      asks.push(readPages(path, since, "cursor", null));
    });
    if (known.length) {
      const last = known[known.length - 1];
      asks.push(readPages(path, params, "cursor", `${last}:${v.carts.get(last).lastSeq}`));
    }
    for (const cart of v.cartsInPoints) {
      if (!v.carts.has(cart)) asks.push(readPages(path, { ...params, cart }, "cursor", null));
    }
    for (const { items } of await Promise.all(asks)) appendAscans(v, items);
  }

  async function pollAnalyses(v) {
    const params = { limit: 1000 };
    const { items } = await readPages(`${v.base}/analyses`, params, "after_id", v.analysisAfter);
    if (items.length) {
      v.analysis = items[items.length - 1];
      v.analysisAfter = v.analysis.id;
      v.dirty.classes = true;
      v.dirty.cloud = true; // its RoI
    }
  }

  function bscanCart(v) {
    const chosen = $("cart-select").value;
    if (chosen && v.carts.has(chosen)) return chosen;
    let newest = null;
    for (const [cart, c] of v.carts) if (!newest || c.lastT > v.carts.get(newest).lastT) newest = cart;
    return newest;
  }

  function dataUrl(blob) {
    return new Promise((resolve, reject) => {
      const reader = new FileReader();
      reader.onload = () => resolve(reader.result);
      reader.onerror = () => reject(reader.error);
      reader.readAsDataURL(blob);
    });
  }

  async function pollBscan(v) {
    const cart = bscanCart(v);
    if (!cart) return;
    const c = v.carts.get(cart);
    const to = c.lastSeq;
    const from = Math.max(c.firstSeq, to - BSCAN_TRACES + 1);
    const key = `${cart}:${from}:${to}`;
    const now = Date.now();
    if (key === v.bscan.key || now - v.bscan.at < BSCAN_EVERY_MS) return;
    v.bscan = { key, at: now };
    const cartBase = `${v.base}/carts/${encodeURIComponent(cart)}`;
    if (!c.timing) {
      const a = await getJson(`${cartBase}/ascans/${to}`);
      c.timing = { dt_ns: a.dt_ns, t0: a.time_zero_sample };
    }
    const png = await fetchOk(url(`${cartBase}/bscan`, { seq_from: from, seq_to: to, format: "png" }));
    const source = await dataUrl(await png.blob());
    const img = $("bscan-img");
    img.src = source;
    await img.decode();
    if (v !== view) return;
    await drawBscan(cart, from, to, c.timing, source, img.naturalWidth);
  }

  // --- drawing -------------------------------------------------------------------------------

  const colourBy = () => document.querySelector("input[name=colour]:checked").value;

  function roiTraces(v) {
    const b = v.analysis?.roi_box;
    if (!b) return [];
    const xs = [b.x_min, b.x_max];
    const ys = [b.y_min, b.y_max];
    const zs = [b.depth_min, b.depth_max];
    const edges = { x: [], y: [], z: [] };
    const corner = (i) => [xs[i & 1], ys[(i >> 1) & 1], zs[(i >> 2) & 1]];
    for (let i = 0; i < 8; i++) {
      for (const bit of [1, 2, 4]) {
        if (i & bit) continue;
        for (const [x, y, z] of [corner(i), corner(i | bit), [null, null, null]]) {
          edges.x.push(x);
          edges.y.push(y);
          edges.z.push(z);
        }
      }
    }
    const inside = { x: [], y: [], z: [] };
    const p = v.pts;
    for (let i = 0; i < p.x.length; i++) {
      const [x, y, d] = [p.x[i], p.y[i], p.depth[i]];
      if (x >= b.x_min && x <= b.x_max && y >= b.y_min && y <= b.y_max) {
        if (d >= b.depth_min && d <= b.depth_max) {
          inside.x.push(x);
          inside.y.push(y);
          inside.z.push(d);
        }
      }
    }
    return [
      {
        type: "scatter3d",
        mode: "lines",
        name: "RoI box",
        ...edges,
        line: { color: "#d62728", width: 5 },
        hoverinfo: "skip",
      },
      {
        type: "scatter3d",
        mode: "markers",
        name: `RoI points (${fmt.format(inside.x.length)})`,
        ...inside,
        marker: { size: 3.5, color: "#d62728", symbol: "diamond" },
        hovertemplate: "RoI point<br>x %{x:.2f} m, y %{y:.2f} m, depth %{z:.3f} m<extra></extra>",
      },
    ];
  }

  function pathTraces(v) {
    const traces = [];
    [...v.carts.keys()].sort().forEach((cart, i) => {
      const c = v.carts.get(cart);
      const colour = CART_COLOURS[i % CART_COLOURS.length];
      const x = [...c.x, c.last.x];
      const y = [...c.y, c.last.y];
      traces.push({
        type: "scatter3d",
        mode: "lines",
        name: `path ${cart}`,
        x,
        y,
        z: x.map(() => 0),
        line: { color: colour, width: 4 },
        hoverinfo: "skip",
      });
      traces.push({
        type: "scatter3d",
        mode: "markers+text",
        name: `cart ${cart}`,
        showlegend: false,
        x: [c.last.x],
        y: [c.last.y],
        z: [0],
        text: [cart],
        textposition: "top center",
        marker: { size: 5, color: colour, symbol: "square" },
        hovertemplate: `cart ${cart}, seq ${c.lastSeq}<br>x %{x:.2f} m, y %{y:.2f} m<extra></extra>`,
      });
    });
    return traces;
  }

  async function drawCloud(v) {
    const by = colourBy();
    const p = v.pts;
    const colour = by === "depth" ? p.depth : p.amp;
    const points = {
      type: "scatter3d",
      mode: "markers",
      name: "points",
      x: p.x,
      y: p.y,
      z: p.depth,
      marker: {
        size: 2,
        color: colour,
        colorscale: by === "depth" ? "Cividis" : "Viridis",
        reversescale: by === "depth",
        colorbar: {
          title: { text: by === "depth" ? "depth (m)" : "amplitude<br>(r_amp)" },
          thickness: 14,
          len: 0.7,
        },
      },
      hovertemplate:
        `x %{x:.2f} m<br>y %{y:.2f} m<br>depth %{z:.3f} m<br>${by} %{marker.color:.3g}` +
        "<extra></extra>",
    };
    const e = v.extent;
    const span = Math.max(e.x[1] - e.x[0], e.y[1] - e.y[0], 1e-6);
    const depth = e.depth > 0 ? e.depth * 1.05 : v.survey.max_depth_m;
    const layout = {
      uirevision: v.survey.id, // keeps the camera while the data change
      margin: { l: 0, r: 0, t: 0, b: 0 },
      legend: { x: 0, y: 1, bgcolor: "rgba(255,255,255,0.7)" },
      scene: {
        xaxis: { title: { text: "x (m)" }, range: e.x },
        yaxis: { title: { text: "y (m)" }, range: e.y },
        zaxis: { title: { text: "depth (m)" }, range: [depth, 0] }, // depth downwards
        aspectmode: "manual",
        aspectratio: {
          x: Math.max(0.25, (e.x[1] - e.x[0]) / span),
          y: Math.max(0.25, (e.y[1] - e.y[0]) / span),
          z: 0.5,
        },
        camera: { eye: { x: 1.1, y: -1.3, z: 0.7 } },
      },
    };
    await Plotly.react("cloud", [points, ...pathTraces(v), ...roiTraces(v)], layout, PLOT_CONFIG);
    v.dirty.cloud = false;
    return p.x.length;
  }

  async function drawClasses(v) {
    const a = v.analysis;
    const probs = a?.class_probs ?? {};
    const names = Object.keys(probs).sort((m, n) => probs[n] - probs[m]);
    const values = names.map((n) => probs[n]);
    const label = $("analysis-label");
    if (a) {
      const roi = a.roi_n_points === null ? "" : `, ${fmt.format(a.roi_n_points)} in the RoI`;
      const volume = a.volume_m3 === null ? "" : `, RoI volume ${a.volume_m3.toPrecision(3)} m³`;
      label.textContent =
        `label: ${a.label ?? "none"} (analysis ${a.id} of ${fmt.format(a.n_points)} points` +
        `${roi}${volume})`;
      label.dataset.label = a.label ?? "";
    } else {
      label.textContent = "no analysis yet";
    }
    const bar = {
      type: "bar",
      x: names,
      y: values,
      text: values.map((p) => p.toFixed(2)),
      textposition: "auto",
      marker: { color: names.map((n) => (n === a?.label ? "#d62728" : "#1f77b4")) },
      hovertemplate: "%{x}: %{y:.3f}<extra></extra>",
    };
    const layout = {
      margin: { l: 50, r: 10, t: 10, b: 40 },
      xaxis: { visible: names.length > 0 },
      yaxis: { title: { text: "probability" }, range: [0, 1] },
      annotations: a?.class_probs
        ? []
        : [{ text: "no class probabilities yet", showarrow: false, xref: "paper", yref: "paper" }],
    };
    await Plotly.react("classes", [bar], layout, PLOT_CONFIG);
    v.dirty.classes = false;
  }

  async function drawBscan(cart, from, to, timing, source, width) {
    $("bscan-note").textContent = `cart ${cart}, A-scans ${from}..${to} (raw, grey: 0)`;
    const image = {
      type: "image",
      source,
      x0: from,
      dx: width > 1 ? (to - from) / (width - 1) : 1,
      y0: -timing.t0 * timing.dt_ns,
      dy: timing.dt_ns,
      hovertemplate: "seq %{x:.0f}<br>%{y:.2f} ns<extra></extra>",
    };
    const layout = {
      margin: { l: 50, r: 10, t: 10, b: 40 },
      xaxis: { title: { text: "A-scan seq" }, scaleanchor: false },
      yaxis: { title: { text: "two-way time (ns)" }, autorange: "reversed", scaleanchor: false },
    };
    await Plotly.react("bscan", [image], layout, PLOT_CONFIG);
  }

  function showStatus(v, drawn) {
    const status = $("status");
    const now = new Date();
    const kept = v.fetched > drawn ? ` (the newest of ${fmt.format(v.fetched)})` : "";
    status.textContent =
      `survey ${v.survey.id} · ${fmt.format(drawn)} points drawn${kept} · ` +
      `${v.carts.size} cart${v.carts.size === 1 ? "" : "s"} · ` +
      `updated ${now.toLocaleTimeString()}`;
    status.classList.remove("error");
    Object.assign(status.dataset, {
      pointsDrawn: String(drawn),
      pointsFetched: String(v.fetched),
      survey: v.survey.id,
      updated: now.toISOString(),
    });
  }

  function showError(message) {
    const status = $("status");
    status.textContent = message;
    status.classList.add("error");
  }

  // --- surveys and the loop ------------------------------------------------------------------

  function fillCarts(v) {
    const select = $("cart-select");
    const want = ["", ...[...v.carts.keys()].sort()];
    const have = [...select.options].map((o) => o.value);
    if (want.join("\n") === have.join("\n")) return;
    const chosen = select.value;
    select.replaceChildren(
      ...want.map((c) => new Option(c || "the newest cart", c, false, c === chosen)),
    );
  }

  async function loadSurveys() {
    surveys = (await getJson("/v1/surveys")).items;
    surveysAt = Date.now();
    const select = $("survey-select");
    const wanted = new URLSearchParams(location.search).get("survey");
    const current = view?.survey.id ?? wanted ?? surveys[surveys.length - 1]?.id ?? "";
    const ids = surveys.map((s) => s.id);
    if (current && !ids.includes(current)) ids.push(current);
    if (ids.join("\n") !== [...select.options].map((o) => o.value).join("\n")) {
      select.replaceChildren(...ids.map((id) => new Option(id, id, false, id === current)));
    }
    if (!view && current) show(current);
  }

  function show(id) {
    const survey = surveys.find((s) => s.id === id);
    const params = new URLSearchParams(location.search);
    if (params.get("survey") !== id) {
      params.set("survey", id);
      history.replaceState(null, "", `${location.pathname}?${params}`);
    }
    view = survey ? newView(survey) : null;
    Plotly.purge("bscan"); // the B-scan of the survey shown before
    $("bscan-img").removeAttribute("src");
    $("bscan-note").textContent = "no A-scans yet";
    if (!survey) showError(`survey ${id} does not exist (yet); waiting for it`);
    $("cap-note").textContent =
      `Draws the newest ${fmt.format(MAX_POINTS)} points at most (older ones stay in the ` +
      `store); cart paths keep at most ${fmt.format(MAX_PATH_VERTICES)} vertices each. ` +
      `Polls every ${POLL_MS / 1000} s for new data only.`;
  }

  async function tick() {
    if (!view || Date.now() - surveysAt > SURVEYS_EVERY_MS) await loadSurveys();
    const v = view;
    if (!v) {
      if (!surveys.length) showError("no survey yet; waiting for one");
      return;
    }
    await Promise.all([pollPoints(v), pollAscans(v), pollAnalyses(v)]);
    if (v !== view) return;
    fillCarts(v);
    if (v.dirty.classes) await drawClasses(v);
    const drawn = v.dirty.cloud ? await drawCloud(v) : v.pts.x.length;
    showStatus(v, drawn);
    await pollBscan(v);
  }

  async function loop() {
    try {
      await tick();
    } catch (err) {
      console.warn("viewer poll failed:", err);
      showError(`${err.message}; retrying`);
    }
    setTimeout(loop, POLL_MS);
  }

  function redrawSoon() {
    if (!view) return;
    view.dirty.cloud = true;
    drawCloud(view).catch((err) => console.warn("redraw failed:", err));
  }

  window.addEventListener("DOMContentLoaded", () => {
    $("survey-select").addEventListener("change", (ev) => show(ev.target.value));
    $("cart-select").addEventListener("change", () => {
      if (view) view.bscan = { key: "", at: 0 };
    });
    for (const r of document.querySelectorAll("input[name=colour]")) {
      r.addEventListener("change", redrawSoon);
    }
    loop();
  });
})();
