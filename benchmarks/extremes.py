"""The formation presets at the ends of their parameter ranges: does each run reach its
figure's end time, how fast, or with what message does it stop?

    python benchmarks/extremes.py [--presets fig3_1 fig3_2] [--timeout 600] [--cells N]

One parameter at a time at each end of D 0.05-10, Mr 1-100, S0 0.05-0.95, chi_gs 0.5-4, the
rest as the preset has them; each run in its own process with a wall-time limit.  Prints a
table: preset, setting, status, time reached, steps, sweeps, rejected, wall time.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

SETTINGS = [("D", 0.05), ("D", 10.0), ("Mr", 1.0), ("Mr", 100.0), ("S0", 0.05), ("S0", 0.95),
            ("chi_gs", 0.5), ("chi_gs", 4.0)]


def run(preset, name, value, timeout, cells):
    out = tempfile.mkdtemp(prefix="extreme-")
    cmd = [sys.executable, "-m", "cavities", "run", "formation", "--preset", preset, "--set",
           f"{name}={value}", "--out", out, "--quiet"] + (["--cells", str(cells)] if cells else [])
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        code = "timeout"
    wall = time.perf_counter() - t0
    path = os.path.join(out, "result.json")
    if not os.path.exists(path):
        return {"status": f"no result ({code})", "wall": wall}
    meta = json.load(open(path))
    s = meta["stats"]
    return {"status": meta["status"], "t": meta["t_reached"], "t_end": meta["t_end"], "steps": s["steps"],
            "sweeps": s["sweeps"], "rejected": s["rejected"], "wall": wall, "message": meta.get("message", "")}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["fig3_1", "fig3_2"])
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--cells", type=int, default=None)
    a = ap.parse_args(argv)
    print("| preset | setting | status | t reached / t_end | steps | sweeps | rejected | wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for preset in a.presets:
        for name, value in SETTINGS:
            r = run(preset, name, value, a.timeout, a.cells)
            reached = f"{r['t']:.4g} / {r['t_end']:g}" if "t" in r else "-"
            print(f"| {preset} | {name} = {value:g} | {r['status']} | {reached} | {r.get('steps', '-')} | "
                  f"{r.get('sweeps', '-')} | {r.get('rejected', '-')} | {r['wall']:.0f} |", flush=True)
            if r.get("message"):
                print(f"|  |  | {r['message'][:150]} |  |  |  |  |  |", flush=True)


if __name__ == "__main__":
    main()
