"""The console's one exception tree.

Every error a user can cause derives from :class:`ConsoleError`; its message names the field, the
value and what is allowed. One place (the CLI's entry point, later the API's error handler) maps
these to exit codes and HTTP status codes; library code never catches them to hide them.
"""


class ConsoleError(Exception):
    """Base of every error the console reports to a user."""


class InvalidInput(ConsoleError, ValueError):
    """A value given by a caller is outside what is allowed."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field}: got {value!r}; allowed: {allowed}")


class UnknownRobot(InvalidInput, LookupError):
    """No model file exists for a robot id."""

    def __init__(self, robot_id: str, known: list[str]):
        super().__init__("robot", robot_id, "one of " + ", ".join(known))


class ModelFileError(ConsoleError):
    """A robot model file is malformed; the message names the file and the field."""

    def __init__(self, path: str, field: str, problem: str):
        self.path, self.field = path, field
        super().__init__(f"{path}: {field}: {problem}")


class JointLimitViolation(ConsoleError):
    """A joint angle lies outside its allowed range."""

    def __init__(self, joint: str, angle_deg: float, lo_deg: float, hi_deg: float,
                 *, t_s: float | None = None, limit: str = "device limits"):
        self.joint, self.angle_deg, self.lo_deg, self.hi_deg, self.t_s = (
            joint, angle_deg, lo_deg, hi_deg, t_s)
        when = "" if t_s is None else f" at t={t_s:.3f} s"
        super().__init__(f"{joint} reaches {angle_deg:.2f}°{when}; {limit} allow "
                         f"{lo_deg:.2f}°..{hi_deg:.2f}°")


class UnknownExercise(InvalidInput, LookupError):
    """No exercise template of that id exists (for that robot)."""

    def __init__(self, exercise_id: str, known: list[str]):
        super().__init__("exercise", exercise_id, "one of " + ", ".join(known))


class ExerciseFileError(ModelFileError):
    """An exercise template file is malformed; the message names the file and the field."""


class TrajectoryRefused(ConsoleError):
    """A planned trajectory failed its safety check; nothing may move along it. ``field``,
    ``value``, ``allowed`` and ``t_s`` name what failed, for every refusal body (None where
    unknown)."""

    field: str | None = None
    value: object = None
    allowed: str | None = None
    t_s: float | None = None

    def __init__(self, message: str, *, field: str | None = None, value: object = None,
                 allowed: str | None = None, t_s: float | None = None):
        super().__init__(message)
        self.field, self.value, self.allowed, self.t_s = field, value, allowed, t_s

    # The refused trajectory (an app.trajectory PiecewiseQuintic), set by the validation that
    # refused it, for display and review; None where no trajectory was planned.
    trajectory: object = None


class MotionRefused(ConsoleError):
    """A motion was not started: it leaves the limits, or the robot is not ready."""


class LimitViolation(TrajectoryRefused, MotionRefused):
    """A motion leaves its envelope: a joint angle, the humerus twist, a velocity or an
    acceleration outside what is allowed, or a non-finite value. Raised by the one limit checker
    (:class:`app.envelope.MotionEnvelope`) that planning validation, the controller's pre-motion
    check and the supervisor share.

    ``field``: the joint id or ``humerus_twist``; ``quantity``: angle, twist, velocity,
    acceleration or finite; ``value``, ``lo``, ``hi`` in ``unit`` (deg, deg/s, deg/s²;
    anatomical where the envelope knows the mapping); ``t_s`` the time, when one applies;
    ``allowed`` the range as text. ``si``: (value, lo, hi) in rad, rad/s, rad/s².
    """

    def __init__(self, field: str, quantity: str, value: float, lo: float, hi: float,
                 unit: str, *, t_s: float | None = None, limit: str = "the limits",
                 si: tuple[float, float, float] | None = None):
        self.field, self.quantity, self.lo, self.hi, self.unit, self.t_s = (
            field, quantity, lo, hi, unit, t_s)
        self.limit, self.si = limit, si
        when = "" if t_s is None else f" at t={t_s:.3f} s"
        self.value: float | str          # the repr of a non-finite value, else the value
        if quantity == "finite":
            self.value, self.allowed = repr(value), "a finite number"
            message = f"{field} has a non-finite value ({value!r}){when}; {limit} need finite values"
        elif quantity in ("angle", "twist"):
            self.value, self.allowed = value, f"{lo:.2f}..{hi:.2f} {unit}"
            verb = "allows" if quantity == "twist" else "allow"
            message = f"{field} reaches {value:.2f}°{when}; {limit} {verb} {lo:.2f}°..{hi:.2f}°"
        else:
            self.value, self.allowed = value, f"<= {hi:.3f} {unit}"
            message = (f"{field} {quantity} reaches {value:.3f} {unit}{when}; the cap allows "
                       f"{hi:.3f} {unit}")
        ConsoleError.__init__(self, message)

    def append_reason(self, reason: str) -> None:
        """Say why in the message itself (what a refusal body's ``detail`` shows)."""
        self.args = (f"{self.args[0]}; {reason}",)


class RomViolation(LimitViolation, JointLimitViolation):
    """A planned trajectory leaves the ROM limits (the patient's ROM within the device limits)."""

    def __init__(self, joint: str, angle_deg: float, lo_deg: float, hi_deg: float, *,
                 t_s: float | None, limit: str = "ROM limits",
                 si: tuple[float, float, float] | None = None):
        self.joint, self.angle_deg, self.lo_deg, self.hi_deg = joint, angle_deg, lo_deg, hi_deg
        LimitViolation.__init__(self, joint, "angle", angle_deg, lo_deg, hi_deg, "deg", t_s=t_s,
                                limit=limit, si=si)


class TwistViolation(LimitViolation):
    """A motion turns the humerus about its long axis beyond the allowed twist."""

    def __init__(self, twist_deg: float, lo_deg: float, hi_deg: float, *, t_s: float | None,
                 si: tuple[float, float, float] | None = None):
        LimitViolation.__init__(self, "humerus_twist", "twist", twist_deg, lo_deg, hi_deg,
                                "deg", t_s=t_s, si=si,
                                limit="the humerus twist range (internal positive)")


class RateLimitViolation(LimitViolation):
    """A planned trajectory exceeds the velocity or acceleration cap of the ROM profile."""

    def __init__(self, joint: str, quantity: str, value: float, cap: float, unit: str, *,
                 t_s: float | None, si: tuple[float, float, float] | None = None):
        self.joint, self.cap = joint, cap
        LimitViolation.__init__(self, joint, quantity, value, -cap, cap, unit, t_s=t_s, si=si)


class Conflict(ConsoleError):
    """The request conflicts with what is stored or who owns it (HTTP 409); names the field,
    the value and what is allowed."""

    def __init__(self, field: str, value: object, allowed: str, message: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(message)


class OtherStation(Conflict):
    """A session's motion is controlled only by the station that runs it."""

    def __init__(self, session_id: int, station: str | None, here: str):
        super().__init__("station", station, here,
                         f"session {session_id} runs at station {station!r}, not at this "
                         f"station ({here!r}): only {station!r} controls its motion; stop it "
                         f"there (its console's Stop or e-stop)")


class StaleRecord(Conflict):
    """An If-Match names a revision of the record that is no longer the stored one."""

    def __init__(self, kind: str, key: object, given: str, current: str):
        super().__init__("If-Match", given, current,
                         f"{kind} {key} was changed since revision {given}; it is now "
                         f"{current}: read it again, then apply the change")
