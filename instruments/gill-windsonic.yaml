# Gill WindSonic 2-D ultrasonic anemometer: the paper's "SA" (sonic anemometer).
# Specifications and accuracy are those of Table "table:independent_sensors" of
# Gonzalez-Rocha et al. (2020), Sensors 20(5), 1341 (row "Gill WindSonic"); the reader
# settings and QC codes are from the Gill manual (Doc 1405-PS-0019) and real data.
id: gill-windsonic
kind: sonic_anemometer
make: Gill Instruments
model: WindSonic
name: SA
format: gill_windsonic
description: >-
  Gill WindSonic 2-D ultrasonic anemometer (SA) mounted on top of a telescoping tower at
  10 m above ground level at the Virginia Tech Kentland Experimental Aircraft Systems (KEAS)
  Laboratory on 5 June 2018, sampling every 0.25 s (4 Hz). Its serial output is read in any
  message mode (Gill polar or UV, NMEA MWV), raw or with a host time prefix, or from a
  Campbell TOA5 table.
specifications:
  # Paper table: "Range N/A", "Spatial N/A", "Temporal 0.25 s".
  range_m: null
  gate_spacing_m: null
  averaging_s: 0.25
  accuracy:
    # Verbatim from the paper's table (Wind Speed, Wind Direction columns).
    wind_speed: "< 1.0% at 12 m/s"
    wind_direction: "0.5° at 12 m/s"
  # Paper text: "mounted on top of a telescoping tower to measure wind velocity at 10 m AGL".
  measurement_height_agl_m: 10.0
  mounting: top of a telescoping tower
  reference: "Gonzalez-Rocha et al. 2020, Sensors 20(5) 1341, Table table:independent_sensors"
reader:
  # UV sign convention: +U = wind FROM north, +V = wind FROM east, i.e. direction from =
  # atan2(V, U), northward = -U, eastward = -V. Evidence: on the NCAS Cape Verde day
  # (shared/samples/gill_windsonic/ncas_cvao_sonic_2017-08-30.txt, UV mode) this puts
  # 99.6 % of the 4413 good records (4397) between 300 and 60 degrees, the NE trades of
  # the site; the manual's tunnel-mode text ("+U vector is a wind from the South") would
  # make them SSW. The manual states the UV polarity only in a drawing (Figure 5).
  # Other values: u_from_south_v_from_west (manual's tunnel reading),
  # u_from_north_v_from_west, u_from_south_v_from_east. Confirm with a fan test.
  uv_polarity: u_from_north_v_from_east
  # True bearing of the sensor's North marker [deg clockwise from true north]; added to every
  # direction (UV components are rotated by it). 0: marker pointed to true north.
  north_offset_deg: 0.0
  # Message rate of an untimed capture [Hz]: P3 = 4 Hz (0.25 s, as in the paper's table).
  output_rate_hz: 4
  # Clock of host prefixes without a zone and of TOA5 logger stamps (local = UTC + h).
  # The Kentland campaign ran on EDT (-4); the campaign file sets it.
  utc_offset_h: null
  # Values the sensor pads the wind fields with on error in fixed-field mode (O2):
  # direction 999, speed 999.99 (999.9 on SDI-12); set to NaN and flagged error_padding.
  padding_values: [999, 999.9, 999.99]
  # Missing-value tokens of Campbell TOA5 tables ("NAN" from CRBasic, -99999 from Edlog).
  toa5_missing_values: ["NAN", "-99999", "INF", "-INF", ""]
qc:
  # Status codes meaning "OK" (anything else sets sensor_status_not_ok): Gill 00, NMEA A.
  ok_statuses: ["00", "A"]
  # Minimum direction velocity (K setting, factory K50 = 0.05 m/s): below it the direction
  # is omitted (CSV mode, O1) or held (fixed-field mode, O2) [m/s].
  low_wind_threshold_m_s: 0.05
bounds:
  # Physical plausibility of a record (applied by windval.io.bounds to every file read).
  # The WindSonic's measurement range is 0-60 m/s (Gill WindSonic specification; the
  # "WindSonic 75" variant reads to 75 m/s: give your own descriptor for it). A speed beyond
  # it is a damaged record: set to NaN and flagged outside_physical_bounds.
  wind_speed_m_s: [0, 60]
  # Introduced in the early 2000s; a stamp before 2000 or after next year is damaged.
  years: [2000, null]
notes: >-
  Status codes (Gill manual 11.5): 00 OK; 01 axis 1 failed; 02 axis 2 failed; 04 both axes
  failed (insufficient samples in the averaging period); 08 NVM checksum failed; 09 ROM
  checksum failed; Campbell's manuals add 10 = maximum gain (questionable); A/V NMEA
  acceptable/void; SDI-12 adds 51 (average building). The raw code is kept in
  sensor_status. Directions are relative to the sensor's North marker; set north_offset_deg
  when the marker was not aligned with true north. The paper does not say how the SA was
  logged; its analysis uses 300 s averages.
