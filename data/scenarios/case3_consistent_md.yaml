# Thesis Case 3, consistent, with the MD error a filter state: case3_consistent.yaml (the same
# draws for a seed) with one change, justified by the NEES of 100 draws (chapter 5, part 2):
# - filter.md_error_state true instead of consider_md_error floor: the rig's MD error (a
#   Gauss-Markov error of aiding.md_sigma_m and an hour's correlation time) is a 16th state
#   of the filter, in the station, CUPT and velocity models (mwd.updates.md_state_table),
#   instead of being left out of the state and its variance floored in the reported
#   position covariance. The station and CUPT noise then keep only what is not the MD error.
name: Case 3, consistent, MD error a state
description: 0.2 m/s, all external updates, the consistent filter with the MD error a state
date: "2018-01-01"
seed: 1
velocity_truth: vibrating
plan: thesis_table_5_4.yaml
schedule:
  speed_mps: 0.2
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
  zupt_sigma_mps: 0.002   # Table 5-3: 0.01; the tool at rest moves by its stationary vibration only
  heading_sigma_deg: 1.0
  update_rate_hz: 1
  velocity_form: vector
  heading_mode: epoch   # a magnetometer heading every second of a stop (station: one survey per stop)
  cupt_while_drilling: true
  heading_per_stop: true
  heading_sigma_from_sensors: true
initial:
  position_error_m: [0.2, 0.2, 0.2]
  velocity_error_mps: [0, 0, 0]
  alignment_s: 60
filter:
  md_error_state: true
