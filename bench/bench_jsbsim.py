"""Generating 10 minutes of 737 flight at 100 Hz from the JSBSim ``cruise`` scenario (issue 3).

Target: under 10 s of wall time, a simulated-to-wall-time ratio above 60. The flight runs
closed-loop at JSBSim's 120 Hz with the scenario autopilot at every step, uncached; best of
three. Baseline, in the same process: bare JSBSim, the same 737 trimmed the same way and
stepped the same 72,000 times with no autopilot and no recording, so the ratio shows what the
scenario machinery costs on top of the flight model itself.

Run: ``.venv/bin/python -m bench jsbsim``.
"""
from __future__ import annotations

import tempfile

from .common import machine, timed

DURATION_S = 600.0
RATE_HZ = 100.0
TARGET_S = 10.0


def bare_jsbsim(steps: int, sim_rate_hz: float) -> None:
    """The flight model alone: trimmed 737 at FL350, ``steps`` calls of run()."""
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0
    with tempfile.TemporaryDirectory() as tmp:
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_output_path(tmp)
        fdm.disable_output()
        fdm.load_model("737")
        fdm.disable_input()
        fdm.set_dt(1.0 / sim_rate_hz)
        fdm["ic/h-sl-ft"] = 35000.0
        fdm["ic/vc-kts"] = 265.0
        fdm["gear/gear-cmd-norm"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.do_trim(1)
        run = fdm.run
        for _ in range(steps):
            run()
        del fdm


def main() -> dict:
    """Run the benchmark, print its figures, and return them."""
    from washout.scenarios import load_scenario
    from washout.scenarios.jsbsim import fly

    spec = load_scenario("cruise")
    steps = int(round(DURATION_S * spec.sim_rate_hz))
    best, flight = timed(fly, spec, rate_hz=RATE_HZ, duration=DURATION_S, repeat=3)
    base, _ = timed(bare_jsbsim, steps, spec.sim_rate_hz, repeat=3)
    result = {
        "samples": flight.trace.n, "sim_s": DURATION_S, "wall_s": best,
        "sim_to_wall": DURATION_S / best, "us_per_step": best / steps * 1e6,
        "bare_jsbsim_s": base, "overhead": best / base, "target_s": TARGET_S,
        "met": best < TARGET_S, "machine": machine(),
    }
    print(f"   {machine()}")
    print(f"   scenario 'cruise' (737), {DURATION_S / 60:g} min at {RATE_HZ:g} Hz "
          f"({flight.trace.n} samples, {steps} JSBSim steps at {spec.sim_rate_hz:g} Hz)")
    print(f"   closed-loop flight + trace: {best:.2f} s best of 3, simulated/wall "
          f"{DURATION_S / best:.0f}x, {result['us_per_step']:.1f} us per step "
          f"(target < {TARGET_S:g} s: {'met' if result['met'] else 'MISSED'})")
    print(f"   baseline, bare JSBSim run() x {steps}: {base:.2f} s; the scenario machinery "
          f"costs {best / base:.1f}x the flight model alone")
    return result
