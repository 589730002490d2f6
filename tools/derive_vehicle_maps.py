"""Derive the engine fuel maps and the machine efficiency maps of the shipped vehicle YAMLs from the
published tables they come from (copied below verbatim, with their repository and commit), and
print the YAML blocks. The derivations are stated in docs/model.md ("Sources of the maps"):

- Gen 2 engine: ADVISOR FC_PRIUS_JPN.m (1NZ-FXE, ANL test data), g/s over rpm × lb-ft. The source's
  cells above its full-load torque are clamped copies; they are replaced by the source's own
  constant fuel step per torque column (the map is linear in torque at every speed), continued to
  the Gen 2 full-load torque (111 N·m), and a 0 N·m column is added the same way. Rows 4500 and
  5000 rpm (the Gen 2 engine revs to 5000 rpm, the source stops at 4000) continue the 3500 → 4000
  rpm rows linearly. No scaling.
- Gen 4 engine: the 2ZR-FXE BSFC map of Powertrain-Design Engine_73_kW.m (2010 Prius, provenance
  weak), fuel = BSFC·P. Its cells below 50 N·m imply a fuel rate that falls with torque (e.g. 0.370
  → 0.326 g/s from 30 to 40 N·m at 1000 rpm), which no engine does: they are replaced by the
  least-squares line through the 50–100 N·m cells at that speed, anchored at the 50 N·m cell. The
  0 rpm row (BSFC of zero power) is dropped. The whole map is scaled by 0.3894/0.40 so that its
  best efficiency is Toyota's 40 % for the Gen 4 engine (the source's own best, 215 g/kWh, is 38.9 %
  at 43.0 MJ/kg: Gen 3's 38.5 %).
- Machines: ADVISOR MC_PRIUS_JPN (Gen 1 MG2, NREL test, ×0.95 inverter) and GC_PRIUS_JPN (Gen 1
  MG1, ×0.95) for Gen 2; the "ORNL 2010 Prius" map of Powertrain-Design Motor_int.m for Gen 4 (MG1:
  the same map at the file's generator convention, torque scaled). Efficiency over |speed| × |torque|
  (the sources are mirror-symmetric); torque axes scaled to the machine's rated torque (efficiency
  preserved at the scaled torque); the ω = 0 row and T = 0 column (placeholders in the sources) are
  dropped; beyond the source's top speed the last row is held to the machine's maximum speed.

Run: python tools/derive_vehicle_maps.py   (prints YAML; the shipped files hold its output)
"""

from __future__ import annotations

import math

import numpy as np

RPM = math.pi / 30.0
LHV_G = 43.0e3  # J/g, the vehicles' fuel_lhv_j_per_kg / 1000

# ---- ADVISOR_555 c99ec0850f04662c0aec9f9d52d8e279e9b60e17 data/fuel_converter/FC_PRIUS_JPN.m
FC_SPD_RPM = [1000, 1250, 1500, 1750, 2000, 2250, 2500, 2750, 3000, 3250, 3500, 4000]
FC_TRQ_LBFT = [6.3, 12.5, 18.8, 25.1, 31.3, 37.6, 43.9, 50.1, 56.4, 62.7, 68.9, 75.2]
FC_MAX_LBFT = [57, 60.5, 62.5, 64, 65.9, 67.2, 68.5, 69.8, 71.1, 72.4, 73.7, 75.2]
FC_FUEL = [
    [0.1513, 0.1984, 0.2455, 0.2925, 0.3396, 0.3867, 0.4338, 0.4808, 0.5279, 0.5279, 0.5279, 0.5279],
    [0.1834, 0.2423, 0.3011, 0.3599, 0.4188, 0.4776, 0.5365, 0.5953, 0.6541, 0.6689, 0.6689, 0.6689],
    [0.2145, 0.2851, 0.3557, 0.4263, 0.4969, 0.5675, 0.6381, 0.7087, 0.7793, 0.8146, 0.8146, 0.8146],
    [0.2451, 0.3274, 0.4098, 0.4922, 0.5746, 0.6570, 0.7393, 0.8217, 0.9041, 0.9659, 0.9659, 0.9659],
    [0.2759, 0.3700, 0.4642, 0.5583, 0.6525, 0.7466, 0.8408, 0.9349, 1.0291, 1.1232, 1.1232, 1.1232],
    [0.3076, 0.4135, 0.5194, 0.6253, 0.7312, 0.8371, 0.9430, 1.0490, 1.1549, 1.2608, 1.2873, 1.2873],
    [0.3407, 0.4584, 0.5761, 0.6937, 0.8114, 0.9291, 1.0468, 1.1645, 1.2822, 1.3998, 1.4587, 1.4587],
    [0.3773, 0.5068, 0.6362, 0.7657, 0.8951, 1.0246, 1.1540, 1.2835, 1.4129, 1.5424, 1.6395, 1.6395],
    [0.4200, 0.5612, 0.7024, 0.8436, 0.9849, 1.1261, 1.2673, 1.4085, 1.5497, 1.6910, 1.8322, 1.8322],
    [0.4701, 0.6231, 0.7761, 0.9290, 1.0820, 1.2350, 1.3880, 1.5410, 1.6940, 1.8470, 1.9999, 2.0382],
    [0.5290, 0.6938, 0.8585, 1.0233, 1.1880, 1.3528, 1.5175, 1.6823, 1.8470, 2.0118, 2.1766, 2.2589],
    [0.6789, 0.8672, 1.0555, 1.2438, 1.4321, 1.6204, 1.8087, 1.9970, 2.1852, 2.3735, 2.5618, 2.7501],
]
LBFT = 1.356  # the file's lbft2Nm

