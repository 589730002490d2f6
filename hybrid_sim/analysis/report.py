"""``--report DIR``: PNG plots (matplotlib, Agg backend) and one self-contained ``report.html``
(the files: docs/analysis.md, "Report")."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from hybrid_sim.interface import topics as T

from .errors import output_folder
from .metrics import AnalysisResult, load_vehicle, number_text, regime_stays, summary_rows
from .series import RunData

MAX_POINTS = 20_000  # per line: longer series are decimated by a stride for plotting


def _dec(*arrays: np.ndarray) -> list[np.ndarray]:
    n = arrays[0].size
    step = max(1, n // MAX_POINTS)
    return [a[::step] for a in arrays]


def _plot(path: Path, draw, *data, nrows: int, height: float) -> Path:
    """Draw ``draw(axes, *data)`` on ``nrows`` stacked axes and save the figure as PNG ``path``."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, 1, figsize=(10, height * nrows), sharex=nrows > 1, squeeze=False)
    draw([a[0] for a in axes], *data)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _no_data(ax, what: str) -> None:
    ax.text(0.5, 0.5, f"no data: {what}", ha="center", va="center", transform=ax.transAxes, color="0.4")


def _speed(axes, run: RunData, res: AnalysisResult) -> None:
    (ax,) = axes
    if run.odometry is not None:
        t, v = _dec(run.odometry.t_s, run.odometry["speed_mps"])
        ax.plot(t, v * 3.6, label="speed", lw=1.2)
    if run.target is not None:
        t, v = _dec(run.target.t_s, run.target["speed_mps"])
        ax.plot(t, v * 3.6, label="target", lw=1.0, ls="--")
    if run.odometry is None and run.target is None:
        _no_data(ax, f"{T.ODOMETRY}, {T.TARGET_SPEED}")
    ax.set(xlabel="time [s]", ylabel="speed [km/h]", title="Vehicle speed and target")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")


def _shafts(axes, run: RunData, res: AnalysisResult) -> None:
    (ax,) = axes
    j = run.joints
    if j is not None:
        for name in run.joint_names:
            key = f"velocity.{name}"
            if key in j.fields:
                t, w = _dec(j.t_s, j[key])
                ax.plot(t, w * 60.0 / (2 * np.pi), label=name, lw=1.0)
        ax.legend(loc="best")
    else:
        _no_data(ax, T.JOINT_STATES)
    ax.set(xlabel="time [s]", ylabel="shaft speed [rpm]", title="Shaft speeds of the members")
    ax.grid(alpha=0.3)


def _torques(axes, run: RunData, res: AnalysisResult) -> None:
    ax, axb = axes
    j = run.joints
    c = run.torque_cmd
    lines = [0, 0]
    for k, (target, names) in enumerate(((ax, ("engine", "mg1", "mg2")), (axb, ("wheel", "brake")))):
        for name in names:
            key = f"effort.{name}"
            if j is not None and key in j.fields:
                t, m = _dec(j.t_s, j[key])
                target.plot(t, m, lw=1.0, label=f"{name} (applied)")
                lines[k] += 1
            if c is not None and key in c.fields:
                t, m = _dec(c.t_s, c[key])
                target.plot(t, m, ls=":", lw=1.0, label=f"{name} (command)")
                lines[k] += 1
    for k, target in enumerate((ax, axb)):
        if lines[k]:
            target.legend(loc="best", fontsize=8, ncol=2)
        else:
            _no_data(target, T.JOINT_STATES)
        target.grid(alpha=0.3)
    ax.set(ylabel="machine torque [N·m]", title="Torques: engine (carrier), MG1 (sun), MG2 (its shaft); brakes at the wheels")
    axb.set(ylabel="brake torque [N·m]\n(wheel: signed, applied)", xlabel="time [s]")


