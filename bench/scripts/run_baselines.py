#!/usr/bin/python3
"""Runs pare and the baselines on one mesh at fixed ratios and prints one table.

Usage (normally through bench/run_baselines.sh):
    run_baselines.py --build BUILD_DIR --input IN.ply [--ratios 2,8.5] [--runs 3]
                     [--with-quadric] [--with-sloppy] [--keep DIR] [--json-out FILE]

Per ratio R the rows are:
    pare            normal=on / normal=off  `pare decimate IN -o OUT --ratio R --threads 1 -q --report`
    vtkDecimatePro  preserve_topology=on,splitting=off / preserve_topology=off
    meshoptimizer   meshopt_simplify to round(tris/R) triangles, target error FLT_MAX
    (optional)      vtkQuadricDecimation, meshopt_simplifySloppy
Every row is --runs separate processes under GNU time (/usr/bin/time); the
table shows medians. Columns:
    dec_s       seconds of the decimation alone: pare's report seconds_decimate,
                the timed Update() for VTK, the timed meshopt_simplify call
    proc_cpu_s  user+sys CPU seconds of the whole process (GNU time)
    proc_wall_s wall seconds of the whole process, reading and writing included
    rss_mb      the process's peak RSS (GNU time); Python+VTK processes carry
                ~200 MB for the interpreter, VTK and the numpy copy of the input
    dec_mb      memory the decimation itself added: pare's engine_peak_bytes
                (its own arrays), and for VTK and meshoptimizer the RSS high-water
                mark during the call minus the RSS just before it
    error_mm    the tool's own error figure, not comparable across tools: pare's
                max_error_bound_mm (largest accumulated distance bound held by a
                vertex), meshoptimizer's result_error x meshopt_simplifyScale
                (its quadric error estimate); vtkDecimatePro reports none
    euler, loops, comps   input -> output: Euler characteristic, boundary loops,
                components (`pare info --json` on the written output)
    nm_e, nm_v, dup, degen  non-manifold edges and vertices, duplicate and
                degenerate triangles in the output
    topo        yes when euler, loops and comps are unchanged and none of
                nm_e, nm_v, dup, degen grew
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
PYTHON = os.environ.get("PYTHON", "/usr/bin/python3")
GNU_TIME = "/usr/bin/time"


def run_timed(cmd, tmp):
    """Runs cmd under GNU time; returns (stdout, wall_s, cpu_s, peak_rss_mb)."""
    tf = os.path.join(tmp, "time.txt")
    p = subprocess.run([GNU_TIME, "-o", tf, "-f", "%e %U %S %M"] + cmd,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    with open(tf) as f:
        wall, user, sys_, maxrss_kb = f.read().split()[-4:]
    return p.stdout, float(wall), float(user) + float(sys_), int(maxrss_kb) / 1024.0


def kv_line(text):
    """The last key=value line of a program's stdout, as a dict."""
    lines = [ln for ln in text.splitlines() if "=" in ln and not ln.startswith("#")]
    return dict(tok.split("=", 1) for tok in lines[-1].split())


def info(build, path):
    p = subprocess.run([os.path.join(build, "cli", "pare"), "info", path, "--json"],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, check=True)
    return json.loads(p.stdout)


def configs(a, build, inp, ratio, tmp):
    """[(tool, setting, command, output path, pare report path)] for one ratio."""
    pare = os.path.join(build, "cli", "pare")
    meshopt = os.path.join(build, "bench", "meshopt_baseline")
    vtk = [PYTHON, os.path.join(BENCH, "baselines", "vtk_decimate.py"), inp, "--ratio", f"{ratio:g}"]
    rows = [
        ("pare", "normal=on", [pare, "decimate", inp, "--ratio", f"{ratio:g}", "--threads", "1", "-q"]),
        ("pare", "normal=off", [pare, "decimate", inp, "--ratio", f"{ratio:g}", "--no-normal-criterion",
                                "--threads", "1", "-q"]),
        ("vtkDecimatePro", "preserve_topology=on", vtk + ["--preserve-topology", "on"]),
        ("vtkDecimatePro", "preserve_topology=off", vtk + ["--preserve-topology", "off"]),
    ]
    if os.access(meshopt, os.X_OK):
        rows.append(("meshoptimizer", "simplify,err=max",
                     [meshopt, inp, "--ratio", f"{ratio:g}", "--target-error", "max"]))
        if a.with_sloppy:
            rows.append(("meshoptimizer", "sloppy,err=max", [meshopt, inp, "--ratio", f"{ratio:g}", "--sloppy"]))
    else:
        print(f"note: {meshopt} not built (libmeshoptimizer-dev missing?); skipping it", file=sys.stderr)
    if a.with_quadric:
        rows.append(("vtkQuadricDecimation", "defaults", vtk + ["--quadric"]))
    out = []
    for i, (tool, setting, cmd) in enumerate(rows):
        path = os.path.join(tmp, f"out_r{ratio:g}_{i}.ply")
        rep = path + ".report.json"
        cmd = cmd + ["-o", path] + (["--report", rep] if tool == "pare" else [])
        out.append((tool, setting, cmd, path, rep))
    return out


