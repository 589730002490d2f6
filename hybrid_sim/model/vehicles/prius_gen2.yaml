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
engine:
  inertia_kgm2: {value: 0.18, unit: "kg*m^2", source: "assumed (literature E6: ADVISOR, Liu & Peng)"}
  max_torque_curve:
    value: {speed_rad_s: [104.72, 209.44, 314.16, 439.82, 523.60], torque_nm: [90.0, 100.0, 106.0, 111.0, 108.9]}
    unit: "rad/s -> N*m"
    source: "src E2/E3 (111 N*m @ 4200 rpm, 57 kW @ 5000 rpm); lower speeds assumed"
  firing_speed_rad_s: {value: 104.72, unit: "rad/s", source: "assumed (MG1 cranks to ~1000 rpm before fuel)"}
  min_running_speed_rad_s: {value: 94.25, unit: "rad/s", source: "assumed (900 rpm)"}
  max_speed_rad_s: {value: 523.60, unit: "rad/s", source: "assumed E4 (5000 rpm)"}
  indicated_efficiency: {value: 0.463, unit: "1", source: "derived: fitted so that the best BSFC is 226 g/kWh (src E5)"}
  friction_nm: {value: 9.0, unit: "N*m", source: "assumed (FMEP ~0.75 bar, 1.497 L)"}
  friction_nm_per_rad_s: {value: 0.0, unit: "N*m*s/rad", source: "assumed"}
  friction_nm_per_rad_s2: {value: 3.65e-5, unit: "N*m*s^2/rad^2", source: "assumed (FMEP ~1.6 bar at 5000 rpm)"}
  load_penalty_per_nm: {value: 3.5774e-3, unit: "1/(N*m)", source: "derived: best efficiency at 80 % of full load at 2000 rpm"}
  fuel_lhv_j_per_kg: {value: 43.0e+6, unit: "J/kg", source: "src E5 (43.0 MJ/kg)"}
  fuel_density_kg_per_l: {value: 0.745, unit: "kg/L", source: "assumed (EPA test gasoline, 33.7 kWh/gal)"}
  hold_capacity_nm: {value: 30.0, unit: "N*m", source: "assumed (static friction and compression of a stopped engine)"}
  one_way_clutch: {value: false, unit: "bool", source: "src (Gen 2 has no input one-way clutch)"}
mg1:
  inertia_kgm2: {value: 0.0226, unit: "kg*m^2", source: "assumed M5 (ADVISOR Gen 1)"}
  max_torque_nm: {value: 60.0, unit: "N*m", source: "assumed M4 (>= 32 N*m needed)"}
  max_power_w: {value: 30000.0, unit: "W", source: "assumed M4"}
  max_speed_rad_s: {value: 1047.2, unit: "rad/s", source: "src M3 (10,000 rpm)"}
  copper_loss_w_per_nm2: {value: 0.30, unit: "W/(N*m)^2", source: "assumed (~1 kW at 60 N*m)"}
  proportional_loss: {value: 0.05, unit: "1", source: "assumed (peak efficiency ~0.93)"}
mg2:
  inertia_kgm2: {value: 0.040, unit: "kg*m^2", source: "assumed M5 (0.03-0.05 plausible)"}
  max_torque_nm: {value: 400.0, unit: "N*m", source: "src M1"}
  max_power_w: {value: 50000.0, unit: "W", source: "src M1"}
  max_speed_rad_s: {value: 680.7, unit: "rad/s", source: "assumed (6500 rpm): no source gives the Gen 2 MG2 maximum speed; it must exceed the 6246 rpm MG2 turns at the sourced 170 km/h top speed with the sourced gearing (4.113, r 0.297 m: 36.74 rpm per km/h). The 6000 rpm used before came from an arithmetic slip in prius.md M2 (170 x 36.7 = 6239, not 5983); 6000 rpm is the Gen 1 limit (ADVISOR) and the end of ORNL's 2004 test range"}
  copper_loss_w_per_nm2: {value: 0.022, unit: "W/(N*m)^2", source: "assumed (efficiency ~0.9 at 400 N*m, 1200 rpm)"}
  proportional_loss: {value: 0.04, unit: "1", source: "assumed (peak efficiency ~0.95)"}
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
  aux_load_w: {value: 1050.0, unit: "W", source: "calibrated (was assumed 300 W, dyno test with accessories off): FASTSim 3.1.0's Prius aux load (sourced for prius_gen4); it also stands for the 12 V DC/DC and inverter/boost-converter standby losses this model lacks; brings the SOC-balanced UDDS/HWFET within 10 % of EPA unadjusted (controller engineer)"}
vehicle:
  mass_kg: {value: 1455.0, unit: "kg", source: "assumed G10 (curb 1317 kg src G9 + 136 kg)"}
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
locks:
  mg1_lock_capacity_nm: {value: 200.0, unit: "N*m", source: "assumed (paper's MG1 'blocked' regime; holds > 6x the engine's reaction on the sun)"}
