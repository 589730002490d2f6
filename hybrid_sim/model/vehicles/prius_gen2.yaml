# 2004–2009 Toyota Prius (NHW20, P112 transaxle, THS-II). Every leaf: value, unit, source.
# Sources refer to the rows of the project's parameter reference (docs/model.md, "Parameter sets"; copied from
# the sourced Prius parameter table): "src" = a public source states it, "derived", or "assumed".
name: prius_gen2
description: 2004-2009 Toyota Prius (Gen 2, NHW20), THS-II power split, MG2 direct on the ring
gear:
  sun_teeth: {value: 30, unit: "1", source: "src G1 (PSD 30/23/78)"}
  planet_teeth: {value: 23, unit: "1", source: "src G1 (P410 planet count, assumed same for P112)"}
  ring_teeth: {value: 78, unit: "1", source: "src G1"}
  carrier_inertia_kgm2: {value: 0.010, unit: "kg*m^2", source: "assumed (carrier and input damper)"}
  planet_inertia_kgm2: {value: 5.0e-5, unit: "kg*m^2", source: "assumed (4 pinions, ~0.12 kg, 12 mm radius)"}
  planet_mass_kg: {value: 0.5, unit: "kg", source: "assumed (4 pinions)"}
  planet_orbit_radius_m: {value: 0.040, unit: "m", source: "assumed (module ~1.5 mm: (z3+z2)/2*m)"}
  sun_inertia_kgm2: {value: 0.001, unit: "kg*m^2", source: "assumed"}
  ring_inertia_kgm2: {value: 0.020, unit: "kg*m^2", source: "assumed (ring gear, chain sprocket)"}
  mg2_ratio: {value: 1.0, unit: "1", source: "src G3 (MG2 direct drive on the ring)"}
  final_ratio: {value: 4.113, unit: "1", source: "src G4 (ring to axle overall ratio)"}
  profile_shifted: {value: true, unit: "bool", source: "derived: with the sourced counts 30/23/78 (ADVISOR prius_model.md: 4 planets of 23 teeth; P410 repair manual, G1) z4 - z3 = 48 differs from 2*z2 = 46, which only profile-shifted (corrected) pinions mesh"}
  transaxle_mesh_efficiency: {value: 0.96875, unit: "1", source: "derived: Gen 4's 2 % mesh loss / 0.8 / 0.8 = 3.125 % (Gen 3 transaxle 'reducing torque losses by as much as 20 %', Gen 4 'mechanical power losses reduced by 20 %', maps.md 3), on the assumed Gen 4 value"}
  transaxle_spin_loss_nm_per_rad_s: {value: 0.014921, unit: "N*m*s/rad", source: "derived: Gen 4's assumed 0.0095493 / 0.8 / 0.8 (the same two 20 % reductions, maps.md 3)"}
