#!/usr/bin/env python3
"""A broken controller, for the tests: holds the trim until frame N, then tries to send a
NaN elevator through hil_client (which refuses it, printing `refused: ...`), then sends it
anyway past the client's check, printing `sent_ns=<CLOCK_MONOTONIC>`, and waits for the
run to go.

    python3 python/tests/bad_command.py RUN_DIR N
"""
import sys
import time

import hil_client
from hil_client import samples


def main(run_dir, bad_frame):
    with hil_client.attach(run_dir, name="bad-client") as s:
        trim = list(s.trim_control)
        try:
            for m in s.measurements():
                if m.is_final:
                    break
                if m.frame < bad_frame:
                    s.send(m.frame, trim)
                    continue
                bad = trim[:1] + [float("nan")] + trim[2:]
                try:
                    s.send(m.frame, bad)
                except hil_client.HilError as e:
                    print(f"refused: {e}", flush=True)
                c = samples.Command()
                c.command[:] = bad
                c.flags = samples.FRESH
                c.header.run_id = s.run_id
                c.header.frame = m.frame
                c.header.sim_time_s = m.sim_time_s
                c.header.publish_ns = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
                s._publish(c)
                print(f"sent_ns={c.header.publish_ns}", flush=True)
        except hil_client.RunGone:
            pass


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]))
