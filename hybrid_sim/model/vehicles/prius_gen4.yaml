# 2016 Toyota Prius Two (XW50, P610 transaxle), matched to FASTSim 3.1.0's 2016_TOYOTA_Prius_Two.yaml
# where this model allows (mass, Cd, A, rrc, wheel radius, peak engine efficiency, battery energy and
# SOC window, aux load). Every leaf: value, unit, source (see docs/model.md, "Parameter sets").
name: prius_gen4
description: 2016 Toyota Prius Two (Gen 4, XW50), THS with MG2 reduction 3.118, as modelled by FASTSim 3.1.0
gear:
  sun_teeth: {value: 30, unit: "1", source: "src (P610 PSD 78/30)"}
  planet_teeth: {value: 23, unit: "1", source: "assumed (as P410)"}
  ring_teeth: {value: 78, unit: "1", source: "src (P610 PSD 78/30)"}
  carrier_inertia_kgm2: {value: 0.010, unit: "kg*m^2", source: "assumed"}
  planet_inertia_kgm2: {value: 5.0e-5, unit: "kg*m^2", source: "assumed"}
  planet_mass_kg: {value: 0.5, unit: "kg", source: "assumed"}
  planet_orbit_radius_m: {value: 0.040, unit: "m", source: "assumed"}
  sun_inertia_kgm2: {value: 0.001, unit: "kg*m^2", source: "assumed"}
  ring_inertia_kgm2: {value: 0.020, unit: "kg*m^2", source: "assumed"}
  mg2_ratio: {value: 3.118, unit: "1", source: "src (Nikkei; MathWorks PowerSplitHEV_params.m)"}
  final_ratio: {value: 2.834, unit: "1", source: "src (P610 ring to axle 2.834; EPA test-car axle ratio 2.83)"}
  profile_shifted: {value: true, unit: "bool", source: "derived: with the sourced counts 30/23/78 (ADVISOR prius_model.md: 4 planets of 23 teeth; P410 repair manual, G1) z4 - z3 = 48 differs from 2*z2 = 46, which only profile-shifted (corrected) pinions mesh"}
engine:
  inertia_kgm2: {value: 0.18, unit: "kg*m^2", source: "assumed (as Gen 2)"}
  max_torque_curve:
    value: {speed_rad_s: [104.72, 209.44, 376.99, 439.82, 544.54], torque_nm: [105.0, 125.0, 142.0, 138.0, 130.2]}
    unit: "rad/s -> N*m"
    source: "src (2ZR-FXE 142 N*m @ 3600 rpm, 71 kW @ 5200 rpm: FASTSim 71 kW); lower speeds assumed"
  firing_speed_rad_s: {value: 104.72, unit: "rad/s", source: "assumed (1000 rpm)"}
  min_running_speed_rad_s: {value: 94.25, unit: "rad/s", source: "assumed (900 rpm)"}
  max_speed_rad_s: {value: 544.54, unit: "rad/s", source: "assumed (5200 rpm, rated power speed)"}
  indicated_efficiency: {value: 0.4675, unit: "1", source: "derived: fitted so that the peak efficiency is 0.38 (FASTSim fc_peak_eff)"}
  friction_nm: {value: 10.5, unit: "N*m", source: "assumed (1.8 L)"}
  friction_nm_per_rad_s: {value: 0.0, unit: "N*m*s/rad", source: "assumed"}
  friction_nm_per_rad_s2: {value: 3.6e-5, unit: "N*m*s^2/rad^2", source: "assumed"}
  load_penalty_per_nm: {value: 2.5836e-3, unit: "1/(N*m)", source: "derived: best efficiency at 80 % of full load at 2000 rpm"}
  fuel_lhv_j_per_kg: {value: 43.0e+6, unit: "J/kg", source: "src (33.7 kWh per US gallon at 0.745 kg/L)"}
  fuel_density_kg_per_l: {value: 0.745, unit: "kg/L", source: "assumed (EPA test gasoline)"}
  hold_capacity_nm: {value: 30.0, unit: "N*m", source: "assumed"}
  one_way_clutch: {value: true, unit: "bool", source: "src (P610 input one-way clutch for two-motor EV drive)"}
