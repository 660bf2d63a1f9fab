# Thesis Case 2 (section 5.3.1.2): Case 1 with the communication outages of
# Table 5-5 (60 s each): no MD-based update (velocity, CUPT) while they last.
name: Case 2
description: Case 1 with the Table 5-5 outages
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
  outages_s:
    - [2000, 2060]
    - [3400, 3460]
    - [6000, 6060]
    - [7100, 7160]
    - [9000, 9060]
    - [11000, 11060]
initial:
  position_error_m: [0.2, 0.2, 0.2]
  velocity_error_mps: [0, 0, 0]
  alignment_s: 60