engine:
  inertia_kgm2: {value: 0.18, unit: "kg*m^2", source: "assumed (literature E6: ADVISOR, Liu & Peng)"}
  max_torque_curve:
    value: {speed_rad_s: [104.72, 209.44, 314.16, 439.82, 523.60], torque_nm: [90.0, 100.0, 106.0, 111.0, 108.9]}
    unit: "rad/s -> N*m"
    source: "src E2/E3 (111 N*m @ 4200 rpm, 57 kW @ 5000 rpm); lower speeds assumed"
  firing_speed_rad_s: {value: 104.72, unit: "rad/s", source: "assumed (MG1 cranks to ~1000 rpm before fuel)"}
  min_running_speed_rad_s: {value: 94.25, unit: "rad/s", source: "assumed (900 rpm)"}
  max_speed_rad_s: {value: 523.60, unit: "rad/s", source: "assumed E4 (5000 rpm)"}
  fuel_map:
    value:
      speed_rad_s: [104.72, 130.9, 157.08, 183.26, 209.44, 235.62, 261.8, 287.98, 314.16, 340.34, 366.52, 418.88, 471.24, 523.6]
      torque_nm: [0, 8.5428, 16.95, 25.493, 34.036, 42.443, 50.986, 59.528, 67.936, 76.478, 85.021, 93.428, 101.97, 111]
      fuel_g_per_s:
        [[0.10394, 0.1513, 0.1984, 0.2455, 0.2925, 0.3396, 0.3867, 0.4338, 0.4808, 0.5279, 0.57526, 0.62186, 0.66922, 0.71927],
        [0.12421, 0.1834, 0.2423, 0.3011, 0.3599, 0.4188, 0.4776, 0.5365, 0.5953, 0.6541, 0.71329, 0.77154, 0.83073, 0.89329],
        [0.14348, 0.2145, 0.2851, 0.3557, 0.4263, 0.4969, 0.5675, 0.6381, 0.7087, 0.7793, 0.85032, 0.92022, 0.99124, 1.0663],
        [0.16223, 0.2451, 0.3274, 0.4098, 0.4922, 0.5746, 0.657, 0.7393, 0.8217, 0.9041, 0.98697, 1.0685, 1.1514, 1.239],
        [0.18125, 0.2759, 0.37, 0.4642, 0.5583, 0.6525, 0.7466, 0.8408, 0.9349, 1.0291, 1.1232, 1.2163, 1.311, 1.411],
        [0.20113, 0.3076, 0.4135, 0.5194, 0.6253, 0.7312, 0.8371, 0.943, 1.049, 1.1549, 1.2608, 1.3656, 1.4721, 1.5846],
        [0.2224, 0.3407, 0.4584, 0.5761, 0.6937, 0.8114, 0.9291, 1.0468, 1.1645, 1.2822, 1.3998, 1.5162, 1.6345, 1.7596],
        [0.24716, 0.3773, 0.5068, 0.6362, 0.7657, 0.8951, 1.0246, 1.154, 1.2835, 1.4129, 1.5424, 1.6705, 1.8006, 1.9382],
        [0.27788, 0.42, 0.5612, 0.7024, 0.8436, 0.9849, 1.1261, 1.2673, 1.4085, 1.5497, 1.691, 1.8322, 1.9743, 2.1245],
        [0.31614, 0.4701, 0.6231, 0.7761, 0.929, 1.082, 1.235, 1.388, 1.541, 1.694, 1.847, 1.9999, 2.1539, 2.3166],
        [0.36319, 0.529, 0.6938, 0.8585, 1.0233, 1.188, 1.3528, 1.5175, 1.6823, 1.847, 2.0118, 2.1766, 2.3424, 2.5177],
        [0.48952, 0.6789, 0.8672, 1.0555, 1.2438, 1.4321, 1.6204, 1.8087, 1.997, 2.1852, 2.3735, 2.5618, 2.7501, 2.9503],
        [0.61584, 0.8288, 1.0406, 1.2525, 1.4643, 1.6762, 1.888, 2.0999, 2.3117, 2.5234, 2.7352, 2.947, 3.1578, 3.3829],
        [0.74217, 0.9787, 1.214, 1.4495, 1.6848, 1.9203, 2.1556, 2.3911, 2.6264, 2.8616, 3.0969, 3.3322, 3.5655, 3.8155]]
    unit: "rad/s, N*m -> g/s"
    source: "src ADVISOR FC_PRIUS_JPN.m (1NZ-FXE, ANL test data; maps.md 1a), its speeds and torques, no scaling; derived (tools/derive_vehicle_maps.py): cells above the source's full-load torque (clamped copies there) and the 0 and 111 N*m columns continue the source's constant fuel step per torque; the 4500 and 5000 rpm rows continue its 3500-4000 rpm rows linearly"
  friction_nm: {value: 9.0, unit: "N*m", source: "assumed (FMEP ~0.75 bar, 1.497 L)"}
  friction_nm_per_rad_s: {value: 0.0, unit: "N*m*s/rad", source: "assumed"}
  friction_nm_per_rad_s2: {value: 3.65e-5, unit: "N*m*s^2/rad^2", source: "assumed (FMEP ~1.6 bar at 5000 rpm)"}
  fuel_lhv_j_per_kg: {value: 43.0e+6, unit: "J/kg", source: "src E5 (43.0 MJ/kg)"}
  fuel_density_kg_per_l: {value: 0.745, unit: "kg/L", source: "assumed (EPA test gasoline, 33.7 kWh/gal)"}
  hold_capacity_nm: {value: 30.0, unit: "N*m", source: "assumed (static friction and compression of a stopped engine)"}
  one_way_clutch: {value: false, unit: "bool", source: "src (Gen 2 has no input one-way clutch)"}
