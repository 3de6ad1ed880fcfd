#!/usr/bin/env python3
"""Writes N translated copies of a binary little-endian PLY surface (float xyz,
uchar-count int-index triangles) side by side into one PLY: a 30M-triangle
CT-like input from a 10M one, for the memory and scaling benchmarks. The copies
are separate components, each with the original's topology and density.

usage: tile_mesh.py IN.ply COPIES OUT.ply
"""
import sys

import numpy as np


def read_ply(path):
    with open(path, "rb") as f:
        header = b""
        while not header.endswith(b"end_header\n"):
            line = f.readline()
            if not line:
                sys.exit(f"{path}: no end_header")
            header += line
        text = header.decode("ascii")
        if "binary_little_endian" not in text:
            sys.exit(f"{path}: not binary little-endian")
        nv = nf = None
        for line in text.splitlines():
            parts = line.split()
            if parts[:2] == ["element", "vertex"]:
                nv = int(parts[2])
            if parts[:2] == ["element", "face"]:
                nf = int(parts[2])
        if "property float x\nproperty float y\nproperty float z\nelement face" not in text:
            sys.exit(f"{path}: expected exactly float x, y, z vertex properties")
        v = np.fromfile(f, dtype="<f4", count=3 * nv).reshape(nv, 3)
        faces = np.fromfile(f, dtype=np.dtype([("n", "u1"), ("i", "<i4", (3,))]), count=nf)
        if not np.all(faces["n"] == 3):
            sys.exit(f"{path}: expected triangles only")
        return v, faces


def main():
    src, copies, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    v, faces = read_ply(src)
    nv, nf = len(v), len(faces)
    shift = float(v[:, 0].max() - v[:, 0].min()) * 1.1
    with open(out, "wb") as f:
        f.write(
            (
                "ply\nformat binary_little_endian 1.0\n"
                f"element vertex {nv * copies}\nproperty float x\nproperty float y\nproperty float z\n"
                f"element face {nf * copies}\nproperty list uchar int vertex_indices\nend_header\n"
            ).encode("ascii")
        )
        for k in range(copies):
            w = v.copy()
            w[:, 0] += np.float32(k * shift)
            w.astype("<f4").tofile(f)
        for k in range(copies):
            g = faces.copy()
            g["i"] += k * nv
            g.tofile(f)
    print(f"{out}: {nv * copies} vertices, {nf * copies} triangles ({copies} copies of {src})")


if __name__ == "__main__":
    main()
