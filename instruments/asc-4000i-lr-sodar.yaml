# ASC 4000i SoDAR: the paper's "LR-SoDAR" (Gonzalez-Rocha et al. 2020, Sensors 20(5) 1341).
# Specifications copied from the paper's table "table:independent_sensors" (row "ASC").
id: asc-4000i-lr-sodar
kind: sodar
make: ASC                     # Atmospheric Systems Corporation; the table says "ASC"
model: 4000i
name: LR-SoDAR
format: asc_sdr
description: >-
  Three-beam Doppler SoDAR used as the long-range SoDAR at Kentland Farm
  (KEAS Laboratory), 5 June 2018. Read from its tagged-record .sdr files.
specifications:
  # As printed in table:independent_sensors: Range, Resolution (Spatial, Temporal), Accuracy.
  range_m: [30, 410]          # "30 - 410 m" (the text says "from 30 to 400 m AGL")
  gate_spacing_m: 5           # Resolution, Spatial: "5 m"
  averaging_s: 30             # Resolution, Temporal: "30 s"
  accuracy_wind_speed: "< 5 m/s above 2 m/s"      # as printed; see notes
  accuracy_wind_direction: "2° above 2 m/s"       # "$ 2^\circ$ above 2 m/s"
  beams: 3                    # two tilted beams and one vertical beam (.sdr rows VR1..VR3)
reader:
  utc_offset_h: null          # null: from the file's own UTC±hh token in every SDR header
  include_raw: true           # keep raw (unfiltered) u, v, w, speed, direction and radials
qc:
  snr_min_db: null            # null: use each record's header SCL (the instrument's own threshold)
bounds:
  # Physical plausibility of a record (applied by windval.io.bounds to every file read).
  # Not a manufacturer's range: a SoDAR's echo fails long before 50 m/s, so a speed beyond
  # it (or a negative one) is damage, set to NaN and flagged outside_physical_bounds.
  wind_speed_m_s: [0, 50]
  vertical_wind_m_s: [-10, 10]
  years: [1990, null]          # the 4000-series era; null: up to next year
notes: >-
  Table values are copied exactly from the paper's table:independent_sensors. Two look odd:
  the speed accuracy "< 5 m/s above 2 m/s" is far looser than the Remtech row (< 0.2 m/s)
  and than typical SoDAR specifications (about 0.5 m/s), so it is probably a typo for
  0.5 m/s; and the range "30 - 410 m" disagrees with the text ("from 30 to 400 m AGL").
  The paper's figure caption also labels this instrument "ASC LR-SoDAR (SR SoDAR)", but the
  table and text call it LR-SoDAR. The paper's text names the model "ASC4000i". A 5 m / 30 s
  configuration should show up as STP 5 and AVE 30 in the .sdr headers; the reader notes any
  difference between these specifications and the file.
