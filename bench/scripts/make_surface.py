#!/usr/bin/env python3
"""Extract an isosurface from an MRI/CT volume and write it as a binary PLY.

Usage:
    make_surface.py VOLUME ISO SPACING_MM OUT.ply [--sigma MM] [--interp linear|cubic]
                    [--all-regions] [--no-pad] [--voxel-coords] [--raw] [--stats OUT.json]
    make_surface.py VOLUME --histogram          # intensity histogram, to pick ISO

Examples (volumes from Debian's mricron-data, /usr/share/mricron/templates):
    make_surface.py ch2.nii.gz    25 1.0   skin_1m.ply  --sigma 0.7   # scalp, ~1 M tris
    make_surface.py ch2bet.nii.gz 90 0.5   brain_1m.ply --sigma 0.5   # white-matter surface
    make_surface.py ch2better.nii.gz 25 0.125 scalp_34m.ply --interp cubic --raw
        # 34M triangles, 2.0M of them of zero area, as a plain Marching Cubes leaves them

Pipeline (VTK only):
    vtkNIFTIImageReader -> float -> zero pad -> [vtkImageGaussianSmooth]
      -> [vtkImageResample to SPACING_MM] -> vtkFlyingEdges3D(ISO)
      -> vtkPolyDataConnectivityFilter(largest) -> vtkCleanPolyData -> vtkTriangleFilter
Triangle count grows roughly as 1/SPACING^2, so a finer SPACING gives a bigger
mesh of the same shape.

Coordinates are millimetres: the NIfTI voxel spacing is honoured and the
file's sform/qform (world) transform is applied unless --voxel-coords.
Triangles are oriented so that a closed surface has outward normals.
Output layout: binary little-endian, float x y z, uchar count + int indices,
shared vertices.  One JSON line of statistics goes to stdout (and --stats).

Requirements: Debian's python3-vtk9 and python3-numpy.
"""

import argparse
import json
import os
import sys
import time

import numpy as np
import vtk
from vtkmodules.util.numpy_support import vtk_to_numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plymesh  # noqa: E402


def read_volume(path):
    r = vtk.vtkNIFTIImageReader()
    r.SetFileName(path)
    r.Update()
    # Prefer sform (the "aligned" transform) and fall back to qform, as most
    # NIfTI tools do.
    m = r.GetSFormMatrix() or r.GetQFormMatrix()
    world = None
    if m is not None:
        world = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
    return r, world


def _morph(mask_img, radius_vox, dilate):
    """Binary dilation/erosion with an ellipsoidal kernel of the given radii."""
    f = vtk.vtkImageContinuousDilate3D() if dilate else vtk.vtkImageContinuousErode3D()
    f.SetInputData(mask_img)
    f.SetKernelSize(*[2 * int(round(r)) + 1 for r in radius_vox])
    f.Update()
    return f.GetOutput()


def outer_envelope(img, iso, close_mm, core_mm, spacing):
    """Return a copy of img whose only ISO crossing is the outer surface.

    On a T1 head the scalp is bright but the skull and CSF under it are dark,
    so an iso value on the real skin edge also yields the skull's surfaces,
    joined to the skin by noise tunnels (high genus, 2-3x the area).  Here:
    threshold at ISO, close small gaps, flood-fill the outside from a corner,
    and raise every voxel more than core_mm inside that region above ISO.
    Voxels near the skin keep their measured intensity, so the surface still
    sits at the sub-voxel ISO crossing rather than on a blocky mask.
    """
    from vtkmodules.util.numpy_support import numpy_to_vtk
    dims = img.GetDimensions()
    val = vtk_to_numpy(img.GetPointData().GetScalars()).astype(np.float32)

    def as_image(arr):
        m = vtk.vtkImageData()
        m.CopyStructure(img)
        m.GetPointData().SetScalars(numpy_to_vtk(arr, deep=True))
        return m

    mask = as_image((val > iso).astype(np.uint8) * 255)
    r_close = [close_mm / s for s in spacing]
    closed = _morph(_morph(mask, r_close, True), r_close, False)

    # Outside = background connected to the (zero-padded) corner voxel.
    ff = vtk.vtkImageThresholdConnectivity()
    ff.SetInputData(closed)
    ext = img.GetExtent()
    seeds = vtk.vtkPoints()
    seeds.InsertNextPoint(*img.GetPoint(0))       # point 0 is the padded corner
    ff.SetSeedPoints(seeds)
    ff.ThresholdBetween(-1, 127)
    ff.SetInValue(255)
    ff.SetOutValue(0)
    ff.ReplaceInOn()
    ff.ReplaceOutOn()
    ff.Update()
    outside = vtk_to_numpy(ff.GetOutput().GetPointData().GetScalars())
    inside = as_image(np.where(outside == 0, 255, 0).astype(np.uint8))
    core = vtk_to_numpy(_morph(inside, [core_mm / s for s in spacing], False)
                        .GetPointData().GetScalars()) > 0
    del ext, dims
    out = val.copy()
    out[core] = max(float(val.max()), 2.0 * iso)
    return as_image(out)


