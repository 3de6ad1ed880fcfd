#!/usr/bin/env python3
"""VTK's isosurface of a NIfTI volume, as a baseline for `pare extract`.

Usage:
    vtk_extract.py VOLUME ISO [--sigma MM] [--method flying-edges|marching-cubes]
                   [--largest] [--out OUT.ply]

The same volume, isovalue and smoothing as `pare extract VOLUME --iso ISO
--smooth MM [--largest]`: native voxel grid (no resampling), a one-voxel
zero pad plus the smoothing radius (pare treats everything beyond the volume
as outside, which a zero pad equals on a scan whose background is 0), a
Gaussian of std-dev MM per axis truncated at 3 sigma, then vtkFlyingEdges3D
or vtkMarchingCubes. Prints one JSON line: triangle and vertex counts (before
and after --largest), seconds per stage and peak memory. Coordinates are
voxel-grid, not world: only counts and timings are compared.

Requirements: Debian's python3-vtk9 and python3-numpy.
"""

import argparse
import json
import math
import os
import sys
import time

import vtk

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plymesh  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("volume")
    ap.add_argument("iso", type=float)
    ap.add_argument("--sigma", type=float, default=0.0, help="Gaussian std-dev in mm (0 = none)")
    ap.add_argument("--method", choices=["flying-edges", "marching-cubes"], default="flying-edges")
    ap.add_argument("--largest", action="store_true", help="keep the largest connected region")
    ap.add_argument("--out", help="write the surface as binary PLY")
    a = ap.parse_args()

    t0 = time.perf_counter()
    r = vtk.vtkNIFTIImageReader()
    r.SetFileName(a.volume)
    r.Update()
    spacing = r.GetOutput().GetSpacing()
    t_read = time.perf_counter() - t0

    t0 = time.perf_counter()
    cast = vtk.vtkImageCast()
    cast.SetInputConnection(r.GetOutputPort())
    cast.SetOutputScalarTypeToFloat()
    radius = [max(1, math.ceil(3 * a.sigma / s - 1e-9)) if a.sigma > 0 else 0 for s in spacing]
    npad = 1 + max(radius)
    ext = r.GetOutput().GetExtent()
    pad = vtk.vtkImageConstantPad()
    pad.SetInputConnection(cast.GetOutputPort())
    pad.SetConstant(0.0)
    pad.SetOutputWholeExtent(ext[0] - npad, ext[1] + npad, ext[2] - npad, ext[3] + npad, ext[4] - npad, ext[5] + npad)
    port = pad.GetOutputPort()
    if a.sigma > 0:
        g = vtk.vtkImageGaussianSmooth()
        g.SetInputConnection(port)
        g.SetDimensionality(3)
        g.SetStandardDeviations(*[a.sigma / s for s in spacing])
        # VTK's kernel radius is std-dev * factor, truncated: 3 sigma as in pare.
        g.SetRadiusFactors(*[(rad + 0.5) / (a.sigma / s) for rad, s in zip(radius, spacing)])
        port = g.GetOutputPort()
    port.GetProducer().Update()
    t_smooth = time.perf_counter() - t0

    t0 = time.perf_counter()
    iso = vtk.vtkFlyingEdges3D() if a.method == "flying-edges" else vtk.vtkMarchingCubes()
    iso.SetInputConnection(port)
    iso.SetValue(0, a.iso)
    iso.ComputeNormalsOff()
    iso.ComputeGradientsOff()
    iso.ComputeScalarsOff()
    iso.Update()
    t_iso = time.perf_counter() - t0
    raw = iso.GetOutput()
    stats = {
        "method": a.method,
        "iso": a.iso,
        "sigma_mm": a.sigma,
        "triangles": raw.GetNumberOfPolys(),
        "vertices": raw.GetNumberOfPoints(),
    }
    out = raw
    t0 = time.perf_counter()
    if a.largest:
        cf = vtk.vtkPolyDataConnectivityFilter()
        cf.SetInputConnection(iso.GetOutputPort())
        cf.SetExtractionModeToLargestRegion()
        cl = vtk.vtkCleanPolyData()
        cl.SetInputConnection(cf.GetOutputPort())
        cl.PointMergingOff()
        cl.Update()
        out = cl.GetOutput()
        stats["largest_triangles"] = out.GetNumberOfPolys()
        stats["largest_vertices"] = out.GetNumberOfPoints()
    t_largest = time.perf_counter() - t0
    if a.out:
        pts, tris = plymesh.from_vtk(out)
        plymesh.write_ply(a.out, pts, tris)
    stats.update({
        "read_s": round(t_read, 3),
        "smooth_s": round(t_smooth, 3),
        "isosurface_s": round(t_iso, 3),
        "largest_s": round(t_largest, 3),
        "extract_s": round(t_smooth + t_iso + t_largest, 3),
        "peak_rss_mb": round(plymesh.peak_rss_mb(), 1),
    })
    print(json.dumps(stats))


if __name__ == "__main__":
    main()
