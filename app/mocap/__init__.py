"""Exercises from motion capture: C3D and Qualisys TSV files to a patient's custom exercise.

``import_motion(path, robot, marker_map, rom=..., fit_fraction=...)`` reads the file, fills gaps
and filters the marker paths, builds the ISB thorax frame and the arm about a functionally found
glenohumeral centre, fits the segment lengths, solves the robot's joint angles frame by frame with
its closed-form IK (continuity from frame to frame), extracts keyframes and plans them as an
exercise through the trajectory machinery and the one limit checker.
"""

from app.mocap.c3d_file import read_c3d, write_c3d
from app.mocap.importer import MotionImport, import_motion, read_recording
from app.mocap.keyframe_extraction import exercise_from_keyframes, extract_keyframes
from app.mocap.marker_map import ROLES, parse_marker_map, suggest_marker_map
from app.mocap.qualisys_tsv import read_qualisys_tsv, write_qualisys_tsv
from app.mocap.recording import MarkerRecording
from app.mocap.synthetic import SyntheticRecording, synthetic_recording, touch_abdomen_back_q

__all__ = ["MarkerRecording", "MotionImport", "ROLES", "SyntheticRecording",
           "exercise_from_keyframes", "extract_keyframes", "import_motion", "parse_marker_map",
           "read_c3d", "read_qualisys_tsv", "read_recording", "suggest_marker_map",
           "synthetic_recording", "touch_abdomen_back_q", "write_c3d", "write_qualisys_tsv"]