def _battery(axes, run: RunData, res: AnalysisResult) -> None:
    b = run.battery
    if b is not None:
        t, soc, cur, volt = _dec(b.t_s, b["soc"], b["current_a"], b["voltage_v"])
        axes[0].plot(t, soc, color="tab:green")
        axes[1].plot(t, cur, color="tab:red")
        axes[2].plot(t, volt, color="tab:blue")
    else:
        for ax in axes:
            _no_data(ax, T.BATTERY)
    axes[0].set(ylabel="SOC [-]", title="Traction battery")
    axes[1].set_ylabel("current [A]\n(< 0 discharging)")
    axes[2].set(ylabel="voltage [V]", xlabel="time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)


def _regimes(axes, run: RunData, res: AnalysisResult) -> None:
    import matplotlib
    from matplotlib.patches import Patch

    (ax,) = axes
    end_s = res.duration_s or 0.0
    stays = regime_stays(run.regime_t_s, run.regime_names, end_s) if run.regime_names else []
    iv = [(a, b, n) for a, b, n in stays if b > a]
    names = sorted({n for _, _, n in iv})
    cmap = matplotlib.colormaps["tab10"]
    colours = {n: cmap(k % 10) for k, n in enumerate(names)}
    for a, b, n in iv:
        ax.axvspan(a, b, color=colours[n], alpha=0.35, lw=0)
    if run.odometry is not None:
        t, v = _dec(run.odometry.t_s, run.odometry["speed_mps"])
        ax.plot(t, v * 3.6, color="k", lw=1.0, label="speed")
    if not iv:
        _no_data(ax, T.REGIME)
    handles = [Patch(color=colours[n], alpha=0.5, label=n) for n in names]
    if handles:
        ax.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8,
                  ncol=min(len(handles), 6), frameon=False)
    ax.set_xlim(0, max(end_s, 1e-9))
    ax.set(xlabel="time [s]", ylabel="speed [km/h]")
    ax.set_title("Regime timeline", loc="left")


def _engine_map(axes, run: RunData, res: AnalysisResult) -> None:
    (ax,) = axes
    p = load_vehicle(res.vehicle)
    if p is not None:
        e = p.engine
        w = np.linspace(e.min_running_speed_rad_s, e.max_speed_rad_s, 80)
        tmax = np.array([e.max_torque_nm(x) for x in w])
        tq = np.linspace(1.0, float(tmax.max()), 60)
        W, TQ = np.meshgrid(w, tq)
        bsfc = e.bsfc_g_per_kwh(W, TQ)
        bsfc = np.where(TQ <= np.interp(W, w, tmax), bsfc, np.nan)
        best = float(np.nanmin(bsfc))
        levels = np.round(best * np.array([1.01, 1.03, 1.06, 1.1, 1.2, 1.35, 1.6, 2.0, 3.0]))
        cs = ax.contour(W * 60 / (2 * np.pi), TQ, bsfc, levels=levels, cmap="viridis_r", linewidths=0.8)
        ax.clabel(cs, fmt="%d", fontsize=7)
        ax.plot(w * 60 / (2 * np.pi), tmax, color="k", lw=1.5, label="full load")
        ax.set_title(f"Engine operating points over the BSFC map [g/kWh] ({p.name})")
    else:
        ax.set_title("Engine operating points (vehicle unknown: no fuel map)")
    j = run.joints
    if j is not None and "velocity.engine" in j.fields and "effort.engine" in j.fields:
        w1, m1 = j["velocity.engine"], j["effort.engine"]
        on = np.isfinite(w1) & np.isfinite(m1) & (w1 > 1.0) & (m1 > 0.0)
        if on.any():
            x, y = _dec(w1[on], m1[on])
            ax.scatter(x * 60 / (2 * np.pi), y, s=4, alpha=0.4, color="tab:red", label="operating points")
    ax.set(xlabel="engine speed [rpm]", ylabel="engine torque [N·m]")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right")


def _energy(axes, run: RunData, res: AnalysisResult) -> None:
    (ax,) = axes
    if res.energy_j:
        labels, vals = list(res.energy_j), np.array(list(res.energy_j.values())) / 1e3
        colours = ["tab:green" if v >= 0 else "tab:red" for v in vals]
        ax.barh(labels, vals, color=colours)
        ax.invert_yaxis()
        for k, v in enumerate(vals):
            ax.text(v, k, f" {v:.1f}", va="center", ha="left" if v >= 0 else "right", fontsize=8)
        ax.axvline(0, color="k", lw=0.8)
    else:
        _no_data(ax, T.LEDGER_STATUS)
    ax.set(xlabel="energy over the run [kJ]", title="Energy by component (ledger)")
    ax.grid(alpha=0.3, axis="x")


PLOTS = {  # file name: (drawer, rows of axes, height of a row, inches)
    "speed": (_speed, 1, 4.0),
    "shafts": (_shafts, 1, 4.0),
    "torques": (_torques, 2, 3.0),
    "battery": (_battery, 3, 2.4),
    "regimes": (_regimes, 1, 3.2),
    "engine_map": (_engine_map, 1, 5.0),
    "energy": (_energy, 1, 4.5),
}