def histogram(reader, bins=64):
    img = reader.GetOutput()
    a = vtk_to_numpy(img.GetPointData().GetScalars()).astype(np.float64)
    print(f"dims {img.GetDimensions()} spacing {img.GetSpacing()} "
          f"range [{a.min():g}, {a.max():g}] zero voxels {np.mean(a == 0):.1%}")
    nz = a[a != 0]
    h, e = np.histogram(nz, bins=bins)
    for i in range(bins):
        print(f"{e[i]:8.1f} .. {e[i + 1]:8.1f} {h[i]:10d} " + "#" * int(60 * h[i] / h.max()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("volume")
    ap.add_argument("iso", type=float, nargs="?")
    ap.add_argument("spacing", type=float, nargs="?",
                    help="isotropic resampling spacing in mm (0 = keep native)")
    ap.add_argument("out", nargs="?")
    ap.add_argument("--histogram", action="store_true", help="print histogram of non-zero voxels and exit")
    ap.add_argument("--sigma", type=float, default=0.0,
                    help="Gaussian pre-smoothing std-dev in mm (0 = none); suppresses voxel noise")
    ap.add_argument("--interp", choices=["linear", "cubic"], default="linear")
    ap.add_argument("--outer", type=float, default=0.0, metavar="MM",
                    help="keep only the outer envelope: voxels deeper than MM inside the "
                         "(closed, hole-filled) iso region are raised above ISO so interior "
                         "layers and tunnels vanish (0 = off)")
    ap.add_argument("--close-mm", type=float, default=2.0,
                    help="with --outer: radius of the morphological closing that seals thin "
                         "gaps before the outside is flood-filled")
    ap.add_argument("--all-regions", action="store_true", help="keep every connected piece")
    ap.add_argument("--no-pad", action="store_true",
                    help="do not zero-pad; surfaces touching the field of view then stay open")
    ap.add_argument("--voxel-coords", action="store_true", help="skip the NIfTI world transform")
    ap.add_argument("--raw", action="store_true",
                    help="resample in the volume's own type (an 8-bit scan stays 8-bit, so voxels equal "
                         "to ISO are common) and merge no points: the coincident vertices and zero-area "
                         "triangles a plain Marching Cubes makes there stay in the mesh")
    ap.add_argument("--stats", help="also write the statistics JSON here")
    ap.add_argument("--vtk-check-max", type=int, default=1_500_000, metavar="TRIS",
                    help="cross-check edge counts with vtkFeatureEdges up to this many triangles")
    a = ap.parse_args()

    t_start = time.perf_counter()
    reader, world = read_volume(a.volume)
    if a.histogram:
        histogram(reader)
        return
    if a.out is None or a.iso is None or a.spacing is None:
        ap.error("VOLUME ISO SPACING_MM OUT.ply are required")
    native = reader.GetOutput().GetSpacing()
    timings = {"read_s": time.perf_counter() - t_start}

    # Work in float so smoothing and interpolation do not quantise to the
    # input's 8-bit grid (that would put steps back into the surface).
    port = reader.GetOutputPort()
    if not a.raw:
        cast = vtk.vtkImageCast()
        cast.SetInputConnection(port)
        cast.SetOutputScalarTypeToFloat()
        port = cast.GetOutputPort()

    if not a.no_pad:
        npad = max(3, int(np.ceil(a.close_mm / min(native))) + 2) if a.outer > 0 else 3
        # Heads are often cropped at the neck or touch the box: a zero border
        # makes the isosurface close there instead of ending in an open rim.
        ext = reader.GetOutput().GetExtent()
        pad = vtk.vtkImageConstantPad()
        pad.SetInputConnection(port)
        pad.SetConstant(0.0)
        pad.SetOutputWholeExtent(ext[0] - npad, ext[1] + npad, ext[2] - npad,
                                 ext[3] + npad, ext[4] - npad, ext[5] + npad)
        port = pad.GetOutputPort()

    if a.sigma > 0:
        g = vtk.vtkImageGaussianSmooth()
        g.SetInputConnection(port)
        g.SetDimensionality(3)
        g.SetStandardDeviations(*[a.sigma / s for s in native])  # VTK wants voxel units
        g.SetRadiusFactors(3.0, 3.0, 3.0)
        port = g.GetOutputPort()

    t0 = time.perf_counter()
    if a.outer > 0:
        port.GetProducer().Update()
        outer_img = outer_envelope(port.GetProducer().GetOutputDataObject(0), a.iso,
                                   a.close_mm, a.outer, native)
        src_img = outer_img            # keep a reference; the pipeline holds none
        port = None
    else:
        src_img = None
    timings["outer_s"] = time.perf_counter() - t0

    if a.spacing > 0 and any(abs(s - a.spacing) > 1e-9 for s in native):
        rs = vtk.vtkImageResample()
        if port is None:
            rs.SetInputData(src_img)
        else:
            rs.SetInputConnection(port)
        for ax in range(3):
            rs.SetAxisOutputSpacing(ax, a.spacing)
        if a.interp == "cubic":
            rs.SetInterpolationModeToCubic()
        else:
            rs.SetInterpolationModeToLinear()
        port = rs.GetOutputPort()

    t0 = time.perf_counter()
    # Run the volume part on its own so the timing split is meaningful.
    if port is None:
        vol = src_img
    else:
        vol_alg = port.GetProducer()
        vol_alg.Update()
        vol = vol_alg.GetOutputDataObject(0)
    timings["resample_s"] = time.perf_counter() - t0
    dims = vol.GetDimensions()

    t0 = time.perf_counter()
    fe = vtk.vtkFlyingEdges3D()
    fe.SetInputData(vol)
    fe.SetValue(0, a.iso)
    fe.ComputeNormalsOff()       # we only want geometry; normals would be dropped anyway
    fe.ComputeGradientsOff()
    fe.ComputeScalarsOff()
    fe.Update()
    timings["isosurface_s"] = time.perf_counter() - t0
    raw_tris = fe.GetOutput().GetNumberOfPolys()

    t0 = time.perf_counter()
    src = fe.GetOutputPort()
    if not a.all_regions:
        # Drop specks (noise blobs, interior pockets) and keep the main surface.
        cf = vtk.vtkPolyDataConnectivityFilter()
        cf.SetInputConnection(src)
        cf.SetExtractionModeToLargestRegion()
        src = cf.GetOutputPort()
    if not a.raw:
        cl = vtk.vtkCleanPolyData()      # merges coincident points, drops unused ones
        cl.SetInputConnection(src)
        cl.SetTolerance(0.0)
        cl.PointMergingOn()
        src = cl.GetOutputPort()
    tf = vtk.vtkTriangleFilter()
    tf.SetInputConnection(src)
    tf.PassLinesOff()
    tf.PassVertsOff()
    tf.Update()
    timings["cleanup_s"] = time.perf_counter() - t0

    pts, tris = plymesh.from_vtk(tf.GetOutput())
    if a.raw:  # the points of the pieces left out are still there
        used = np.unique(tris)
        remap = np.full(len(pts), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        pts, tris = pts[used], remap[tris].astype(tris.dtype)
    del fe, vol  # free the volume before the numpy work on big meshes
    if world is not None and not a.voxel_coords:
        pts = pts @ world[:3, :3].T + world[:3, 3]
        if np.linalg.det(world[:3, :3]) < 0:      # mirroring transform flips winding
            tris = tris[:, ::-1].copy()
    # Orient outward: the signed volume of a closed outward surface is positive.
    p0, p1, p2 = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    signed_vol = np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0
    if signed_vol < 0:
        tris = tris[:, ::-1].copy()
        signed_vol = -signed_vol

    t0 = time.perf_counter()
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    plymesh.write_ply(a.out, pts, tris)
    timings["write_s"] = time.perf_counter() - t0
    make_s = time.perf_counter() - t_start  # everything up to a written file

    topo = plymesh.topology(pts, tris)
    # Cross-check the numpy edge counts with VTK's own feature-edge extractor.
    # Only on moderate meshes: vtkFeatureEdges in VTK 9.1 aborts with a
    # multi-GB allocation on some meshes of ~2 M triangles and more.
    vtk_check = {}
    if topo["triangles"] <= a.vtk_check_max:
        for kind in ("boundary", "nonmanifold"):
            fe_e = vtk.vtkFeatureEdges()
            fe_e.SetInputConnection(tf.GetOutputPort())
            fe_e.FeatureEdgesOff()
            fe_e.ManifoldEdgesOff()
            fe_e.SetBoundaryEdges(kind == "boundary")
            fe_e.SetNonManifoldEdges(kind == "nonmanifold")
            fe_e.Update()
            vtk_check[f"vtk_{kind}_edges"] = fe_e.GetOutput().GetNumberOfLines()

    lo, hi = pts.min(0), pts.max(0)
    stats = {
        "out": a.out,
        "volume": os.path.basename(a.volume),
        "iso": a.iso,
        "spacing_mm": a.spacing,
        "sigma_mm": a.sigma,
        "interp": a.interp,
        "raw": a.raw,
        "outer_mm": a.outer,
        "grid": list(dims),
        "raw_isosurface_tris": raw_tris,
        **topo,
        **vtk_check,
        "enclosed_volume_ml": signed_vol / 1000.0,
        "bbox_mm": [round(float(x), 2) for x in (*lo, *hi)],
        "make_s": round(make_s, 2),
        **{k: round(v, 2) for k, v in timings.items()},
        "peak_rss_mb": round(plymesh.peak_rss_mb(), 1),
    }
    line = json.dumps(stats)
    print(line)
    if a.stats:
        with open(a.stats, "w") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