# ---- Powertrain-Design bc9730bbec3b4517b0feb070d7628e8c2e65d1aa .../Components/Engine_73_kW.m (eng_bsfc, g/kWh)
ZR_RPM = list(range(1000, 5201, 200))
ZR_TRQ = list(range(10, 151, 10))
ZR_BSFC = [
    [700, 592, 424, 280, 254, 243, 230, 225, 221, 226, 230, 236, 243, 245, 247],
    [700, 594, 423, 281, 254, 243, 230, 224, 219, 223, 228, 232, 241, 243, 246],
    [700, 596, 422, 282, 253, 242, 229, 224, 217, 221, 225, 230, 238, 242, 245],
    [680, 600, 421, 283, 253, 242, 229, 223, 216, 219, 223, 228, 235, 240, 244],
    [680, 600, 420, 284, 253, 242, 230, 223, 218, 217, 221, 226, 230, 238, 242],
    [690, 600, 420, 285, 254, 242, 231, 224, 219, 215, 219, 226, 228, 236, 241],
    [690, 600, 420, 286, 254, 243, 232, 225, 220, 216, 218, 225, 227, 234, 238],
    [690, 600, 420, 287, 255, 244, 233, 226, 221, 217, 217, 224, 226, 232, 234],
    [700, 600, 421, 288, 256, 244, 234, 227, 222, 218, 218, 224, 226, 230, 232],
    [700, 610, 424, 289, 257, 245, 236, 228, 223, 219, 219, 225, 227, 230, 233],
    [700, 612, 428, 289, 258, 246, 238, 229, 224, 221, 220, 226, 228, 232, 235],
    [700, 615, 430, 289, 259, 246, 240, 231, 226, 222, 222, 227, 228, 234, 238],
    [700, 617, 433, 292, 261, 247, 242, 233, 227, 224, 224, 228, 229, 235, 240],
    [700, 620, 437, 295, 263, 248, 245, 235, 229, 226, 227, 228, 231, 236, 242],
    [700, 622, 439, 300, 265, 249, 247, 237, 230, 227, 229, 229, 233, 237, 244],
    [700, 624, 441, 305, 267, 250, 249, 239, 233, 230, 231, 232, 235, 239, 246],
    [700, 628, 446, 310, 270, 252, 250, 241, 237, 231, 233, 235, 237, 241, 248],
    [700, 631, 448, 315, 272, 254, 251, 244, 241, 235, 236, 238, 239, 242, 249],
    [700, 635, 450, 320, 274, 255, 252, 248, 242, 242, 239, 240, 241, 243, 251],
    [710, 638, 452, 325, 276, 257, 254, 250, 244, 244, 241, 242, 242, 244, 253],
    [710, 640, 454, 330, 279, 259, 255, 252, 246, 245, 243, 244, 243, 244, 255],
    [700, 640, 455, 335, 282, 262, 257, 253, 248, 246, 244, 245, 245, 246, 257],
]
GEN4_PEAK_EFFICIENCY = 0.40  # Toyota, 2ZR-FXE of the 2016 Prius (maps.md 1d)

