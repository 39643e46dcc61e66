#!/usr/bin/env python3
"""Writes a copy of an OBJ with lightmap UVs (vt) for tests/test_lightmap.sh: every face is
projected onto its own plane and placed in its own cell of a grid over [0,1]^2 at one uniform
scale (a margin around each face for the gutter). Usage: obj_with_vt.py IN.obj OUT.obj [MODE]
MODE: ok (default), half (every UV halved: a quarter of the texels), missing (the last face has
no vt), outside (one vt at u = 1.5). Prints the faces' total area and perimeter in UV units."""
import math, sys

src, dst = sys.argv[1], sys.argv[2]
mode = sys.argv[3] if len(sys.argv) > 3 else "ok"
lines = open(src).read().splitlines()
verts, faces = [], []  # faces: (line number, [vertex indices 0-based])
for i, ln in enumerate(lines):
    t = ln.split()
    if t and t[0] == "v":
        verts.append([float(x) for x in t[1:4]])
    elif t and t[0] == "f":
        faces.append((i, [int(x.split("/")[0]) - 1 for x in t[1:]]))

def sub(a, b): return [a[k] - b[k] for k in range(3)]
def dot(a, b): return sum(a[k] * b[k] for k in range(3))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def unit(a):
    n = math.sqrt(dot(a, a))
    return [x / n for x in a]

proj = []  # per face: projected corners relative to their bbox, and the extent
for _, idx in faces:
    p = [verts[k] for k in idx]
    n = [0.0, 0.0, 0.0]
    for k in range(len(p)):  # Newell normal
        a, b = p[k], p[(k + 1) % len(p)]
        n[0] += (a[1] - b[1]) * (a[2] + b[2])
        n[1] += (a[2] - b[2]) * (a[0] + b[0])
        n[2] += (a[0] - b[0]) * (a[1] + b[1])
    n = unit(n)
    u = unit(sub(p[1], p[0]))
    v = cross(n, u)
    q = [(dot(sub(x, p[0]), u), dot(sub(x, p[0]), v)) for x in p]
    lo = (min(a for a, _ in q), min(b for _, b in q))
    q = [(a - lo[0], b - lo[1]) for a, b in q]
    proj.append((q, max(max(a for a, _ in q), max(b for _, b in q))))

cols = math.ceil(math.sqrt(len(faces)))
rows = math.ceil(len(faces) / cols)
cell = 1.0 / max(cols, rows)
margin = 0.08 * cell
scale = (cell - 2 * margin) / max(e for _, e in proj)
vt, fvt = [], []
for f, (q, _) in enumerate(proj):
    cx, cy = (f % cols) * cell + margin, (f // cols) * cell + margin
    base = len(vt)
    vt += [(cx + a * scale, cy + b * scale) for a, b in q]
    fvt.append(list(range(base, base + len(q))))
if mode == "half":
    vt = [(a * 0.5, b * 0.5) for a, b in vt]
area = perim = 0.0
for f in fvt:
    q = [vt[k] for k in f]
    fa = 0.0
    for k in range(len(q)):
        a, b = q[k], q[(k + 1) % len(q)]
        fa += 0.5 * (a[0] * b[1] - b[0] * a[1])
        perim += math.hypot(b[0] - a[0], b[1] - a[1])
    area += abs(fa)
print("%.9f %.9f" % (area, perim))
if mode == "outside":
    vt[0] = (1.5, vt[0][1])
out = []
for i, ln in enumerate(lines):
    t = ln.split()
    if t and t[0] == "f":
        fi = [k for k, (li, _) in enumerate(faces) if li == i][0]
        idx = faces[fi][1]
        if mode == "missing" and fi == len(faces) - 1:
            out.append("f " + " ".join(str(k + 1) for k in idx))
        else:
            out.append("f " + " ".join("%d/%d" % (k + 1, fvt[fi][c] + 1) for c, k in enumerate(idx)))
    else:
        out.append(ln)
    if t and t[0] == "mtllib":
        out += ["vt %.7f %.7f" % x for x in vt]
open(dst, "w").write("\n".join(out) + "\n")
