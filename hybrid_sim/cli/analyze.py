"""``hybrid-sim analyze BAG [--json] [--report DIR]``: summarise a recorded run (no ROS graph needed).

Exit status: 0 on success, 2 when the bag cannot be read (one-line error on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["add_arguments", "format_summary", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="rosbag2 bag folder (metadata.yaml + .mcap) or a bare .mcap file")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    parser.add_argument("--report", metavar="DIR", help="write PNG plots and a self-contained report.html to DIR")
    parser.add_argument("--allow-truncated", action="store_true",
                        help="analyse a bag without a summary (recorder killed) up to its last complete chunk")


def _num(v, fmt: str = ".3f", unit: str = "") -> str:
    if v is None:
        return "n/a"
    return f"{v:{fmt}}{(' ' + unit) if unit else ''}"


def format_summary(res) -> str:
    """The human-readable table of an AnalysisResult."""
    rows: list[tuple[str, str]] = []
    add = rows.append
    add(("bag", res.bag))
    if res.vehicle:
        add(("vehicle", res.vehicle))
    add(("duration", _num(res.duration_s, ".2f", "s")))
    add(("distance", _num(res.distance_m / 1000.0 if res.distance_m is not None else None, ".4f", "km")))
    add(("fuel", f"{_num(res.fuel_g, '.2f', 'g')}  ({_num(res.fuel_l, '.4f', 'L')}, "
                 f"density {_num(res.fuel_density_kg_l, '.3f', 'kg/L')})"))
    add(("fuel economy", f"{_num(res.fuel_l_per_100km, '.2f', 'L/100 km')}  {_num(res.mpg_us, '.1f', 'mpg (US)')}"))
    add(("SOC start / end", f"{_num(res.soc_start, '.4f')} / {_num(res.soc_end, '.4f')}"))
    add(("battery energy out", f"{_num(res.battery_energy_change_j / 1e3 if res.battery_energy_change_j is not None else None, '.1f', 'kJ')}"
                               f" ({res.battery_energy_source or 'n/a'})"))
    add(("SOC-corrected fuel", f"{_num(res.fuel_soc_corrected_g, '.2f', 'g')}  "
                               f"{_num(res.fuel_soc_corrected_l_per_100km, '.2f', 'L/100 km')}  "
                               f"{_num(res.mpg_us_soc_corrected, '.1f', 'mpg (US)')}"))
    if res.energy_j:
        for k, v in res.energy_j.items():
            add((f"energy: {k}", _num(v / 1e3, ".2f", "kJ")))
    add(("ledger closure (rel)", _num(res.energy_residual_rel, ".3e")))
    if res.regime_time_s:
        for k, v in sorted(res.regime_time_s.items(), key=lambda kv: -kv[1]):
            share = (res.regime_share or {}).get(k)
            count = (res.regime_count or {}).get(k, 0)
            add((f"regime: {k}", f"{v:.2f} s  ({100 * share:.1f} %, {count}x)" if share is not None else f"{v:.2f} s"))
    else:
        add(("regimes", "n/a"))
    add(("speed error max / rms", f"{_num(res.speed_error_max_mps, '.4f')} / {_num(res.speed_error_rms_mps, '.4f', 'm/s')}"))
    add(("kinematic residual eq.(4)", f"max {_num(res.kinematic_residual_max_rad_s, '.3e', 'rad/s')}, "
                                      f"rms {_num(res.kinematic_residual_rms_rad_s, '.3e')}  "
                                      f"(i = {_num(res.gear_ratio_i, '.6g')}, i_t = {_num(res.final_ratio, '.6g')}, "
                                      f"{res.gear_ratio_source or 'n/a'})"))
    add(("publish period (stamps)", f"mean {_num(res.loop_period_mean_s, '.6f', 's')}, std {_num(res.loop_period_std_s, '.2e')}, "
                                    f"min {_num(res.loop_period_min_s, '.6f')}, max {_num(res.loop_period_max_s, '.6f')}"))
    add(("publish period (log time)", f"mean {_num(res.log_period_mean_s, '.6f', 's')}, std {_num(res.log_period_std_s, '.2e')}, "
                                      f"max {_num(res.log_period_max_s, '.6f')}"))
    add(("loop", f"overruns {res.loop_overruns if res.loop_overruns is not None else 'n/a'}, "
                 f"steps {res.loop_steps if res.loop_steps is not None else 'n/a'}, mode {res.loop_mode or 'n/a'}"))
    counts = ", ".join(f"{t} {n}" for t, n in sorted(res.message_counts.items()))
    add(("messages", counts or "none"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def main(args: argparse.Namespace) -> int:
    from hybrid_sim.interface import topics
    from hybrid_sim.analysis import AnalysisError, compute, load_run

    try:
        extra = (topics.TORQUE_CMD, topics.DEMAND) if args.report else ()
        run = load_run(args.bag, extra_topics=extra, allow_truncated=args.allow_truncated)
        res = compute(run)
        report_path = None
        if args.report:
            from hybrid_sim.analysis.report import write_report

            report_path = write_report(run, args.report, result=res)
    except AnalysisError as exc:
        print(f"hybrid-sim analyze: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"hybrid-sim analyze: error: {exc.filename or args.bag}: {exc.strerror}", file=sys.stderr)
        return 2
    if res.truncated:
        print(f"hybrid-sim analyze: warning: {args.bag}: truncated file read up to its last complete chunk",
              file=sys.stderr)
    if args.json:
        print(json.dumps(res.to_json_dict(), indent=2, sort_keys=False))
    else:
        print(format_summary(res))
        if report_path is not None:
            print(f"report: {report_path}")
    return 0
