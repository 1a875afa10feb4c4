#!/usr/bin/env python3
"""Browser check of the report written by `nmp reproduce`: opens DIR/index.html in headless
Chromium and checks that it rendered: a non-blank screenshot, every image (SVG) loaded, no
JavaScript or console errors. Exit code 0 if all hold, 1 otherwise (one line per failure).

usage: python3 scripts/check_report.py DIR
"""
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib


def browser():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("check_report: no chromium found (apt-get install chromium)")


def run(args):
    base = [browser(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
            "--enable-logging=stderr", "--v=0"]
    p = subprocess.run(base + args, capture_output=True, text=True, timeout=180)
    return p.stdout, p.stderr


def png_pixels(path):
    """Decodes an 8-bit RGB/RGBA non-interlaced PNG into rows of pixel tuples."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, width, height, ctype = 8, b"", 0, 0, 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or interlace:
                raise ValueError(f"unsupported PNG (depth {depth}, colour type {ctype})")
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    bpp = 4 if ctype == 6 else 3
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        ftype = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if ftype == 1:
                line[i] = (line[i] + a) & 255
            elif ftype == 2:
                line[i] = (line[i] + b) & 255
            elif ftype == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ftype == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, rows


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = os.path.abspath(sys.argv[1])
    index = os.path.join(d, "index.html")
    results = json.load(open(os.path.join(d, "results.json")))
    failures = []
    url = "file://" + index
    with tempfile.TemporaryDirectory() as tmp:
        shot = os.path.join(tmp, "shot.png")
        _, err = run(["--window-size=1200,1600", f"--screenshot={shot}", url])
        if not os.path.exists(shot):
            failures.append("no screenshot written: " + err.strip().splitlines()[-1:][0] if err.strip() else "no screenshot")
        else:
            w, h, bpp, rows = png_pixels(shot)
            colours, ink = set(), 0
            for row in rows[::4]:
                for x in range(0, w * bpp, bpp * 4):
                    px = row[x:x + 3]
                    colours.add(px)
                    if px != b"\xff\xff\xff":
                        ink += 1
            total = (len(rows[::4])) * len(range(0, w * bpp, bpp * 4))
            if ink < 0.01 * total or len(colours) < 8:
                failures.append(f"screenshot looks blank ({ink} of {total} sampled pixels not white, {len(colours)} colours)")
    dom, err = run(["--virtual-time-budget=5000", "--dump-dom", url])
    body = re.search(r"<body([^>]*)>", dom)
    attrs = dict(re.findall(r'([\w-]+)="([^"]*)"', body.group(1))) if body else {}
    expected = len(results.get("figures", []))
    if attrs.get("data-images") != str(expected):
        failures.append(f"page reports {attrs.get('data-images')} images, results.json lists {expected}")
    if attrs.get("data-images-failed", "x").strip():
        failures.append("images that did not load: " + attrs.get("data-images-failed", "(no report)"))
    if attrs.get("data-js-errors", "").strip():
        failures.append("JavaScript errors: " + attrs["data-js-errors"].strip())
    console = [l for l in err.splitlines() if "CONSOLE" in l and ("ERROR" in l or "Uncaught" in l)]
    if console:
        failures.append("console errors: " + " | ".join(console[:3]))
    # every table of the dissertation that has an experiment we model has rows, and every row
    # says why when ours is missing
    tables = {r["table"] for r in results.get("rows", [])}
    for t in ["1.1", "2.2", "3.1", "6.1", "6.2", "7.1", "7.2", "7.3", "9.1", "9.2", "9.3"]:
        if t not in tables:
            failures.append(f"results.json has no row for Table {t}")
    for r in results.get("rows", []):
        if r.get("ours") is None and not r.get("note"):
            failures.append(f"row without our value and without a note: {r.get('quantity')}")
    for f in failures:
        print("check_report:", f)
    if failures:
        sys.exit(1)
    print(f"check_report: ok ({expected} figures loaded, screenshot not blank, no console errors)")


if __name__ == "__main__":
    main()
