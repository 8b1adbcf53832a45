// @ts-check
// Joint plots on uPlot (vendored, global window.uPlot): the planned curves of a prescription,
// and the live plot of a session, which keeps the last seconds in a ring buffer and redraws when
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

/** Commanded (dashed) and measured (solid) angles of the active joints, as they arrive. */
export class LivePlot {
  /**
   * @param {HTMLElement} el
   * @param {object} plot
   * @param {string[]} plot.joints the robot's joint ids
   * @param {number[]} plot.active the indices of the joints to draw
   * @param {(q_deg: number[]) => number[]} plot.toAnatomical
   */
  constructor(el, { joints, active, toAnatomical }) {
    this.el = el;
    this.active = active;
    this.toAnatomical = toAnatomical;
    this.capacity = LIVE_WINDOW_S * 60;
    /** @type {number[]} */
    this.t = [];
    /** @type {number[][]} per active joint: measured, then commanded */
    this.columns = active.flatMap(() => [[], []]);
    /** @type {ReturnType<typeof setTimeout> | null} */
    this.pending = null;
    this.lastDraw = 0;
    /** @type {import("uplot").Series[]} */
    const series = [{ label: "t (s)" }];
    active.forEach((j, k) => {
      const colour = JOINT_COLOURS[k % JOINT_COLOURS.length];
      series.push({ label: `${jointLabel(joints[j])} measured`, stroke: colour, width: 3 },
        { label: `${jointLabel(joints[j])} commanded`, stroke: colour, width: 2, dash: [8, 6] });
    });
    this.plot = new window.uPlot({ ...size(el), axes: axes("angle (°)"), series,
      scales: { x: { time: false } }, legend: { live: false } }, [[], ...this.columns], el);
    this.release = follow(el, this.plot);
  }

  /** One live message.
   * @param {{t_s: number, q_deg: number[], q_cmd_deg: number[]}} message */
  push(message) {
    const q = this.toAnatomical(message.q_deg);
    const cmd = this.toAnatomical(message.q_cmd_deg);
    this.t.push(message.t_s);
    this.active.forEach((j, k) => {
      this.columns[2 * k].push(q[j]);
      this.columns[2 * k + 1].push(cmd[j]);
    });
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
