#!/usr/bin/env python3
"""The README's sampling-time table: case1 and sensor_noise flown at controller periods T of
2, 5, 10, 20 and 40 ms, with the error gains rescaled to the same decay per second
(K(T) = K(10 ms)^(T / 10 ms): K1 = 0.9, K2 = 0.8 at 10 ms), with ideal actuators and with
the F-16's (actuator.preset = "f16"), networks on and off. Each row is one `hil sim`.

usage: t_sweep.py HIL_BINARY
"""
import json
import os
import subprocess
import sys
import tempfile

PERIODS_MS = (2, 5, 10, 20, 40)
K1, K2 = 0.9, 0.8


def run(hil, scenario, t_ms, actuators, nn, tmp):
    f = t_ms / 10.0
    sets = [
        f"rates.controller_period_s={t_ms / 1000}",
        f"controller.k1=[{K1 ** f!r}, {K1 ** f!r}, {K1 ** f!r}]",
        f"controller.k2=[{K2 ** f!r}, {K2 ** f!r}, {K2 ** f!r}]",
    ]
    if actuators == "f16":
        sets.append("actuator.preset=f16")
    out = os.path.join(tmp, "o")
    cmd = [hil, "sim", "--scenario", scenario, "--nn", nn, "--no-record", "--out", out]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if not os.path.exists(os.path.join(out, "summary.json")) or p.returncode == 2:
        sys.exit(f"{' '.join(cmd)}: {p.stderr}")
    return json.load(open(os.path.join(out, "summary.json")))


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    hil = sys.argv[1]
    print(
        "| scenario | actuators | T [ms] | networks | alpha rms post [deg] | phi rms post [deg] "
        "| e / a / r rms command rate [deg/s] | limit cycles | end |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for scenario in ("case1", "sensor_noise"):
            for actuators in ("ideal", "f16"):
                for t in PERIODS_MS:
                    for nn in ("on", "off"):
                        v = run(hil, scenario, t, actuators, nn, tmp)
                        tr, s = v["tracking"], v["surfaces"]
                        fmt = lambda x: "-" if x is None else f"{x:.3f}"
                        rates = " / ".join(f"{s[n]['rms_rate_deg_s']:.0f}" for n in ("elevator", "aileron", "rudder"))
                        lc = ", ".join(n[0] for n in ("elevator", "aileron", "rudder") if s[n]["oscillation"]["limit_cycle"])
                        end = f"diverged at {v['diverged_at_s']:.2f} s" if v["diverged"] else "completed"
                        print(
                            f"| {scenario} | {actuators} | {t} | {nn} | {fmt(tr['alpha']['rms_post_deg'])} "
                            f"| {fmt(tr['phi']['rms_post_deg'])} | {rates} | {lc or '-'} | {end} |"
                        )


if __name__ == "__main__":
    main()
