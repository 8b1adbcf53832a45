"""The MuJoCo digital twin: an exoskeleton with a patient's arm in it, behind the Driver protocol.

``twin_mjcf`` generates the model from the robot's D-H table (kinematics equal ``fk`` by
construction), ``models/twin/<robot>.toml`` holds the device's physical parameters, the patient's
segments follow Winter's anthropometric table, and ``TwinDriver`` runs it in fast or real-time mode.
"""

from app.twin.anthropometrics import (TABLE_SOURCE, WINTER_2009, SegmentFractions, SegmentInertia,
                                      segment_inertias)
from app.twin.arm import ArmDynamics, ArmWeight
from app.twin.device import DeviceParameters, JointDrive, load_device_parameters
from app.twin.driver import TwinDriver
from app.twin.mjcf import DEFAULT_BODY_MASS_KG, home_pose, twin_mjcf, write_twin_mjcf
from app.twin.pacing import PacingStats, WallClockPacer, realtime_priority
from app.twin.patient import (PATIENT_MODELS, JointTone, PatientModel, PatientTorque,
                              patient_model)

__all__ = ["ArmDynamics", "ArmWeight", "DEFAULT_BODY_MASS_KG", "DeviceParameters", "JointDrive", "JointTone",
           "PATIENT_MODELS", "PacingStats", "PatientModel", "PatientTorque", "SegmentFractions",
           "SegmentInertia", "TABLE_SOURCE", "TwinDriver", "WINTER_2009", "WallClockPacer",
           "home_pose", "load_device_parameters", "patient_model", "realtime_priority",
           "segment_inertias",
           "twin_mjcf", "write_twin_mjcf"]
