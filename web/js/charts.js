// @ts-check
// Joint plots on uPlot (vendored, global window.uPlot): the planned curves of a prescription,
// and the live plots of a session (angles; assistance), which keeps the last seconds in a ring buffer and redraws when
// data comes, at most REDRAW_HZ times a second, so a 50 Hz stream never blocks the page. A timer,
// not animation frames: where the browser presents few frames, the plot stays current anyway.

import { JOINT_COLOURS, jointLabel } from "./labels.js";

const LIVE_WINDOW_S = 20;
const REDRAW_HZ = 30;

/** @param {HTMLElement} el */
function size(el) {
  return { width: Math.max(320, el.clientWidth || 600), height: 300 };
}

/** @param {string} yLabel @returns {import("uplot").Axis[]} */
function axes(yLabel) {
  return [{ label: "time (s)", stroke: "#111", grid: { stroke: "#e3e6ea" } },
    { label: yLabel, stroke: "#111", grid: { stroke: "#e3e6ea" }, size: 60 }];
}

/** Keeps ``plot`` the width of ``el``; returns what removes both.
 * @param {HTMLElement} el @param {import("uplot")} plot */
function follow(el, plot) {
  const observer = new ResizeObserver(() => plot.setSize(size(el)));
  observer.observe(el);
  return () => { observer.disconnect(); plot.destroy(); };
}

/**
 * A static chart; returns its cleanup.
 * @param {HTMLElement} el
 * @param {object} chart
 * @param {number[]} chart.t (n,) [s]
 * @param {Series[]} chart.series
 * @param {string} [chart.yLabel]
 * @param {string} [chart.title]
 * @returns {() => void}
 */
export function curveChart(el, { t, series, yLabel = "angle (°)", title }) {
  const options = {
    ...size(el), title, axes: axes(yLabel), legend: { live: true }, scales: { x: { time: false } },
    series: [{ label: "t (s)" }, ...series.map((s) => ({ label: s.label, stroke: s.colour, width: 2.5, dash: s.dash }))],
  };
  const plot = new window.uPlot(options, [t, ...series.map((s) => s.values)], el);
  return follow(el, plot);
}

/**
 * The joints' anatomical angles of a trajectory document (rehab plan JSON).
 * @param {{anatomical_deg: number[][]}} trajectory
 * @param {string[]} joints the robot's joint ids
 * @param {number[]} active the indices of the joints to draw
 * @returns {Series[]}
 */
export function plannedSeries(trajectory, joints, active) {
  return active.map((j, k) => ({
    label: jointLabel(joints[j]), colour: JOINT_COLOURS[k % JOINT_COLOURS.length],
    values: trajectory.anatomical_deg.map((row) => row[j]),
  }));
}

/** A plot of live messages in a ring buffer: ``series`` [{label, stroke, width, dash}] and
 * ``valuesOf(message)`` -> one number (or null) per series; redrawn at most REDRAW_HZ a second. */
export class LivePlot {
  /**
   * @param {HTMLElement} el
   * @param {object} plot
   * @param {import("uplot").Series[]} plot.series one per plotted value
   * @param {(message: any) => (number | null)[]} plot.valuesOf one value (or null) per series
   * @param {string} plot.yLabel
   * @param {[number, number]} [plot.range] a fixed y range
   */
  constructor(el, { series, valuesOf, yLabel, range }) {
    this.el = el;
    this.valuesOf = valuesOf;
    this.capacity = LIVE_WINDOW_S * 60;
    /** @type {number[]} */
    this.t = [];
    /** @type {(number | null)[][]} one column per series */
    this.columns = series.map(() => []);
    /** @type {ReturnType<typeof setTimeout> | null} */
    this.pending = null;
    this.lastDraw = 0;
    const y = range ? { range } : {};
    this.plot = new window.uPlot({ ...size(el), axes: axes(yLabel), series: [{ label: "t (s)" }, ...series],
      scales: { x: { time: false }, y }, legend: { live: false } }, [[], ...this.columns], el);
    this.release = follow(el, this.plot);
  }

  /** One live message (its t_s and what ``valuesOf`` reads).
   * @param {{t_s: number}} message */
  push(message) {
    const values = this.valuesOf(message);
    this.t.push(message.t_s);
    this.columns.forEach((c, i) => c.push(values[i]));
    if (this.t.length > this.capacity) {
      this.t.shift();
      this.columns.forEach((c) => c.shift());
    }
    if (this.pending === null) {
      const wait = Math.max(0, this.lastDraw + 1000 / REDRAW_HZ - performance.now());
      this.pending = setTimeout(() => this.draw(), wait);
    }
  }

  draw() {
    this.pending = null;
    this.lastDraw = performance.now();
    this.plot.setData([this.t, ...this.columns]);
  }

  destroy() {
    clearTimeout(this.pending ?? undefined);
    this.release();
  }
}

/** Commanded (dashed) and measured (solid) angles of the active joints, as they arrive. */
export function anglePlot(el, { joints, active, toAnatomical }) {
  const series = active.flatMap((j, k) => {
    const colour = JOINT_COLOURS[k % JOINT_COLOURS.length];
    return [{ label: `${jointLabel(joints[j])} measured`, stroke: colour, width: 3 },
      { label: `${jointLabel(joints[j])} commanded`, stroke: colour, width: 2, dash: [8, 6] }];
  });
  const valuesOf = (message) => {
    const q = toAnatomical(message.q_deg);
    const cmd = toAnatomical(message.q_cmd_deg);
    return active.flatMap((j) => [q[j], cmd[j]]);
  };
  return new LivePlot(el, { series, valuesOf, yLabel: "angle (°)" });
}

/** The assistance level (0..1) of the active joints, as it arrives: 1 under position control,
 * the adapting level in assist, 0 in transparent and resist. */
export function assistancePlot(el, { joints, active }) {
  const series = active.flatMap((j, k) => {
    const colour = JOINT_COLOURS[k % JOINT_COLOURS.length];
    return [{ label: `${jointLabel(joints[j])} assistance`, stroke: colour, width: 3 }];
  });
  const valuesOf = (message) => active.map((j) => message.assistance?.[j] ?? null);
  return new LivePlot(el, { series, valuesOf, yLabel: "assistance (0 to 1)", range: [0, 1.05] });
}
