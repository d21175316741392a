#!/usr/bin/env python3
"""Writes the README's before/after pictures of the editing tools (bones, cages, cuts, a mirrored point
handle, a mirrored layer, the GrabCut selection) with the anamorph CLI and the handle scripts in
examples/tools/: each picture is two panels, before | after, half size.

    python3 scripts/make-tool-pictures.py [--cli build/apps/cli/anamorph] [--out docs/pictures]

Standard library only (PNG read and write, the generated scene's PLY)."""

import argparse
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOOLS = os.path.join(ROOT, "examples", "tools")


# ---- PNG (8-bit RGB / RGBA, not interlaced) ----
def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG")
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        (n,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or colour not in (2, 6) or interlace:
                raise SystemExit(f"{path}: only 8-bit RGB(A) PNGs")
            ch = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw, stride = zlib.decompress(idat), w * ch
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - ch] if i >= ch else 0
            b, c = prev[i], prev[i - ch] if i >= ch else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line[k] for i in range(w) for k in range(i * ch, i * ch + 3)))
        prev = line
    return w, h, rows  # rows of RGB bytes


def write_png(path, w, h, rows):
    raw = b"".join(b"\x01" + bytes((r[i] - (r[i - 3] if i >= 3 else 0)) & 255 for i in range(len(r)))
                   for r in rows)
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
           chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    tmp = path + ".tmp"
    open(tmp, "wb").write(png)
    os.replace(tmp, path)


