#!/usr/bin/env python3
"""Read a run's rerun recording back with rerun's own code (rerun-sdk of the same version
as the Rust crate) and check it against the run's own files.

usage: check_recording.py RUN_DIR [--latency] [--partial] [--streamed FILE]

Checks: `rerun rrd verify` accepts the file; every documented entity path exists; the
sim_time, frame and wall_time timelines exist; alpha has one row per frame recorded
(the frames in trajectory.csv); values equal trajectory.csv at several frames; a
blueprint travels with the recording. --latency also requires the per-second latency
entities; --partial (a run that ended early) requires at least one frame and compares the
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

REQUIRED = [
    "/tracking/alpha_deg/state", "/tracking/alpha_deg/reference", "/tracking/alpha_deg/measured",
    "/tracking/beta_deg/state", "/tracking/beta_deg/reference",
    "/tracking/phi_deg/state", "/tracking/phi_deg/reference",
    "/surfaces/elevator_deg/commanded", "/surfaces/elevator_deg/actual",
    "/surfaces/elevator_deg/limit_min", "/surfaces/elevator_deg/limit_max",
    "/surfaces/aileron_deg/commanded", "/surfaces/aileron_deg/actual", "/surfaces/aileron_deg/limit_max",
    "/surfaces/rudder_deg/commanded", "/surfaces/rudder_deg/actual", "/surfaces/rudder_deg/limit_max",
    "/rates/p_deg_s/state", "/rates/q_deg_s/state", "/rates/r_deg_s/state",
    "/rates/p_deg_s/virtual", "/rates/q_deg_s/virtual", "/rates/r_deg_s/virtual",
    "/flight/vt_ft_s", "/flight/altitude_ft", "/flight/throttle", "/flight/power_pct",
    "/nn/norm/w1", "/nn/norm/v1", "/nn/norm/w2", "/nn/norm/v2",
    "/nn/eps1/alpha_rad", "/nn/eps2/q_rad_s",
    "/nn/hidden_sd_units/nn1", "/nn/hidden_sd_steps/nn2", "/nn/change_rel/w1", "/nn/change_rel/v2",
    "/ame/slow/CX_pct", "/ame/fast/Cm_pct",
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
    rows, values, timelines = {}, {}, set()
    for chunk in reader.stream():
        path = chunk.entity_path
        rows[path] = rows.get(path, 0) + chunk.num_rows
        batch = chunk.to_record_batch()
        names = batch.schema.names
        timelines.update(k for k in names if k in ("sim_time", "frame", "wall_time", "log_time"))
        if "frame" in names and "Scalars:scalars" in names:
            d = values.setdefault(path, {})
            frames = batch.column("frame").to_pylist()
            scalars = batch.column("Scalars:scalars").to_pylist()
            for f, s in zip(frames, scalars):
                d[f] = s[0]
    missing = [p for p in REQUIRED if p not in rows]
    if need_latency:
        missing += [p for p in ["/latency/turnaround/p99_us", "/latency/hop_plant_sensor/p50_us"] if p not in rows]
    if missing:
        fail(f"missing entity paths: {missing}")
    for t in ("sim_time", "frame", "wall_time"):
        if t not in timelines:
            fail(f"timeline {t} missing (have {sorted(timelines)})")

    with open(os.path.join(run_dir, "trajectory.csv")) as f:
        traj = list(csv.DictReader(f))
    n_alpha = rows["/tracking/alpha_deg/state"]
    if partial:
        if n_alpha == 0 or not traj:
            fail(f"a partial recording must hold frames: alpha rows {n_alpha}, csv rows {len(traj)}")
        traj = traj[: min(n_alpha, len(traj))]
    elif n_alpha != len(traj):
        fail(f"alpha has {n_alpha} rows, trajectory.csv {len(traj)} frames")
    checks = 0
    for i in sorted({0, len(traj) // 3, len(traj) // 2, len(traj) - 1}):
        row = traj[i]
        k = int(row["frame"])
        pairs = [
            ("/tracking/alpha_deg/state", float(row["alpha_rad"]) * RAD_TO_DEG),
            ("/tracking/phi_deg/state", float(row["phi_rad"]) * RAD_TO_DEG),
            ("/tracking/alpha_deg/reference", float(row["alpha_ref_rad"]) * RAD_TO_DEG),
            ("/surfaces/elevator_deg/actual", float(row["elevator_deg"])),
            ("/surfaces/aileron_deg/commanded", float(row["aileron_cmd_deg"])),
            ("/flight/vt_ft_s", float(row["vt_ft_s"])),
        ]
        for path, want in pairs:
            got = values[path].get(k)
            if got is None or not math.isclose(got, want, rel_tol=1e-12, abs_tol=1e-12):
                fail(f"{path} at frame {k}: recording {got}, trajectory.csv {want}")
            checks += 1
    if len(stores) != 1:
        fail(f"expected one recording in the file, found {stores}")
    if not reader.blueprints():
        fail("no blueprint in the recording: the viewer would not open on the project's layout")
    print(json.dumps({"ok": True, "frames": n_alpha, "entities": len(rows), "value_checks": checks}))


if __name__ == "__main__":
    main()
