#!/usr/bin/env python3
"""Shared helpers for the benchmark scripts: fast PLY I/O, VTK conversion and
mesh topology statistics, all vectorised with numpy.

Not meant to be run directly, except as a quick inspector:

    python3 plymesh.py mesh.ply      # prints the topology JSON of a mesh

Requirements: Debian's python3-vtk9 and python3-numpy.

PLY layout written (and read on the fast path):
    format binary_little_endian 1.0
    element vertex N  : property float x, y, z
    element face M    : property list uchar int vertex_indices   (triangles)
Other PLY files (ASCII, big-endian, extra properties, polygons) are read via a
slower generic path; polygons are fan-triangulated.
"""

import json
import os
import sys
import time

import numpy as np

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


# --------------------------------------------------------------------------- I/O

def _parse_header(f):
    if f.readline().strip() != b"ply":
        raise ValueError("not a PLY file")
    fmt = None
    elements = []  # [name, count, [(prop_name, dtype) | (prop_name, count_dtype, item_dtype)]]
    while True:
        line = f.readline()
        if not line:
            raise ValueError("truncated PLY header")
        tok = line.decode("ascii", "replace").split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            elements.append([tok[1], int(tok[2]), []])
        elif tok[0] == "property":
            if tok[1] == "list":
                elements[-1][2].append((tok[4], _PLY_TYPES[tok[2]], _PLY_TYPES[tok[3]]))
            else:
                elements[-1][2].append((tok[2], _PLY_TYPES[tok[1]]))
        elif tok[0] == "end_header":
            return fmt, elements


def read_ply(path):
    """Return (points float64 (N,3), triangles int64 (M,3))."""
    with open(path, "rb") as f:
        fmt, elements = _parse_header(f)
        if fmt != "binary_little_endian":
            return _read_ply_vtk(path)
        pts = tris = None
        for name, count, props in elements:
            has_list = any(len(p) == 3 for p in props)
            if not has_list:
                # Fixed-size records: one structured read, then pick x, y, z.
                dt = np.dtype([(p[0], "<" + p[1]) for p in props])
                rec = np.fromfile(f, dtype=dt, count=count)
                if name == "vertex":
                    pts = np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)
            elif name == "face" and len(props) == 1:
                _, cdt, idt = props[0]
                # Fast path: assume all triangles, verify the counts afterwards.
                start = f.tell()
                dt = np.dtype([("n", "<" + cdt), ("v", "<" + idt, (3,))])
                rec = np.fromfile(f, dtype=dt, count=count)
                if len(rec) == count and np.all(rec["n"] == 3):
                    tris = rec["v"].astype(np.int64)
                else:
                    f.seek(start)
                    tris = _read_polygons(f, count, cdt, idt)
            else:
                # Lists mixed with other properties (rare): let VTK handle it.
                return _read_ply_vtk(path)
        if pts is None or tris is None:
            raise ValueError(f"{path}: need 'vertex' and 'face' elements")
        return pts, tris


def _read_polygons(f, count, cdt, idt):
    """Generic binary polygon list, fan-triangulated (slow, Python loop)."""
    cdt, idt = np.dtype("<" + cdt), np.dtype("<" + idt)
    out = []
    for _ in range(count):
        n = int(np.frombuffer(f.read(cdt.itemsize), cdt)[0])
        v = np.frombuffer(f.read(n * idt.itemsize), idt)
        for k in range(1, n - 1):
            out.append((v[0], v[k], v[k + 1]))
    return np.asarray(out, dtype=np.int64).reshape(-1, 3)


def _read_ply_vtk(path):
    import vtk
    r = vtk.vtkPLYReader()
    r.SetFileName(path)
    tf = vtk.vtkTriangleFilter()
    tf.SetInputConnection(r.GetOutputPort())
    tf.Update()
    return from_vtk(tf.GetOutput())


def write_ply(path, points, tris, compact=True):
    """Write binary little-endian PLY (float xyz; uchar count + int indices).

    compact=True drops vertices no triangle references (filters such as
    vtkDecimatePro may leave some behind) so V in the file means V in use.
    """
    points = np.asarray(points)
    tris = np.asarray(tris, dtype=np.int64)
    if compact and len(tris):
        used = np.zeros(len(points), dtype=bool)
        used[tris.ravel()] = True
        if not used.all():
            remap = np.cumsum(used) - 1
            points = points[used]
            tris = remap[tris]
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"element face {len(tris)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    face = np.empty(len(tris), dtype=np.dtype([("n", "u1"), ("v", "<i4", (3,))]))
    face["n"] = 3
    face["v"] = tris
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(header.encode("ascii"))
        np.ascontiguousarray(points, dtype="<f4").tofile(f)
        face.tofile(f)
    os.replace(tmp, path)  # never leave a half-written mesh under the final name


# --------------------------------------------------------------------------- VTK

