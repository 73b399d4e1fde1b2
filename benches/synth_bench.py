#!/usr/bin/env python3
"""Same-invocation timings of `platformd synth` against numpy (docs/PERFORMANCE.md, issue 14).

`synth` mode, per run (the order rotates from run to run):
  - numpy: the blocked direct sum of the same components as the plan (the wave and the six DOF
    positions, Y_j(t) = sum_k c_jk cos(w_k t + phi_jk) = cos(w t) @ A - sin(w t) @ B with
    A = c cos phi, B = c sin phi, blocks of --numpy-block samples), computed in this process;
  - `platformd synth --format parquet --out DIR/synth.parquet` (all 19 columns);
  - `platformd synth` (CSV) to /dev/null through a pipe-less redirect, or with --csv-out FILE
    to that file (`--out FILE`, removed after each run: a tmpfs path times the kernel's copy
    of the text without a disk);
  - with --baseline-bin, the same CSV command of an older binary.
Prints per-run wall and CPU times (user + system over all threads: steadier than wall time on
a shared machine), min/median/max of each and of the per-run ratios, the load average
before and after each run, and JSON with everything (--json FILE). Before timing it checks that
numpy's sum matches platformd's CSV within 1e-9 sigma over the first samples.

`tick` mode: one 6-DOF evaluation (position, velocity, acceleration of 7 series) with numpy at
N bins (random coefficients; the cost depends on N only), per call, min/median/max of --runs.

Needs numpy (`pip install numpy`). Example:
  python3 benches/synth_bench.py synth --platformd target/release/platformd \\
      --baseline-bin /tmp/platformd-old --profile configs/storm.toml --runs 3
  python3 benches/synth_bench.py tick --bins 256 --runs 5
"""

import argparse
import datetime
import io
import json
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

SERIES = ["wave", "surge", "sway", "heave", "roll", "pitch", "yaw"]


def load_components(platformd, profile):
    """Run frequencies (N,) and A, B (N, 7) of the wave and six DOFs from `platformd plan`."""
    out = subprocess.run(
        [platformd, "plan", "--profile", profile, "--format", "json"],
        check=True,
        capture_output=True,
    ).stdout
    plan = json.loads(out)
    omega = np.array(plan["wave"]["omega_rad_s"])
    amp = [plan["wave"]["amplitude_m"]] + [plan["dof"][d]["amplitude"] for d in SERIES[1:]]
    phase = [plan["wave"]["phase_rad"]] + [plan["dof"][d]["phase_rad"] for d in SERIES[1:]]
    for d in SERIES[1:]:
        assert np.array_equal(np.array(plan["dof"][d]["omega_rad_s"]), omega)
    amp, phase = np.array(amp).T, np.array(phase).T
    return omega, amp * np.cos(phase), amp * np.sin(phase)


def numpy_direct(omega, a, b, rate_hz, samples, block):
    """Blocked direct sum: out[n, j] = sum_k A_kj cos(w_k t_n) - B_kj sin(w_k t_n)."""
    out = np.empty((samples, a.shape[1]))
    for first in range(0, samples, block):
        n = min(block, samples - first)
        wt = np.outer((first + np.arange(n)) / rate_hz, omega)
        out[first : first + n] = np.cos(wt) @ a - np.sin(wt) @ b
    return out


def check_against_platformd(args, omega, a, b):
    seconds = 60.0
    csv = subprocess.run(
        [args.platformd, "synth", "--profile", args.profile, "--duration-s", str(seconds),
         "--rate-hz", str(args.rate_hz)],
        check=True,
        capture_output=True,
    ).stdout
    got = np.loadtxt(io.BytesIO(csv), delimiter=",", skiprows=1)[:, 1:8]
    want = numpy_direct(omega, a, b, args.rate_hz, got.shape[0], args.numpy_block)
    sigma = np.sqrt(0.5 * (a**2 + b**2).sum(axis=0))
    worst = (np.abs(got - want) / np.maximum(sigma, 1e-300)).max()
    print(f"check: numpy vs platformd CSV over {got.shape[0]} samples: worst {worst:.2e} sigma")
    if worst > 1e-9:
        sys.exit("numpy and platformd disagree: not the same components")


def children_cpu_s():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(cmd, stdout=subprocess.DEVNULL):
    """Wall time and CPU time (user + system, all threads) of one run of `cmd`, s."""
    c, t = children_cpu_s(), time.perf_counter()
    subprocess.run(cmd, check=True, stdout=stdout)
    return time.perf_counter() - t, children_cpu_s() - c


def spread(xs):
    return {"min": min(xs), "median": statistics.median(xs), "max": max(xs)}


def fmt(s):
    return f"{s['min']:.3g} / {s['median']:.3g} / {s['max']:.3g}"


