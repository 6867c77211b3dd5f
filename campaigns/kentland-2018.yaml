# The DRBWindPro validation campaign at the Virginia Tech Kentland Experimental Aircraft
# Systems (KEAS) Laboratory, Kentland Farm, 5 June 2018 (Gonzalez-Rocha et al. 2020,
# Sensors 20(5) 1341: the "seed"), and the identification flights of the day before.
#
# Schema: docs/campaigns.md.  Positions are metres east and north of the flight site; times
# are local clock times (America/New_York, EDT in June); paths are relative to this file.
# The seed gives no distances between the instruments: the positions below place the
# sonic tower and the two SoDARs a few tens of metres from the flight site such that the
# drone enters both SoDARs' tilted beams near 60 m above ground, as the seed's appendix found.
schema_version: 1
kind: campaign
name: kentland-2018
title: DRBWindPro validation, Kentland Farm, 5 June 2018
description: >-
  A 3DR Solo hovering at 10 m and profiling 10-120 m at 0.5-2.0 m/s beside a Gill
  WindSonic on a 10 m tower, a Remtech PA-0 SR-SoDAR and an ASC 4000i LR-SoDAR,
  09:00-20:30 EDT.  North-westerly wind, 5-minute means of 1-8 m/s increasing with height.
reference: >-
  Gonzalez-Rocha, J.; De Wekker, S.F.J.; Ross, S.D.; Woolsey, C.A. Wind Profiling in the
  Lower Atmosphere from Wind-Induced Perturbations to Multirotor UAS. Sensors 2020, 20, 1341.
