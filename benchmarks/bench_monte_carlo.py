"""Benchmark: the Monte Carlo of the perturbed lattice (target: 1,000 draws on the Ch. VI
lattice in at most 5 minutes on the 2-core machine, with the peak memory stated).

    python benchmarks/bench_monte_carlo.py                       # 1,000 draws, 2 workers
    python benchmarks/bench_monte_carlo.py --draws 200 --case free
    python benchmarks/bench_monte_carlo.py --out reports/benchmarks/monte_carlo.txt \
        --plot reports/benchmarks     # the output and the histogram the docs include

Runs :func:`imsc_opt.sensitivity.monte_carlo.monte_carlo` on a local cluster (cluster
start, the nominal plans and every draw included in the wall time) and prints the wall
time, the draws per second, the seconds of a draw on its worker (median and largest), the
nominal plans' task, the failures, the summary, and the peak memory: the largest sum of
the resident memory of this process and all its descendants (scheduler in this process,
the nannies and the worker processes), sampled every 0.1 s.

``--out FILE`` also writes that output, headed by the command, the date and the load
average, to ``FILE`` (the documentation includes it); ``--plot DIR`` writes the
histogram (:func:`~imsc_opt.sensitivity.monte_carlo.plot_monte_carlo`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time

from timing import write_output


def _peak_rss(stop: threading.Event, out: dict) -> None:
    import psutil

    me = psutil.Process()
    while not stop.is_set():
        total = 0
        for p in [me, *me.children(recursive=True)]:
            try:
                total += p.memory_info().rss
            except psutil.Error:  # a process that ended between the listing and here
                pass
        out["peak"] = max(out.get("peak", 0), total)
        stop.wait(0.1)


def main(argv=None) -> int:
    from imsc_opt.sensitivity.monte_carlo import monte_carlo

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="ch6")
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="also write the output to this file")
    ap.add_argument("--plot", metavar="DIR", help="write the histogram into DIR")
    args = ap.parse_args(argv)
    lines = []
    stop, mem = threading.Event(), {}
    sampler = threading.Thread(target=_peak_rss, args=(stop, mem), daemon=True)
    sampler.start()
    t0 = time.perf_counter()
    res = monte_carlo(args.case, draws=args.draws, seed=args.seed, n_workers=args.workers)
    wall = time.perf_counter() - t0
    stop.set()
    sampler.join()
    secs = [float(r["seconds"]) for r in res.rows if r.get("seconds") is not None]
    s = res.summary
    lines.append(f"{res.case}: {res.draws} draws ({', '.join(res.parameters)} uniform "
          f"+-{100 * res.spread:g} %, seed {res.seed}) in {wall:.1f} s on {args.workers} "
          f"workers: {res.draws / wall:.1f} draws/s; {res.n_failed} failed")
    lines.append(f"  a draw on its worker: median {statistics.median(secs):.3f} s, largest "
          f"{max(secs):.3f} s; the nominal plans (one task): imsc fuel "
          f"{res.nominal.get('imsc_fuel', float('nan')):.6g}, global fuel "
          f"{res.nominal.get('global_fuel', float('nan')):.6g} lbf s")
    for col in ("imsc_controlled", "global_controlled", "imsc_uncontrolled",
                "global_uncontrolled", "imsc_spillover", "global_spillover"):
        d = s[col]
        lines.append(f"  {col:18s} median {d['median']:.3e}  p95 {d['p95']:.3e}  "
                     f"max {d['max']:.3e}")
    lines.append(f"  draws above {s['tolerance']:g} of the initial energy (controlled "
                 f"modes): IMSC {100 * s['imsc_fraction_above']:.1f} %, global optimum "
                 f"{100 * s['global_fraction_above']:.1f} %")
    lines.append(f"  peak memory (this process and its descendants): "
                 f"{mem.get('peak', 0) / 2**20:.0f} MiB")
    if args.plot:
        from imsc_opt.sensitivity.monte_carlo import plot_monte_carlo

        lines.append(f"  histogram: {plot_monte_carlo(res, args.plot)}")
    print("\n".join(lines))
    if args.out:
        write_output(args.out, "python benchmarks/bench_monte_carlo.py " +
                     " ".join(sys.argv[1:] if argv is None else argv), lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