def half(w, h, rows):
    """2x2 box filter."""
    out = []
    for y in range(0, h - 1, 2):
        a, b = rows[y], rows[y + 1]
        out.append(bytes((a[6 * x + k] + a[6 * x + 3 + k] + b[6 * x + k] + b[6 * x + 3 + k] + 2) // 4
                         for x in range(w // 2) for k in range(3)))
    return w // 2, h // 2, out


def side_by_side(path, before, after):
    (w, h, a), (w2, h2, b) = read_png(before), read_png(after)
    if (w, h) != (w2, h2):
        raise SystemExit(f"{before} and {after} differ in size")
    gap = b"\xff\xff\xff" * 4
    rows = [a[y] + gap + b[y] for y in range(h)]
    write_png(path, *half(2 * w + 4, h, rows))
    print(f"wrote {path} ({os.path.getsize(path) // 1024} KB)")


# ---- the generated statue on a plinth (as tests/cli/test_cli_select.cpp builds it) ----
def statue_scene_ply(path):
    pts = []
    n = 6000
    for i in range(n):
        y = 1 - 2 * (i + 0.5) / n
        rr, phi = math.sqrt(1 - y * y), i * 2.39996323
        pts.append(((0.3 * rr * math.cos(phi), 0.5 + 0.3 * y, 0.3 * rr * math.sin(phi)), (0.85, 0.15, 0.1), 0.012))
    grey, step = (0.6, 0.6, 0.6), 0.025

    def rng(a, b, s):
        k = 0
        while a + k * s <= b + 1e-6:
            yield a + k * s
            k += 1
    for a in rng(-0.25, 0.25, step):
        for y in rng(-1, 0.2, step):
            for p in ((a, y, 0.25), (a, y, -0.25), (0.25, y, a), (-0.25, y, a)):
                pts.append((p, grey, 0.015))
        for b in rng(-0.25, 0.25, step):
            pts.append(((a, 0.2, b), grey, 0.015))
    for x in rng(-1.5, 1.5, 0.04):
        for z in rng(-1.2, 1.2, 0.04):
            pts.append(((x, -1, z), (0.3, 0.55, 0.2), 0.025))
        for y in rng(-1, 1.5, 0.04):
            pts.append(((x, y, -1.2), (0.25, 0.35, 0.8), 0.025))
    names = ["x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
             "rot_0", "rot_1", "rot_2", "rot_3"]
    head = "ply\nformat binary_little_endian 1.0\nelement vertex %d\n" % len(pts)
    head += "".join(f"property float {p}\n" for p in names) + "end_header\n"
    c0, op = 0.28209479177387814, math.log(0.95 / 0.05)
    body = b"".join(struct.pack("<14f", *p, *((c - 0.5) / c0 for c in col), op, *([math.log(s)] * 3), 1, 0, 0, 0)
                    for p, col, s in pts)
    open(path, "wb").write(head.encode() + body)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "apps", "cli", "anamorph"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "pictures"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix="anamorph-tools-")

    def cli(*args):
        r = subprocess.run([a.cli, *map(str, args)], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"anamorph {' '.join(map(str, args))}: {r.stderr.strip() or r.stdout.strip()}")
        return r.stdout

    def t(name):
        return os.path.join(tmp, name)

    demo, front, size = "demo", "0,10", "400x400"
    # Bones, cages, cuts and a mirrored point handle on the front view (one layer each).
    for name in ("bone", "cage", "cut", "mirror"):
        proj = t(name + ".anamorph.json")
        cli("new", demo, "-o", proj)
        cli("edit", proj, "--add-layer", "--view", front, "--size", size, "--width", "20,20", "--handles",
            os.path.join(TOOLS, name + ".json"))
        cli("render", demo, "-p", proj, "--view", front, "--size", size, "-o", t(name + "_after.png"))
        cli("render", demo, "--view", front, "--size", size, "-o", t(name + "_before.png"))
        side_by_side(os.path.join(a.out, f"tool_{name}.png"), t(name + "_before.png"), t(name + "_after.png"))
    # A mirrored layer: the edit made from the left (40°), seen from the right (−40°) before and after
    # `edit --mirror-layer`.
    proj = t("side.anamorph.json")
    cli("new", demo, "-o", proj)
    cli("edit", proj, "--add-layer", "--view", "40,10", "--size", size, "--width", "20,20", "--handles",
        os.path.join(TOOLS, "side.json"))
    cli("render", demo, "-p", proj, "--view", "-40,10", "--size", size, "-o", t("mirror_layer_before.png"))
    cli("edit", proj, "--mirror-layer", "1", "--plane", "auto")
    cli("render", demo, "-p", proj, "--view", "-40,10", "--size", size, "-o", t("mirror_layer_after.png"))
    side_by_side(os.path.join(a.out, "tool_mirror_layer.png"), t("mirror_layer_before.png"),
                 t("mirror_layer_after.png"))
    # GrabCut: the statue picked on the generated scene moves alone (the connected pick takes the plinth,
    # the ground and the wall too). The pick: the red statue's centroid in the render.
    scene = t("scene.ply")
    statue_scene_ply(scene)
    view = "0,-3"
    cli("render", scene, "--view", view, "--size", size, "-o", t("scene_before.png"))
    w, h, rows = read_png(t("scene_before.png"))
    red = [(x, y) for y in range(h) for x in range(w)
           if rows[y][3 * x] > rows[y][3 * x + 2] + 80 and rows[y][3 * x] > rows[y][3 * x + 1] + 80]
    cx, cy = sum(p[0] for p in red) / len(red), sum(p[1] for p in red) / len(red)
    top = min(p[1] for p in red)
    open(t("statue.json"), "w").write(
        '{"handles": [{"at": [%.1f, %.1f], "translate": [40, -10], "rotate_deg": 20}]}' % (cx, (cy + top) / 2))
    proj = t("scene.anamorph.json")
    cli("new", scene, "-o", proj)
    cli("edit", proj, "--add-layer", "--view", view, "--size", size, "--pick", f"{cx:.1f},{cy:.1f}", "--handles",
        t("statue.json"))
    cli("render", scene, "-p", proj, "--view", view, "--size", size, "-o", t("scene_after.png"))
    side_by_side(os.path.join(a.out, "tool_grabcut.png"), t("scene_before.png"), t("scene_after.png"))
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
