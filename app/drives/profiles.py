"""Per-vendor drive profiles: the unit objects and limits a family of drives needs written at
start-up, in ``models/drives/profiles/<name>.toml``.

CiA 402 leaves units and limits to the vendor: one drive takes its encoder resolution and gear
in 0x608F and 0x6091 and counts velocity in increments per second, another (maxon EPOS4) has
its gear in 0x3003 and reports velocity in motor rpm (scaled by 0x60A9). A profile lists the
objects to write, each with a literal value or one of these quantities of the joint, in the
profile's units:

| quantity | value |
|---|---|
| ``counts_per_rev`` | encoder counts per motor revolution (the site file's) |
| ``gear_numerator``, ``gear_denominator`` | the gear ratio as a fraction (motor : joint) |
| ``max_velocity`` | the site file's ``max_velocity_deg_s`` at the motor, in the profile's velocity unit |
| ``max_motor_rpm`` | the same in motor rpm (whole, rounded up) |
| ``max_acceleration`` | the site file's ``max_acceleration_deg_s2`` at the motor, in counts/s² |

and the velocity unit the drive reports 0x606C in (``counts_per_s`` or ``milli_rpm``, 0.001
motor rpm). The start-up writes every object and reads it back (a drive that keeps another
value is refused naming the object); the driver converts 0x606C with the profile's unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from app.drives.units import JointUnits
from app.exceptions import ModelFileError
from app.model_files import read_fields
from app.resources import data_dir

PROFILES_DIR = data_dir("models") / "drives" / "profiles"
VELOCITY_UNITS = ("counts_per_s", "milli_rpm")
QUANTITIES = ("counts_per_rev", "gear_numerator", "gear_denominator", "max_velocity",
              "max_motor_rpm", "max_acceleration")
_TOP = ("name", "vendor", "source", "velocity_unit", "objects")
_OBJECT = ("index", "subindex", "name", "value")


class ProfileFileError(ModelFileError):
    """A drive profile is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class ProfileObject:
    index: int
    subindex: int | None
    name: str
    value: int | str          # a literal, or one of QUANTITIES

    @property
    def where(self) -> str:
        return f"0x{self.index:04X}" + ("" if self.subindex is None else f":{self.subindex:02d}")


@dataclass(frozen=True)
class DriveProfile:
    name: str
    vendor: str
    source: str
    velocity_unit: str
    objects: tuple[ProfileObject, ...]

    def counts_s_per_velocity_word(self, units: JointUnits) -> float:
        """Encoder counts/s of one unit of the drive's velocity words (0x606C)."""
        if self.velocity_unit == "milli_rpm":
            return units.counts_per_rev / 60_000.0
        return 1.0

    def values(self, units: JointUnits, max_velocity: float, max_acceleration: float
               ) -> list[tuple[ProfileObject, int]]:
        """Each object with the value to write for a joint of ``units``; the limits
        [rad/s, rad/s²] at the joint."""
        gear = Fraction(units.gear_ratio).limit_denominator(10_000)
        motor_rad_s = max_velocity * units.gear_ratio
        quantities = {
            "counts_per_rev": units.counts_per_rev,
            "gear_numerator": gear.numerator, "gear_denominator": gear.denominator,
            "max_velocity": math.ceil(max_velocity * units.counts_per_rad
                                      / self.counts_s_per_velocity_word(units)),
            "max_motor_rpm": math.ceil(motor_rad_s * 60.0 / (2.0 * math.pi)),
            "max_acceleration": math.ceil(max_acceleration * units.counts_per_rad)}
        return [(o, quantities[o.value] if isinstance(o.value, str) else o.value)
                for o in self.objects]


def profile_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in PROFILES_DIR.glob("*.toml")))


def load_profile(name: str) -> DriveProfile:
    """The shipped profile ``name`` (models/drives/profiles/<name>.toml)."""
    field = read_fields(PROFILES_DIR / f"{name}.toml", ProfileFileError,
                        f"no drive profile {name!r}; shipped: {', '.join(profile_names())}", _TOP)
    unit = field.text("velocity_unit")
    if unit not in VELOCITY_UNITS:
        field.fail("velocity_unit", f"got {unit!r}; one of {', '.join(VELOCITY_UNITS)}")
    if not isinstance(field.data.get("objects"), list):
        field.fail("objects", "need [[objects]] tables (index, subindex, name, value)")
    objects = []
    for row in field.rows("objects"):
        row.known(_OBJECT)
        index = row.integer("index", 0x1000, 0xFFFF)
        subindex = row.integer("subindex", 0, 255) if "subindex" in row.data else None
        value = row.value("value")
        if isinstance(value, str):
            if value not in QUANTITIES:
                row.fail("value", f"got {value!r}; an integer or one of {', '.join(QUANTITIES)}")
        elif not isinstance(value, int) or isinstance(value, bool):
            row.fail("value", f"got {value!r}; an integer or one of {', '.join(QUANTITIES)}")
        objects.append(ProfileObject(index, subindex, row.text("name"), value))
    return DriveProfile(field.text("name"), field.text("vendor"), field.text("source"), unit,
                        tuple(objects))
