"""The watchdog's rule, without threads or timing: frames are fed to the driver's bus cycle in
bus order. A drive that leaves one SYNC unanswered is silent at the next SYNC (so a fault within
two control periods of its last answer); a period the console itself was stalled in is not
judged; a heartbeat older than its timeout is lost; ``seq`` grows only with complete samples."""

import canopen

from app.drives.cycle import BusCycle
from app.drives.site import load_site
from app.drives.startup import TPDO_LAYOUT, TPDO_STRUCTS, cob_id
from app.kinematics import load_robot

PERIOD = 0.004


class Bus:
    """A BusCycle over exo6's six nodes on an unconnected canopen Network: nothing is sent;
    what the drives and the driver's own SYNC echo would bring is fed in by hand."""

    def __init__(self, *, tolerated: int = 0):
        robot = load_robot("exo6")
        site = load_site(robot)
        self.network = canopen.Network()
        self.nodes = [self.network.add_node(j.node_id, str(site.eds_path)) for j in site.joints]
        for node in self.nodes:                      # the PDO map as start-up writes it
            node.tpdo.read(from_od=True)
            for number, (base, transmission, objects) in enumerate(TPDO_LAYOUT, start=1):
                pdo = node.tpdo[number]
                pdo.clear()
                for index in objects:
                    pdo.add_variable(index)
                pdo.cob_id, pdo.trans_type, pdo.enabled = cob_id(base, node.id), transmission, True
                pdo.subscribe()
        self.cycle = BusCycle(self.network, self.nodes, site, missed_syncs_tolerated=tolerated)
        self.cycle.monitoring = True
        self.t = 100.0

    def sync(self, *, stalled: bool = False) -> None:
        """The echo of the next SYNC, on time, the heartbeats of every node just before it."""
        self.t += PERIOD
        for node in self.nodes:
            node.nmt.on_heartbeat(0x700 + node.id, bytes([5]), self.t - 0.001)
        self.cycle._syncs.append((self.t, 0.0, stalled))
        self.cycle._on_sync_echo(0x80, b"", self.t)

    def answer(self, *, skip=()) -> None:
        """TPDO1 and TPDO2 of every node but ``skip`` (indices), as drives answer SYNC."""
        for j, node in enumerate(self.nodes):
            if j in skip:
                continue
            for (base, _, _), layout, values in zip(TPDO_LAYOUT, TPDO_STRUCTS,
                                                    ((0x1237, 8, 1000), (0, 0))):
                self.network.notify(cob_id(base, node.id), bytearray(layout.pack(*values)),
                                    self.t + 0.0002)


def test_a_drive_that_misses_one_sync_is_silent_at_the_next_sync():
    bus = Bus()
    for _ in range(5):
        bus.sync()
        bus.answer()
    assert bus.cycle.fault is None and bus.cycle.seq == 5
    bus.sync()
    bus.answer(skip={3})                               # SYNC 6: node 4 silent from here on
    assert bus.cycle.fault is None and bus.cycle.seq == 5       # no sample, no verdict yet
    bus.sync()                                         # SYNC 7: SYNC 6 is judged
    assert bus.cycle.fault == ("node 4 (elbow_flexion): no TPDO answered SYNC within 4 ms "
                               "(drive silent)")
    assert bus.cycle.silent == {3}


def test_a_period_the_console_was_stalled_in_is_not_judged():
    bus = Bus()
    bus.sync()
    bus.answer()
    bus.sync()
    bus.answer(skip={0, 1, 2, 3, 4, 5})                 # nobody answered in time ...
    bus.sync(stalled=True)                               # ... but the console was stalled
    assert bus.cycle.fault is None and bus.cycle.unjudged == 1
    bus.answer(skip={5})
    bus.sync()
    assert "node 6 (wrist_flexion): no TPDO answered SYNC" in bus.cycle.fault


def test_tolerated_misses_then_silent():
    bus = Bus(tolerated=2)
    bus.sync()
    bus.answer()
    for expected in (None, None):
        bus.sync()
        bus.answer(skip={1})
        assert bus.cycle.fault is expected
    bus.sync()
    bus.answer(skip={1})
    bus.sync()
    assert bus.cycle.fault.startswith("node 2 (shoulder_flexion): no TPDO answered SYNC 3 times")


def test_a_drive_that_answers_again_starts_its_count_afresh():
    bus = Bus(tolerated=1)
    for skip in ({2}, set(), {2}, set(), {2}):
        bus.sync()
        bus.answer(skip=skip)
    bus.sync()
    assert bus.cycle.fault is None


def test_a_stale_heartbeat_is_lost_at_the_next_sync():
    bus = Bus()
    bus.sync()
    bus.answer()
    bus.nodes[4].nmt.timestamp = bus.t - 0.045           # 45 ms before this SYNC ...
    bus.cycle._syncs.append((bus.t + PERIOD, 0.0, False))
    bus.cycle._on_sync_echo(0x80, b"", bus.t + PERIOD)   # ... 49 ms at the next: fresh
    assert bus.cycle.fault is None
    bus.t += PERIOD
    bus.answer()
    bus.cycle._syncs.append((bus.t + PERIOD, 0.0, False))
    bus.cycle._on_sync_echo(0x80, b"", bus.t + PERIOD)   # 53 ms: lost
    assert bus.cycle.fault == "node 5 (forearm_rotation): heartbeat lost (none within 50 ms)"


def test_the_sample_is_published_only_when_every_drive_answered():
    bus = Bus()
    bus.sync()
    bus.answer(skip={0})
    assert bus.cycle.seq == 0
    bus.answer(skip={1, 2, 3, 4, 5})                    # node 1 late, before the next SYNC
    assert bus.cycle.seq == 1 and bus.cycle.snapshot.q.shape == (6,)


def test_heartbeats_are_judged_in_a_period_the_console_was_stalled_in_too():
    bus = Bus()
    bus.sync()
    bus.answer()
    bus.t += PERIOD
    bus.nodes[2].nmt.timestamp = bus.t - 0.060           # 60 ms old at this SYNC
    bus.cycle._syncs.append((bus.t, 0.0, True))          # and the console was stalled
    bus.cycle._on_sync_echo(0x80, b"", bus.t)
    assert bus.cycle.unjudged == 1                       # the TPDOs are not judged ...
    assert bus.cycle.fault == "node 3 (shoulder_rotation): heartbeat lost (none within 50 ms)"


def test_a_statusword_of_no_cia402_state_is_a_fault_naming_it():
    bus = Bus()
    bus.sync()
    bus.network.notify(cob_id(TPDO_LAYOUT[0][0], bus.nodes[1].id),
                       bytearray(TPDO_STRUCTS[0].pack(0x0001, 8, 1000)), bus.t + 0.0002)
    assert bus.cycle.fault == "node 2 (shoulder_flexion): statusword 0x0001 is no CiA 402 state"
