# Remtech PA-0 phased-array Doppler SoDAR: the paper's "SR-SoDAR" (short range).
# Specifications and accuracy are those of Table "table:independent_sensors" of
# Gonzalez-Rocha et al. (2020), Sensors 20(5), 1341; nothing here is from the vendor.
id: remtech-pa0-sr-sodar
kind: sodar
make: Remtech
model: PA-0
name: SR-SoDAR
format: remtech_dat
description: >-
  Remtech PA-0 phased-array monostatic Doppler SoDAR (one antenna, electronically
  steered beams), used as the short-range SoDAR (SR-SoDAR) at the Virginia Tech
  Kentland Experimental Aircraft Systems (KEAS) Laboratory on 5 June 2018. Writes daily
  .DAT files of BL# blocks with wind speed, direction, vertical velocity and echo
  strength per gate.
specifications:
  # Paper table: "Range 10 - 200 m", "Spatial 10 m", "Temporal 300 s".
  range_m: [10, 200]
  gate_spacing_m: 10
  averaging_s: 300
  accuracy:
    # Verbatim from the paper's table (Wind Speed, Wind Direction columns).
    wind_speed: "< 0.2 m/s above 6 m/s"
    wind_direction: "3° above 2 m/s"
  reference: "Gonzalez-Rocha et al. 2020, Sensors 20(5) 1341, Table table:independent_sensors"
reader:
  # The .DAT time stamps carry no time zone, so the offset must be given (local = UTC + h).
  # The Kentland (KEAS) campaign of 5 June 2018 ran on EDT, i.e. utc_offset_h = -4; the
  # campaign file sets it (or give --utc-offset), since this descriptor is not tied to a site.
  utc_offset_h: null
  # Missing value written by the instrument, per column (a gate that failed Remtech's
  # real-time validation); becomes NaN.
  fill_value: -9999
  # Units of SPEED and W (and, by assumption, SW SU SV) in the file.
  speed_units: cm/s
  # Height of the antenna above ground, added to ALT (0: antenna on the ground).
  antenna_height_m: 0.0
qc:
  # Profile-level thresholds, in the file's raw scales; null = not known, test skipped.
  # Minimum per-beam profile SNR (SNRn) of the tested beams.
  snr_min: null
  # Minimum number of validations (VALn) of the tested beams.
  val_min: null
  # Beam numbers (the n of VALn/SNRn) of the tilted beams, used for the horizontal wind,
  # and of the vertical beam, used for w. Not documented for the .DAT; null = test every
  # beam in use in the file.
  tilted_beams: null
  vertical_beam: null
bounds:
  # Physical plausibility of a record (applied by windval.io.bounds to every file read).
  # Not a manufacturer's range: a SoDAR's echo fails long before 50 m/s, so a speed beyond
  # it (or a negative one) is damage, set to NaN and flagged outside_physical_bounds.
  wind_speed_m_s: [0, 50]
  vertical_wind_m_s: [-10, 10]
  years: [1985, null]          # Remtech PA-series era; null: up to next year
notes: >-
  The .DAT gives SNR, noise, SPU and validation counts per beam and per profile, not per
  gate, so only profile-level QC is possible besides the -9999 mask. The paper reports that
  close-proximity quadrotor flights lowered SNR and raised noise of both SoDARs, and that the
  SR-SoDAR dropped gates at 30-110 m during flights (15:30-20:00 EDT).