def measure(tool, stdout, rep):
    """(tris_out, dec_s, dec_mb, note) from one run's own output."""
    if tool == "pare":
        with open(rep) as f:
            r = json.load(f)
        note = "" if r.get("target_met", True) else "target not met"
        return (int(r["output_triangles"]), float(r["seconds_decimate"]),
                r.get("engine_peak_bytes", float("nan")) / 2**20,
                float(r.get("max_error_bound_mm", float("nan"))), note)
    kv = kv_line(stdout)
    if tool == "meshoptimizer":
        dec_mb = float(kv["call_peak_rss_mb"]) - float(kv["rss_before_mb"])
        err = float(kv["error_mm"])
    else:
        dec_mb = float(kv["filter_peak_rss_mb"]) - float(kv["rss_before_mb"])
        err = float("nan")
    return int(kv["tris_out"]), float(kv["median_s"]), dec_mb, err, ""


def topo_kept(tin, tout):
    same = all(tin[k] == tout[k] for k in ("euler_characteristic", "boundary_loops", "components"))
    no_worse = all(tout[k] <= tin[k] for k in ("non_manifold_edges", "non_manifold_vertices",
                                               "duplicate_triangles", "degenerate_triangles"))
    return same and no_worse


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", required=True)
    ap.add_argument("--input", required=True)
    ap.add_argument("--ratios", default="2,8.5")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--with-quadric", action="store_true")
    ap.add_argument("--with-sloppy", action="store_true")
    ap.add_argument("--keep", help="keep the decimated meshes in this directory")
    ap.add_argument("--json-out", help="also write every row as a JSON line here")
    a = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="pare-bench-")
    try:
        tin = info(a.build, a.input)
        print(f"# input {a.input}: {tin['triangles']} triangles, {tin['vertices']} vertices, "
              f"euler {tin['euler_characteristic']}, boundary loops {tin['boundary_loops']}, "
              f"components {tin['components']}; medians of {a.runs} runs; "
              f"host {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}", flush=True)
        header = ("tool", "setting", "ratio", "tris_out", "dec_s", "proc_cpu_s", "proc_wall_s", "rss_mb",
                  "dec_mb", "error_mm", "euler", "loops", "comps", "nm_e", "nm_v", "dup", "degen", "topo", "note")
        print("| " + " | ".join(header) + " |")
        print("|" + "|".join("---" for _ in header) + "|", flush=True)
        results = []
        for ratio in [float(r) for r in a.ratios.split(",")]:
            rtext = f"{ratio:g}"
            for tool, setting, cmd, out, rep in configs(a, a.build, a.input, ratio, tmp):
                runs = []
                try:
                    for _ in range(a.runs):
                        stdout, wall, cpu, rss = run_timed(cmd, tmp)
                        tris_out, dec_s, dec_mb, err, note = measure(tool, stdout, rep)
                        runs.append((tris_out, dec_s, cpu, wall, rss, dec_mb, err, note))
                except (RuntimeError, OSError, KeyError, ValueError) as e:
                    # One broken tool must not cost the other rows.
                    first = str(e).strip().splitlines()
                    print(f"| {tool} | {setting} | {rtext} | " + " | ".join("-" * 15)
                          + f" | FAILED: {first[-1] if first else e} |", flush=True)
                    print(f"{tool} {setting} failed: {e}", file=sys.stderr)
                    continue
                counts = {r[0] for r in runs}
                tout = info(a.build, out)
                med = [statistics.median(r[j] for r in runs) for j in range(1, 7)]
                note = runs[-1][7]
                if len(counts) > 1:
                    note = (note + "; " if note else "") + f"tris_out varies {sorted(counts)}"
                row = {
                    "tool": tool, "setting": setting, "ratio": ratio, "tris_out": runs[-1][0],
                    "dec_s": med[0], "proc_cpu_s": med[1], "proc_wall_s": med[2], "rss_mb": med[3],
                    "dec_mb": med[4], "error_mm": med[5],
                    "euler": [tin["euler_characteristic"], tout["euler_characteristic"]],
                    "loops": [tin["boundary_loops"], tout["boundary_loops"]],
                    "comps": [tin["components"], tout["components"]],
                    "nm_e": tout["non_manifold_edges"], "nm_v": tout["non_manifold_vertices"],
                    "dup": tout["duplicate_triangles"], "degen": tout["degenerate_triangles"],
                    "topo": topo_kept(tin, tout), "note": note,
                }
                results.append(row)
                cells = (tool, setting, rtext, str(row["tris_out"]), f"{row['dec_s']:.2f}",
                         f"{row['proc_cpu_s']:.2f}", f"{row['proc_wall_s']:.2f}", f"{row['rss_mb']:.0f}",
                         f"{row['dec_mb']:.0f}",
                         "-" if row["error_mm"] != row["error_mm"] else f"{row['error_mm']:.3g}", "%d→%d" % tuple(row["euler"]), "%d→%d" % tuple(row["loops"]),
                         "%d→%d" % tuple(row["comps"]), str(row["nm_e"]), str(row["nm_v"]),
                         str(row["dup"]), str(row["degen"]), "yes" if row["topo"] else "no", note)
                print("| " + " | ".join(cells) + " |", flush=True)
                if a.keep:
                    os.makedirs(a.keep, exist_ok=True)
                    shutil.copy(out, os.path.join(a.keep, f"{tool}_{setting.replace(',', '_')}_r{rtext}.ply"))
        if a.json_out:
            with open(a.json_out, "w") as f:
                for row in results:
                    f.write(json.dumps(row) + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
