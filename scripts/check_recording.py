#!/usr/bin/env python3
"""Read a run's rerun recording back with rerun's own code (rerun-sdk of the same version
as the Rust crate) and check it against the run's own files.

usage: check_recording.py RUN_DIR [--latency] [--partial] [--streamed FILE]

Checks: `rerun rrd verify` accepts the file; every documented entity path exists; the
sim_time, frame and wall_time timelines exist; alpha has one row per frame recorded
(the frames in trajectory.csv); values equal trajectory.csv at several frames; a
blueprint travels with the recording; the surface rates equal those of trajectory.csv's
positions. The JSON names the surfaces the recording logged a limit cycle for
(`limit_cycles`). --latency also requires the per-second latency
entities, in RUN_DIR/run.timing.rrd (the same recording; run.rrd holds no wall-clock data
but its wall_time timeline); --partial (a run that ended early) requires at least one frame and compares the
frames both files hold instead of requiring the same count. --streamed FILE checks FILE,
a stream a viewer received (`rerun --port P --save FILE`, fed by `--connect`), instead of
RUN_DIR/run.rrd; such a file has no footer when the viewer is stopped by a signal, so
`rrd verify` is skipped and the reader scans it whole. Prints one JSON line; exits 1 on the
first failure.
"""
import csv
import json
import math
import os
import subprocess
import sys
import warnings

from rerun.experimental import RrdReader

RAD_TO_DEG = 57.29578

# Entities holding several series: one row per frame, the series as its instances, in
# this order (the recorder's FRAME_GROUPS and CTRL_GROUPS). A series is named here as
# "entity[series]".
GROUPS = {
    "/tracking/alpha_deg": ["state", "reference", "measured"],
    "/tracking/beta_deg": ["state", "reference", "measured"],
    "/tracking/phi_deg": ["state", "reference", "measured"],
    "/surfaces/elevator_deg": ["commanded", "actual"],
    "/surfaces/aileron_deg": ["commanded", "actual"],
    "/surfaces/rudder_deg": ["commanded", "actual"],
    "/rates/state_deg_s": ["p", "q", "r"],
    "/rates/virtual_deg_s": ["p virtual", "q virtual", "r virtual"],
    "/controller/reference_deg": ["alpha", "beta", "phi"],
    "/nn/norm": ["w1", "v1", "w2", "v2"],
    "/nn/eps1": ["alpha_rad", "beta_rad", "phi_rad"],
    "/nn/eps2": ["p_rad_s", "q_rad_s", "r_rad_s"],
    "/ame/slow": ["CX_pct", "CY_pct", "CZ_pct"],
    "/ame/fast": ["Cl_pct", "Cm_pct", "Cn_pct"],
    "/nn/hidden_sd_units": ["nn1", "nn2"],
    "/nn/hidden_sd_steps": ["nn1", "nn2"],
    "/nn/change_rel": ["w1", "v1", "w2", "v2"],
    "/controller/fast_estimator/effectiveness": ["elevator", "aileron", "rudder"],
    "/surfaces/abs_rate_deg_s": ["elevator", "aileron", "rudder"],
    "/surfaces/command_rate_over_limit": ["elevator", "aileron", "rudder"],
    "/surfaces/oscillation/amplitude_deg": ["elevator", "aileron", "rudder"],
    "/surfaces/oscillation/frequency_hz": ["elevator", "aileron", "rudder"],
}

# The detector's windows start 2 s into a run: a shorter one has none.
WINDOWED = {"/surfaces/oscillation/amplitude_deg", "/surfaces/oscillation/frequency_hz"}

REQUIRED = [g for g in GROUPS if g not in WINDOWED] + [
    "/surfaces/elevator_deg/limit_min", "/surfaces/elevator_deg/limit_max",
    "/surfaces/aileron_deg/limit_max", "/surfaces/rudder_deg/limit_max",
    "/flight/vt_ft_s", "/flight/altitude_ft", "/flight/theta_deg", "/flight/throttle",
    "/flight/power_pct",
    "/events/damage",
    "/config",
]


def fail(msg):
    print(json.dumps({"ok": False, "error": msg}))
    sys.exit(1)


