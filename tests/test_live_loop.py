"""washout live end to end over loopback UDP: JSBSim (its own FLIGHTGEAR output) -> washout
live -> the robot emulator; faults; the udp and null sinks; the last limit check.

Every loop here is bounded in count and time (durations, timeouts, emulator run limits).
"""
from __future__ import annotations

import json
import math
import os
import signal
import socket
import struct
import threading
import time

import numpy as np
import pytest

from live_helpers import JSBSimSender, check_targets, free_port, make_fdm, wait_for
from washout.cli import main
from washout.live import LiveFault, LiveOptions, open_session
from washout.live.emulator import RobotEmulator
from washout.live.sinks import CommandGuard, LimitViolation
from washout.platform import get_platform

PLAT = get_platform("irb7600")
NEUTRAL = PLAT.neutral_actuators
LIM = PLAT.limits
MAXDEV = float(np.degrees(LIM.vel).max() * 1.05)  # the emulator also rejects any faster target


class quiet_signal:
    """A no-op handler for ``sig`` around a block, so a signal the test sends after the command
    has already returned (and restored its own handlers) cannot stop the test process."""

    def __init__(self, sig):
        self.sig = sig

    def __enter__(self):
        self.prev = signal.signal(self.sig, lambda *a: None)
        return self

    def __exit__(self, *exc):
        signal.signal(self.sig, self.prev)
        return False


def _fg_packet(acc=(0.0, 0.0, -32.17), rates=(0.0, 0.0, 0.0), cur_time=1234567890, size=408):
    b = bytearray(size)
    struct.pack_into(">II", b, 0, 24, 0)
    struct.pack_into(">3f", b, 56, *rates)
    struct.pack_into(">3f", b, 100, *acc)
    struct.pack_into(">I", b, 356, cur_time)
    return bytes(b)


def _garbage(port: int, at: float, done: threading.Event) -> None:
    """Garbage into the FlightGear port during the flight: each kind of bad packet once."""
    time.sleep(at)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plausible = _fg_packet(cur_time=1234567890)  # accepted once (a level-flight sample) ...
    for p in (b"\x00" * 100, _fg_packet()[:407], _fg_packet(size=552),       # size
              struct.pack(">I", 26) + bytes(404),                            # size/version
              _fg_packet(acc=(math.nan, 0.0, -32.2)),                        # NaN
              _fg_packet(acc=(0.0, 0.0, -5000.0)),                           # out of range
              _fg_packet(rates=(0.0, 40.0, 0.0)),                            # out of range
              _fg_packet(cur_time=1234567000),                               # time backwards
              plausible, plausible):                                         # ... then a duplicate
        s.sendto(p, ("127.0.0.1", port))
        time.sleep(0.003)
    s.close()
    done.set()