def synth(args):
    omega, a, b = load_components(args.platformd, args.profile)
    samples = int(np.ceil(args.duration_s * args.rate_hz - 1e-9))
    check_against_platformd(args, omega, a, b)
    os.makedirs(args.out_dir, exist_ok=True)
    common = ["synth", "--profile", args.profile, "--duration-s", str(args.duration_s),
              "--rate-hz", str(args.rate_hz)]
    pq_path = os.path.join(args.out_dir, "synth.parquet")
    csv_out = ["--out", args.csv_out] if args.csv_out else []
    jobs = {
        "numpy": None,
        "parquet": [args.platformd] + common + ["--format", "parquet", "--out", pq_path],
        "csv": [args.platformd] + common + csv_out,
    }
    if args.baseline_bin:
        jobs["baseline_csv"] = [args.baseline_bin] + common + csv_out
    names = list(jobs)
    runs = []
    for r in range(args.runs):
        order = names[r % len(names):] + names[: r % len(names)]
        load_before = os.getloadavg()
        times, cpu = {}, {}
        for name in order:
            if name == "numpy":
                c, t = time.process_time(), time.perf_counter()
                numpy_direct(omega, a, b, args.rate_hz, samples, args.numpy_block)
                times[name], cpu[name] = time.perf_counter() - t, time.process_time() - c
            else:
                times[name], cpu[name] = timed(jobs[name])
                if args.csv_out and name.endswith("csv"):
                    os.remove(args.csv_out)
        load_after = os.getloadavg()
        runs.append({"order": order, "s": times, "cpu_s": cpu, "load_before": load_before,
                     "load_after": load_after})
        print(f"run {r + 1}: " + ", ".join(
            f"{k} {times[k]:.2f} s (cpu {cpu[k]:.2f} s)" for k in order)
              + f"; load {load_before[0]:.2f} -> {load_after[0]:.2f}")
    summary = {name: spread([x["s"][name] for x in runs]) for name in names}
    cpu_summary = {name: spread([x["cpu_s"][name] for x in runs]) for name in names}
    pairs = [("parquet", "numpy"), ("csv", "numpy")]
    if args.baseline_bin:
        pairs.append(("baseline_csv", "csv"))
    ratios = {}
    for num, den in pairs:
        ratios[f"{num}/{den} wall"] = spread([x["s"][num] / x["s"][den] for x in runs])
        ratios[f"{num}/{den} cpu"] = spread([x["cpu_s"][num] / x["cpu_s"][den] for x in runs])
    loads = [x["load_before"][0] for x in runs] + [x["load_after"][0] for x in runs]
    print(f"\n{datetime.datetime.now().isoformat(timespec='seconds')}  {args.profile}, "
          f"{samples} samples at {args.rate_hz} Hz, N = {omega.size}, {args.runs} runs, "
          f"CSV to {args.csv_out or '/dev/null'}, "
          f"1-min load average {min(loads):.2f}-{max(loads):.2f}")
    print("wall time, s (min / median / max) | cpu time (user + sys), s:")
    for name in names:
        print(f"  {name:14s} {fmt(summary[name])} | {fmt(cpu_summary[name])}")
    print("per-run ratios (min / median / max):")
    for name, s in ratios.items():
        print(f"  {name:24s} {fmt(s)}")
    print(f"parquet file: {os.path.getsize(pq_path) / 2**20:.1f} MiB "
          f"({19 * 8 * samples / 2**20:.1f} MiB as raw doubles)")
    result = {"mode": "synth", "argv": sys.argv, "profile": args.profile, "samples": samples,
              "bins": int(omega.size), "runs": runs, "wall_s": summary, "cpu_s": cpu_summary, "ratios": ratios,
              "numpy": np.__version__, "date": datetime.datetime.now().isoformat()}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)


def tick(args):
    rng = np.random.default_rng(1)
    n = args.bins
    omega = np.sort(rng.uniform(0.05, 0.4, n))
    a, b = rng.normal(size=(n, 7)), rng.normal(size=(n, 7))
    w2 = omega * omega

    def evaluate(t):
        wt = omega * t
        c, s = np.cos(wt), np.sin(wt)
        pos = c @ a - s @ b
        vel = -((omega * s) @ a + (omega * c) @ b)
        acc = -((w2 * c) @ a - (w2 * s) @ b)
        return pos, vel, acc

    per_call = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        for i in range(args.calls):
            evaluate(i * 0.01)
        per_call.append((time.perf_counter() - t0) / args.calls)
    s = spread(per_call)
    print(f"{datetime.datetime.now().isoformat(timespec='seconds')}  numpy {np.__version__}, "
          f"one 6-DOF evaluation at N = {n}: {fmt({k: v * 1e6 for k, v in s.items()})} us "
          f"(min / median / max of {args.runs} runs of {args.calls} calls), "
          f"load average {os.getloadavg()[0]:.2f}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("synth")
    s.add_argument("--platformd", default="target/release/platformd")
    s.add_argument("--baseline-bin", help="an older platformd to time the same CSV command with")
    s.add_argument("--profile", default="configs/storm.toml")
    s.add_argument("--duration-s", type=float, default=86400.0)
    s.add_argument("--rate-hz", type=float, default=100.0)
    s.add_argument("--runs", type=int, default=3)
    s.add_argument("--numpy-block", type=int, default=4096)
    s.add_argument("--out-dir", default="/tmp/synth-bench")
    s.add_argument("--csv-out", help="write the CSV jobs to this file instead of /dev/null")
    s.add_argument("--json")
    t = sub.add_parser("tick")
    t.add_argument("--bins", type=int, default=256)
    t.add_argument("--runs", type=int, default=5)
    t.add_argument("--calls", type=int, default=20000)
    args = p.parse_args()
    synth(args) if args.mode == "synth" else tick(args)


if __name__ == "__main__":
    main()
