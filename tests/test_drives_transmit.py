"""The transmit path fails safe: one frame the bus refuses latches "CAN transmit failed" within
two periods and a quick stop reaches every drive; ``disable`` and ``reset_fault`` send their
controlwords whether or not the cycle runs; no echo of the SYNC is a fault; a bus that does not
echo is refused at start-up; and with a 10-frame transmit queue and injected errors the cycle
goes on over 10⁵ periods."""

import time
import uuid

import canopen
import numpy as np
import pytest

from app.control.driver import DriverFault
from app.drives import cia402
from app.drives.bus import socketcan_problems
from app.drives.cycle import BusCycle
from app.drives.site import load_site
from app.drives.wire import WireBus
from app.kinematics import load_robot
from tests.drives_rig import in_fresh_process, rig, wait_until

QUICK_STOP = cia402.Command.QUICK_STOP


def _controlwords_since(bus, node_id, t0):
    return [int.from_bytes(d, "little") for t, d in bus.of(0x300 + node_id) if t >= t0]


@in_fresh_process
def test_one_send_error_latches_transmit_failed_within_8_ms_and_quick_stops_every_drive():
    took = []
    for _ in range(5):
        with rig("exo6", capture=True) as (robot, driver, drives, bus):
            driver.enable()
            t0 = time.time()
            driver.network.bus.fail_sends(1)              # the next frame: ENETDOWN
            took.append(wait_until(lambda: driver.read().fault is not None, timeout_s=0.5))
            assert driver.read().fault.startswith("CAN transmit failed on ")
            assert "injected bus error" in driver.read().fault
            wait_until(lambda: all(QUICK_STOP in _controlwords_since(bus, j.node_id, t0)
                                   for j in driver.site.joints))
            wait_until(lambda: all(d.state is cia402.State.SWITCH_ON_DISABLED for d in drives))
            assert driver._cycle.running                  # the SYNC thread lives on
            seq = driver.read().seq
            wait_until(lambda: driver.read().seq > seq + 5)
    assert max(took) <= 0.008, [f"{t * 1e3:.1f} ms" for t in took]


@in_fresh_process
def test_disable_and_reset_fault_send_their_controlwords_when_the_cycle_is_not_running():
    with rig("exo6", capture=True) as (robot, driver, drives, bus):
        driver.enable()
        driver._cycle.stop()                              # the SYNC thread is gone
        t0 = time.time()
        driver.disable()
        wait_until(lambda: all(QUICK_STOP in _controlwords_since(bus, j.node_id, t0)
                               for j in driver.site.joints if j.brake))
        # Without the console's heartbeat the drives fault by themselves (0x1016) ...
        wait_until(lambda: all(d.state is cia402.State.FAULT for d in drives), timeout_s=0.5)
        wait_until(lambda: driver.read().fault is not None)
        t1 = time.time()
        driver.reset_fault()                              # ... and the reset still goes out
        for j in driver.site.joints:
            words = _controlwords_since(bus, j.node_id, t1)
            assert words[-2:] == [0x0000, 0x0080], (j.joint, words)
        wait_until(lambda: all(d.state is cia402.State.SWITCH_ON_DISABLED for d in drives))
        assert "the fault reset did not clear it" in driver.read().fault   # no samples: kept


@in_fresh_process
def test_no_echo_of_the_sync_within_its_timeout_is_a_fault():
    with rig("exo6") as (robot, driver, drives, _):
        driver.enable()
        lost = time.perf_counter()
        driver.network.bus.receive_own_messages = False   # frames accepted, none comes back
        wait_until(lambda: driver.read().fault is not None, timeout_s=0.5)
        took = time.perf_counter() - lost
        assert "no echo of the console's SYNC for" in driver.read().fault
        # The first SYNC not echoed goes out up to a period after the loss, the timeout, the
        # next SYNC sees it (one period), one period of margin (the poll, the latch).
        bound_s = driver.site.sync_echo_timeout_ms * 1e-3 + 3 * driver.period_s
        assert took <= bound_s, f"{took * 1e3:.1f} ms"
        wait_until(lambda: all(d.state is cia402.State.SWITCH_ON_DISABLED
                               for d in drives if d.brake))


@in_fresh_process
def test_a_bus_that_does_not_echo_is_refused_at_start_up():
    with rig("exo6") as (robot, driver, drives, _):
        driver.network.bus.receive_own_messages = False
        with pytest.raises(DriverFault, match="must echo transmitted frames"):
            driver.enable()


def test_a_socketcan_interface_without_echo_or_with_a_short_queue_is_named(tmp_path):
    (tmp_path / "can0").mkdir()
    (tmp_path / "can0" / "flags").write_text("0x80\n")              # IFF_NOARP, no IFF_ECHO
    (tmp_path / "can0" / "tx_queue_len").write_text("10\n")
    problems = socketcan_problems("can0", 10, sysfs=str(tmp_path))
    assert any("does not echo" in p for p in problems)
    assert any("txqueuelen is 10; at least 20" in p for p in problems)
    (tmp_path / "can0" / "flags").write_text("0x40080\n")
    (tmp_path / "can0" / "tx_queue_len").write_text("128\n")
    assert socketcan_problems("can0", 10, sysfs=str(tmp_path)) == []


def test_the_cycle_keeps_running_over_100000_periods_with_a_10_frame_queue_and_injected_faults():
    """The SYNC thread's period, 10⁵ times on a wire whose clock the test drives: a 10-frame
    transmit queue, a refused frame every 997 periods, a quick stop of every drive on top of a
    period's frames every 5000, and a stall (the clock stands still for 3 periods) every 7919.
    Every period still sends its SYNC unless the queue refused that very frame."""
    robot = load_robot("exo6")
    site = load_site(robot)
    clock = [0.0]
    bus = WireBus(f"test-drives-{uuid.uuid4().hex}", tx_queue_frames=10,
                  clock=lambda: clock[0])
    network = canopen.Network(bus)
    nodes = [network.add_node(j.node_id, str(site.eds_path)) for j in site.joints]
    cycle = BusCycle(network, nodes, site)
    cycle.hold(np.zeros(len(nodes), dtype=np.int64))
    period, periods = site.period_s, 100_000
    stalled_until = -1
    for k in range(periods):
        if k % 997 == 0:
            bus.fail_sends(1)
        if k % 5000 == 0:
            cycle.quick_stop_all()
        if k % 7919 == 0:
            stalled_until = k + 3
        if k >= stalled_until:
            clock[0] += period
        cycle.period(clock[0], now=clock[0])
    assert cycle.cycles == periods
    assert cycle.fault.startswith("CAN transmit failed on ")
    assert bus.refused >= periods // 997
    assert cycle.transmit_errors == bus.refused
    assert any("transmit queue full" in m for _, m in cycle.history)     # the stalls did it
    assert not cycle.quick_stop_pending               # every quick stop went out in the end
    frames_per_period = len(nodes) + 1                # RPDO1s and SYNC (and the heartbeats)
    assert bus.sent >= periods * frames_per_period - bus.refused
    network.disconnect()
