#!/usr/bin/env python3
"""Replay the commands of an earlier run: send, on each controller frame, the command that
run wrote to its trajectory.csv. Against the same scenario in lockstep it reproduces that
run's trajectory digest bit for bit (the numbers in trajectory.csv round-trip exactly),
which is how the external-controller slot is checked to apply a command exactly as the
built-in controller does.

    hil run --scenario case1 --out runA                      # the built-in law
    hil run --scenario case1 --controller external --out runB &
    python3 examples/python/replay.py runB runA/trajectory.csv
"""
import csv
import sys

import hil_client


def main(run_dir, trajectory):
    with open(trajectory) as f:
        rows = {
            int(r["frame"]): [float(r[k]) for k in ("throttle_cmd", "elevator_cmd_deg", "aileron_cmd_deg", "rudder_cmd_deg")]
            for r in csv.DictReader(f)
        }
    with hil_client.attach(run_dir, name="replay") as s:
        for m in s.measurements():
            if m.is_final:
                break
            s.send(m.frame, rows[m.frame])


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
