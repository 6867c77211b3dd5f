# A 3DR Solo hovering beside a sonic anemometer on two days (Crowe, Pamula, Cheung,
# De Wekker 2020, Sensors 20(19) 5638; data: asthecroweflies/drone_ml_wind_estimation).
# The files are the authors' 1 Hz exports: the Solo's roll and pitch (no heading, no
# velocity) and the sonic's speed and direction, time-matched in each row
# (docs/uas-logs.md, presets crowe2020_solo).  The files have no heading column, but they do
# carry directions: the sonic's (sonic_wind_dir, read as the reference direction) and the
# authors' own Solo direction (solo_wind_dir), which equals the tilt azimuth at heading 0
# (north) on 96 % of the Solo's rows (2428 March, 2300 June; the mav's March file: 10 %).
# So each flight reads the log with a heading of 0 assumed (reader option heading_deg, said
# in the read report: an assumption, not a measurement), which gives the tilt method's
# direction, and the campaign compares directions with the sonic's.  The hover estimates
# have no height, so they stay off the fused grid (a note says so).  The tilt method's
# speed is calibrated against the sonic on the *other* day and compared on this one, both
# ways; cross-day numbers and the standard error's coverage: docs/estimator.md section 5.
#
#   windval campaign campaigns/crowe-2020.yaml --data ../shared/samples/uas/crowe2020_solo_sonic
#
# Schema: docs/campaigns.md.  Times are UTC: the files' stamps are UTC (March: +00:00 in
# the file; June: no zone, read as UTC like March, which the files do not state).
schema_version: 1
kind: campaign
name: crowe-2020
title: 3DR Solo beside a sonic anemometer, 26 March and 2 June 2020 (Crowe et al. 2020)
description: >-
  A hovering 3DR Solo next to a tower-mounted sonic anemometer for about 50 minutes on each
  of two days; 1 Hz roll, pitch and sonic wind exported by the authors.  Tilt-method speed,
  calibrated on one day and compared on the other, both ways.
reference: >-
  Crowe, D.; Pamula, R.; Cheung, H. Y.; De Wekker, S. F. J. Two Supervised Machine Learning
  Approaches for Wind Velocity Estimation Using Multi-Rotor Copter Attitude Measurements.
  Sensors 2020, 20, 5638.
site:
  # The files carry no position; this is approximate (the authors' institution, the
  # University of Virginia, Charlottesville) and no computation uses it.
  name: not stated in the files (University of Virginia, Charlottesville, approximately)
  latitude: 38.03
  longitude: -78.51
  elevation_m: 150.0
  time_zone: UTC
  origin: unknown (no positions in the files)
date: 2020-03-26
period: {start: "17:00", end: "21:00"}
# The sample files beside a windval checkout; give --data for another copy.
data: ../../shared/samples/uas/crowe2020_solo_sonic

instruments:
  sonic:
    # The reference columns of the flight files (sonic_wind / sonic_wspd, sonic_wind_dir).
    source: flight_logs

aircraft:
  descriptor: 3dr-solo-2018
  take_off: {east: 0.0, north: 0.0}

flights:
  - name: solo-0326
    kind: hover
    date: 2020-03-26
    start: "17:56"
    end: "18:48"
    log: data_032620-concat-solo.csv
    reader: {heading_deg: 0}      # assumed: see the note at the top
  - name: solo-0602
    kind: hover
    date: 2020-06-02
    start: "19:36"
    end: "20:24"
    log: drone_and_sonic_data_060320-concat-solo.csv
    reader: {utc_offset: 0, heading_deg: 0}   # zone-less stamps, read as UTC; heading assumed

estimation:
  method: tilt
  models: [calibrated]

# Tilt-to-speed fit against the sonic on 10-s windows; each day's estimate uses the fit of
# the other day (leave one day out).
calibration:
  reference: sonic
  curve: linear
  average_s: 10

comparisons:
  - name: hover-300s
    title: Tilt-method speed against the sonic, five-minute means (the paper's blocks)
    kind: hover
    reference: sonic
    period: 300s
  - name: hover-60s
    title: Tilt-method speed against the sonic, one-minute means
    kind: hover
    reference: sonic
    period: 60s

outputs:
  figure_format: png
  dpi: 90
