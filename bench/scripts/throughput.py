#!/usr/bin/env python3
"""Whole-process throughput of pare (2 and 1 threads) against meshoptimizer.

Called by bench/run_throughput.sh. Each round runs pare --threads 2, pare
--threads 1 and meshopt_baseline once each, in that order, under GNU time
(wall, user + system CPU, peak RSS); pare's --report gives its stage seconds.
meshopt_baseline runs with GLIBC_TUNABLES=glibc.malloc.hugetlb=1, as pare
runs itself.
Prints a line per run, then a markdown table of medians: wall, CPU, CPU/wall,
input triangles per second, pare's stages, the ratios meshoptimizer / pare
(2 threads) and pare 1 thread / 2 threads, whether the two pare outputs are
the same bytes, and the load average before and after.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def timed(cmd, time_file, env=None):
    full = ["/usr/bin/time", "-f", "%e %U %S %M", "-o", time_file] + cmd
    p = subprocess.run(full, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    wall, user, sys_s, rss_kb = open(time_file).read().split()[-4:]
    return {"wall": float(wall), "cpu": float(user) + float(sys_s), "rss_mb": int(rss_kb) / 1024.0,
            "stdout": p.stdout}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", required=True)
    ap.add_argument("--input", required=True)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--ratio", type=float, default=8.5)
    ap.add_argument("--keep", help="keep outputs and reports in this directory")
    a = ap.parse_args()

    pare = os.path.join(a.build, "cli", "pare")
    meshopt = os.path.join(a.build, "bench", "meshopt_baseline")
    have_meshopt = os.access(meshopt, os.X_OK)
    work = a.keep or tempfile.mkdtemp(prefix="pare_throughput_")
    os.makedirs(work, exist_ok=True)
    tfile = os.path.join(work, "time.txt")

    tools = [("pare t2", 2), ("pare t1", 1)] + ([("meshoptimizer", 0)] if have_meshopt else [])
    runs = {name: [] for name, _ in tools}
    load_before = os.getloadavg()
    tris_in = None
    same_bytes = True
    for k in range(a.runs):
        outs = {}
        for name, threads in tools:
            out = os.path.join(work, f"{name.replace(' ', '_')}.drc")
            if threads:
                rep = out + ".json"
                r = timed([pare, "decimate", a.input, "-o", out, "--ratio", str(a.ratio), "--threads", str(threads),
                           "-q", "--report", rep], tfile)
                j = json.load(open(rep))
                tris_in = j["input_triangles"]
                r["tris_out"] = j["output_triangles"]
                r["stages"] = {s: j["stages"][s]["seconds"] for s in ("read", "first_pass", "seam_pass", "write")}
                r["chunks"] = [p["chunks"] for p in j["passes"]]
            else:
                # pare restarts itself with glibc's heaps on transparent huge
                # pages (cli/main.cpp); the baseline gets the same (it took
                # 0.89 of its time with them on the 8.2M scalp).
                env = dict(os.environ)
                if "glibc.malloc.hugetlb" not in env.get("GLIBC_TUNABLES", ""):
                    env["GLIBC_TUNABLES"] = ":".join(
                        x for x in (env.get("GLIBC_TUNABLES", ""), "glibc.malloc.hugetlb=1") if x)
                r = timed([meshopt, a.input, "--ratio", str(a.ratio), "-o", out], tfile, env)
                fields = dict(f.split("=", 1) for f in r["stdout"].split() if "=" in f)
                r["tris_out"] = int(fields.get("tris_out", 0))
                tris_in = tris_in or int(fields.get("tris_in", 0))
            outs[name] = open(out, "rb").read()
            runs[name].append(r)
            extra = f" stages={r['stages']} chunks={r['chunks']}" if threads else ""
            print(f"run {k + 1} {name:14s} wall={r['wall']:.2f}s cpu={r['cpu']:.2f}s rss={r['rss_mb']:.0f}MB "
                  f"tris_out={r['tris_out']}{extra}", flush=True)
        same_bytes = same_bytes and outs["pare t1"] == outs["pare t2"]
    load_after = os.getloadavg()

    med = lambda name, key: statistics.median(r[key] for r in runs[name])
    print()
    print(f"input {a.input}: {tris_in} triangles, ratio {a.ratio}, medians of {a.runs} (whole processes)")
    print()
    print("| run | wall s | CPU s | CPU/wall | M input tris/s | read | first pass | seam pass | write | peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, threads in tools:
        wall, cpu = med(name, "wall"), med(name, "cpu")
        st = ([f"{statistics.median(r['stages'][s] for r in runs[name]):.2f}" for s in
               ("read", "first_pass", "seam_pass", "write")] if threads else ["", "", "", ""])
        print(f"| {name} | {wall:.2f} | {cpu:.2f} | {cpu / wall:.2f} | {tris_in / wall / 1e6:.2f} | "
              + " | ".join(st) + f" | {med(name, 'rss_mb'):.0f} |")
    print()
    if have_meshopt:
        print(f"meshoptimizer / pare (2 threads), wall: {med('meshoptimizer', 'wall') / med('pare t2', 'wall'):.2f}")
    print(f"pare 1 thread / 2 threads, wall: {med('pare t1', 'wall') / med('pare t2', 'wall'):.2f}")
    print(f"pare outputs the same bytes for 1 and 2 threads: {'yes' if same_bytes else 'NO'}")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} (on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
