"""The motion envelope: the one limit checker for joints, caps, the humerus twist and NaN."""

from app.envelope.checker import MotionEnvelope

__all__ = ["MotionEnvelope"]
