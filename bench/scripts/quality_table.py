#!/usr/bin/python3
"""Quality of pare against the baselines at equal output triangle counts; one table.

Usage (normally through bench/run_quality.sh):
    quality_table.py --build BUILD_DIR --input IN.ply [--ratios 2,3.5,8.5] [--keep DIR]
                     [--tools pare,meshopt,vtkpro,vtkquadric,openmesh,cgal] [--pare-extra "ARGS"]
                     [--json-out FILE]

Per ratio R the rows are, at the same output triangle count N where the tool can:
    pare            normal=on / normal=off  `pare decimate IN -o OUT --target-triangles N
                    [--no-normal-criterion] --chunk-triangles 0 --threads 1 -q --report`
                    (+ the --pare-extra arguments, shown in the setting column)
    vtkDecimatePro  preserve_topology=on (splitting off), `vtk_decimate.py --ratio tris_in/N`
    vtkQuadricDecimation  `vtk_decimate.py --quadric --ratio tris_in/N`; it cannot be
                    held to an exact count, so its own count is reported
    meshoptimizer   meshopt_simplify, target error FLT_MAX (the count is forced)
    OpenMesh        `openmesh_baseline --target-triangles N`: DecimaterT with ModQuadricT
                    alone (halfedge collapses, link condition checked), which may end a
                    triangle or two off N (on a closed mesh a collapse removes two)
    CGAL            `cgal_baseline --target-triangles N`: Surface_mesh_simplification's
                    edge_collapse with Lindstrom-Turk cost and placement (link condition
                    checked; the vertices move; vertices where several fans meet are split
                    first), which may end a triangle off N
N is settled first: meshoptimizer runs at R (it may stop a few triangles short of
round(tris_in/R)), vtkDecimatePro at meshoptimizer's count, and the two alternate
until they agree (at most 4 rounds). Without meshoptimizer (--tools) N is
round(tris_in/R) (vtkDecimatePro, if run, aims at it); without vtkDecimatePro
it is meshoptimizer's count. pare meets any count the topology allows. A row
whose count is not N says "count differs (+-k)" in the last column.
Each tool runs once per case; every output is measured against the input with
`pare compare IN OUT --json`. Columns:
    tris_out         the output's triangles
    target_met       pare: its report's target_met (yes/no); other tools: -
    hausdorff_mm     symmetric Hausdorff distance (the larger direction)
    mean_mm, rms_mm  mean and RMS surface distance, average of both directions
    normal_mean_deg  mean normal deviation, average of both directions
    normal_p95_deg   95th percentile of the normal deviation, the larger direction
    topology kept    yes when Euler characteristic, boundary loops and components
                     equal the input's and non-manifold edges did not grow; the
                     last column lists what changed (in->out)
    dec_s            seconds of the decimation alone: pare's report seconds_decimate,
                     the timed Update() for VTK, the timed meshopt_simplify call, the
                     timed decimater (initialize, decimate_to_faces, garbage_collection)
                     for OpenMesh, edge_collapse and collect_garbage for CGAL
                     (wall; the machine may be shared, so secondary here)
--json-out FILE writes every row (full precision, failures included) as JSON.
"""

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
PYTHON = os.environ.get("PYTHON", "/usr/bin/python3")
TOPOLOGY = ("euler", "boundary_loops", "components", "non_manifold_edges")
SHORT = {"euler": "euler", "boundary_loops": "loops", "components": "comps", "non_manifold_edges": "nm_e"}


# note: a peer that hangs must not hold up the table: CGAL's simplification
# walked forever around a vertex where two fans meet (Wuson at 20:1, a 563k
# cortex at 8.5:1) until cgal_baseline split such vertices; a run past this
# fails its row.
PEER_TIMEOUT_S = 600


def run(cmd, timeout=None):
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{os.path.basename(cmd[0])} did not finish in {timeout} s")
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


TOOLS = ("pare", "meshopt", "vtkpro", "vtkquadric", "openmesh", "cgal")
ERRORS = (RuntimeError, OSError, KeyError, ValueError)


def result(tris_out, dec_s, path, note="", target_met="-"):
    return {"tris_out": tris_out, "dec_s": dec_s, "path": path, "note": note, "target_met": target_met}