def main():
    run_dir = sys.argv[1]
    args = sys.argv[2:]
    need_latency = "--latency" in args
    partial = "--partial" in args
    streamed = args[args.index("--streamed") + 1] if "--streamed" in args else None
    rrd = streamed or os.path.join(run_dir, "run.rrd")
    if not os.path.isfile(rrd):
        fail(f"{rrd} does not exist")
    if not streamed:
        rerun_cli = os.path.join(os.path.dirname(sys.executable), "rerun")
        v = subprocess.run([rerun_cli, "rrd", "verify", rrd], capture_output=True, text=True)
        if v.returncode != 0:
            fail(f"rerun rrd verify rejected {rrd}: {v.stderr.strip()[-500:]}")

    with warnings.catch_warnings():
        # A streamed file has no footer; the reader says so and scans it whole.
        warnings.simplefilter("ignore")
        reader = RrdReader(rrd)
    stores = reader.recordings()
    rows, frame_rows, values, timelines, series_named = {}, {}, {}, set(), set()
    limit_cycles = []
    for chunk in reader.stream():
        path = chunk.entity_path
        rows[path] = rows.get(path, 0) + chunk.num_rows
        batch = chunk.to_record_batch()
        names = batch.schema.names
        timelines.update(k for k in names if k in ("sim_time", "frame", "wall_time", "log_time"))
        if "frame" in names and "Scalars:scalars" in names:
            frames = batch.column("frame").to_pylist()
            scalars = batch.column("Scalars:scalars").to_pylist()
            frame_rows[path] = frame_rows.get(path, 0) + len(frames)
            series = GROUPS.get(path)
            for f, s in zip(frames, scalars):
                if series is None:
                    values.setdefault(path, {})[f] = s[0]
                    continue
                if len(s) != len(series):
                    fail(f"{path} at frame {f}: {len(s)} values, expected {len(series)} ({series})")
                for name, v in zip(series, s):
                    values.setdefault(f"{path}[{name}]", {})[f] = v
        if path == "/events/limit_cycle" and "TextLog:text" in names:
            for row in batch.column("TextLog:text").to_pylist():
                texts = row if isinstance(row, list) else [row]
                limit_cycles += [t.split(" ")[0] for t in texts if t]
        if "SeriesLines:names" in names and path in GROUPS:
            got = [n for row in batch.column("SeriesLines:names").to_pylist() if row for n in row]
            if got and got != GROUPS[path]:
                fail(f"{path}: series names {got}, expected {GROUPS[path]}")
            series_named.add(path)
    missing = [p for p in REQUIRED if p not in rows]
    unnamed = [p for p in GROUPS if p in rows and p not in series_named]
    if unnamed:
        fail(f"no series names (SeriesLines) for {unnamed}")
    latency_paths = ["/latency/turnaround/p99_us", "/latency/hop_plant_sensor/p50_us"]
    if need_latency and streamed:
        # A viewer receives both files' streams as the one recording they are.
        missing += [p for p in latency_paths if p not in rows]
    elif need_latency:
        timing = os.path.join(run_dir, "run.timing.rrd")
        v = subprocess.run([rerun_cli, "rrd", "verify", timing], capture_output=True, text=True)
        if v.returncode != 0:
            fail(f"rerun rrd verify rejected {timing}: {v.stderr.strip()[-500:]}")
        timing_reader = RrdReader(timing)
        if [r.recording_id for r in timing_reader.recordings()] != [r.recording_id for r in stores]:
            fail(f"{timing} is not the same recording as {rrd}")
        timing_rows = {c.entity_path for c in timing_reader.stream()}
        missing += [p for p in latency_paths if p not in timing_rows]
    if not streamed:
        wall_clock = [p for p in rows if p.startswith("/latency/") or p == "/events/deadline_miss"]
        if wall_clock:
            fail(f"wall-clock data in {rrd} (it belongs in run.timing.rrd): {wall_clock[:3]}")
    if missing:
        fail(f"missing entity paths: {missing}")
    for t in ("sim_time", "frame", "wall_time"):
        if t not in timelines:
            fail(f"timeline {t} missing (have {sorted(timelines)})")

    with open(os.path.join(run_dir, "trajectory.csv")) as f:
        traj = list(csv.DictReader(f))
    n_alpha = frame_rows.get("/tracking/alpha_deg", 0)
    if partial:
        if n_alpha == 0 or not traj:
            fail(f"a partial recording must hold frames: alpha rows {n_alpha}, csv rows {len(traj)}")
        # The frames both hold: in real time the recorder and the launcher subscribe on
        # their own, and under load either can miss a frame the other has (the recorder
        # counts its own in summary.json's recording.dropped).
        held = values.get("/tracking/alpha_deg[state]", {})
        traj = [r for r in traj if int(r["frame"]) in held]
        if not traj:
            fail("a partial recording and trajectory.csv hold no frame in common")
    elif n_alpha != len(traj):
        fail(f"alpha has {n_alpha} rows, trajectory.csv {len(traj)} frames")
    checks = 0
    for i in sorted({0, len(traj) // 3, len(traj) // 2, len(traj) - 1}):
        row = traj[i]
        k = int(row["frame"])
        pairs = [
            ("/tracking/alpha_deg[state]", float(row["alpha_rad"]) * RAD_TO_DEG),
            ("/tracking/phi_deg[state]", float(row["phi_rad"]) * RAD_TO_DEG),
            ("/tracking/alpha_deg[reference]", float(row["alpha_ref_rad"]) * RAD_TO_DEG),
            ("/surfaces/elevator_deg[actual]", float(row["elevator_deg"])),
            ("/surfaces/aileron_deg[commanded]", float(row["aileron_cmd_deg"])),
            ("/rates/state_deg_s[q]", float(row["q_rad_s"]) * RAD_TO_DEG),
            ("/flight/vt_ft_s", float(row["vt_ft_s"])),
        ]
        if i > 0 and int(traj[i - 1]["frame"]) == k - 1:
            # The recorder's |rate| of the position over the frame before.
            prev = traj[i - 1]
            dt = float(row["t_s"]) - float(prev["t_s"])
            for s in ("elevator", "aileron", "rudder"):
                rate = abs(float(row[f"{s}_deg"]) - float(prev[f"{s}_deg"])) / dt
                got = values["/surfaces/abs_rate_deg_s[" + s + "]"].get(k)
                if got is None or not math.isclose(got, rate, rel_tol=1e-6, abs_tol=1e-6):
                    fail(f"/surfaces/abs_rate_deg_s[{s}] at frame {k}: recording {got}, trajectory.csv {rate}")
                checks += 1
        for path, want in pairs:
            got = values[path].get(k)
            if got is None or not math.isclose(got, want, rel_tol=1e-12, abs_tol=1e-12):
                fail(f"{path} at frame {k}: recording {got}, trajectory.csv {want}")
            checks += 1
    if len(stores) != 1:
        fail(f"expected one recording in the file, found {stores}")
    if not reader.blueprints():
        fail("no blueprint in the recording: the viewer would not open on the project's layout")
    print(json.dumps({"ok": True, "frames": n_alpha, "entities": len(rows), "value_checks": checks,
                      "limit_cycles": sorted(limit_cycles)}))


if __name__ == "__main__":
    main()
