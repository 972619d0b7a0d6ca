#!/usr/bin/env python3
"""Read back what `hil plot` wrote, with decoders independent of the Rust side.

    check_figures.py FIGURES_DIR

Prints one JSON object: for each PNG its size and how many distinct colours it has and
whether each palette colour appears; for each SVG whether it parses as XML, its size and
its text; for index.html the figure ids and whether every image is inlined. Exit code 1
if any file does not decode.
"""
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from PIL import Image

# The first colours of plot::PALETTE (tab10): run 1, run 2.
PALETTE = {"blue": (31, 119, 180), "orange": (255, 127, 14)}


def png(path):
    with Image.open(path) as im:
        im.load()
        rgb = im.convert("RGB")
        colours = rgb.getcolors(maxcolors=1 << 20) or []
        present = {c for _, c in colours}
        return {
            "format": im.format,
            "width": im.width,
            "height": im.height,
            "colours": len(colours),
            "palette": {k: v in present for k, v in PALETTE.items()},
        }


def svg(path):
    root = ET.parse(path).getroot()
    texts = [t.text or "" for t in root.iter() if t.tag.endswith("text")]
    return {
        "root": root.tag.split("}")[-1],
        "width": root.get("width"),
        "height": root.get("height"),
        "texts": texts,
    }


def main():
    d = Path(sys.argv[1])
    out, ok = {}, True
    for f in sorted(d.iterdir()):
        try:
            if f.suffix == ".png":
                out[f.name] = png(f)
            elif f.suffix == ".svg":
                out[f.name] = svg(f)
            elif f.name == "index.html":
                h = f.read_text()
                out[f.name] = {
                    "bytes": len(h),
                    "inlined_png": h.count("data:image/png;base64,"),
                    "inlined_svg": h.count("<svg"),
                    "external_refs": h.count('src="http') + h.count("href=\"http"),
                }
        except Exception as e:  # noqa: BLE001 - report any decoder failure by file
            ok = False
            out[f.name] = {"error": f"{type(e).__name__}: {e}"}
    print(json.dumps(out))
    sys.exit(0 if ok else 1)


main()
