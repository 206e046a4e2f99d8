// msf-gcs browser view: draws /view/<kind>/<id>/figure.json with plotly.js; a flight's track grows live from
// the WebSocket /v1/flights/<id>/track/ws, and the moving obstacles' markers follow their ADS-B positions sent
// with each point. The API key, if any, comes from ?api_key= in the page's URL.
"use strict";

(function () {
  const root = document.getElementById("view");
  const status = document.getElementById("status");
  const key = new URLSearchParams(window.location.search).get("api_key");
  const headers = key ? { "X-API-Key": key } : {};
  window.msfView = { ready: false, traces: [], live: 0, movers: 0, error: null };

  function show(text) { status.textContent = text; }

  function followTrack(flightId, trackIndex, moversIndex) {
    const scheme = window.location.protocol === "https:" ? "wss:" : "ws:";
    const query = "rate_hz=10" + (key ? "&api_key=" + encodeURIComponent(key) : "");
    const socket = new WebSocket(scheme + "//" + window.location.host + "/v1/flights/" + flightId + "/track/ws?" + query);
    const pending = { x: [], y: [], z: [] };
    let movers = null;  // the latest ADS-B positions, by callsign, not drawn yet
    let drawing = false;

    // A redraw of a 3-D scene can take longer than the 10 Hz stream (software WebGL): points that arrive
    // meanwhile are drawn together by the next update, so the page never falls behind. The movers' markers
    // move in the same call (one redraw per batch).
    function draw() {
      if (drawing || pending.x.length === 0) { return; }
      drawing = true;
      const batch = { x: [pending.x.splice(0)], y: [pending.y.splice(0)], z: [pending.z.splice(0)] };
      const flown = root.data[trackIndex];
      const update = {
        x: [flown.x.concat(batch.x[0])], y: [flown.y.concat(batch.y[0])], z: [flown.z.concat(batch.z[0])],
      };
      const indices = [trackIndex];
      const moved = movers !== null && moversIndex !== null;
      let names = [];
      if (moved) {
        names = Object.keys(movers).sort();
        update.x.push(names.map(function (n) { return movers[n][0]; }));
        update.y.push(names.map(function (n) { return movers[n][1]; }));
        update.z.push(names.map(function (n) { return movers[n][2]; }));
        indices.push(moversIndex);
        movers = null;
      }
      const relabel = moved && names.join() !== (root.data[moversIndex].text || []).join();
      Plotly.restyle(root, update, indices).then(function () {
        return relabel ? Plotly.restyle(root, { text: [names] }, [moversIndex]) : null;  // a mover came or went
      }).then(function () {
        window.msfView.live += batch.x[0].length;
        window.msfView.movers += moved ? 1 : 0;
        drawing = false;
        draw();
      });
    }

    socket.onmessage = function (event) {
      const point = JSON.parse(event.data);
      if (point.done) { show("flight " + point.state); return; }
      pending.x.push(point.x_m);
      pending.y.push(point.y_m);
      pending.z.push(point.z_m);
      if (point.movers && Object.keys(point.movers).length > 0) { movers = point.movers; }
      show(point.state + ": " + point.x_m.toFixed(1) + ", " + point.y_m.toFixed(1) + ", " + point.z_m.toFixed(1) + " m");
      draw();
    };
  }

  async function main() {
    const kind = root.dataset.kind;
    const id = root.dataset.id;
    const response = await fetch("/view/" + kind + "/" + id + "/figure.json", { headers: headers });
    if (!response.ok) {
      const problem = await response.json();
      show(problem.detail || problem.title);
      window.msfView.error = problem.title;
      return;
    }
    const figure = await response.json();
    await Plotly.newPlot(root, figure.data, figure.layout, { responsive: true, displaylogo: false });
    window.msfView.traces = figure.data.map(function (t) { return t.name; });
    window.msfView.ready = true;
    show(figure.caption || "");
    if (kind === "flights" && figure.live) {
      const live = figure.live_traces || {};
      followTrack(id, live.flown === undefined ? figure.data.length - 1 : live.flown,
                  live.movers === undefined ? null : live.movers);
    }
  }

  main().catch(function (error) { window.msfView.error = String(error); show(String(error)); });
})();
