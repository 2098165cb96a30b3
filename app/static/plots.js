// Plot helpers on plotly.js (loaded from /static/vendor/plotly.min.js): one look for every chart.
export const COLORS = { mindlin: "#1f5fa8", kirchhoff: "#d0622a" };
const PALETTE = ["#1f5fa8", "#d0622a", "#2a9d5b", "#8a4fbf", "#b8860b", "#c2185b", "#00838f", "#5d4037"];

export function colour(i) {
  return PALETTE[i % PALETTE.length];
}

export function axis(title, unit, extra) {
  return {
    title: { text: unit ? `${title} [${unit}]` : title, font: { size: 12 } },
    showline: true,
    linecolor: "#7a8794",
    mirror: true,
    ticks: "outside",
    gridcolor: "#e3e8ee",
    zeroline: false,
    automargin: true,
    ...(extra || {}),
  };
}

// A logarithmic frequency axis ticked at the nominal one-third-octave bands the series use (50, 63, 80 …),
// not at plotly's decades ("5 6 7 8 9 100 2 3").
export function bandAxis(title, unit, series) {
  const bands = [...new Set(series.flatMap((s) => s.x).filter((v) => v > 0))].sort((a, b) => a - b);
  const step = Math.max(1, Math.ceil(bands.length / 16)); // at most ~16 labels
  const shown = bands.filter((_, i) => i % step === 0);
  return axis(title, unit, { type: "log", tickvals: shown, ticktext: shown.map((v) => `${v}`), tickangle: shown.length > 10 ? -45 : 0 });
}

export function layout(title, xaxis, yaxis, extra) {
  const axes = {};
  if (xaxis) axes.xaxis = xaxis; // 3-D charts have a scene instead
  if (yaxis) axes.yaxis = yaxis;
  return {
    title: { text: title, font: { size: 14 }, x: 0.01, xanchor: "left" },
    ...axes,
    margin: { l: 70, r: 20, t: 40, b: 55 },
    font: { family: "Inter, Segoe UI, Helvetica, Arial, sans-serif", size: 12, color: "#1d2733" },
    paper_bgcolor: "#ffffff",
    plot_bgcolor: "#ffffff",
    // Below the axes: above them a legend collides with the title and the toolbar.
    legend: { orientation: "h", x: 0, xanchor: "left", y: -0.18, yanchor: "top", font: { size: 11 } },
    hovermode: "closest",
    ...(extra || {}),
  };
}

export const CONFIG = {
  responsive: true,
  displaylogo: false,
  scrollZoom: false,
  toImageButtonOptions: { format: "png", scale: 2 },
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

export function ready() {
  return typeof window.Plotly !== "undefined";
}

export async function draw(el, traces, lay, config) {
  if (!ready()) {
    el.innerHTML = '<p class="error">plotly.js did not load (/static/vendor/plotly.min.js).</p>';
    return;
  }
  await window.Plotly.react(el, traces, lay, { ...CONFIG, ...(config || {}) });
}

export function purge(el) {
  if (ready() && el) window.Plotly.purge(el);
}