class Tools:
    def __init__(self, build, inp, tmp, selected, pare_extra):
        self.pare = os.path.join(build, "cli", "pare")
        self.meshopt = os.path.join(build, "bench", "meshopt_baseline")
        self.openmesh = os.path.join(build, "bench", "openmesh_baseline")
        self.cgal = os.path.join(build, "bench", "cgal_baseline")
        self.vtk = os.path.join(BENCH, "baselines", "vtk_decimate.py")
        self.inp, self.tmp = inp, tmp
        self.pare_extra = pare_extra
        self.use = set(selected)
        for key, prog, pkg in (("meshopt", self.meshopt, "libmeshoptimizer-dev"),
                               ("openmesh", self.openmesh, "libopenmesh-dev"),
                               ("cgal", self.cgal, "libcgal-dev")):
            if key in self.use and not os.access(prog, os.X_OK):
                print(f"note: {prog} not built ({pkg} missing?); skipping it", file=sys.stderr)
                self.use.discard(key)

    def out(self, name):
        return os.path.join(self.tmp, name + ".ply")

    def run_meshopt(self, ratio, out):
        kv = kv_line(run([self.meshopt, self.inp, "--ratio", ratio, "--target-error", "max", "-o", out]))
        return result(int(kv["tris_out"]), float(kv["median_s"]), out)

    def vtk_input(self):
        # vtk_decimate.py reads PLY only: another format goes through `pare weld`
        # once, which gives the welded mesh pare itself reads from an STL.
        if self.inp.lower().endswith(".ply"):
            return self.inp
        ply = os.path.join(self.tmp, "input_welded.ply")
        if not os.path.exists(ply):
            run([self.pare, "weld", self.inp, "-o", ply])
        return ply

    def run_vtk(self, ratio, out, quadric=False):
        mode = ["--quadric"] if quadric else ["--preserve-topology", "on"]
        kv = kv_line(run([PYTHON, self.vtk, self.vtk_input(), "--ratio", ratio] + mode + ["-o", out]))
        return result(int(kv["tris_out"]), float(kv["median_s"]), out)

    def run_count_peer(self, prog, n, out):
        """openmesh_baseline or cgal_baseline (the same command line and output line) at n triangles."""
        kv = kv_line(run([prog, self.inp, "--target-triangles", str(n), "-o", out],
                         timeout=PEER_TIMEOUT_S))
        rejected = int(kv.get("faces_rejected", "0"))
        split = int(kv.get("vertices_split", "0"))
        note = "; ".join(([f"{rejected} input faces rejected"] if rejected else [])
                         + ([f"{split} non-manifold vertices split"] if split else []))
        return result(int(kv["tris_out"]), float(kv["median_s"]), out, note)

    def run_pare(self, n, normal, out):
        rep = out + ".report.json"
        run([self.pare, "decimate", self.inp, "-o", out, "--target-triangles", str(n),
             "--chunk-triangles", "0", "--threads", "1", "-q", "--report", rep]
            + ([] if normal else ["--no-normal-criterion"]) + self.pare_extra)
        with open(rep) as f:
            r = json.load(f)
        met = r.get("target_met")
        return result(int(r["output_triangles"]), float(r["seconds_decimate"]), out,
                      target_met="-" if met is None else ("yes" if met else "no"))

    def compare(self, out):
        return json.loads(run([self.pare, "compare", self.inp, out, "--json"]))


