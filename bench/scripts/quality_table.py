#!/usr/bin/python3
"""Quality of pare against the baselines at equal output triangle counts; one table.

Usage (normally through bench/run_quality.sh):
    quality_table.py --build BUILD_DIR --input IN.ply [--ratios 2,3.5,8.5] [--keep DIR]

Per ratio R the rows are, all at the same output triangle count N:
    pare            normal=on / normal=off  `pare decimate IN -o OUT --target-triangles N
                    [--no-normal-criterion] --chunk-triangles 0 --threads 1 -q --report`
    vtkDecimatePro  preserve_topology=on (splitting off), `vtk_decimate.py --ratio tris_in/N`
    meshoptimizer   meshopt_simplify, target error FLT_MAX (the count is forced)
N is settled first: meshoptimizer runs at R (it may stop a few triangles short of
round(tris_in/R)), vtkDecimatePro at meshoptimizer's count, and the two alternate
until they agree (at most 4 rounds); pare meets any count exactly. Each tool runs
once per case; every output is measured against the input with
`pare compare IN OUT --json`. Columns:
    tris_out         the output's triangles
    hausdorff_mm     symmetric Hausdorff distance (the larger direction)
    mean_mm, rms_mm  mean and RMS surface distance, average of both directions
    normal_mean_deg  mean normal deviation, average of both directions
    normal_p95_deg   95th percentile of the normal deviation, the larger direction
    topology kept    yes when Euler characteristic, boundary loops and components
                     equal the input's and non-manifold edges did not grow; the
                     last column lists what changed (in->out)
    dec_s            seconds of the decimation alone: pare's report seconds_decimate,
                     the timed Update() for VTK, the timed meshopt_simplify call
                     (wall; the machine may be shared, so secondary here)
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
PYTHON = os.environ.get("PYTHON", "/usr/bin/python3")
TOPOLOGY = ("euler", "boundary_loops", "components", "non_manifold_edges")
SHORT = {"euler": "euler", "boundary_loops": "loops", "components": "comps", "non_manifold_edges": "nm_e"}


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{os.path.basename(cmd[0])} failed ({p.returncode}): {p.stderr.strip()[-500:]}")
    return p.stdout


def kv_line(text):
    """The last key=value line of a program's stdout, as a dict."""
    lines = [ln for ln in text.splitlines() if "=" in ln and not ln.startswith("#")]
    if not lines:
        raise RuntimeError("no key=value line in the output")
    return dict(tok.split("=", 1) for tok in lines[-1].split())


def ratio_for(tris_in, n):
    """A --ratio string whose round(tris_in / ratio) is exactly n."""
    r = tris_in / n
    assert round(tris_in / r) == n
    return repr(r)


class Tools:
    def __init__(self, build, inp, tmp):
        self.pare = os.path.join(build, "cli", "pare")
        self.meshopt = os.path.join(build, "bench", "meshopt_baseline")
        self.vtk = os.path.join(BENCH, "baselines", "vtk_decimate.py")
        self.inp, self.tmp = inp, tmp
        self.has_meshopt = os.access(self.meshopt, os.X_OK)

    def out(self, name):
        return os.path.join(self.tmp, name + ".ply")

    def run_meshopt(self, ratio, out):
        kv = kv_line(run([self.meshopt, self.inp, "--ratio", ratio, "--target-error", "max", "-o", out]))
        return int(kv["tris_out"]), float(kv["median_s"]), ""

    def run_vtk(self, ratio, out):
        kv = kv_line(run([PYTHON, self.vtk, self.inp, "--ratio", ratio, "--preserve-topology", "on", "-o", out]))
        return int(kv["tris_out"]), float(kv["median_s"]), ""

    def run_pare(self, n, normal, out):
        rep = out + ".report.json"
        run([self.pare, "decimate", self.inp, "-o", out, "--target-triangles", str(n),
             "--chunk-triangles", "0", "--threads", "1", "-q", "--report", rep]
            + ([] if normal else ["--no-normal-criterion"]))
        with open(rep) as f:
            r = json.load(f)
        note = "" if r.get("target_met", True) else "target not met"
        return int(r["output_triangles"]), float(r["seconds_decimate"]), note

    def compare(self, out):
        return json.loads(run([self.pare, "compare", self.inp, out, "--json"]))


