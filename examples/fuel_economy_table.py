#!/usr/bin/env python3
"""Fuel economy and speed tracking per vehicle and cycle, headless and SOC-balanced, against the
EPA and FASTSim references (a Markdown table).

    python examples/fuel_economy_table.py [--vehicles prius_gen2 prius_gen4] [--cycles udds hwfet nedc wltc]
                                          [--json results.json]

Each cycle is re-run from the previous run's final SOC until |ΔSOC| < 0.5 % (hybrid_sim.sim.headless.
soc_balanced).
"""

import argparse
import json

from hybrid_sim.sim.headless import soc_balanced

REFERENCES = {  # L/100 km (FASTSim 3.1.0, prius_gen4) or US mpg (EPA unadjusted, prius_gen2)
    ("prius_gen4", "udds"): ("FASTSim 3.1.0", 3.710),
    ("prius_gen4", "hwfet"): ("FASTSim 3.1.0", 3.350),
    ("prius_gen2", "udds"): ("EPA unadjusted city (FTP)", 235.215 / 66.7),
    ("prius_gen2", "hwfet"): ("EPA unadjusted highway", 235.215 / 65.4),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=["prius_gen2", "prius_gen4"])
    ap.add_argument("--cycles", nargs="+", default=["udds", "hwfet", "nedc", "wltc"])
    ap.add_argument("--json", help="also write the rows to this JSON file")
    args = ap.parse_args()
    rows = []
    print("| vehicle | cycle | L/100 km | mpg | reference | Δ | runs | ΔSOC % | err max able m/s | RMS m/s | transitions | engine starts |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for v in args.vehicles:
        for c in args.cycles:
            s = soc_balanced(v, c).summary
            ref = REFERENCES.get((v, c))
            delta = f"{(s['fuel_l_per_100km'] / ref[1] - 1) * 100:+.1f} %" if ref else ""
            reftxt = f"{ref[0]} {ref[1]:.3f}" if ref else "-"
            print(f"| {v} | {c} | {s['fuel_l_per_100km']:.3f} | {s['mpg_us']:.1f} | {reftxt} | {delta} | {s['soc_runs']} "
                  f"| {(s['soc_end'] - s['soc_start']) * 100:+.2f} | {s['speed_error_max_able_mps']:.3f} "
                  f"| {s['speed_error_rms_mps']:.3f} | {s['transitions']} | {s['engine_starts']} |", flush=True)
            rows.append({k: s[k] for k in ("vehicle", "cycle", "fuel_l_per_100km", "mpg_us", "soc_runs", "soc_start",
                                           "soc_end", "speed_error_max_mps", "speed_error_max_able_mps",
                                           "speed_error_rms_mps", "transitions", "engine_starts", "short_stays",
                                           "regime_time_s", "limit_ratio_max", "clamped_steps", "limited_time_s")})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