def settle_count(tools, tris_in, ratio, tag):
    """Runs meshoptimizer and vtkDecimatePro (those selected) until they reach the same count.

    Returns (N, {key: result dict or exception}).
    """
    results = {}
    n = round(tris_in / ratio)
    use_meshopt, use_vtk = "meshopt" in tools.use, "vtkpro" in tools.use
    for rnd in range(4):
        if use_meshopt:
            path = tools.out(f"{tag}_meshopt_{rnd}")
            try:
                results["meshopt"] = tools.run_meshopt(ratio_for(tris_in, n), path)
                n = results["meshopt"]["tris_out"]
            except ERRORS as e:
                results["meshopt"] = e
        if not use_vtk:
            break
        if isinstance(results.get("vtk"), dict) and results["vtk"]["tris_out"] == n:
            break
        path = tools.out(f"{tag}_vtk_{rnd}")
        try:
            results["vtk"] = tools.run_vtk(ratio_for(tris_in, n), path)
        except ERRORS as e:
            results["vtk"] = e
            break
        print(f"#   ratio {ratio:g} round {rnd}: meshoptimizer {n if use_meshopt else '-'}, "
              f"vtkDecimatePro {results['vtk']['tris_out']}", file=sys.stderr, flush=True)
        if results["vtk"]["tris_out"] == n or not use_meshopt or isinstance(results.get("meshopt"), Exception):
            break
        # note: vtkDecimatePro with PreserveTopology on can stall far above the
        # count (4:1 where 8.5:1 was asked on a cortex); chasing it would put
        # every row at its count, so the others stay at the ratio asked.
        if results["vtk"]["tris_out"] > n * 1.02:
            break
        n = results["vtk"]["tris_out"]
    else:
        n = min(results["meshopt"]["tris_out"], results["vtk"]["tris_out"])
    return n, results


def topology_cells(cmp):
    a, b = cmp["a"], cmp["b"]
    kept = all(a[k] == b[k] for k in TOPOLOGY[:3]) and b["non_manifold_edges"] <= a["non_manifold_edges"]
    changed = [f"{SHORT[k]} {a[k]}→{b[k]}" for k in TOPOLOGY if a[k] != b[k]]
    return ("yes" if kept else "no"), ", ".join(changed)