def test_jsbsim_flightgear_to_emulator(tmp_path, capsys):
    """Engage from a non-neutral robot pose without a jump, fly JSBSim's own FLIGHTGEAR
    packets, reject garbage, fade and park when JSBSim pauses, resume, park after it stops,
    end on SIGTERM with status 0; every target within the limits; the record reads back."""
    fg_port, egm_port = free_port(), free_port()
    start = NEUTRAL + np.array([0.15, -0.08, 0.10, 0.25, 0.15, -0.20])
    emu = RobotEmulator(PLAT, f"127.0.0.1:{egm_port}", start_rad=start, comm_timeout_s=5.0,
                        max_speed_deviation_degps=MAXDEV, duration_s=120.0)
    fdm = make_fdm(tmp_path, fg_port)
    sender = JSBSimSender(fdm, max_s=120.0)
    gdone = threading.Event()
    script_error = []

    def at_neutral(n=25):
        t = emu.log.targets[-n:]
        return len(t) == n and np.abs(np.array([x[2:] for x in t]) - np.degrees(NEUTRAL)).max() < 1e-5

    def moving():
        t = emu.log.targets[-1:]
        return bool(t) and np.abs(np.array(t[0][2:]) - np.degrees(NEUTRAL)).max() > 1e-3

    def script():
        """Drive the flight from what the robot is told: engaged -> fly (garbage) -> pause ->
        parked -> resume -> flying -> stop -> parked -> SIGTERM."""
        try:
            wait_for(lambda: len(emu.log.targets) > 0, 60, "the first target")  # start-up: imports, kernels
            sender.sending.set()                   # a flight already under way
            wait_for(lambda: at_neutral(1), 15, "engaged at neutral")
            wait_for(moving, 10, "cueing")
            time.sleep(0.8)
            _garbage(fg_port, 0.0, gdone)
            time.sleep(0.5)
            sender.sending.clear()                 # JSBSim pauses: no packets
            wait_for(at_neutral, 15, "parked after the pause")
            sender.sending.set()                   # and comes back
            wait_for(moving, 10, "cueing again")
            time.sleep(1.0)
            sender.stop_flag.set()                 # JSBSim stops
            wait_for(at_neutral, 15, "parked after the source stopped")
            time.sleep(0.3)
        except AssertionError as exc:
            script_error.append(str(exc))
        os.kill(os.getpid(), signal.SIGTERM)

    stopper = threading.Thread(target=script, daemon=True)
    rec = tmp_path / "rec"
    emu.start()
    sender.start()
    stopper.start()
    with quiet_signal(signal.SIGTERM):
        rc = main(["live", "--source", f"flightgear:127.0.0.1:{fg_port}", "--sink",
                   f"egm:127.0.0.1:{egm_port}", "--record", str(rec), "--fade-s", "0.5",
                   "--robot-timeout", "5", "--robot-wait", "60", "--duration", "90", "--quiet"])
        stopper.join(20)
    emu.stop()
    log = emu.join(5)
    sender.stop_flag.set()
    stopper.join(5)
    assert not script_error, script_error
    assert rc == 0, capsys.readouterr().err
    summary = json.loads((rec / "summary.json").read_text())
    assert summary["stop_reason"] == "SIGTERM" and summary["fault"] is None
    states = [s["state"] for s in summary["transitions"]]
    # engage -> run -> (pause) fade/park -> run again -> (stop) park
    assert states[:2] == ["waiting", "running"]
    assert states.count("running") >= 2 and states[-1] == "parked"
    assert "fading" in states and "parking" in states
    rej = summary["packets"]["rejected"]
    for reason in ("size", "nonfinite", "range", "duplicate", "time_backwards"):
        assert rej[reason] >= 1, (reason, rej)
    assert rej["nonfinite"] == 1 and rej["range"] == 2 and rej["time_backwards"] == 1
    assert summary["packets"]["accepted"] > 100
    T = check_targets(log, 0.004, start)
    # parked at neutral at the end
    np.testing.assert_allclose(T[-1], NEUTRAL, atol=1e-6)
    # the record: every cycle, readable as a trace by the offline tools
    from washout.trace import read_csv

    tr = read_csv(rec / "cycles.csv")
    assert tr.n == summary["cycles"] == summary["record"]["rows"]
    assert "q1_rad" in tr.extra and "fb_q6_rad" in tr.extra and "answer_us" in tr.extra
    manifest = json.loads((rec / "manifest.json").read_text())
    assert manifest["status"] == "complete" and "cycles.csv" in manifest["files"]
    # the engage ran before any cueing: the commanded cabin pose is zero until running
    state = tr.extra["state"]
    first_run = int(np.argmax(state == 2))
    assert first_run > 10 and np.all(tr.extra["cmd_x_m"][:first_run] == 0.0)


def _trace_csv(tmp_path, seconds=6.0, rate=100.0):
    from washout.trace import Trace

    t = np.arange(int(seconds * rate)) / rate
    f = np.column_stack([1.5 * np.sin(0.8 * t), 0.8 * np.sin(1.3 * t), -9.81 + 0.5 * np.sin(t)])
    w = np.column_stack([0.1 * np.sin(0.7 * t), 0.05 * np.cos(0.9 * t), 0.02 * np.sin(0.3 * t)])
    path = tmp_path / "flight.csv"
    Trace(t, f, w, name="flight").to_csv(path)
    return path


