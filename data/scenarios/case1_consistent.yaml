# Thesis Case 1 with the filter made consistent: the same well, schedule, sensors,
# environment, aiding and initial errors as case1.yaml (so the same draws for a seed),
# with the modelling changes of chapter 5 (part 1, section 5.7.3) that the NEES of
# 100 draws justifies:
# - velocity_truth vibrating: the velocity errors are taken against the tool's own
#   vibrating motion, which the strapdown solution follows;
# - aiding.heading_per_stop: the magnetometer heading error is one error per stop (the
#   biases, scale factors, attitude and field are the same in every second of it), so
#   the n headings of a stop inform the filter as one;
# - aiding.heading_sigma_from_sensors: each stop's heading sigma from the unit's
#   magnetometer and accelerometer errors at that attitude instead of Table 5-3's 1 deg;
# - filter.consider_md_error floor: the along-hole position variance the filter reports
#   is never below the MD error's (the MD error is one error for an hour, but enters
#   every station and CUPT update as new noise);
# - aiding.zupt_sigma_mps 0.002 instead of Table 5-3's 0.01: at rest the tool moves only by
#   its stationary vibration, 0.0013 m/s RMS for 0.05 m/s^2 over 2-20 Hz.
name: Case 1, consistent
description: 0.1 m/s, all external updates, the consistent filter
date: "2018-01-01"
seed: 1
velocity_truth: vibrating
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
  consider_md_error: floor
