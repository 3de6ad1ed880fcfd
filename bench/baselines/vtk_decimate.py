#!/usr/bin/python3
"""VTK decimation baselines on a PLY: vtkDecimatePro (Schroeder's vertex
decimation descendant) and, optionally, vtkQuadricDecimation (Garland-Heckbert).

Usage:
    vtk_decimate.py IN.ply --ratio R [--preserve-topology on|off] [--quadric]
                    [--runs N] [-o OUT.ply]

--ratio R asks for tris_in / R triangles: SetTargetReduction(1 - 1/R).
vtkDecimatePro settings: PreserveTopology as given; with it on, SplittingOff
as well (splitting would tear the mesh apart); BoundaryVertexDeletion,
FeatureAngle, MaximumError and the rest stay at VTK's defaults. With
PreserveTopology on, vtkDecimatePro may stop short of the target.
--quadric runs vtkQuadricDecimation at the same TargetReduction instead
(defaults otherwise; --preserve-topology does not apply).

Only the filter's Update() is timed (wall and process CPU); reading, the
numpy <-> VTK conversion and writing are not. The output is written as binary
PLY so `pare info --json OUT.ply` can check Euler characteristic, boundary
loops and non-manifold edges against the input. One line to stdout:
    tool=... setting=... tris_in=... tris_out=... target_tris=... ratio=...
    median_s=... min_s=... max_s=... cpu_s=... mtris_per_s=...
    rss_before_mb=... peak_rss_mb=... filter_peak_rss_mb=...
peak_rss_mb is the process's peak (getrusage, reading included);
filter_peak_rss_mb is the peak during the filter runs alone (the kernel's
high-water mark is reset first through /proc/self/clear_refs, Linux >= 4.0).

Requirements: Debian's python3-vtk9 and python3-numpy.
"""

import argparse
import os
import resource
import sys
import time

sys.dont_write_bytecode = True  # keep __pycache__ out of the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import plymesh  # noqa: E402
import vtk  # noqa: E402


def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def reset_peak_rss():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def hwm_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def make_filter(a, reduction, polydata):
    if a.quadric:
        f = vtk.vtkQuadricDecimation()
        f.SetTargetReduction(reduction)
        setting = "quadric"
    else:
        f = vtk.vtkDecimatePro()
        f.SetTargetReduction(reduction)
        if a.preserve_topology == "on":
            f.PreserveTopologyOn()
            f.SplittingOff()
            setting = "preserve_topology=on,splitting=off"
        else:
            f.PreserveTopologyOff()
            setting = "preserve_topology=off"
    f.SetInputData(polydata)
    return f, setting


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("--ratio", type=float, required=True, help="input/output triangles, >= 1")
    ap.add_argument("--preserve-topology", choices=["on", "off"], default="on")
    ap.add_argument("--quadric", action="store_true", help="vtkQuadricDecimation instead of vtkDecimatePro")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("-o", "--output")
    a = ap.parse_args()
    if a.ratio < 1 or a.runs < 1:
        ap.error("--ratio >= 1 and --runs >= 1")

    pts, tris = plymesh.read_ply(a.input)
    pd = plymesh.to_vtk(pts, tris)
    tris_in = len(tris)
    del pts, tris
    reduction = 1.0 - 1.0 / a.ratio

    rss_before = rss_mb()
    scoped = reset_peak_rss()
    wall, cpu = [], []
    out = None
    for _ in range(a.runs):
        out = None
        f, setting = make_filter(a, reduction, pd)
        c0, t0 = time.process_time(), time.perf_counter()
        f.Update()
        t1, c1 = time.perf_counter(), time.process_time()
        wall.append(t1 - t0)
        cpu.append(c1 - c0)
        out = f.GetOutput()
        del f
    filter_peak = hwm_mb() if scoped else float("nan")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    tris_out = out.GetNumberOfPolys()
    if a.output:
        opts, otris = plymesh.from_vtk(out)
        plymesh.write_ply(a.output, opts, otris)

    wall.sort()
    cpu.sort()
    med = wall[len(wall) // 2] if len(wall) % 2 else 0.5 * (wall[len(wall) // 2 - 1] + wall[len(wall) // 2])
    cmed = cpu[len(cpu) // 2] if len(cpu) % 2 else 0.5 * (cpu[len(cpu) // 2 - 1] + cpu[len(cpu) // 2])
    tool = "vtkQuadricDecimation" if a.quadric else "vtkDecimatePro"
    print(f"tool={tool} setting={setting} tris_in={tris_in} tris_out={tris_out} "
          f"target_tris={round(tris_in / a.ratio)} ratio={tris_in / max(tris_out, 1):.3f} "
          f"median_s={med:.4f} min_s={wall[0]:.4f} max_s={wall[-1]:.4f} cpu_s={cmed:.4f} "
          f"mtris_per_s={tris_in / med / 1e6:.3f} rss_before_mb={rss_before:.1f} "
          f"peak_rss_mb={peak:.1f} filter_peak_rss_mb={filter_peak:.1f}")


if __name__ == "__main__":
    main()