def test_sigint_while_running_parks_then_exits_0(tmp_path, capsys):
    """jsbsim:SCENARIO flown in process; SIGINT in the middle of the flight: fade, park at
    neutral within the limits, exit 0."""
    egm_port = free_port()
    emu = RobotEmulator(PLAT, f"127.0.0.1:{egm_port}", comm_timeout_s=5.0,
                        max_speed_deviation_degps=MAXDEV, duration_s=90.0)
    def interrupt():
        """SIGINT once the robot has been moving (cueing) for a second."""
        try:
            wait_for(lambda: bool(emu.log.targets) and np.abs(np.radians(emu.log.targets[-1][2:])
                                                               - NEUTRAL).max() > 1e-3, 60, "cueing")
            time.sleep(1.0)
        finally:
            os.kill(os.getpid(), signal.SIGINT)

    emu.start()
    rec = tmp_path / "rec"
    with quiet_signal(signal.SIGINT):
        timer = threading.Thread(target=interrupt, daemon=True)
        timer.start()
        rc = main(["live", "--source", "jsbsim:turn", "--sink", f"egm:127.0.0.1:{egm_port}",
                   "--record", str(rec), "--fade-s", "0.4", "--robot-timeout", "5", "--robot-wait", "60",
                   "--duration", "60"])
        timer.join(60)
    emu.stop()
    log = emu.join(5)
    err = capsys.readouterr().err
    assert rc == 0, err
    summary = json.loads((rec / "summary.json").read_text())
    assert summary["stop_reason"] == "SIGINT"
    states = [s["state"] for s in summary["transitions"]]
    assert states[-3:] == ["fading", "parking", "parked"], states
    T = check_targets(log, 0.004, NEUTRAL)
    np.testing.assert_allclose(T[-1], NEUTRAL, atol=1e-6)
    # it did move while running
    assert np.abs(T - NEUTRAL).max() > 1e-3
    assert "running" in err  # plain log lines when not on a terminal


@pytest.mark.parametrize("fault,expect", [
    ({"motors_off_at": 1.5}, "motors off"),
    ({"mci_stop_at": 1.5}, "MCI"),
    ({"silent_at": 1.5, "utilization_over_at": 1.0}, "stopped talking"),
])
def test_robot_faults_stop_commanding(tmp_path, fault, expect):
    egm_port = free_port()
    emu = RobotEmulator(PLAT, f"127.0.0.1:{egm_port}", comm_timeout_s=5.0, duration_s=20.0,
                        inject=fault)
    logs = []
    ses = open_session(f"replay:{_trace_csv(tmp_path)}", f"egm:127.0.0.1:{egm_port}",
                       options=LiveOptions(duration_s=10.0, robot_timeout_s=0.3, robot_wait_s=10.0),
                       log=logs.append)
    emu.start()
    with pytest.raises(LiveFault, match=expect):
        ses.run()
    t_end = time.perf_counter()
    # a datagram the session sent before it saw the fault may still be in the socket buffers:
    # let it land, then nothing more may arrive (the session stopped commanding)
    time.sleep(0.2)
    n_targets = len(emu.log.targets)
    time.sleep(0.3)
    emu.stop()
    log = emu.join(5)
    assert len(log.targets) == n_targets  # nothing sent after the fault
    assert ses.loop.fault and expect.split()[0] in ses.loop.fault
    check_targets(log, 0.004)
    if "utilization_over_at" in fault:
        assert ses.loop.util_over > 0 and any("utilisation" in m for m in logs)
    assert t_end  # bounded by the timeouts above


def test_robot_fault_from_the_command_line_exit_3(tmp_path, capsys):
    egm_port = free_port()
    emu = RobotEmulator(PLAT, f"127.0.0.1:{egm_port}", duration_s=20.0, inject={"motors_off_at": 1.0})
    emu.start()
    rc = main(["live", "--source", f"replay:{_trace_csv(tmp_path)}", "--sink",
               f"egm:127.0.0.1:{egm_port}", "--duration", "10", "--quiet"])
    emu.stop()
    emu.join(5)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3
    assert [ln for ln in err if ln.startswith("washout:")] == [
        "washout: fault: robot reports motors off: stopped commanding"]


