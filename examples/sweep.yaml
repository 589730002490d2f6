# A parameter sweep: hybrid-sim sweep examples/sweep.yaml --out sweeps/mass
# 14 headless runs at a 10 ms physics step (its wall time on the benchmark machine: benchmarks/README.md):
# fuel economy of both Priuses over UDDS and HWFET at three test masses, and the Gen 4 on UDDS from
# two initial SOCs.
# Input keys: vehicle, cycle, strategy, soc0, dt, or a vehicle parameter as section.key (the
# vehicle YAML's names, validated by the model: a bad value fails its point, not the sweep).
base:                       # every point starts from these
  dt: 0.01
grid:                       # every combination: 3 x 2 x 2 = 12 points
  vehicle.mass_kg: [1300, 1450, 1600]
  cycle: [udds, hwfet]
  vehicle: [prius_gen2, prius_gen4]
points:                     # and these, one by one (inputs not given keep the base or default)
  - {vehicle: prius_gen4, cycle: udds, soc0: 0.5}
  - {vehicle: prius_gen4, cycle: udds, soc0: 0.7}
plot:                       # sweeps/mass/fuel_l_per_100km.png
  figure: fuel_l_per_100km
  x: vehicle.mass_kg
  by: cycle
