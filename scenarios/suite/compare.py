#!/usr/bin/env python3
"""Native engine vs SUMO on every suite case: 3 seeds each, means, relative differences, PASS/FAIL.

Usage: scenarios/suite/compare.py [--end S] [--controller program] [--seeds 0,1,2] [--suite DIR]
                                  [--json FILE] [case ...]
Runs `greentime simulate --sumocfg <case>/run.sumocfg --controller C --format json --seed S
[--backend sumo]` for every case and seed and prints a Markdown table, one row per case, each cell
"native mean / SUMO mean (relative difference)" (tolerances: 3% delay, queue, CO2, fuel; 0.3%
throughput). Exits 1 if a check fails. Needs `cargo build --release` first.
"""
import argparse, json, os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
METRICS = [("delay_s_per_veh", "delay (s/veh)", 0.03), ("queue_veh", "queue (veh)", 0.03),
           ("co2_g_per_veh", "CO2 (g/veh)", 0.03), ("fuel_g_per_veh", "fuel (g/veh)", 0.03),
           ("throughput_veh", "throughput (veh)", 0.003)]


def cases(suite):
    return sorted(d for d in os.listdir(suite) if os.path.isfile(os.path.join(suite, d, "run.sumocfg")))


def run(bin_, suite, case, backend, seed, controller, end):
    cmd = [bin_, "simulate", "--sumocfg", os.path.join(os.path.relpath(suite, ROOT), case, "run.sumocfg"),
           "--controller", controller, "--format", "json", "--seed", str(seed), "--backend", backend]
    if end is not None:
        cmd += ["--end", str(end)]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{out.stderr}")
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cases", nargs="*")
    ap.add_argument("--end", type=int)
    ap.add_argument("--controller", default="program")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--bin", default=os.path.join(ROOT, "target/release/greentime"))
    ap.add_argument("--json", help="also write the per-run results here")
    ap.add_argument("--suite", default=HERE, help="directory of the cases (default: this script's)")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    raw, fails = {}, 0
    print("| case | " + " | ".join(name for _, name, _ in METRICS) + " | result |")
    print("|---|" + "---|" * len(METRICS) + "---|")
    suite = os.path.abspath(a.suite)
    for case in a.cases or cases(suite):
        runs = {b: [run(a.bin, suite, case, b, s, a.controller, a.end) for s in seeds] for b in ("native", "sumo")}
        raw[case] = runs
        cells, bad = [], []
        for key, name, tol in METRICS:
            n = sum(r[key] for r in runs["native"]) / len(seeds)
            s = sum(r[key] for r in runs["sumo"]) / len(seeds)
            d = (n - s) / s if s else 0.0
            ok = abs(d) <= tol
            if not ok:
                bad.append(name.split(" ")[0])
            cells.append(f"{n:.2f} / {s:.2f} ({100*d:+.2f}%)" + ("" if ok else " **FAIL**"))
        fails += len(bad)
        print(f"| {case} | " + " | ".join(cells) + f" | {'PASS' if not bad else 'FAIL (' + ', '.join(bad) + ')'} |")
        sys.stdout.flush()
    print(f"\ntolerances: {', '.join(f'{name.split(chr(32))[0]} {100*tol:.1f}%' for _, name, tol in METRICS)}; "
          f"means of seeds {a.seeds}; controller {a.controller}" + (f"; --end {a.end}" if a.end is not None else ""))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(raw, f, indent=1)
    print(f"{fails} check(s) failed")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
