#!/usr/bin/env python3
"""The README's scenario results table: `hil sim --scenario NAME --compare-baseline` for
each scenario, networks on, off and the null model (each network one adaptive bias),
with the actuators each scenario flies (ideal, the seed's 40 rad/s second order, or the
F-16's first order with rate limits) and the surface instruments: time at the position
and at the rate limit, the command rate over the rate limit, and the limit cycles found.

usage: scenario_table.py HIL_BINARY [--law LAW[,LAW...]] [SCENARIO ...]
    (default: every built-in, each with its own law; --law flies each with each law named,
    shin_kim, command_filtered, indi)
"""
import json
import os
import re
import subprocess
import sys
import tempfile
import tomllib

SURFACES = ("elevator", "aileron", "rudder")


def builtins(hil):
    p = subprocess.run([hil, "sim", "--scenario", "?"], capture_output=True, text=True)
    m = re.search(r"possible values: ([^\]]*)\]", p.stderr) or re.search(r"known: (.*)", p.stderr)
    return [n.strip() for n in m.group(1).split(",")] if m else []


def law(config):
    with open(config, "rb") as f:
        return tomllib.load(f).get("controller", {}).get("law", "shin_kim")


def actuators(config):
    with open(config, "rb") as f:
        a = tomllib.load(f).get("actuator", {})
    if not a.get("dynamics", False):
        s = "ideal"
    else:
        e = a.get("elevator", {})
        kind = "first order" if e.get("kind") == "first_order" else "second order"
        s = f"{kind} {e.get('wn_rad_s', 40.0):g} rad/s"
        rates = [a.get(n, {}).get("rate_limit_deg_s") for n in SURFACES]
        s += f", {' / '.join(f'{r:g}' for r in rates)} deg/s" if all(rates) else ", no rate limit"
    if a.get("delay_s", 0.0) > 0:
        s += f", {a['delay_s'] * 1000:g} ms delay"
    return s


def fmt(v, p):
    return "-" if v is None else f"{v:.{p}f}"


def row(label, t, s, end):
    pos = " / ".join(f"{100 * s[n]['saturated_fraction']:.0f}" for n in SURFACES)
    rate = " / ".join(
        "-" if s[n].get("rate_limited_fraction") is None else f"{100 * s[n]['rate_limited_fraction']:.0f}"
        for n in SURFACES
    )
    over = " / ".join(f"{s[n]['rms_rate_over_limit']:.1f}" for n in SURFACES)
    lc = ", ".join(
        f"{n[0]} {s[n]['oscillation']['amplitude_deg']:.0f}@{s[n]['oscillation']['frequency_hz']:.1f}"
        for n in SURFACES
        if s[n]["oscillation"]["limit_cycle"]
    )
    return (
        f"| | {label} | {fmt(t['alpha']['rms_post_deg'], 3)} | {t['beta']['max_deg']:.2f} | "
        f"{fmt(t['phi']['rms_post_deg'], 3)} | {pos} | {rate} | {over} | {lc or '-'} | {end} |"
    )


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    hil = sys.argv[1]
    args = sys.argv[2:]
    laws = [None]
    if args[:1] == ["--law"]:
        laws = args[1].split(",")
        args = args[2:]
    names = args or builtins(hil)
    print(
        "| scenario (actuators; law) | | alpha rms post [deg] | beta max [deg] | phi rms post [deg] "
        "| e / a / r at position limit [%] | at rate limit [%] | command rate / rate limit | limit cycles [deg@Hz] | end |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            for chosen in laws:
                out = os.path.join(tmp, f"{name}-{chosen}")
                cmd = [hil, "sim", "--scenario", name, "--compare-baseline", "--no-record", "--out", out]
                if chosen:
                    cmd += ["--set", f'controller.law="{chosen}"']
                subprocess.run(cmd, capture_output=True)
                v = json.load(open(os.path.join(out, "summary.json")))
                config = os.path.join(out, "config.toml")
                print(f"| {name} ({actuators(config)}; {law(config)}) | | | | | | | | | |")
                end = f"diverged at {v['diverged_at_s']:.2f} s" if v["diverged"] else "completed"
                print(row("nn on", v["tracking"], v["surfaces"], end))
                for key, label in (("baseline", "nn off"), ("bias", "bias")):
                    b = v[key]
                    print(row(label, b["tracking"], b["surfaces"], "diverged" if b["diverged"] else "completed"))


if __name__ == "__main__":
    main()
