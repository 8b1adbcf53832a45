"""Per-vendor drive profiles: the site file names one (the simulated drive's CiA 402 units, or
maxon EPOS4's gear object and rpm velocities); the start-up writes each of its objects over SDO
and reads it back, and the driver reads velocities in the profile's unit. A profile whose objects
the EDS lacks, or an unknown profile, is refused naming the field."""

import math
import struct

import numpy as np
import pytest

from app.drives.profiles import load_profile, profile_names
from app.drives.site import DRIVES_DIR, SiteFileError, load_site
from app.kinematics import load_robot
from tests.drives_rig import ELBOW, ELBOW_P0_DEG, in_fresh_process, rig

EPOS4_MILLI_RPM = 0xFDB44700          # 0x60A9: 10^-3 rev/min (CiA 303-2)


def _site_file(tmp_path, profile: str, eds: str):
    text = (DRIVES_DIR / "exo6.toml").read_text(encoding="utf-8")
    text = text.replace('profile = "simulated"', f'profile = "{profile}"').replace(
        'eds = "cia402_servo.eds"', f'eds = "{eds}"')
    for name in ("cia402_servo.eds", "epos4.eds"):
        (tmp_path / name).write_text((DRIVES_DIR / name).read_text(encoding="utf-8"),
                                     encoding="utf-8")
    path = tmp_path / "exo6.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _expected(profile: str, units, site) -> dict[tuple[int, int | None], int]:
    """What each profile must leave in a drive, worked out here from the site file's figures."""
    motor_rad_s = site.max_velocity * units.gear_ratio
    if profile == "epos4":
        rpm = motor_rad_s * 60 / (2 * math.pi)
        return {(0x60A9, None): EPOS4_MILLI_RPM, (0x3003, 1): round(units.gear_ratio),
                (0x3003, 2): 1, (0x3003, 3): math.ceil(rpm), (0x6080, None): math.ceil(rpm),
                (0x607F, None): math.ceil(rpm * 1000)}
    counts_per_rad = units.counts_per_rev * units.gear_ratio / (2 * math.pi)
    return {(0x608F, 1): units.counts_per_rev, (0x608F, 2): 1,
            (0x6091, 1): round(units.gear_ratio), (0x6091, 2): 1,
            (0x607F, None): math.ceil(site.max_velocity * counts_per_rad),
            (0x60C5, None): math.ceil(site.max_acceleration * counts_per_rad),
            (0x60C6, None): math.ceil(site.max_acceleration * counts_per_rad)}


def _sdo_downloads(bus, node_id) -> dict[tuple[int, int], int]:
    """(index, subindex) -> the last value the console downloaded to the drive (expedited)."""
    out = {}
    for _, data in bus.of(0x600 + node_id):
        if data[0] & 0xE0 == 0x20:
            index, sub = struct.unpack("<HB", data[1:4])
            size = 4 - ((data[0] >> 2) & 3) if data[0] & 0x01 else 4
            out[(index, sub)] = int.from_bytes(data[4:4 + size], "little")
    return out


def test_the_shipped_profiles_load_and_name_their_objects():
    assert profile_names() == ("epos4", "simulated")
    epos4, simulated = load_profile("epos4"), load_profile("simulated")
    assert epos4.velocity_unit == "milli_rpm" and simulated.velocity_unit == "counts_per_s"
    assert {o.where for o in epos4.objects} == {"0x60A9", "0x3003:01", "0x3003:02", "0x3003:03",
                                                 "0x6080", "0x607F"}
    assert {o.where for o in simulated.objects} >= {"0x608F:01", "0x6091:01", "0x607F",
                                                     "0x60C5", "0x60C6"}
    assert load_site(load_robot("exo7")).profile.name == "simulated"


@pytest.mark.parametrize("profile,eds", [("simulated", "cia402_servo.eds"),
                                         ("epos4", "epos4.eds")])
@in_fresh_process
def test_start_up_writes_the_profile_and_reads_it_back_and_velocities_are_in_its_unit(
        tmp_path, profile, eds):
    robot = load_robot("exo6")
    site = load_site(robot, _site_file(tmp_path, profile, eds))
    assert site.profile.name == profile
    with rig("exo6", q0_deg=ELBOW_P0_DEG, capture=True, site=site) as (_, driver, drives, bus):
        state = driver.enable()
        for joint, node in zip(site.joints, driver.nodes):
            wanted = _expected(profile, joint.units, site)
            downloads = _sdo_downloads(bus, joint.node_id)
            for (index, sub), value in wanted.items():
                var = node.sdo[index] if sub is None else node.sdo[index][sub]
                assert var.raw == value, (joint.joint, hex(index), sub, var.raw, value)
                assert downloads.get((index, sub or 0)) == value, (joint.joint, hex(index), sub)
        # Velocities read in the profile's unit: the elbow moved at 10 deg/s reads 10 deg/s.
        q, speed = state.q.copy(), math.radians(10.0)
        qd = np.zeros(robot.dof)
        qd[ELBOW] = speed
        seen = []
        for _ in range(100):
            q[ELBOW] += speed * driver.period_s
            driver.command(q, qd)
            driver.sync()
            seen.append(driver.read().qd[ELBOW])
        word = drives[ELBOW].node.sdo[0x606C].raw
        assert np.median(seen[50:]) == pytest.approx(speed, rel=0.05), (profile, word)
        if profile == "epos4":                   # the drive itself speaks milli-rpm
            rpm = speed * site.joints[ELBOW].units.gear_ratio * 60 / (2 * math.pi)
            assert abs(abs(word) - rpm * 1000) <= 0.1 * rpm * 1000, (word, rpm)   # elbow: -1


def test_a_profile_whose_objects_the_eds_lacks_or_an_unknown_profile_is_refused(tmp_path):
    robot = load_robot("exo6")
    with pytest.raises(SiteFileError, match=r"profile.*'epos4' writes 0x60A9 .*"
                       r"cia402_servo.eds does not have"):
        load_site(robot, _site_file(tmp_path, "epos4", "cia402_servo.eds"))
    with pytest.raises(SiteFileError, match=r"profile.*got 'elmo'.*shipped: epos4, simulated"):
        load_site(robot, _site_file(tmp_path, "elmo", "cia402_servo.eds"))