# ---- ADVISOR MC_PRIUS_JPN.m (Gen 1 MG2): speeds rpm, torques N·m >= 5 (mirror-symmetric), before ×0.95
MC_RPM = [500, 1000, 1500, 2000, 2500, 3000, 3500, 4000, 4500, 6000]
MC_TRQ = [5, 35, 65, 95, 125, 155, 185, 215, 245, 275, 305]
MC_EFF = [
    [0.87, 0.9, 0.85, 0.8, 0.76, 0.72, 0.68, 0.65, 0.62, 0.59, 0.56],
    [0.85, 0.94, 0.91, 0.89, 0.86, 0.83, 0.81, 0.78, 0.76, 0.74, 0.72],
    [0.83, 0.94, 0.93, 0.92, 0.9, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.82, 0.95, 0.95, 0.93, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.81, 0.95, 0.95, 0.94, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.81, 0.95, 0.96, 0.95, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.8, 0.95, 0.96, 0.95, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.8, 0.95, 0.95, 0.95, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.79, 0.95, 0.95, 0.95, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
    [0.79, 0.95, 0.95, 0.95, 0.92, 0.88, 0.86, 0.78, 0.76, 0.74, 0.72],
]
MC_MAX_NM = 305.0
# ---- ADVISOR GC_PRIUS_JPN.m (Gen 1 MG1): |speed| rpm 500..5500, torques >= 5, before ×0.95
GC_RPM = [500, 1000, 1500, 2000, 2500, 3000, 3500, 4000, 5500]
GC_TRQ = [5, 15, 25, 35, 45, 55]
GC_EFF = [
    [0.8, 0.77, 0.69, 0.63, 0.57, 0.52],
    [0.81, 0.84, 0.8, 0.76, 0.72, 0.68],
    [0.82, 0.87, 0.85, 0.82, 0.79, 0.76],
    [0.82, 0.89, 0.87, 0.85, 0.83, 0.8],
    [0.82, 0.89, 0.89, 0.87, 0.85, 0.83],
    [0.81, 0.9, 0.9, 0.89, 0.87, 0.85],
    [0.8, 0.9, 0.9, 0.9, 0.88, 0.87],
    [0.79, 0.9, 0.91, 0.9, 0.89, 0.88],
    [0.79, 0.9, 0.91, 0.9, 0.89, 0.88],
]
GC_MAX_NM = 55.0
# ---- Powertrain-Design Motor_int.m ("From Oak Ridge National Laboratory, 2010 Prius"): rpm 500..12000, N·m 10..200
PD_RPM = list(range(500, 12001, 500))
PD_TRQ = list(range(10, 201, 10))
PD_EFF = [
    [0.6, 0.68, 0.71, 0.72, 0.72, 0.72, 0.71, 0.7, 0.695, 0.68, 0.66, 0.65, 0.635, 0.61, 0.6, 0.6, 0.6, 0.58, 0.54, 0.46],
    [0.72, 0.785, 0.815, 0.822, 0.825, 0.827, 0.827, 0.825, 0.82, 0.804, 0.8, 0.786, 0.78, 0.765, 0.75, 0.742, 0.72, 0.7, 0.66, 0.65],
    [0.768, 0.82, 0.848, 0.858, 0.864, 0.865, 0.863, 0.854, 0.855, 0.85, 0.843, 0.84, 0.827, 0.821, 0.809, 0.798, 0.78, 0.769, 0.74, 0.735],
    [0.8, 0.859, 0.872, 0.882, 0.886, 0.888, 0.887, 0.881, 0.883, 0.882, 0.878, 0.877, 0.867, 0.869, 0.85, 0.84, 0.82, 0.811, 0.794, 0.794],
    [0.81, 0.861, 0.883, 0.896, 0.904, 0.906, 0.907, 0.902, 0.904, 0.901, 0.897, 0.894, 0.888, 0.883, 0.876, 0.868, 0.856, 0.85, 0.846, 0.846],
    [0.822, 0.872, 0.897, 0.908, 0.915, 0.918, 0.921, 0.923, 0.92, 0.917, 0.914, 0.908, 0.907, 0.901, 0.897, 0.892, 0.886, 0.886, 0.886, 0.886],
    [0.84, 0.88, 0.905, 0.916, 0.924, 0.927, 0.93, 0.931, 0.931, 0.93, 0.927, 0.921, 0.917, 0.912, 0.913, 0.913, 0.913, 0.913, 0.913, 0.913],
    [0.842, 0.886, 0.912, 0.925, 0.932, 0.936, 0.938, 0.94, 0.94, 0.94, 0.935, 0.932, 0.926, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922],
    [0.859, 0.9, 0.921, 0.936, 0.943, 0.946, 0.948, 0.947, 0.946, 0.944, 0.941, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938],
    [0.852, 0.909, 0.931, 0.947, 0.95, 0.951, 0.952, 0.951, 0.948, 0.946, 0.946, 0.946, 0.946, 0.946, 0.946, 0.946, 0.946, 0.946, 0.946, 0.946],
    [0.86, 0.91, 0.938, 0.948, 0.952, 0.951, 0.945, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94],
    [0.85, 0.91, 0.94, 0.948, 0.953, 0.951, 0.945, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938, 0.938],
    [0.87, 0.92, 0.941, 0.95, 0.953, 0.947, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943, 0.943],
    [0.882, 0.925, 0.943, 0.95, 0.95, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945],
    [0.882, 0.921, 0.94, 0.946, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945, 0.945],
    [0.88, 0.92, 0.938, 0.943, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94, 0.94],
    [0.88, 0.917, 0.934, 0.939, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937, 0.937],
    [0.88, 0.914, 0.932, 0.936, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935],
    [0.882, 0.92, 0.933, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935, 0.935],
    [0.883, 0.921, 0.933, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93, 0.93],
    [0.88, 0.919, 0.929, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927, 0.927],
    [0.87, 0.916, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926, 0.926],
    [0.864, 0.91, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923, 0.923],
    [0.84, 0.9, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922, 0.922],
]
PD_MAX_NM = 200.0


def gen2_engine() -> tuple[list[float], list[float], np.ndarray]:
    """(speeds rad/s, torques N·m, fuel g/s) for the 1NZ-FXE from FC_PRIUS_JPN (see module docstring)."""
    fuel = np.array(FC_FUEL)
    trq = np.array(FC_TRQ_LBFT) * LBFT
    torques = [0.0] + list(trq) + [111.0]
    rows = []
    for k in range(len(FC_SPD_RPM)):
        steps = np.diff(fuel[k])
        n_lin = 1 + int(np.argmax(np.abs(steps - steps[0]) > 5e-4)) if np.any(np.abs(steps - steps[0]) > 5e-4) else len(trq)
        last = n_lin - 1  # cells 0..last rise by the same step: the Willans line (the next ones are clamped)
        slope = (fuel[k, last] - fuel[k, 0]) / (trq[last] - trq[0])
        row = [fuel[k, 0] - slope * trq[0]]
        row += [fuel[k, j] if j <= last else fuel[k, last] + slope * (trq[j] - trq[last]) for j in range(len(trq))]
        row.append(fuel[k, last] + slope * (111.0 - trq[last]))
        rows.append(row)
    rows = np.array(rows)
    speeds = list(FC_SPD_RPM)
    d = (rows[-1] - rows[-2]) / (4000 - 3500)
    for rpm in (4500, 5000):
        rows = np.vstack([rows, rows[FC_SPD_RPM.index(4000)] + d * (rpm - 4000)])
        speeds.append(rpm)
    return [s * RPM for s in speeds], torques, rows


def gen4_engine() -> tuple[list[float], list[float], np.ndarray]:
    """(speeds rad/s, torques N·m, fuel g/s) for the 2ZR-FXE from Engine_73_kW (see module docstring)."""
    bsfc = np.array(ZR_BSFC, dtype=float)
    w = np.array(ZR_RPM) * RPM
    t = np.array(ZR_TRQ, dtype=float)
    fuel = bsfc * (w[:, None] * t[None, :] / 1000.0) / 3600.0
    best = 3.6e6 / (bsfc.min() * LHV_G * 1000.0) * 1000.0
    fuel *= best / GEN4_PEAK_EFFICIENCY
    k50 = list(t).index(50.0)
    fit = slice(k50, list(t).index(100.0) + 1)
    torques = [0.0] + list(t)
    rows = []
    for k in range(len(w)):
        slope = np.polyfit(t[fit], fuel[k, fit], 1)[0]
        row = [fuel[k, k50] - slope * 50.0] + [fuel[k, j] if t[j] >= 50.0 else fuel[k, k50] - slope * (50.0 - t[j]) for j in range(len(t))]
        rows.append(row)
    return list(w), torques, np.array(rows)


def machine(rpm, trq, eff, scale_eff, t_scale, max_speed_rad_s):
    """(|speed| rad/s, |torque| N·m, efficiency) with the torque axis scaled and the last row held to the maximum speed."""
    speeds = [r * RPM for r in rpm]
    e = np.array(eff) * scale_eff
    if speeds[-1] < max_speed_rad_s:
        speeds.append(max_speed_rad_s)
        e = np.vstack([e, e[-1]])
    return speeds, [x * t_scale for x in trq], e


def block(name: str, x_key: str, y_key: str, z_key: str, xs, ys, z, unit: str, source: str, digits: int) -> str:
    fmt = lambda v: f"{v:.{digits}g}"  # noqa: E731
    rows = ",\n        ".join("[" + ", ".join(fmt(v) for v in row) + "]" for row in np.asarray(z))
    return (f"  {name}:\n    value:\n      {x_key}: [{', '.join(f'{v:.5g}' for v in xs)}]\n"
            f"      {y_key}: [{', '.join(f'{v:.5g}' for v in ys)}]\n      {z_key}:\n        [{rows}]\n"
            f"    unit: \"{unit}\"\n    source: \"{source}\"\n")


def main() -> None:
    w, t, f = gen2_engine()
    print("# gen2 engine")
    print(block("fuel_map", "speed_rad_s", "torque_nm", "fuel_g_per_s", w, t, f, "rad/s, N*m -> g/s",
                "src ADVISOR FC_PRIUS_JPN.m (1NZ-FXE, ANL test data; maps.md 1a), its speeds and torques, no scaling; "
                "derived (tools/derive_vehicle_maps.py): cells above the source's full-load torque (clamped copies there) "
                "and the 0 and 111 N*m columns continue the source's constant fuel step per torque; the 4500 and 5000 rpm "
                "rows continue its 3500-4000 rpm rows linearly", 5))
    w, t, f = gen4_engine()
    print("# gen4 engine")
    print(block("fuel_map", "speed_rad_s", "torque_nm", "fuel_g_per_s", w, t, f, "rad/s, N*m -> g/s",
                "src Powertrain-Design Engine_73_kW.m (2ZR-FXE, 2010 Prius; BSFC of unstated origin, maps.md 1b), fuel = BSFC*P; "
                "derived (tools/derive_vehicle_maps.py): scaled by 0.3894/0.40 to Toyota's 40 % peak for the Gen 4 engine "
                "(maps.md 1d); cells below 50 N*m (fuel falling with torque in the source) replaced by the least-squares line "
                "of the 50-100 N*m cells, anchored at 50 N*m; the 0 rpm row dropped", 5))
    for label, args, src in (
        ("gen2 mg2", (MC_RPM, MC_TRQ, MC_EFF, 0.95, 400.0 / MC_MAX_NM, 680.7),
         "src ADVISOR MC_PRIUS_JPN.m (Gen 1 MG2, NREL test at Unique Mobility, x0.95 for the inverter as the file does; maps.md 2a); "
         "derived: torque axis scaled by 400/305 to the Gen 2 rating (efficiency kept), 6000 rpm row held to 6500 rpm"),
        ("gen2 mg1", (GC_RPM, GC_TRQ, GC_EFF, 0.95, 60.0 / GC_MAX_NM, 1047.2),
         "src ADVISOR GC_PRIUS_JPN.m (Gen 1 MG1, Unique Mobility test, x0.95 as the file does; maps.md 2b); "
         "derived: torque axis scaled by 60/55 (the assumed Gen 2 MG1 torque), 5500 rpm row held to 10000 rpm"),
        ("gen4 mg2", (PD_RPM, PD_TRQ, PD_EFF, 1.0, 163.0 / PD_MAX_NM, 1780.0),
         "src Powertrain-Design Motor_int.m ('From Oak Ridge National Laboratory, 2010 Prius', digitised; inverter included or not "
         "unstated; maps.md 2c); derived: torque axis scaled by 163/200 to the Gen 4 MG2 (efficiency kept), 12000 rpm row held to 17000 rpm"),
        ("gen4 mg1", (PD_RPM[:21], PD_TRQ, PD_EFF[:21], 1.0, 60.0 / PD_MAX_NM, 1047.2),
         "src Powertrain-Design Motor_int.m (as MG2: the file uses the motor map for the generator with scaled torque; maps.md 2c); "
         "derived: torque axis scaled by 60/200 to the assumed Gen 4 MG1 torque, rows to 10500 rpm"),
    ):
        w, t, e = machine(*args)
        print(f"# {label}")
        print(block("efficiency_map", "speed_rad_s", "torque_nm", "efficiency", w, t, e, "rad/s, N*m -> 1", src, 4))


if __name__ == "__main__":
    main()