def settle_count(tools, tris_in, ratio, tag):
    """Runs meshoptimizer and vtkDecimatePro until they reach the same count.

    Returns (N, {key: (tris_out, dec_s, note, path) or exception}).
    """
    results = {}
    n = round(tris_in / ratio)
    for rnd in range(4):
        if tools.has_meshopt:
            path = tools.out(f"{tag}_meshopt_{rnd}")
            try:
                results["meshopt"] = tools.run_meshopt(ratio_for(tris_in, n), path) + (path,)
                n = results["meshopt"][0]
            except (RuntimeError, OSError, KeyError, ValueError) as e:
                results["meshopt"] = e
        if isinstance(results.get("vtk"), tuple) and results["vtk"][0] == n:
            break
        path = tools.out(f"{tag}_vtk_{rnd}")
        try:
            results["vtk"] = tools.run_vtk(ratio_for(tris_in, n), path) + (path,)
        except (RuntimeError, OSError, KeyError, ValueError) as e:
            results["vtk"] = e
            break
        print(f"#   ratio {ratio:g} round {rnd}: meshoptimizer {n}, vtkDecimatePro {results['vtk'][0]}",
              file=sys.stderr, flush=True)
        if results["vtk"][0] == n or not tools.has_meshopt or isinstance(results.get("meshopt"), Exception):
            break
        n = results["vtk"][0]
    else:
        n = min(results["meshopt"][0], results["vtk"][0])
    if isinstance(results.get("vtk"), tuple) and results["vtk"][0] != n:
        results["vtk"] = results["vtk"][:2] + ("count differs",) + results["vtk"][3:]
    return n, results


def topology_cells(cmp):
    a, b = cmp["a"], cmp["b"]
    kept = all(a[k] == b[k] for k in TOPOLOGY[:3]) and b["non_manifold_edges"] <= a["non_manifold_edges"]
    changed = [f"{SHORT[k]} {a[k]}→{b[k]}" for k in TOPOLOGY if a[k] != b[k]]
    return ("yes" if kept else "no"), ", ".join(changed)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", required=True)
    ap.add_argument("--input", required=True)
    ap.add_argument("--ratios", default="2,3.5,8.5")
    ap.add_argument("--keep", help="keep the decimated meshes in this directory")
    a = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="pare-quality-")
    try:
        tools = Tools(a.build, a.input, tmp)
        tin = json.loads(run([tools.pare, "info", a.input, "--json"]))
        tris_in = int(tin["triangles"])
        print(f"# input {a.input}: {tris_in} triangles, euler {tin['euler_characteristic']}, "
              f"boundary loops {tin['boundary_loops']}, components {tin['components']}, "
              f"non-manifold edges {tin['non_manifold_edges']}; one run per case; "
              f"host {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}", flush=True)
        if not tools.has_meshopt:
            print(f"note: {tools.meshopt} not built (libmeshoptimizer-dev missing?); skipping it",
                  file=sys.stderr)
        header = ("ratio", "tool", "setting", "tris_out", "hausdorff_mm", "mean_mm", "rms_mm",
                  "normal_mean_deg", "normal_p95_deg", "topology kept", "dec_s", "changed / note")
        print("| " + " | ".join(header) + " |")
        print("|" + "|".join("---" for _ in header) + "|", flush=True)
        for ratio in [float(r) for r in a.ratios.split(",")]:
            tag = f"r{ratio:g}"
            n, base = settle_count(tools, tris_in, ratio, tag)
            rows = []
            for normal in (True, False):
                path = tools.out(f"{tag}_pare_{'on' if normal else 'off'}")
                try:
                    res = tools.run_pare(n, normal, path) + (path,)
                except (RuntimeError, OSError, KeyError, ValueError) as e:
                    res = e
                rows.append(("pare", "normal=on" if normal else "normal=off", res))
            rows.append(("vtkDecimatePro", "preserve_topology=on", base.get("vtk")))
            if tools.has_meshopt:
                rows.append(("meshoptimizer", "simplify,err=max", base.get("meshopt")))
            for tool, setting, res in rows:
                lead = (f"{ratio:g}", tool, setting)
                try:
                    if isinstance(res, Exception):
                        raise res
                    tris_out, dec_s, note, path = res
                    c = tools.compare(path)
                except (RuntimeError, OSError, KeyError, ValueError) as e:
                    print("| " + " | ".join(lead + ("-",) * 8) + f" | FAILED: {e} |", flush=True)
                    continue
                kept, changed = topology_cells(c)
                cells = lead + (str(tris_out),
                                f"{c['hausdorff']['symmetric']:.3f}",
                                f"{c['mean_distance']['symmetric']:.4f}",
                                f"{c['rms_distance']['symmetric']:.4f}",
                                f"{c['normal_deviation_mean_deg']['symmetric']:.2f}",
                                f"{c['normal_deviation_p95_deg']['symmetric']:.2f}",
                                kept, f"{dec_s:.2f}", "; ".join(x for x in (changed, note) if x))
                print("| " + " | ".join(cells) + " |", flush=True)
                if a.keep:
                    os.makedirs(a.keep, exist_ok=True)
                    shutil.copy(path, os.path.join(a.keep, f"{tool}_{setting.split(',')[0]}_{tag}.ply"))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
