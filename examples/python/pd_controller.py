"""A linear controller of the kind flight-control textbooks start with, in the loop of a
hil run: proportional-integral on alpha with pitch-rate damping (elevator), the same on
the bank angle with roll-rate damping (aileron), and a yaw damper with sideslip feedback
(rudder). It tracks the scenario's reference as the run hands it over (`m.reference_rad`,
the built-in command filter's output, against which the run measures tracking). No model,
no adaptation: the baseline to put Shin & Kim's law against (README, "Test your own
controller").

    hil run --scenario case1 --controller external &
    python3 examples/python/pd_controller.py out/case1/lockstep [--place]

`--place` runs it where and as the built-in controller would (real time: the chain's
core, its SCHED_FIFO priority, mlockall).
"""
import math
import sys

import hil_client
from hil_client import ALPHA, BETA, P, PHI, Q, R

DEG = 180.0 / math.pi

# Gains, by hand on case1 (README, "Test your own controller"). Signs (docs/wire.md): +
# elevator pitches nose-down, + aileron rolls left, + rudder yaws nose-left.
K_ALPHA, K_Q = 4.0, 2.0  # elevator [deg] per deg of alpha error, per deg/s of pitch rate
K_PHI, K_P = 2.5, 0.6  # aileron per deg of bank error, per deg/s of roll rate
K_BETA, K_R = 3.0, 1.0  # rudder per deg of sideslip, per deg/s of yaw rate
KI_ALPHA, KI_PHI = 8.0, 0.3  # integral: elevator, aileron per deg s of error


def main(run_dir, place=False):
    with hil_client.attach(run_dir, name="pd-controller") as s:
        if place:
            s.place_like_builtin()
        trim = s.trim_control
        integral = [0.0, 0.0]
        dt = s.controller_period_s
        for m in s.measurements():
            if m.is_final:
                break
            y = m.measured
            ref = (m.reference_rad[0] * DEG, m.reference_rad[2] * DEG)
            e_alpha, e_phi = y[ALPHA] * DEG - ref[0], y[PHI] * DEG - ref[1]
            integral = [integral[0] + e_alpha * dt, integral[1] + e_phi * dt]
            elevator = trim[1] + K_ALPHA * e_alpha + KI_ALPHA * integral[0] + K_Q * y[Q] * DEG
            aileron = trim[2] + K_PHI * e_phi + KI_PHI * integral[1] + K_P * y[P] * DEG
            rudder = trim[3] - K_BETA * y[BETA] * DEG + K_R * y[R] * DEG
            s.send(m.frame, s.clip([trim[0], elevator, aileron, rudder]), reference_rad=m.reference_rad)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--place"]
    if len(args) != 1:
        sys.exit(__doc__)
    main(args[0], place="--place" in sys.argv[1:])