def optimal_rows(o: dict) -> list[tuple[str, str]]:
    """The (label, text) rows of the score against the fuel floor."""
    return [
        ("fuel vs optimal", f"{number_text(o['fuel_vs_optimal'], '.3f')}  (run {number_text(o['run_fuel_g_soc_corrected'], '.2f', 'g')} "
                            f"SOC-corrected, floor {number_text(o['optimal_fuel_g'], '.2f', 'g')}: {o['optimal_source']})"),
        ("charge balance", number_text(o['charge_balance_soc'], '+.4f', 'SOC')),
        ("engine starts", f"{number_text(o['engine_starts_per_km'], '.2f', 'per km')}  "
                          f"(optimum {number_text(o['optimal_engine_starts_per_km'], '.2f', 'per km')})"),
        ("tracking error", f"RMS {number_text(o['tracking_error_rms_mps'], '.3f', 'm/s')}, "
                           f"max {number_text(o['tracking_error_max_mps'], '.3f', 'm/s')}"),
    ]


def format_optimal(o: dict) -> str:
    """The lines of the score against the fuel floor (``analyze --optimal``)."""
    return "\n".join(f"{label:<17}  {text}" for label, text in optimal_rows(o))


def _vs_optimal(axes, run: RunData, trajectory) -> None:
    """SOC and engine power of the run beside the optimum's."""
    ax_soc, ax_p = axes
    t_opt = trajectory["t_s"]
    if run.battery is not None:
        ax_soc.plot(run.battery.t_s, run.battery["soc"] * 100.0, label="run", lw=1.0)
    ax_soc.plot(t_opt, trajectory["soc"] * 100.0, label="optimum (DP)", lw=1.0, ls="--")
    ax_soc.set_ylabel("SOC, %")
    ax_soc.legend(loc="best")
    j = run.joints
    if j is not None and "effort.engine" in j.fields and "velocity.engine" in j.fields:
        ax_p.plot(j.t_s, np.nan_to_num(j["velocity.engine"] * j["effort.engine"]) / 1000.0, label="run", lw=0.8)
    else:
        _no_data(ax_p, "joint states")
    ax_p.step(t_opt, trajectory["engine_speed_rad_s"] * trajectory["engine_torque_nm"] / 1000.0, where="post",
              label="optimum (DP)", lw=0.8)
    ax_p.set(ylabel="engine power, kW", xlabel="time, s")
    ax_p.legend(loc="best")


def _html(res: AnalysisResult, images: dict[str, Path], optimal: dict | None = None) -> str:
    rows = [f"<tr><th>{html.escape(label)}</th><td>{html.escape(text)}</td></tr>"
            for label, text in summary_rows(res) + (optimal_rows(optimal) if optimal else [])]
    imgs = []
    for name, p in images.items():
        b64 = base64.b64encode(p.read_bytes()).decode("ascii")
        imgs.append(f'<h2>{html.escape(name)}</h2>\n<img alt="{html.escape(name)}" src="data:image/png;base64,{b64}">')
    js = html.escape(json.dumps({**res.to_json_dict(), **(optimal or {})}, indent=2))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>hybrid_sim run report</title>
<style>body{{font-family:sans-serif;max-width:1040px;margin:auto;padding:1em}}
table{{border-collapse:collapse}}th,td{{text-align:left;padding:2px 10px;border-bottom:1px solid #ddd;vertical-align:top}}
img{{max-width:100%}}pre{{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}}</style></head>
<body><h1>hybrid_sim run report</h1>
<p>{html.escape(res.bag)}</p>
<table>
{chr(10).join(rows)}
</table>
{chr(10).join(imgs)}
<h2>JSON</h2><pre>{js}</pre>
</body></html>
"""


def write_report(run: RunData, out_dir: str | Path, res: AnalysisResult, optimal: tuple[dict, object] | None = None) -> Path:
    """Write the plots and ``report.html`` of a loaded run (with ``/powertrain/torque_cmd``) and its figures
    to ``out_dir``; returns the HTML path. ``optimal``: (figures, trajectory) of
    ``hybrid_sim.optimal.score.score``, shown with a plot of SOC and engine power beside the optimum."""
    out = output_folder(out_dir, "report")
    images = {name: _plot(out / f"{name}.png", draw, run, res, nrows=nrows, height=height)
              for name, (draw, nrows, height) in PLOTS.items()}
    if optimal is not None:
        images["vs optimum (DP)"] = _plot(out / "optimal.png", _vs_optimal, run, optimal[1], nrows=2, height=3.2)
    page = out / "report.html"
    page.write_text(_html(res, images, optimal[0] if optimal is not None else None), encoding="utf-8")
    return page
