// Shared by the live and the review pages: the token, numbers, sparklines.
"use strict";
const withme = (() => {
  const token = new URLSearchParams(window.location.search).get("token");
  function url(path) {
    return token ? path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token) : path;
  }
  function fmt(v, digits) {
    return v === null || v === undefined ? "-" : Number(v).toFixed(digits === undefined ? 2 : digits);
  }
  function el(tag, attrs, text) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    return e;
  }
  const SVG = "http://www.w3.org/2000/svg";
  // points: [[t, w or null], ...] -> an SVG polyline of W (0..1) over the points' span
  function sparkline(points, width, height) {
    const svg = document.createElementNS(SVG, "svg");
    svg.setAttribute("width", width); svg.setAttribute("height", height);
    svg.setAttribute("class", "spark");
    const known = points.filter(p => p[1] !== null);
    if (points.length > 1) {
      const t0 = points[0][0], t1 = points[points.length - 1][0] || t0 + 1;
      const xs = t => (t - t0) / Math.max(t1 - t0, 1e-9) * (width - 2) + 1;
      const ys = w => (1 - w) * (height - 2) + 1;
      const line = document.createElementNS(SVG, "polyline");
      line.setAttribute("points", known.map(p => xs(p[0]).toFixed(1) + "," + ys(p[1]).toFixed(1)).join(" "));
      svg.appendChild(line);
    }
    return svg;
  }
  return { token, url, fmt, el, sparkline };
})();