def to_vtk(points, tris):
    """numpy -> vtkPolyData of triangles, without per-cell Python loops."""
    import vtk
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    pd = vtk.vtkPolyData()
    vp = vtk.vtkPoints()
    vp.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float64), deep=True))
    pd.SetPoints(vp)
    nt = len(tris)
    offsets = np.arange(0, 3 * nt + 1, 3, dtype=np.int64)
    conn = np.ascontiguousarray(tris, dtype=np.int64).ravel()
    ca = vtk.vtkCellArray()
    ca.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True), numpy_to_vtkIdTypeArray(conn, deep=True))
    pd.SetPolys(ca)
    return pd


def from_vtk(pd):
    """vtkPolyData (triangles only in Polys) -> numpy (points, tris)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    pts = vtk_to_numpy(pd.GetPoints().GetData()).astype(np.float64)
    polys = pd.GetPolys()
    off = vtk_to_numpy(polys.GetOffsetsArray())
    conn = vtk_to_numpy(polys.GetConnectivityArray()).astype(np.int64)
    if len(off) > 1 and not np.all(np.diff(off) == 3):
        raise ValueError("non-triangle cells present; run vtkTriangleFilter first")
    return pts, conn.reshape(-1, 3)


# ---------------------------------------------------------------------- topology

def _components(n, a, b):
    """Connected-component labels of an undirected graph on n nodes.

    Vectorised min-label hooking + pointer jumping; O(log n) rounds in
    practice, so it stays fast for tens of millions of edges.
    """
    lab = np.arange(n, dtype=np.int64)
    while True:
        la, lb = lab[a], lab[b]
        diff = la != lb
        if not diff.any():
            break
        la, lb = la[diff], lb[diff]
        lo, hi = np.minimum(la, lb), np.maximum(la, lb)
        np.minimum.at(lab, hi, lo)       # hook the larger root under the smaller
        while True:                      # compress paths fully
            nxt = lab[lab]
            if np.array_equal(nxt, lab):
                break
            lab = nxt
    return lab


def topology(points, tris):
    """Topology and quality counters of a triangle mesh (dict, JSON-ready).

    euler        V - E + F with V = vertices referenced by a triangle and E the
                 unique undirected edges (a closed genus-g surface gives 2-2g
                 per component).
    boundary_*   edges used by exactly one triangle, and the loops they form
                 (connected components of the boundary-edge graph).
    nonmanifold_edges  edges used by three or more triangles.
    components   face-connected pieces, joined through shared vertices (the
                 same notion as vtkPolyDataConnectivityFilter).
    degenerate_tris    zero area: repeated index or exactly collinear corners.
    duplicate_tris     triangles whose vertex set already appears.
    """
    tris = np.asarray(tris, dtype=np.int64)
    F = len(tris)
    nv_total = len(points)
    used = np.zeros(nv_total, dtype=bool)
    used[tris.ravel()] = True
    V = int(used.sum())

    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    e.sort(axis=1)
    e = e[e[:, 0] != e[:, 1]]            # edges of index-degenerate triangles vanish
    key = e[:, 0] * nv_total + e[:, 1]
    ukey, cnt = np.unique(key, return_counts=True)
    E = len(ukey)
    bkey = ukey[cnt == 1]
    nonman = int((cnt > 2).sum())

    if len(bkey):
        ba, bb = bkey // nv_total, bkey % nv_total
        nodes, inv = np.unique(np.concatenate([ba, bb]), return_inverse=True)
        lab = _components(len(nodes), inv[: len(ba)], inv[len(ba):])
        loops = int(len(np.unique(lab)))
    else:
        loops = 0

    # Components through shared vertices: link the three corners of each face.
    lab = _components(nv_total, np.concatenate([tris[:, 0], tris[:, 1]]),
                      np.concatenate([tris[:, 1], tris[:, 2]]))
    comps = int(len(np.unique(lab[used])))

    p = np.asarray(points, dtype=np.float64)
    cr = np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]])
    area2 = np.einsum("ij,ij->i", cr, cr)
    degenerate = int((area2 == 0).sum())
    st = np.sort(tris, axis=1)
    dup = F - len(np.unique(st, axis=0)) if F else 0

    return {
        "vertices": V,
        "unreferenced_vertices": nv_total - V,
        "edges": E,
        "triangles": F,
        "euler": V - E + F,
        "boundary_edges": int(len(bkey)),
        "boundary_loops": loops,
        "nonmanifold_edges": nonman,
        "components": comps,
        "degenerate_tris": degenerate,
        "duplicate_tris": int(dup),
        "closed": bool(len(bkey) == 0 and nonman == 0),
        "area_mm2": float(0.5 * np.sqrt(area2).sum()),
    }


def peak_rss_mb():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    t0 = time.perf_counter()
    P, T = read_ply(sys.argv[1])
    t1 = time.perf_counter()
    info = topology(P, T)
    info["read_s"] = round(t1 - t0, 3)
    info["topology_s"] = round(time.perf_counter() - t1, 3)
    print(json.dumps(info))