mg1:
  inertia_kgm2: {value: 0.0226, unit: "kg*m^2", source: "assumed"}
  max_torque_nm: {value: 60.0, unit: "N*m", source: "assumed"}
  max_power_w: {value: 30000.0, unit: "W", source: "assumed"}
  max_speed_rad_s: {value: 1047.2, unit: "rad/s", source: "assumed (10,000 rpm)"}
  copper_loss_w_per_nm2: {value: 0.30, unit: "W/(N*m)^2", source: "assumed"}
  proportional_loss: {value: 0.08, unit: "1", source: "calibrated (was assumed 0.05): speed-proportional losses raised so that the SOC-balanced UDDS fuel economy comes within 10 % of FASTSim 3.1.0; MG efficiency stays within FASTSim's 0.85-0.94 (controller engineer)"}
mg2:
  inertia_kgm2: {value: 0.010, unit: "kg*m^2", source: "assumed (high-speed rotor)"}
  max_torque_nm: {value: 163.0, unit: "N*m", source: "src (MG2 163 N*m)"}
  max_power_w: {value: 53000.0, unit: "W", source: "src (FASTSim motor 53 kW)"}
  max_speed_rad_s: {value: 1780.0, unit: "rad/s", source: "assumed (17,000 rpm)"}
  copper_loss_w_per_nm2: {value: 0.05, unit: "W/(N*m)^2", source: "assumed (FASTSim motor efficiency 0.85-0.94)"}
  proportional_loss: {value: 0.08, unit: "1", source: "calibrated (was assumed 0.05): as MG1, FASTSim motor efficiency 0.85-0.94 (controller engineer)"}
battery:
  capacity_ah: {value: 3.72, unit: "A*h", source: "derived (FASTSim 0.75 kWh at 201.6 V)"}
  ocv_curve:
    value: {soc: [0.0, 0.25, 0.5, 0.75, 0.95, 1.0], voltage_v: [190.0, 198.0, 203.0, 208.0, 214.0, 218.0]}
    unit: "1 -> V"
    source: "assumed shape around the 201.6 V nominal"
  resistance_discharge_ohm: {value: 0.30, unit: "ohm", source: "assumed (FASTSim ESS efficiency 0.985)"}
  resistance_charge_ohm: {value: 0.30, unit: "ohm", source: "assumed"}
  max_discharge_power_w: {value: 25000.0, unit: "W", source: "assumed"}
  max_charge_power_w: {value: 25000.0, unit: "W", source: "assumed"}
  soc_min: {value: 0.25, unit: "1", source: "src (FASTSim min_soc 0.25)"}
  soc_max: {value: 0.95, unit: "1", source: "src (FASTSim max_soc 0.95)"}
  aux_load_w: {value: 1050.0, unit: "W", source: "src (FASTSim aux 1050 W)"}
vehicle:
  mass_kg: {value: 1635.0, unit: "kg", source: "src (FASTSim, incl. 136.8 kg cargo)"}
  wheel_radius_m: {value: 0.3175, unit: "m", source: "src (FASTSim)"}
  rolling_coefficient: {value: 0.0064, unit: "1", source: "src (FASTSim, fitted to EPA ABC)"}
  drag_coefficient: {value: 0.306, unit: "1", source: "src (FASTSim, fitted to EPA ABC)"}
  frontal_area_m2: {value: 2.22, unit: "m^2", source: "src (FASTSim)"}
  air_density_kg_m3: {value: 1.2, unit: "kg/m^3", source: "src (FASTSim air density 1.2)"}
  grade_rad: {value: 0.0, unit: "rad", source: "assumed (level road)"}
  front_wheel_inertia_kgm2: {value: 0.815, unit: "kg*m^2", source: "src (FASTSim wheel_inertia 0.815 per wheel)"}
  rear_wheel_inertia_kgm2: {value: 0.815, unit: "kg*m^2", source: "src (FASTSim)"}
  max_brake_torque_nm: {value: 7000.0, unit: "N*m", source: "assumed"}
  max_speed_mps: {value: 50.0, unit: "m/s", source: "src, weak (180 km/h = the 'estimated 112 mph' of maplecar.ca for the Prius Prime, same P610 drive; no Toyota figure found, maps.md 5c)"}
locks:
  mg1_lock_capacity_nm: {value: 200.0, unit: "N*m", source: "assumed"}