def test_udp_sink_hexapod_and_null_sink(tmp_path):
    from washout.live.sinks.udp import SIZE, decode

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.2)
    port = rx.getsockname()[1]
    raw = []
    done = threading.Event()

    def receive():  # drain while the loop sends (a socket buffer holds only a few hundred)
        deadline = time.monotonic() + 120.0  # bounded in time, whatever the park takes
        while time.monotonic() < deadline:
            try:
                raw.append(rx.recv(4096))
            except TimeoutError:
                if done.is_set():
                    return

    reader = threading.Thread(target=receive, daemon=True)
    reader.start()
    ses = open_session(f"replay:{_trace_csv(tmp_path, seconds=1.0)}", f"udp:127.0.0.1:{port}",
                       platform="hexapod", rate_hz=200.0,
                       options=LiveOptions(duration_s=1.5, fade_s=0.2))
    summary = ses.run()
    done.set()
    reader.join(5)
    rx.close()
    assert all(len(d) == SIZE for d in raw)
    got = [decode(d) for d in raw]
    assert summary["final_state"] in ("parked", "waiting")
    assert len(got) == summary["sent"] == summary["cycles"]
    assert [g["seq"] for g in got] == list(range(1, len(got) + 1))
    assert all(g["flags"] & 1 for g in got)  # leg lengths in m
    hexa = get_platform("hexapod")
    L = np.array([g["actuators"] for g in got])
    assert np.all(L >= hexa.limits.lower_safe - 1e-9) and np.all(L <= hexa.limits.upper_safe + 1e-9)
    V = np.diff(L, axis=0) * 200.0
    assert np.all(np.abs(V) <= hexa.limits.vel * (1 + 1e-6) + 1e-12)
    np.testing.assert_allclose(L[-1], hexa.neutral_actuators, atol=1e-6)
    assert {g["state"] for g in got} >= {2, 4}
    # null: a dry run at the asked rate
    ses = open_session(f"replay:{_trace_csv(tmp_path, seconds=0.5)}", "null", rate_hz=100.0,
                       options=LiveOptions(duration_s=0.8, fade_s=0.1))
    s = ses.run()
    assert s["sink"].startswith("null") and s["cycles"] >= 60
    # the asked rate, whatever the park took: N cycles span N - 1 periods (61 cycles in 0.604 s
    # is 99.4 Hz, not 101)
    assert 70.0 <= (s["cycles"] - 1) / s["duration_s"] <= 101.0


def test_command_guard_refuses_limit_breaking_commands():
    dt = 0.004
    u = LIM.acc * dt * dt
    g = CommandGuard(LIM, dt, NEUTRAL)
    q = NEUTRAL.copy()
    g.check(q)
    q2 = q + 0.9 * u
    g.check(q2)  # within every limit
    with pytest.raises(LimitViolation, match="q1_rad: acceleration"):
        g.check(q2 + np.array([3.0 * u[0], 0, 0, 0, 0, 0]))
    g.reset(NEUTRAL)
    with pytest.raises(LimitViolation, match="q5_rad: speed"):
        g.check(NEUTRAL + np.array([0, 0, 0, 0, LIM.vel[4] * dt * 1.5, 0]))
    g.reset(LIM.upper_safe)
    with pytest.raises(LimitViolation, match="q2_rad = .* outside"):
        g.check(LIM.upper_safe + np.array([0, 1e-6, 0, 0, 0, 0]))


