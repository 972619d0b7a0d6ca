#!/usr/bin/env python3
"""A linear controller of the kind flight-control textbooks start with, in the loop of a
hil run: proportional-integral on alpha with pitch-rate damping (elevator), the same on
the bank angle with roll-rate damping (aileron), and a yaw damper with sideslip feedback
(rudder). It flies the scenario's manoeuvre: the alpha and phi commands come from the
run's resolved scenario, smoothed by a first-order filter. No model, no adaptation: the
baseline to put Shin & Kim's law against (README, "Test your own controller").

    hil run --scenario case1 --controller external &
    python3 examples/python/pd_controller.py out/case1/lockstep
"""
import math
import sys
import tomllib

import hil_client
from hil_client import ALPHA, BETA, P, PHI, Q, R

DEG = 180.0 / math.pi

# Gains, by hand on case1 (README, "Test your own controller").
K_ALPHA, K_Q = 4.0, 2.0  # elevator [deg] per deg of alpha error, per deg/s of pitch rate
K_PHI, K_P = 2.5, 0.6  # aileron per deg of bank error, per deg/s of roll rate
K_BETA, K_R = 3.0, 1.0  # rudder per deg of sideslip, per deg/s of yaw rate
KI_ALPHA, KI_PHI = 8.0, 0.3  # integral: elevator, aileron per deg s of error
TAU_S = 0.5  # first-order smoothing of the commanded steps


def step_value(steps, t, trim_deg):
    """The scenario's commanded value at time t (a list of {at_s, deg | trim})."""
    v = trim_deg
    for s in steps:
        if s["at_s"] <= t:
            v = trim_deg if s.get("trim") else s["deg"]
    return v


def main(run_dir):
    with hil_client.attach(run_dir, name="pd-controller") as s:
        with open(s.scenario_path, "rb") as f:
            manoeuvre = tomllib.load(f).get("manoeuvre", {})
        trim = s.trim_control
        alpha_trim = s.trim_state[ALPHA] * DEG
        ref = [alpha_trim, 0.0]
        a_t = s.controller_period_s / TAU_S
        integral = [0.0, 0.0]
        dt = s.controller_period_s
        for m in s.measurements():
            if m.is_final:
                break
            t = m.sim_time_s
            y = m.measured
            targets = (
                step_value(manoeuvre.get("alpha", []), t, alpha_trim),
                step_value(manoeuvre.get("phi", []), t, 0.0),
            )
            ref = [r + a_t * (c - r) for r, c in zip(ref, targets)]
            e_alpha, e_phi = y[ALPHA] * DEG - ref[0], y[PHI] * DEG - ref[1]
            integral = [integral[0] + e_alpha * dt, integral[1] + e_phi * dt]
            elevator = trim[1] + K_ALPHA * e_alpha + KI_ALPHA * integral[0] + K_Q * y[Q] * DEG
            aileron = trim[2] + K_PHI * e_phi + KI_PHI * integral[1] + K_P * y[P] * DEG
            rudder = trim[3] - K_BETA * y[BETA] * DEG + K_R * y[R] * DEG
            clip = lambda v, lim: max(-lim, min(lim, v))
            s.send(
                m.frame,
                [trim[0], clip(elevator, 25.0), clip(aileron, 21.5), clip(rudder, 30.0)],
                reference_rad=(ref[0] / DEG, 0.0, ref[1] / DEG),
            )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
