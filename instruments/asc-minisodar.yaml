# ASC MiniSoDAR (4000-series) real-time ASCII record ("HT SPD DIR W SDW IW ..." columns).
id: asc-minisodar
kind: sodar
make: ASC                     # Atmospheric Systems Corporation
model: MiniSoDAR (4000 series)
name: MiniSoDAR
format: asc_minisodar
description: >-
  ASC MiniSoDAR real-time record: a period line "STATION MM/DD/YYYY hh:mm:ss TO
  MM/DD/YYYY hh:mm:ss VERSION MODEL ...", a configuration line, a "3 COMPONENT nnHTS
  ZENITH a-b ARA ... TEMPC" line, the column header and one row per gate (top down).
specifications:
  # From the public sample record (WHPS, 2014-03-02); not from a manual.
  range_m: [30, 200]
  gate_spacing_m: 10
  gates: 18
  averaging_s: 900
  tilted_beam_zenith_deg: 16
  transmit_model_token: 4500R   # probably the 4500 Hz model (inferred)
reader:
  # The file carries no time zone. utc_offset_h MUST be set here (or the utc_offset option
  # given, e.g. --utc-offset -5): hours, local = UTC + offset. null makes reading fail.
  utc_offset_h: null
  fill_values: [99.99, 9999]   # written for missing speeds (99.99) and directions (9999)
  include_raw: true            # keep the antenna-frame U, V columns (u_antenna, v_antenna)
qc:
  snr_min: null                # SNR as reported (no unit given); null: no SNR test
bounds:
  # Physical plausibility of a record (applied by windval.io.bounds to every file read).
  # Not a manufacturer's range: a SoDAR's echo fails long before 50 m/s, so a speed beyond
  # it (or a negative one, e.g. a negated fill value) is damage, set to NaN and flagged.
  wind_speed_m_s: [0, 50]
  vertical_wind_m_s: [-10, 10]
  years: [1990, null]          # the 4000-series era; null: up to next year
notes: >-
  U and V are antenna-frame components: direction = atan2(-U, -V) + ARA (verified on the
  sample). The reader rotates them by ARA to eastward/northward. Units from the
  cal-poly-dxhub/weather_data_product schema comments (intensities and noise in mV).
