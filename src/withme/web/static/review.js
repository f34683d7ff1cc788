// The review page: the session's lanes on one time axis under the video.
"use strict";
(() => {
  const data = JSON.parse(document.getElementById("page-data").textContent);
  const $ = id => document.getElementById(id);
  const video = $("video"), timeline = $("timeline"), cursor = $("cursor");
  const duration = Math.max(data.duration, 1e-6);
  const palette = ["#1976d2", "#388e3c", "#f57c00", "#7b1fa2", "#00838f", "#c2185b", "#5d4037", "#455a64"];
  const colours = {};
  const colour = label => {
    if (label === "other") return "#bdbdbd";
    if (!(label in colours)) colours[label] = palette[Object.keys(colours).length % palette.length];
    return colours[label];
  };
  const norm = label => String(label).trim().toLowerCase();
  $("session").textContent = data.session;
  if (data.video) video.src = withme.url(data.video); else { video.hidden = true; $("no-video").hidden = false; }

  const pct = t => (100 * t / duration).toFixed(4) + "%";
  function lane(label, cls) {
    const row = withme.el("div", { class: "lane " + (cls || "") });
    row.appendChild(withme.el("div", { class: "label", title: label }, label));
    const track = withme.el("div", { class: "track" });
    row.appendChild(track);
    timeline.appendChild(row);
    return track;
  }
  function segments(track, intervals, byLabel) {
    for (const [a, b, label] of intervals) {
      const seg = withme.el("div", { class: "seg", title: label + " " + a.toFixed(2) + "-" + b.toFixed(2) + " s" });
      seg.style.left = pct(a); seg.style.width = pct(b - a);
      seg.style.background = colour(byLabel ? norm(label) : label);
      track.appendChild(seg);
    }
  }
  const phases = lane("phases", "phases");
  segments(phases, data.phases, false);
  const disagreements = [];
  for (const p of data.persons) {
    const est = lane(p.name + ": estimate", "estimate");
    est.dataset.person = p.name;
    segments(est, p.focus.map(([a, b, l]) => [a, b, l]), true);
    for (const [a, b] of p.disagreements) {
      const mark = withme.el("div", { class: "disagree", title: "disagreement " + a.toFixed(2) + " s" });
      mark.style.left = pct(a); mark.style.width = pct(Math.max(b - a, duration / 2000));
      est.appendChild(mark);
      disagreements.push([a, b, p.name]);
    }
    if (p.coding) segments(lane(p.name + ": coding", "coding"), p.coding, true);
    const wl = lane(p.name + ": W", "w");
    const svg = withme.sparkline(p.w.length ? [[0, null], ...p.w, [duration, null]] : [], 1000, 20);
    svg.setAttribute("viewBox", "0 0 1000 20"); svg.setAttribute("preserveAspectRatio", "none");
    svg.style.width = "100%"; svg.style.height = "100%";
    wl.appendChild(svg);
  }
  disagreements.sort((x, y) => x[0] - y[0]);
  for (const [label, c] of Object.entries(colours)) {
    const item = withme.el("span");
    const swatch = withme.el("i"); swatch.style.background = c;
    item.appendChild(swatch); item.appendChild(document.createTextNode(label));
    $("legend").appendChild(item);
  }
  const mark = withme.el("span"); const sw = withme.el("i"); sw.style.background = "rgba(211,47,47,0.55)";
  mark.appendChild(sw); mark.appendChild(document.createTextNode("disagreement (" + disagreements.length + ")"));
  $("legend").appendChild(mark);

  let now = 0;
  function show(t) {
    now = Math.min(Math.max(t, 0), duration);
    const first = timeline.querySelector(".track");
    const left = first ? first.offsetLeft : 0;
    cursor.style.left = (left + (timeline.clientWidth - left) * now / duration) + "px";
    $("time").textContent = now.toFixed(2) + " s";
  }
  function seek(t) {
    show(t);
    if (data.video) video.currentTime = now;
  }
  timeline.addEventListener("click", e => {
    const first = timeline.querySelector(".track");
    const box = first.getBoundingClientRect();
    seek((e.clientX - box.left) / box.width * duration);
  });
  video.addEventListener("timeupdate", () => show(video.currentTime));
  video.addEventListener("seeked", () => show(video.currentTime));
  const follow = () => { if (!video.paused) { show(video.currentTime); requestAnimationFrame(follow); } };
  video.addEventListener("play", () => requestAnimationFrame(follow));
  function step(direction) {
    if (!disagreements.length) return;
    const eps = 1e-3;
    let k = direction > 0 ? disagreements.findIndex(d => d[0] > now + eps)
                          : disagreements.map(d => d[0] < now - eps).lastIndexOf(true);
    if (k < 0) return;
    $("which").textContent = (k + 1) + " / " + disagreements.length + " (" + disagreements[k][2] + ")";
    seek(disagreements[k][0]);
  }
  document.addEventListener("keydown", e => {
    if (e.target instanceof HTMLInputElement) return;
    if (e.key === "n") step(1);
    else if (e.key === "p") step(-1);
    else if (e.key === "ArrowRight") seek(now + 1);
    else if (e.key === "ArrowLeft") seek(now - 1);
    else if (e.key === " ") { e.preventDefault(); if (video.paused) video.play(); else video.pause(); }
    else return;
  });
  window.addEventListener("resize", () => show(now));
  show(0);
  window.withmeReview = { data, disagreements, now: () => now };
})();