mg1:
  inertia_kgm2: {value: 0.0226, unit: "kg*m^2", source: "assumed M5 (ADVISOR Gen 1)"}
  max_torque_nm: {value: 60.0, unit: "N*m", source: "assumed M4 (>= 32 N*m needed)"}
  max_power_w: {value: 30000.0, unit: "W", source: "assumed M4"}
  max_speed_rad_s: {value: 1047.2, unit: "rad/s", source: "src M3 (10,000 rpm)"}
  efficiency_map:
    value:
      speed_rad_s: [52.36, 104.72, 157.08, 209.44, 261.8, 314.16, 366.52, 418.88, 575.96, 1047.2]
      torque_nm: [5.4545, 16.364, 27.273, 38.182, 49.091, 60]
      efficiency:
        [[0.76, 0.7315, 0.6555, 0.5985, 0.5415, 0.494],
        [0.7695, 0.798, 0.76, 0.722, 0.684, 0.646],
        [0.779, 0.8265, 0.8075, 0.779, 0.7505, 0.722],
        [0.779, 0.8455, 0.8265, 0.8075, 0.7885, 0.76],
        [0.779, 0.8455, 0.8455, 0.8265, 0.8075, 0.7885],
        [0.7695, 0.855, 0.855, 0.8455, 0.8265, 0.8075],
        [0.76, 0.855, 0.855, 0.855, 0.836, 0.8265],
        [0.7505, 0.855, 0.8645, 0.855, 0.8455, 0.836],
        [0.7505, 0.855, 0.8645, 0.855, 0.8455, 0.836],
        [0.7505, 0.855, 0.8645, 0.855, 0.8455, 0.836]]
    unit: "rad/s, N*m -> 1"
    source: "src ADVISOR GC_PRIUS_JPN.m (Gen 1 MG1, Unique Mobility test, x0.95 as the file does; maps.md 2b); derived: torque axis scaled by 60/55 (the assumed Gen 2 MG1 torque), 5500 rpm row held to 10000 rpm"
mg2:
  inertia_kgm2: {value: 0.040, unit: "kg*m^2", source: "assumed M5 (0.03-0.05 plausible)"}
  max_torque_nm: {value: 400.0, unit: "N*m", source: "src M1"}
  max_power_w: {value: 50000.0, unit: "W", source: "src M1"}
  max_speed_rad_s: {value: 680.7, unit: "rad/s", source: "assumed (6500 rpm): no source gives the Gen 2 MG2 maximum speed; it must exceed the 6246 rpm MG2 turns at the sourced 170 km/h top speed with the sourced gearing (4.113, r 0.297 m: 36.74 rpm per km/h). The 6000 rpm used before came from an arithmetic slip in prius.md M2 (170 x 36.7 = 6239, not 5983); 6000 rpm is the Gen 1 limit (ADVISOR) and the end of ORNL's 2004 test range"}
  efficiency_map:
    value:
      speed_rad_s: [52.36, 104.72, 157.08, 209.44, 261.8, 314.16, 366.52, 418.88, 471.24, 628.32, 680.7]
      torque_nm: [6.5574, 45.902, 85.246, 124.59, 163.93, 203.28, 242.62, 281.97, 321.31, 360.66, 400]
      efficiency:
        [[0.8265, 0.855, 0.8075, 0.76, 0.722, 0.684, 0.646, 0.6175, 0.589, 0.5605, 0.532],
        [0.8075, 0.893, 0.8645, 0.8455, 0.817, 0.7885, 0.7695, 0.741, 0.722, 0.703, 0.684],
        [0.7885, 0.893, 0.8835, 0.874, 0.855, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.779, 0.9025, 0.9025, 0.8835, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.7695, 0.9025, 0.9025, 0.893, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.7695, 0.9025, 0.912, 0.9025, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.76, 0.9025, 0.912, 0.9025, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.76, 0.9025, 0.9025, 0.9025, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.7505, 0.9025, 0.9025, 0.9025, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.7505, 0.9025, 0.9025, 0.9025, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684],
        [0.7505, 0.9025, 0.9025, 0.9025, 0.874, 0.836, 0.817, 0.741, 0.722, 0.703, 0.684]]
    unit: "rad/s, N*m -> 1"
    source: "src ADVISOR MC_PRIUS_JPN.m (Gen 1 MG2, NREL test at Unique Mobility, x0.95 for the inverter as the file does; maps.md 2a); derived: torque axis scaled by 400/305 to the Gen 2 rating (efficiency kept), 6000 rpm row held to 6500 rpm"
