#!/usr/bin/env python3
"""The delay-compensation table of the README: the plain law, the compensated law with the
nominal fast model (estimator "none", the law before the estimator) and with the online
effectiveness estimator (estimator "rls", the default), networks on and off, at several
transport delays. Each row is a `hil sim` of delay_100ms's configuration with the delay
(and the compensation) changed. With --search it also finds the delays at which the
targets hold (networks on: alpha RMS after damage <= 0.25 deg, phi <= 3 deg,
|beta| <= 2 deg, each surface at its limit <= 10 % of the time).

usage: delay_table.py HIL_BINARY [--search]
"""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BASE = open(os.path.join(HERE, "..", "scenarios", "delay_100ms.toml")).read()
LAWS = {"plain": None, "compensated": "none", "compensated + estimator": "rls"}


def run(hil, delay_ms, law, nn, tmp):
    text = BASE.replace("delay_s = 0.1", f"delay_s = {delay_ms / 1000}")
    kind = LAWS[law]
    if kind is not None and delay_ms > 0:
        text += (
            f"\n[controller.delay_compensation]\nenabled = true\ndelay_s = {delay_ms / 1000}\n"
            f"include_actuator = true\n[controller.delay_compensation.fast_estimator]\n"
            f'kind = "{kind}"\n'
        )
    cfg = os.path.join(tmp, "c.toml")
    open(cfg, "w").write(text)
    out = os.path.join(tmp, "o")
    subprocess.run([hil, "sim", "--config", cfg, "--nn", nn, "--no-record", "--out", out], capture_output=True)
    return json.load(open(os.path.join(out, "summary.json")))


def row(v):
    t, s = v["tracking"], v["surfaces"]
    sat = [100 * s[x]["saturated_fraction"] for x in ("elevator", "aileron", "rudder")]
    post = lambda c: t[c]["rms_post_deg"]
    fmt = lambda x: "-" if x is None else f"{x:.3f}"
    end = "completed" if not v["diverged"] else f"diverged at {v['diverged_at_s']:.2f} s"
    return (post("alpha"), post("phi"), t["beta"]["max_deg"], sat,
            f"{fmt(post('alpha'))} | {fmt(post('beta'))} | {fmt(post('phi'))} | {t['beta']['max_deg']:.2f} | "
            f"{' / '.join(f'{x:.1f}' for x in sat)} | {s['aileron']['rms_rate_deg_s']:.0f} / {s['rudder']['rms_rate_deg_s']:.0f} | {end}")


def meets(r):
    a, p, b, sat, _ = r
    return a is not None and p is not None and a <= 0.25 and p <= 3.0 and b <= 2.0 and max(sat) <= 10.0


def main():
    hil = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        print("| delay | law | networks | alpha rms post | beta rms post | phi rms post | beta max | elev / ail / rud at limit [%] | ail / rud rms command rate [deg/s] | end |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for d in (0, 50, 100, 150, 200):
            for law in LAWS:
                if d == 0 and law != "plain":
                    continue  # at 0 ms every law is the plain one
                for nn in ("on", "off"):
                    print(f"| {d} ms | {law} | {nn} | {row(run(hil, d, law, nn, tmp))[4]} |")
        if "--search" in sys.argv:
            for law in ("compensated", "compensated + estimator"):
                for nn in ("on", "off"):
                    ok = [d for d in range(0, 201, 10) if meets(row(run(hil, d, law, nn, tmp)))]
                    print(f"{law}, networks {nn}: targets hold at delays {ok} ms")


if __name__ == "__main__":
    main()
