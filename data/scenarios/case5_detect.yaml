# Thesis Case 5 (section 5.3.3): Case 1 with shocks of 1000 g, 800 g and 600 g
# on the x, y and z axes in 0.1 s pulses during one minute (from 6000 s:
# three pulses 6 s apart on each axis, the axes 20 s apart). The pulse shape,
# the sensors' 10 g range and the bias shifts are this book's (chapter 4).
# With the shock detection and recovery of chapter 8 (mwd.shocks): saturated samples start a
# shock interval that the filter coasts over and widens its covariance after; every update is
# tested against the 99.9 % chi-square quantile of its NIS.
name: Case 5 with shock detection
description: 0.1 m/s with shocks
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
  shocks:
    - {start_s: 6000, peak_g: 1000, axis: x, duration_s: 0.1, count: 3, interval_s: 6}
    - {start_s: 6020, peak_g: 800, axis: y, duration_s: 0.1, count: 3, interval_s: 6}
    - {start_s: 6040, peak_g: 600, axis: z, duration_s: 0.1, count: 3, interval_s: 6}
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
shock_detection:
  enabled: true
  gate: true
