#!/usr/bin/env python3
"""Check an FMU of `hil fmu export` with fmpy (a tool not written here): its model
description validates, and simulated with the commands of a `hil sim` run of the same
scenario as inputs, its states equal that run's at every communication point.

    python3 scripts/check_fmu.py F16.fmu SIM_RUN_DIR [--tol 1e-9] [--set NAME=VALUE ...]
    python3 scripts/check_fmu.py F16.fmu --refusals

`--set` gives parameters of the FMU (flight.xcg=0.3): compare with a `hil sim` run with
the same `--set`. Prints one JSON object: validation problems, points compared, the
largest relative difference and where. Exit 0 when there are no problems and every state
is within --tol (relative, of max(|value|, 1)); 1 otherwise.

`--refusals` drives the FMU through fmpy's FMI 2.0 wrapper with a bad parameter, a
parameter after initialization, a step that is not whole base periods and a NaN input,
and prints what each call returned and logged (JSON); exit 0 when each was refused with
fmi2Error and a message naming what was wrong, and the instance still steps afterwards.
"""
import argparse
from ctypes import byref
import csv
import json
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

STATES = ["vt_ft_s", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad", "p_rad_s",
          "q_rad_s", "r_rad_s", "north_ft", "east_ft", "altitude_ft", "power_pct"]
INPUTS = ["throttle", "elevator_cmd_deg", "aileron_cmd_deg", "rudder_cmd_deg"]
CSV_INPUTS = ["throttle_cmd", "elevator_cmd_deg", "aileron_cmd_deg", "rudder_cmd_deg"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("fmu")
    ap.add_argument("run", nargs="?")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--refusals", action="store_true")
    a = ap.parse_args()
    if a.refusals:
        sys.exit(refusals(a.fmu))
    if a.run is None:
        ap.error("a hil sim run directory is needed (or --refusals)")
    start = {}
    for s in a.set:
        name, _, value = s.partition("=")
        start[name] = float(value)
    problems = validate_fmu(a.fmu)
    md = read_model_description(a.fmu)
    dt = md.defaultExperiment.stepSize
    dt = float(dt)
    with open(f"{a.run}/trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    n = len(rows)
    inputs = np.array(
        [tuple([k * dt] + [float(r[c]) for c in CSV_INPUTS]) for k, r in enumerate(rows)],
        dtype=[("time", np.float64)] + [(name, np.float64) for name in INPUTS],
    )
    try:
        result = simulate_fmu(
            a.fmu, start_time=0.0, stop_time=(n - 1) * dt, step_size=dt, output_interval=dt,
            input=inputs, output=STATES, start_values=start,
        )
    except Exception as e:  # the FMU refused a call: it names why in its log (above)
        print(json.dumps({"problems": [str(p) for p in problems], "frames": n,
                          "error": str(e), "ok": False}, indent=1))
        sys.exit(1)
    worst = (0.0, None, None)
    compared = 0
    for k in range(min(n, len(result))):
        for s in STATES:
            want, got = float(rows[k][s]), float(result[s][k])
            rel = abs(got - want) / max(abs(want), 1.0)
            compared += 1
            if not rel <= worst[0]:
                worst = (rel, k, s)
    ok = not problems and len(result) >= n and worst[0] <= a.tol
    print(json.dumps({
        "problems": [str(p) for p in problems],
        "frames": n,
        "points": len(result),
        "compared": compared,
        "max_rel": worst[0],
        "at_frame": worst[1],
        "state": worst[2],
        "ok": ok,
    }, indent=1))
    sys.exit(0 if ok else 1)


def refusals(path):
    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    dt = float(md.defaultExperiment.stepSize)
    logged = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="f16")
    # fmpy's instantiate takes the logger through its callbacks.
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
        fmi2CallbackFreeMemoryTYPE, calloc, free

    def log(env, name, status, category, message):
        logged.append(message.decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(log)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    from fmpy.logging import addLoggerProxy
    addLoggerProxy(byref(cb))  # as fmpy's own callbacks: the proxy formats variadic messages
    fmu.instantiate(callbacks=cb)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    cases = []

    def attempt(what, f, must_name):
        del logged[:]
        try:
            f()
            cases.append({"call": what, "refused": False, "logged": list(logged)})
        except FMICallException as e:
            text = " | ".join(logged)
            cases.append({"call": what, "refused": e.status == 3, "status": e.status,
                          "logged": list(logged), "names_it": all(m in text for m in must_name)})

    attempt("xcg = 1.5", lambda: fmu.setReal([vr["flight.xcg"]], [1.5]), ["flight.xcg", "1.5", "[0, 1]"])
    attempt("vt = -10", lambda: fmu.setReal([vr["flight.vt_ft_s"]], [-10.0]), ["flight.vt_ft_s"])
    fmu.exitInitializationMode()
    attempt("xcg after initialization", lambda: fmu.setReal([vr["flight.xcg"]], [0.3]),
            ["flight.xcg", "fixed parameter"])
    attempt("step of 1.5 periods", lambda: fmu.doStep(0.0, 1.5 * dt), ["whole number", str(dt)])
    attempt("NaN elevator", lambda: fmu.setReal([vr["elevator_cmd_deg"]], [float("nan")]),
            ["elevator_cmd_deg", "finite"])
    # Still usable: a good step goes through and the state moves on.
    fmu.doStep(0.0, dt)
    vt = fmu.getReal([vr["vt_ft_s"]])[0]
    fmu.terminate()
    fmu.freeInstance()
    ok = all(c.get("refused") and c.get("names_it") for c in cases) and vt > 0
    print(json.dumps({"cases": cases, "vt_after_ft_s": vt, "ok": ok}, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    main()
