#!/usr/bin/env python3
"""Check hil_client's ctypes samples against the Rust types: every size, alignment, type
name and field offset `hil ipc layout --json` prints.

usage: check_layout.py HIL_BINARY     (prints one JSON line; exit 1 on the first mismatch)
"""
import ctypes
import json
import subprocess
import sys

from hil_client import samples


def fail(msg):
    print(json.dumps({"ok": False, "error": msg}))
    sys.exit(1)


def main():
    out = subprocess.run([sys.argv[1], "ipc", "layout", "--json"], capture_output=True, text=True, check=True)
    layout = json.loads(out.stdout)
    checked = 0
    for t in layout["types"]:
        cls = samples.TYPES.get(t["rust_name"])
        if cls is None:
            fail(f"hil_client has no class for {t['rust_name']}")
        if ctypes.sizeof(cls) != t["size"] or ctypes.alignment(cls) != t["align"]:
            fail(f"{t['rust_name']}: {ctypes.sizeof(cls)} bytes align {ctypes.alignment(cls)}, Rust {t['size']} align {t['align']}")
        if t["service"] is not None and cls.type_name() != t["type_name"]:
            fail(f"{t['rust_name']}: type name {cls.type_name()!r}, Rust {t['type_name']!r}")
        ours = samples.flat_fields(cls)
        theirs = [(f["name"], f["offset"], f["size"]) for f in t["fields"]]
        if ours != theirs:
            fail(f"{t['rust_name']}: fields {ours} vs Rust {theirs}")
        checked += 1
    for name, value in layout["flags"].items():
        if getattr(samples, name) != value:
            fail(f"flag {name}: {getattr(samples, name)} vs Rust {value}")
    print(json.dumps({"ok": True, "types": checked, "flags": len(layout["flags"])}))


if __name__ == "__main__":
    main()
