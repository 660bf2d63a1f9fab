# Thesis Case 3's well, schedule, sensors and aiding with the station coordinates from the
# tool's own surveys (aiding.station_coordinates: survey, mwd.survey_mode): nothing of the true
# path reaches the aiding; the errors every magnetic survey shares (declination, axial
# interference, sag, misalignment, depth) are the ISCWSA MWD Rev5.11 terms, drawn once per run.
name: Case 3 in survey mode
description: 0.2 m/s, all external updates, station coordinates from the tool's own surveys
date: "2018-01-01"
seed: 1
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
  zupt_sigma_mps: 0.01
  heading_sigma_deg: 1.0
  update_rate_hz: 1
  velocity_form: vector
  heading_mode: epoch   # a magnetometer heading every second of a stop (station: one survey per stop)
  cupt_while_drilling: true
  station_coordinates: survey
initial:
  position_error_m: [0.2, 0.2, 0.2]
  velocity_error_mps: [0, 0, 0]
  alignment_s: 60
survey:
  error_model: ISCWSA MWD Rev5.11
  terms: [declination, axial interference, sag, misalignment, depth]