site:
  name: Kentland Farm, Virginia Tech KEAS Laboratory, Blacksburg, Virginia
  latitude: 37.197
  longitude: -80.578
  elevation_m: 610.0
  time_zone: America/New_York
  origin: the flight site (the quadrotor's take-off point)
date: 2018-06-05
period: {start: "09:00", end: "20:30"}
# Real data are not public; put them here in the layout below (or run `windval simulate`).
data: ../data/kentland-2018

instruments:
  sonic:
    descriptor: gill-windsonic
    position: {east: -25.0, north: -15.0}   # the telescoping tower, ~29 m from the flight site
    height_m: 10.0
    files: sonic/*.txt
    reader: {}                              # host stamps carry their zone (UTC)
    period: {start: "13:00", end: "20:30"}  # seed: sonic and SR-SoDAR compared 13:00-20:30
  sr-sodar:
    descriptor: remtech-pa0-sr-sodar
    position: {east: -28.0, north: 12.3}    # ~31 m from the flight site
    height_m: 0.0
    files: sr-sodar/*.dat
    reader: {utc_offset: -4}                # the .DAT clock is EDT with no zone in the file
    beams: {azimuths_deg: [114.0, 24.0], zenith_deg: 22.0, width_deg: 5.0}
    # The formats do not say what a record's stamp marks (docs/formats.md); the twin stamps
    # the end of each average (docs/twin.md).  Set `unknown` for files you cannot vouch for
    # (then each record may cover the averaging period on either side of its stamp).
    stamp: end
  lr-sodar:
    descriptor: asc-4000i-lr-sodar
    position: {east: 15.0, north: -16.0}    # ~22 m from the flight site
    height_m: 0.0
    files: lr-sodar/*.sdr
    reader: {}                              # the SDR headers carry UTC-04
    beams: {azimuths_deg: [317.0, 47.0], zenith_deg: 15.52, width_deg: 5.0}
    stamp: end

aircraft:
  descriptor: 3dr-solo-2018
  take_off: {east: 0.0, north: 0.0}

flights:
  # The seed's hover table (10 m AGL).
  - {name: hover-1805, kind: hover, start: "18:05", end: "18:15", height_m: 10, log: flights/hover-1805.bin}
  - {name: hover-1819, kind: hover, start: "18:19", end: "18:27", height_m: 10, log: flights/hover-1819.bin}
  - {name: hover-2008, kind: hover, start: "20:08", end: "20:17", height_m: 10, log: flights/hover-2008.bin}
  # Profiles 10 -> 120 m between 15:30 and 20:00 EDT: one at 0.5 m/s (15:30-15:46), three at
  # 1.0 m/s, four at 2.0 m/s and four at 1.5 m/s in the stationary period 18:35-19:06 (the
  # seed's figures); `start` is when the climb from 10 m begins.
  - {name: profile-1532, kind: profile, start: "15:32", ascent_rate: 0.5, log: flights/profile-1532.bin}
  - {name: profile-1610, kind: profile, start: "16:10", ascent_rate: 1.0, log: flights/profile-1610.bin}
  - {name: profile-1625, kind: profile, start: "16:25", ascent_rate: 1.0, log: flights/profile-1625.bin}
  - {name: profile-1640, kind: profile, start: "16:40", ascent_rate: 1.0, log: flights/profile-1640.bin}
  - {name: profile-1710, kind: profile, start: "17:10", ascent_rate: 2.0, log: flights/profile-1710.bin}
  - {name: profile-1720, kind: profile, start: "17:20", ascent_rate: 2.0, log: flights/profile-1720.bin}
  - {name: profile-1730, kind: profile, start: "17:30", ascent_rate: 2.0, log: flights/profile-1730.bin}
  - {name: profile-1740, kind: profile, start: "17:40", ascent_rate: 2.0, log: flights/profile-1740.bin}
  - {name: profile-1836, kind: profile, start: "18:36", ascent_rate: 1.5, log: flights/profile-1836.bin}
  - {name: profile-1844, kind: profile, start: "18:44", ascent_rate: 1.5, log: flights/profile-1844.bin}
  - {name: profile-1852, kind: profile, start: "18:52", ascent_rate: 1.5, log: flights/profile-1852.bin}
  - {name: profile-1900, kind: profile, start: "19:00", ascent_rate: 1.5, log: flights/profile-1900.bin}

# Calm-air identification flights with the pilot's sinusoidal stick inputs, three per ascent
# rate, on the morning before the campaign (ALT_HOLD).
identification:
  date: 2018-06-04
  start: "07:00"
  interval_min: 12
  ascent_rates: [0.0, 0.5, 1.0, 1.5, 2.0]
  repeats: 3
  folder: identification
  # one drag flight after the sweeps: steady translations at 3-5 m/s in calm air, from
  # which the drag's growth with airspeed is fitted (docs/sysid.md, "The drag curve")
  drag_flights: 1

# The digital twin's day (`windval simulate`); see docs/twin.md.  Values between schedule
# times are interpolated.  The seed: north-westerly, 5-minute means 1-8 m/s increasing with
# height; the sonic's 10-m mean 16:30-20:30 was 2.0 m/s from 284 degrees; stationary periods
# at 15:30-15:46 and 18:35-19:06, variable otherwise.
twin:
  heading_deg: 300
  angle_max_deg: 30
  # Before each hover and each profile's climb the pilot yaws twelve full circles in 180 s
  # (24 deg/s) and holds 10 s (a trim sweep: an addition to the 2018 procedure, which held one
  # heading; the flights take off 190 s earlier, their measurements stay as planned).  The
  # runner fits each flight's attitude level error on it (estimation.trim: flight); twelve
  # circles give a trim error a third smaller than six in 90 s (docs/estimator.md, in-flight
  # trim).  hover-1819 starts 4 minutes after hover-1805 ends, too soon for a sweep before it:
  # it turns after its measurement, before landing (`after`).  Turn it off to fly the day
  # exactly as flown:  trim_sweep: {enabled: false}
  trim_sweep: {enabled: true, duration_s: 180, turns: 12, settle_s: 10, after: [hover-1819]}
  # After the turn, a heading check (also an addition): in LOITER the pilot pushes the stick
  # for 5 s (about 5.6 m/s), lets go, and flies back the same way; then in a second direction
  # (52 s and a 10-s hold; the flights take off that much earlier).  The aircraft accelerates
  # where it truly leans, so the GPS velocity gives each flight's compass error
  # (estimation.heading: flight).  The pulses go 90 and 135 deg right of the nose (bearings
  # 30 and 75 deg, about 30 m out): away from the SR-SoDAR (bearing 294 deg), the sonic (239)
  # and the LR-SoDAR (137).  Off:  heading_check: {enabled: false}
  heading_check:
    {enabled: true, directions_deg: [90, 135], stick: 0.45, hold_s: 5, rest_s: 6, settle_s: 10}
  atmosphere:
    roughness_length: 0.3
    veer_deg_per_100m: 18
    veer_top_m: 200
    mesoscale_speed_fraction: 0.3
    mesoscale_direction_deg: 22
    schedule:
      - {time: "08:30", speed_10m: 1.2, direction_10m: 300, obukhov_length: -15, variability: 0.8}
      - {time: "11:00", speed_10m: 1.8, direction_10m: 305, obukhov_length: -12, variability: 1.0}
      - {time: "13:00", speed_10m: 2.3, direction_10m: 298, obukhov_length: -20, variability: 1.0}
      - {time: "15:15", speed_10m: 2.5, direction_10m: 292, obukhov_length: -50, variability: 0.8}
      - {time: "15:30", speed_10m: 2.4, direction_10m: 290, obukhov_length: -60, variability: 0.15}
      - {time: "15:46", speed_10m: 2.4, direction_10m: 290, obukhov_length: -70, variability: 0.15}
      - {time: "16:05", speed_10m: 2.5, direction_10m: 288, obukhov_length: -90, variability: 0.9}
      - {time: "17:30", speed_10m: 2.3, direction_10m: 286, obukhov_length: -200, variability: 0.9}
      - {time: "18:20", speed_10m: 2.0, direction_10m: 285, obukhov_length: -1000, variability: 0.5}
      - {time: "18:35", speed_10m: 2.0, direction_10m: 284, obukhov_length: 1000, variability: 0.1}
      - {time: "19:06", speed_10m: 1.9, direction_10m: 284, obukhov_length: 300, variability: 0.1}
      - {time: "19:30", speed_10m: 1.8, direction_10m: 282, obukhov_length: 120, variability: 0.7}
      - {time: "21:00", speed_10m: 1.5, direction_10m: 280, obukhov_length: 50, variability: 0.8}
  identification_atmosphere:
    roughness_length: 0.3
    schedule:
      - {time: "06:00", speed_10m: 0.3, direction_10m: 200, obukhov_length: 60, variability: 0.1}
      - {time: "11:00", speed_10m: 0.5, direction_10m: 230, obukhov_length: -300, variability: 0.1}
    turbulence: {intensity_factor: 0.5}

# The campaign runner (`windval campaign`): how the wind is estimated and what is compared.
# The identified model (from the identification flights) is shown beside the published one.
estimation:
  method: drbwindpro
  models: [identified, published]
  trim: flight  # each flight's attitude trim from its own heading turn (windval.uas.trim)
  heading: flight  # each flight's compass error from its own heading check (windval.uas.heading)

# The SoDARs' records are flagged where the drone was inside a beam (three half widths
# about each axis, plus 1 m) or their SNR and noise jumped during a flight; flagged records
# are left out of the block averages.
interference: {half_widths: 3, margin_m: 1.0, noise_jumps: true}

# The seed's tables, each block average 300 s (the SR-SoDAR's averaging), aligned to 00:00 UTC.
comparisons:
  - name: sonic-vs-sr-sodar
    title: Sonic anemometer (SA) and SR-SoDAR at 10 m, 13:00-20:30 EDT
    kind: series
    reference: sonic
    candidate: sr-sodar
    height_m: 10
    window: {start: "13:00", end: "20:30"}
  - name: sr-vs-lr-sodar
    title: SR-SoDAR and LR-SoDAR at 30, 70 and 110 m, 09:00-20:30 EDT
    kind: series
    reference: sr-sodar
    candidate: lr-sodar
    height_m: [30, 70, 110]
    window: {start: "09:00", end: "20:30"}
  - name: hover
    title: UAS hovering at 10 m against the SA and the SR-SoDAR (five-minute biases)
    kind: hover
    reference: [sonic, sr-sodar]
  - name: profiles
    title: UAS profiles against the SoDARs 15 minutes before and after each flight
    kind: profile
    reference: [sr-sodar, lr-sodar]
    before: 15min
    after: 15min

outputs:
  figure_format: png
  dpi: 90
  fuse_heights_m: [10, 30, 70, 110]
