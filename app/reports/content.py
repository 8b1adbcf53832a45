"""What a session report says, gathered from stored data alone: text blocks, tables, figures.

Everything here is derived from the database (the session, its prescription and ROM snapshot,
samples, safety events, the twin's dry run, the patient's earlier sessions); the report's date
is the session's end (or creation) time, never the time it is drawn.
"""

from __future__ import annotations

import datetime
import math
from dataclasses import dataclass

import numpy as np

from app.metrics import hand_positions_m, hand_velocity_m_s
from app.reports import plots
from app.reports.record import SessionRecord, clinician_of, outcomes, outcomes_for

MOVED_DEG = 0.5            # joints commanded through less than this are left out of the plots


@dataclass(frozen=True)
class ReportContent:
    """The report's parts: key/value blocks, tables (first row = header), PNG figures."""

    title: str
    created: datetime.datetime
    blocks: list[tuple[str, list[tuple[str, str]]]]
    tables: dict[str, list[list[str]]]
    figures: dict[str, bytes]


def fmt(value, digits: int = 2, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{round(value, digits) + 0.0:.{digits}f}{unit}"      # + 0.0: no "-0.0"
    return f"{value}{unit}"


def _pair(pair, digits: int = 1) -> str:
    if pair is None or None in pair:
        return "-"
    return f"{fmt(float(pair[0]), digits)} .. {fmt(float(pair[1]), digits)}"


def report_date(session: dict) -> datetime.datetime:
    stamp = session.get("ended_at") or session.get("started_at") or session["created_at"]
    return datetime.datetime.fromisoformat(stamp)


def build_content(db, record: SessionRecord, history: list[SessionRecord]) -> ReportContent:
    """The report of ``record``; ``history`` is the patient's sessions up to and including it."""
    metrics = outcomes(db, record)
    s, rx, patient = record.session, record.prescription, record.patient
    clinician = clinician_of(db, s)
    moved = [n for n in metrics["joints"] if (metrics["rom"][n]["commanded_deg"][0] is not None
             and metrics["rom"][n]["commanded_deg"][1] - metrics["rom"][n]["commanded_deg"][0]
             >= MOVED_DEG)]
    blocks = [
        ("Patient", [("Name", patient["name"]), ("MRN", patient["mrn"]),
                     ("Side", patient["side"]), ("Birth date", fmt(patient.get("birth_date")))]),
        ("Session", [("Session", str(s["id"])), ("Status", s["status"]),
                     ("Stop reason", fmt(s.get("stop_reason"))),
                     ("Driver", f"{s['driver']} ({'real-time' if s['realtime'] else 'fast'})"),
                     ("Clinician", clinician["label"]), ("Created", s["created_at"]),
                     ("Started", fmt(s.get("started_at"))), ("Ended", fmt(s.get("ended_at")))]),
        ("Prescription", [("Prescription", str(rx["id"])), ("Robot", rx["robot"]),
                          ("Exercise", f"{record.exercise_name} ({rx['exercise']})"),
                          ("Exercise source", fmt(rx["plan"].get("exercise_source"))),
                          ("Parameters", ", ".join(f"{k}={v}" for k, v in
                                                   sorted(rx["parameters"].items()))),
                          ("ROM version", fmt(rx["rom"].get("version"))),
                          ("Caps", f"{fmt(rx['rom'].get('max_velocity_deg_s'), 1)} deg/s, "
                                   f"{fmt(rx['rom'].get('max_acceleration_deg_s2'), 1)} deg/s2"),
                          ("Prescribed by", f"{rx['created_by']} at {rx['created_at']}")]),
        ("Twin dry run", _dry_run(s.get("dry_run"))),
        ("Work", [("Interaction mode", fmt((rx.get("interaction") or {}).get("mode", "passive"))),
                  ("Robot work on the arm", fmt(metrics.get("work", {}).get("robot_work_j"), 3,
                                                " J")),
                  ("Robot positive work", fmt(metrics.get("work", {}).get(
                      "robot_positive_work_j"), 3, " J")),
                  ("Interaction torque RMS", fmt(metrics.get("work", {}).get(
                      "interaction_torque_rms_nm"), 3, " N.m")),
                  *_interactive(metrics.get("interactive") or {})]),
    ]
    tables = {"rom_snapshot": _rom_snapshot(rx), "joints": _joint_table(metrics),
              "hand": _hand_table(metrics), "events": _events_table(metrics)}
    figures = _session_figures(db, record, moved)
    progress = _progress(db, history)
    tables["progress"] = progress.pop("table")
    figures["progress"] = plots.progress_png(**progress)
    return ReportContent(title=f"Session report: session {s['id']}, {patient['name']}",
                         created=report_date(s), blocks=blocks, tables=tables, figures=figures)


def _interactive(figures: dict) -> list[tuple[str, str]]:
    """The mode's figures from the recorded channels (app.metrics.interactive)."""
    share = figures.get("robot_work_fraction")
    rom = figures.get("active_rom_deg") or {}
    return [("Mode of the motion (recorded)", fmt(figures.get("mode"))),
            ("Patient positive work", fmt(figures.get("patient_positive_work_j"), 3, " J")),
            ("Robot share of the positive work",
             fmt(None if share is None else 100 * share, 1, " %")),
            ("Assistance (mean level)", fmt(figures.get("assistance"), 2)),
            ("Assistance by repetition", ", ".join(
                fmt(v, 2) for v in figures.get("assistance_by_repetition") or []) or "-"),
            ("Active ROM", "; ".join(f"{j}: {fmt(lo, 1)} to {fmt(hi, 1)} deg"
                                      for j, (lo, hi) in rom.items()
                                      if lo is not None and hi is not None
                                      and hi - lo >= MOVED_DEG) or "-")]


def _dry_run(dry_run: dict | None) -> list[tuple[str, str]]:
    if not dry_run:
        return [("Result", "no dry run recorded")]
    return [("Result", dry_run.get("status", "-")), ("Stop reason", fmt(dry_run.get("stop_reason"))),
            ("Tracking RMS / max", f"{fmt(dry_run.get('tracking_rms_deg'), 3)} / "
                                   f"{fmt(dry_run.get('tracking_max_deg'), 3)} deg"),
            ("Peak motor torque", fmt(dry_run.get("max_torque_nm"), 2, " N.m")),
            ("Peak interaction torque", fmt(dry_run.get("max_interaction_torque_nm"), 2, " N.m")),
            ("Duration", fmt(dry_run.get("duration_s"), 2, " s"))]


def _rom_snapshot(rx: dict) -> list[list[str]]:
    rows = [["Joint", "ROM min [deg]", "ROM max [deg]"]]
    for joint, bounds in rx["rom"].get("joints", {}).items():
        rows.append([joint, fmt(bounds.get("min_deg"), 1), fmt(bounds.get("max_deg"), 1)])
    return rows


def _joint_table(m: dict) -> list[list[str]]:
    rows = [["Joint", "Achieved [deg]", "Commanded [deg]", "% cmd", "% ROM", "Track RMS/max",
             "Peak int. [N.m]", "Stiff. [N.m/rad]"]]
    for joint in m["joints"]:
        rom, track = m["rom"][joint], m["tracking"]["by_joint"].get(joint, {})
        inter = m["interaction"].get(joint, {})
        rows.append([joint, _pair(rom["achieved_deg"]), _pair(rom["commanded_deg"]),
                     fmt(rom["of_commanded_pct"], 0), fmt(rom["of_rom_pct"], 0),
                     f"{fmt(track.get('rms_deg'), 2)} / {fmt(track.get('max_deg'), 2)}",
                     fmt(inter.get("peak_nm"), 2), fmt(inter.get("stiffness_nm_per_rad"), 2)])
    return rows


def _hand_table(m: dict) -> list[list[str]]:
    h = m["hand"]
    return [["Metric", "Value"],
            ["Tracking error RMS / max (all joints)",
             f"{fmt(m['tracking']['rms_deg'], 3)} / {fmt(m['tracking']['max_deg'], 3)} deg"],
            ["Movements (hand speed >= 5 % of peak)", fmt(h["movements"])],
            ["SPARC (mean per movement)", fmt(h["sparc"], 3)],
            ["LDLJ (mean per movement)", fmt(h["ldlj"], 3)],
            ["Speed peaks per movement", fmt(h["velocity_peaks"], 1)],
            ["Path length ratio", fmt(h["path_length_ratio"], 3)],
            ["Movement time (mean)", fmt(h["movement_time_s"], 2, " s")],
            ["Peak / mean hand speed", f"{fmt(h['peak_speed_m_s'], 3)} / "
                                       f"{fmt(h['mean_speed_m_s'], 3)} m/s"],
            ["Hand path length", fmt(h["path_length_m"], 3, " m")],
            ["Motion duration", fmt(m["motion_duration_s"], 2, " s")]]


def _events_table(m: dict) -> list[list[str]]:
    rows = [["t [s]", "Kind", "Joint", "Value", "Limit", "Message"]]
    for e in m["safety_events"]["events"]:
        rows.append([fmt(e["t_s"], 3), e["kind"], fmt(e["joint"]), fmt(e["value"], 3),
                     fmt(e["limit_value"], 3), e["message"] or ""])
    return rows


def _session_figures(db, record: SessionRecord, moved: list[str]) -> dict[str, bytes]:
    motion = record.signals(db).motion()
    robot = record.robot
    index = [robot.joint_names.index(n) for n in moved]
    measured = np.degrees(robot.anatomical_from_q(motion.q)) if motion.n else np.zeros((0, robot.dof))
    commanded = np.degrees(robot.anatomical_from_q(motion.q_cmd)) if motion.n else measured
    t = motion.t_s - (motion.t_s[0] if motion.n else 0.0)
    speed = np.zeros(motion.n)
    if motion.n > 1:
        speed = np.linalg.norm(hand_velocity_m_s(hand_positions_m(robot, motion.q),
                                                 motion.rate_hz), axis=1)
    spans = [(m["t_start_s"] - motion.t_s[0], m["t_start_s"] - motion.t_s[0] +
              m["movement_time_s"]) for m in outcomes(db, record)["hand"]["by_movement"]]
    return {"joints": plots.joint_curves_png(t, measured[:, index], commanded[:, index], moved),
            "speed": plots.hand_speed_png(t, speed, spans)}


def _progress(db, history: list[SessionRecord]) -> dict:
    done = [r for r in history if r.finished]
    metrics = outcomes_for(db, done)
    done = [r for r in done if metrics[r.id]["motion_samples"] > 1]
    joints = sorted({n for r in done for n in metrics[r.id]["joints"]
                     if (metrics[r.id]["rom"][n]["achieved_deg"][0] is not None and
                         metrics[r.id]["rom"][n]["commanded_deg"][1]
                         - metrics[r.id]["rom"][n]["commanded_deg"][0] >= MOVED_DEG)})

    def span(m, n):
        lo, hi = m["rom"].get(n, {}).get("achieved_deg", (None, None))
        return None if lo is None else hi - lo

    table = [["Session", "Date", "Exercise", "Status", "SPARC", "Track RMS [deg]",
              *[f"{n} [deg]" for n in joints]]]
    for r in done:
        m = metrics[r.id]
        table.append([str(r.id), report_date(r.session).date().isoformat(),
                      r.exercise_name, r.session["status"], fmt(m["hand"]["sparc"], 3),
                      fmt(m["tracking"]["rms_deg"], 3), *[fmt(span(m, n), 1) for n in joints]])
    return {"table": table, "sessions": [r.id for r in done],
            "rom_span_deg": {n: [span(metrics[r.id], n) for r in done] for n in joints},
            "sparc": [metrics[r.id]["hand"]["sparc"] for r in done],
            "tracking_rms_deg": [metrics[r.id]["tracking"]["rms_deg"] for r in done]}