battery:
  capacity_ah: {value: 6.5, unit: "A*h", source: "src B2"}
  ocv_curve:
    value: {soc: [0.0, 0.2, 0.4, 0.5, 0.6, 0.8, 1.0], voltage_v: [196.0, 206.0, 212.0, 215.3, 218.0, 224.0, 235.0]}
    unit: "1 -> V"
    source: "assumed shape through src B4 (28 modules x 7.69 V at 50 % SOC)"
  resistance_discharge_ohm: {value: 0.35, unit: "ohm", source: "assumed (B4 gives 0.75 from Gen 1 modules, which cannot deliver the sourced 21 kW (B3): V^2/4R = 15 kW; Gen 2 prismatic modules are lower)"}
  resistance_charge_ohm: {value: 0.30, unit: "ohm", source: "assumed (scaled with the discharge value, B4 ratio)"}
  max_discharge_power_w: {value: 21000.0, unit: "W", source: "src B3"}
  max_charge_power_w: {value: 21000.0, unit: "W", source: "assumed (same as discharge, B3)"}
  soc_min: {value: 0.40, unit: "1", source: "src B2 (40-80 % window)"}
  soc_max: {value: 0.80, unit: "1", source: "src B2"}
  aux_load_w: {value: 350.0, unit: "W", source: "src ADVISOR ACC_PRIUS_JPN.m revision 9/1/99: 350 W, the average 12 V load from Unique Mobility testing, before the a/c load was added back (700 W); EPA dyno tests run with accessories off (maps.md 5b). No measured Gen 2/Gen 4 DC-DC figure was found"}
vehicle:
  mass_kg: {value: 1474.2, unit: "kg", source: "src EPA test-car list 2008/09 PRIUS: equivalent test weight 3250 lb (maps.md 5a), the dyno mass of the EPA fuel-economy figures"}
  wheel_radius_m: {value: 0.297, unit: "m", source: "derived G7"}
  rolling_coefficient: {value: 0.0085, unit: "1", source: "assumed G13"}
  drag_coefficient: {value: 0.26, unit: "1", source: "src G11"}
  frontal_area_m2: {value: 2.2, unit: "m^2", source: "assumed G12"}
  air_density_kg_m3: {value: 1.2, unit: "kg/m^3", source: "assumed (20 C, sea level)"}
  grade_rad: {value: 0.0, unit: "rad", source: "assumed (level road; the drive cycles define none)"}
  front_wheel_inertia_kgm2: {value: 0.815, unit: "kg*m^2", source: "assumed M6 (FASTSim default per wheel)"}
  rear_wheel_inertia_kgm2: {value: 0.815, unit: "kg*m^2", source: "assumed M6"}
  max_brake_torque_nm: {value: 6000.0, unit: "N*m", source: "assumed (~1.4 g at the test mass)"}
  max_speed_mps: {value: 47.222, unit: "m/s", source: "src (170 km/h: prius.md M2, priuschat ken1784; maximum-cars lists 104 mph = 167.4 km/h)"}
  acceleration_mass_kg: {value: 1385.0, unit: "kg", source: "derived: curb 1317 kg (prius.md G9) + a 68 kg (150 lb) driver (assumed): the acceleration runs; Edmunds' 0-60 mph test prints no test mass"}
locks:
  mg1_lock_capacity_nm: {value: 200.0, unit: "N*m", source: "assumed (paper's MG1 'blocked' regime; holds > 6x the engine's reaction on the sun)"}