def test_emulator_supervision_and_motion():
    """The emulator follows targets within its limits and lag, and stops the session on a
    target beyond a joint limit or a jump above the max speed deviation."""
    from washout.live.egm_wire import EgmCodec, model_to_abb_deg

    codec = EgmCodec()
    for bad, why in ((lambda q: q + np.array([0, 0, 0, 0, 0, 10.0]), "joint limit"),
                     (lambda q: q + np.array([0.05, 0, 0, 0, 0, 0]), "max speed deviation")):
        sensor = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sensor.bind(("127.0.0.1", 0))
        sensor.settimeout(1.0)
        emu = RobotEmulator(PLAT, f"127.0.0.1:{sensor.getsockname()[1]}", duration_s=5.0,
                            max_speed_deviation_degps=100.0).start()
        q = NEUTRAL.copy()
        mci = []
        for k in range(120):
            data, addr = sensor.recvfrom(4096)
            r = codec.decode_robot(data)
            mci.append(r.mci)
            if r.mci != 3:
                break
            target = q + np.array([0.3, 0, 0, 0, 0, 0]) * min(k, 50) / 50 * 0.004 * 10 if k < 100 else bad(q)
            sensor.sendto(codec.encode_sensor(k + 1, r.tm_ms, model_to_abb_deg(target)), addr)
        emu.stop()
        log = emu.join(5)
        sensor.close()
        assert mci[-1] == 2 and log.violation and why in log.stop_reason
        fb = log.feedback_rad()
        v = np.diff(fb, axis=0) / 0.004
        assert np.all(np.abs(v) <= LIM.vel * (1 + 1e-9))
        a = np.diff(v, axis=0) / 0.004
        assert np.all(np.abs(a) <= LIM.acc * (1 + 1e-6) + 1e-9)


def test_input_hold_and_bounded_extrapolation():
    from washout.live.loop import LiveLoop
    from washout.live.sinks.udp import NullSink
    from washout.live.sources.base import Source
    from washout.pipeline import Pipeline

    src = Source()
    loop = LiveLoop(Pipeline(0.004, "classical", platform=PLAT), src, NullSink(0.004),
                    LiveOptions(max_extrapolation_s=0.01))
    src.offer(0.0, 10.0, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0))
    assert loop._input(10.5) == (0.0, 0.0, -9.81, 0.0, 0.0, 0.0)  # one sample: held
    src.offer(0.02, 10.02, (1.0, 0.0, -9.81), (0.1, 0.0, 0.0))
    x = loop._input(10.025)  # 5 ms after the sample: extrapolated along the last slope
    assert x[0] == pytest.approx(1.25) and x[3] == pytest.approx(0.125)
    x = loop._input(11.0)  # long after: extrapolation capped at 10 ms
    assert x[0] == pytest.approx(1.5)
    assert not loop._fresh(11.0) and loop._fresh(10.1)


def test_configuration_mistakes_exit_2(tmp_path, capsys):
    cases = [["--source", "bogus:1"], ["--source", "jsbsim:cruise", "--sink", "egm:127.0.0.1:1",
                                       "--platform", "hexapod"],
             ["--source", "jsbsim:cruise", "--sink", "egm:127.0.0.1:1", "--cycle-ms", "5"],
             ["--source", "jsbsim:cruise", "--sink", "tcp:1"],
             ["--source", f"replay:{tmp_path / 'none.csv'}"],
             ["--source", "jsbsim:cruise", "--silence-ms", "-1"],
             ["--source", "jsbsim:cruise", "--ramp-in-degps", "-1"]]
    for args in cases:
        rc = main(["live", *args])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and err[0].startswith("washout: error:"), (args, err)


@pytest.mark.parametrize("cue", ["classical", "optimal"])
def test_live_runs_the_platform_design_without_params(tmp_path, cue):
    """`washout live --platform NAME` without --params drives the design sized for that platform,
    as `washout run --platform NAME` does, not the placeholder-sized defaults; the log names it."""
    from washout.cueing import make_cueing
    from washout.cueing.platform_design import platform_params

    said = []
    ses = open_session(f"replay:{_trace_csv(tmp_path, seconds=0.5)}", "null", cueing=cue, platform="hexapod",
                       log=said.append)
    design = platform_params(cue, get_platform("hexapod"))
    assert any(str(design) in line for line in said), said
    sized = make_cueing(cue, 0.004, design).params()
    assert ses.loop.pipe.cueing.params() == sized
    assert sized != make_cueing(cue, 0.004).params()  # not the placeholder-sized defaults
    # --params still wins
    mine = open_session(f"replay:{_trace_csv(tmp_path, seconds=0.5)}", "null", cueing=cue, platform="hexapod",
                        params=str(design))
    assert mine.loop.pipe.cueing.params() == sized
