// The live page: the image stream, the state events, the phase buttons, the alerts.
"use strict";
(() => {
  const $ = id => document.getElementById(id);
  const belowSince = {};
  let settingsSet = false;
  let buttonsFor = null;
  $("image").src = withme.url("stream.mjpg");

  function setPhase(name) {
    $("phase-error").textContent = "";
    fetch(withme.url("phase"), {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ phase: name }),
    }).then(r => r.json().then(body => {
      if (!r.ok) $("phase-error").textContent = body.error || ("error " + r.status);
    })).catch(err => { $("phase-error").textContent = String(err); });
  }

  function buttons(state) {
    const key = JSON.stringify([state.phases, state.phases_live]);
    if (key === buttonsFor) return;
    buttonsFor = key;
    const box = $("phase-buttons");
    box.textContent = "";
    for (const name of [...state.phases, null]) {
      const b = withme.el("button", { type: "button", "data-phase": name === null ? "" : name },
                          name === null ? "no phase" : name);
      b.disabled = !state.phases_live;
      b.addEventListener("click", () => setPhase(name));
      box.appendChild(b);
    }
    if (!state.phases_live) {
      $("phase-error").textContent = "phases come from " + (state.phases_from || "a file") + ": buttons off";
    }
  }

  function alerting(p, t) {
    const below = Number($("alert-below").value), after = Number($("alert-after").value);
    if (p.w !== null && p.w < below) {
      if (belowSince[p.name] === undefined) belowSince[p.name] = t;
      return t - belowSince[p.name] >= after;
    }
    delete belowSince[p.name];
    return false;
  }

  function person(p, t) {
    const card = withme.el("div", { class: "person", "data-name": p.name });
    const alert = alerting(p, t);
    if (alert) card.classList.add("alert");
    card.appendChild(withme.el("h3", {}, p.name + (p.in_view ? "" : " (out of view)")));
    const focus = p.focus === null ? "unknown" : (p.focus.length ? p.focus.join(", ") : "other");
    const table = withme.el("dl");
    for (const [label, cls, value] of [
      ["focus", "focus", focus], ["W (window)", "w", withme.fmt(p.w)],
      ["W expected", "w-expected", withme.fmt(p.w_expected)],
      ["W (session)", "w-session", withme.fmt(p.w_session)]]) {
      table.appendChild(withme.el("dt", {}, label));
      table.appendChild(withme.el("dd", { class: cls }, value));
    }
    card.appendChild(table);
    if (p.probabilities) {
      const probs = withme.el("div", { class: "probs" });
      for (const [name, v] of Object.entries(p.probabilities).sort((a, b) => b[1] - a[1])) {
        const row = withme.el("div", { class: "prob" });
        row.appendChild(withme.el("span", {}, name));
        const bar = withme.el("span", { class: "bar" });
        bar.style.width = (100 * v).toFixed(0) + "px";
        row.appendChild(bar);
        row.appendChild(withme.el("span", {}, withme.fmt(v)));
        probs.appendChild(row);
      }
      card.appendChild(probs);
    }
    card.appendChild(withme.sparkline(p.spark, 260, 40));
    if (alert) card.appendChild(withme.el("p", { class: "alert-text" },
      "W below " + $("alert-below").value + " for " + $("alert-after").value + " s"));
    return card;
  }

  function show(state) {
    if (!settingsSet) {
      $("alert-below").value = state.alert.below;
      $("alert-after").value = state.alert.after;
      settingsSet = true;
    }
    $("frames").textContent = state.frames;
    $("rate").textContent = state.rate === null ? "-" : withme.fmt(state.rate, 1) + " /s";
    $("dropped").textContent = state.dropped;
    $("in-view").textContent = state.in_view;
    $("out-dir").textContent = state.out_dir || "-";
    $("status").textContent = state.ended ? "ended" : "running";
    $("phase").textContent = state.phase === null ? "no phase" : state.phase;
    $("pending").textContent = state.pending.length ? "(asked: " +
      state.pending.map(p => p === null ? "no phase" : p).join(", ") + ")" : "";
    buttons(state);
    const box = $("persons");
    box.textContent = "";
    for (const p of state.persons) box.appendChild(person(p, state.t || 0));
  }

  const source = new EventSource(withme.url("events"));
  source.onmessage = e => show(JSON.parse(e.data));
  source.onerror = () => {
    if ($("status").textContent !== "ended") $("status").textContent = "disconnected";
    source.close();
  };
})();