def case_rows(tools, tris_in, ratio, tag):
    """All rows of one ratio: (tool, setting, result dict or exception), and N."""
    n, base = settle_count(tools, tris_in, ratio, tag)

    def attempt(fn, *args):
        try:
            return fn(*args)
        except ERRORS as e:
            return e

    extra = (" " + " ".join(tools.pare_extra)) if tools.pare_extra else ""
    rows = []
    if "pare" in tools.use:
        for normal in (True, False):
            path = tools.out(f"{tag}_pare_{'on' if normal else 'off'}")
            rows.append(("pare", ("normal=on" if normal else "normal=off") + extra,
                         attempt(tools.run_pare, n, normal, path)))
    if "vtkpro" in tools.use:
        rows.append(("vtkDecimatePro", "preserve_topology=on", base.get("vtk")))
    if "vtkquadric" in tools.use:
        rows.append(("vtkQuadricDecimation", "quadric",
                     attempt(tools.run_vtk, ratio_for(tris_in, n), tools.out(f"{tag}_vtkquadric"), True)))
    if "meshopt" in tools.use:
        rows.append(("meshoptimizer", "simplify,err=max", base.get("meshopt")))
    if "openmesh" in tools.use:
        rows.append(("OpenMesh", "quadric",
                     attempt(tools.run_count_peer, tools.openmesh, n, tools.out(f"{tag}_openmesh"))))
    if "cgal" in tools.use:
        rows.append(("CGAL", "lindstrom_turk",
                     attempt(tools.run_count_peer, tools.cgal, n, tools.out(f"{tag}_cgal"))))
    return n, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", required=True)
    ap.add_argument("--input", required=True)
    ap.add_argument("--ratios", default="2,3.5,8.5")
    ap.add_argument("--tools", default=",".join(TOOLS),
                    help="rows to run, comma-separated, of " + ",".join(TOOLS) + " (default all)")
    ap.add_argument("--pare-extra", default="", metavar="ARGS",
                    help='extra arguments for pare decimate in its rows, one string ("--foo 1 --bar")')
    ap.add_argument("--keep", help="keep the decimated meshes in this directory")
    ap.add_argument("--json-out", metavar="FILE", help="also write all rows to FILE as JSON")
    # `--pare-extra "--foo 1"`: argparse would take the value for an option, so glue it on.
    argv, i = [], 1
    while i < len(sys.argv):
        if sys.argv[i] == "--pare-extra" and i + 1 < len(sys.argv):
            argv.append("--pare-extra=" + sys.argv[i + 1])
            i += 2
        else:
            argv.append(sys.argv[i])
            i += 1
    a = ap.parse_args(argv)
    selected = [t.strip() for t in a.tools.split(",") if t.strip()]
    unknown = [t for t in selected if t not in TOOLS]
    if unknown or not selected:
        ap.error(f"--tools: unknown {', '.join(unknown) or '(none given)'}; choose from {','.join(TOOLS)}")
    ratios = [float(r) for r in a.ratios.split(",")]
    if any(not r >= 1 for r in ratios):
        ap.error("--ratios must all be >= 1")

    tmp = tempfile.mkdtemp(prefix="pare-quality-")
    records, tin = [], None
    try:
        tools = Tools(a.build, a.input, tmp, selected, shlex.split(a.pare_extra))
        tin = json.loads(run([tools.pare, "info", a.input, "--json"]))
        tris_in = int(tin["triangles"])
        print(f"# input {a.input}: {tris_in} triangles, euler {tin['euler_characteristic']}, "
              f"boundary loops {tin['boundary_loops']}, components {tin['components']}, "
              f"non-manifold edges {tin['non_manifold_edges']}; one run per case; "
              f"host {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}", flush=True)
        header = ("ratio", "tool", "setting", "tris_out", "target_met", "hausdorff_mm", "mean_mm", "rms_mm",
                  "normal_mean_deg", "normal_p95_deg", "topology kept", "dec_s", "changed / note")
        print("| " + " | ".join(header) + " |")
        print("|" + "|".join("---" for _ in header) + "|", flush=True)
        for ratio in ratios:
            tag = f"r{ratio:g}"
            n, rows = case_rows(tools, tris_in, ratio, tag)
            for tool, setting, res in rows:
                lead = (f"{ratio:g}", tool, setting)
                rec = {"ratio": ratio, "target_triangles": n, "tool": tool, "setting": setting}
                records.append(rec)
                try:
                    if isinstance(res, Exception):
                        raise res
                    if res is None:
                        raise RuntimeError("did not run")
                    c = tools.compare(res["path"])
                except ERRORS as e:
                    rec["error"] = str(e)
                    msg = " ".join(str(e).split()).replace("|", "/")  # one table line
                    print("| " + " | ".join(lead + ("-",) * 9) + f" | FAILED: {msg} |", flush=True)
                    continue
                kept, changed = topology_cells(c)
                note = res["note"]
                if res["tris_out"] != n:
                    note = "; ".join(x for x in (note, f"count differs ({res['tris_out'] - n:+d})") if x)
                rec.update(tris_out=res["tris_out"], target_met=res["target_met"],
                           hausdorff_mm=c["hausdorff"]["symmetric"],
                           mean_mm=c["mean_distance"]["symmetric"],
                           rms_mm=c["rms_distance"]["symmetric"],
                           normal_mean_deg=c["normal_deviation_mean_deg"]["symmetric"],
                           normal_p95_deg=c["normal_deviation_p95_deg"]["symmetric"],
                           topology_kept=kept, dec_s=res["dec_s"], changed=changed, note=note,
                           topology_out={k: c["b"][k] for k in TOPOLOGY})
                cells = lead + (str(res["tris_out"]), res["target_met"],
                                f"{rec['hausdorff_mm']:.3f}",
                                f"{rec['mean_mm']:.4f}",
                                f"{rec['rms_mm']:.4f}",
                                f"{rec['normal_mean_deg']:.2f}",
                                f"{rec['normal_p95_deg']:.2f}",
                                kept, f"{res['dec_s']:.2f}", "; ".join(x for x in (changed, note) if x))
                print("| " + " | ".join(cells) + " |", flush=True)
                if a.keep:
                    os.makedirs(a.keep, exist_ok=True)
                    kept_name = f"{tool}_{setting.split(',')[0].split(' ')[0]}_{tag}.ply"
                    shutil.copy(res["path"], os.path.join(a.keep, kept_name))
                    rec["kept"] = os.path.join(a.keep, kept_name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if a.json_out:
            keys = ("triangles", "euler_characteristic", "boundary_loops", "components", "non_manifold_edges")
            doc = {"input": a.input, "input_info": {k: tin[k] for k in keys} if tin else None,
                   "ratios": ratios, "tools": selected, "pare_extra": a.pare_extra,
                   "host_cores": os.cpu_count(), "load": os.getloadavg()[0], "rows": records}
            with open(a.json_out, "w") as f:
                json.dump(doc, f, indent=2)
                f.write("\n")


if __name__ == "__main__":
    main()
