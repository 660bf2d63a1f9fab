# The east-west hold (data/ew_hold.yaml) drilled as Case 1, with the string
# rotating at 10 deg/s: a magnetized string (300 nT axial, a cross-axial part)
# and a second bottom-hole assembly run in at station 17, in the straight
# hold, with 450 nT axial. Reference-field errors as in
# case1_interference.yaml.
name: East-west hold with interference
description: east-west hold, rotating string, 300 nT axial interference, a new BHA in the hold
date: "2018-01-01"
seed: 1
plan: ew_hold.yaml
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
    cross_nT: [40, -30]    # body x, z: fixed in the tool
    changes:               # a new bottom-hole assembly, run in at station 17 (in the hold)
      - {at_station: 17, axial_nT: 450, cross_nT: [-60, 50]}
  reference:               # the tool's reference field, one error draw per run
    model: igrf
    declination_sigma_deg: 0.1
    dip_sigma_deg: 0.05
    total_sigma_nT: 50
  corrections: [short_collar, multi_station, ins]
