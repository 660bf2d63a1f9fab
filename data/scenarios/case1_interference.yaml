# Thesis Case 1 (the Table 5-4 S-well, every update) with a magnetized drill
# string: 300 nT along the tool axis, and the tool's reference field wrong by
# an in-field-referenced survey's errors (drawn once per run). The well runs
# close to magnetic south (true 208 deg, declination 14 deg east), so the
# axial field does little harm here (chapter 8).
name: Case 1 with interference
description: Case 1 with 300 nT axial drill-string interference and reference-field errors
date: "2018-01-01"
seed: 1
plan: thesis_table_5_4.yaml
schedule:
  speed_mps: 0.1
  stop_s: 300
  rate_hz: 100
  toolface_rate_deg_s: 10
  initial_s: 600
sensors:
  preset: thesis_table_5_1
environment:
  vibration_drilling_mps2: 2.0
  vibration_stationary_mps2: 0.05
  surface_temperature_degc: 10
  gradient_degc_per_m: 0.03
  drilling_heating_degc_per_m: 0.05
  calibration_temperature_degc: 25
aiding:
  md_sigma_m: 0.2
  zupt_sigma_mps: 0.01
  heading_sigma_deg: 1.0
  update_rate_hz: 1
  velocity_form: vector
  heading_mode: epoch   # a magnetometer heading every second of a stop (station: one survey per stop)
  cupt_while_drilling: true
initial:
  position_error_m: [0.2, 0.2, 0.2]
  velocity_error_mps: [0, 0, 0]
  alignment_s: 60
magnetics:
  interference:            # drill-string field in body axes (nT)
    axial_nT: 300          # along the tool axis (AMIL)
    cross_nT: [0, 0]       # body x, z: fixed in the tool
  reference:               # the tool's reference field, one error draw per run
    model: igrf
    declination_sigma_deg: 0.1
    dip_sigma_deg: 0.05
    total_sigma_nT: 50
  corrections: [short_collar, multi_station, ins]
