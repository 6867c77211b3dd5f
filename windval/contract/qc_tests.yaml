# Every QC test windval runs, declared once (ACT's pattern, arm-doe/ACT qcfilter).
#
# <meaning>:                 the token in flag_meanings of a qc_<var> variable
#   assessment: Bad|Suspect   Bad: do not use the value; Suspect: use with care
#   description: ...          what the test checks (flag_descriptions gives the run's details)
#   thresholds:               attributes of qc_<var> that hold the limits the run used
#     <attribute>: ...        ACT's fail_min/fail_max (value outside them fails) for a test
#                             on the variable itself; fail_<quantity>_min/_max for a test on
#                             another quantity (SNR, coverage); one name belongs to one test
# add_qc writes flag_assessments (one word per meaning, in the order of flag_meanings) from
# this table and the thresholds a test reports; a meaning not declared here (a test of one's
# own) is assessed Suspect.

# --- ground sensors: written by the readers (windval/io/ground) and windval.validation.qc
snr_below_threshold:
  assessment: Bad
  description: per-gate SNR of a beam used below the threshold (ASC .sdr SN in dB, tilted
    beams for u, v, speed and direction, the vertical beam for w; MiniSoDAR SNRU/SNRV, SNRW)
  thresholds:
    fail_snr_min: lowest SNR accepted (dB for ASC .sdr, as reported for the MiniSoDAR); absent
      when the threshold is each record's header SCL
profile_snr_below_threshold:
  assessment: Bad
  description: Remtech profile SNR (SNRn, raw scale) of a tested beam below the threshold
    (whole profile)
  thresholds:
    fail_profile_snr_min: lowest profile SNR accepted (raw scale)
few_validations:
  assessment: Bad
  description: Remtech VALn (validations) of a tested beam below the threshold (whole profile)
  thresholds:
    fail_validations_min: fewest validations accepted
rejected_by_instrument:
  assessment: Bad
  description: the instrument's own cleaning left the value blank while the raw value exists
row_missing:
  assessment: Bad
  description: the record's row was missing or dropped as damaged (value NaN)
gate_row_unreadable:
  assessment: Bad
  description: the gate row of the record was unreadable in the file (values NaN)
sensor_status_not_ok:
  assessment: Bad
  description: Gill status code not among the OK codes (axis failure, checksum, maximum gain)
nmea_void:
  assessment: Bad
  description: Gill NMEA status V (data void)
error_padding:
  assessment: Bad
  description: value padded with 9s by the sensor on error (set to NaN)
direction_missing_low_wind:
  assessment: Bad
  description: Gill direction field empty below the minimum direction velocity (direction and
    components NaN)
direction_held_low_wind:
  assessment: Suspect
  description: Gill direction given with a speed below the minimum direction velocity (the
    sensor repeats the last valid direction)
direction_undefined_calm:
  assessment: Bad
  description: both components zero, direction undefined (NaN)
fill_value:
  assessment: Bad
  description: value equal to a fill value the reader did not decode
outside_valid_range:
  assessment: Bad
  description: value outside its valid range
  thresholds:
    fail_min: smallest valid value (absent for an open side)
    fail_max: largest valid value (absent for an open side)
outside_physical_bounds:
  assessment: Bad
  description: value outside the instrument descriptor's physical bounds (set to NaN)
drone_in_beam_volume:
  assessment: Suspect
  description: the drone was inside a SoDAR beam's volume (windval.validation.interference)
snr_noise_jump_during_flight:
  assessment: Suspect
  description: SoDAR SNR or noise jumped while a drone flew (windval.validation.interference)

# --- UAS wind estimates (windval.uas.result.QC_FLAGS; descriptions in QC_DESCRIPTIONS)
outside_envelope:
  assessment: Suspect
  description: climb rate outside the identified envelope; nearest model used
tilt_beyond_linear_range:
  assessment: Suspect
  description: tilt larger than the linear range of the models
model_switch_transient:
  assessment: Suspect
  description: within a few wind time constants after a model switch
input_unknown:
  assessment: Suspect
  description: commanded lean angle unknown; the measured attitude used as the command
velocity_gap:
  assessment: Suspect
  description: no GPS velocity for more than one second; wind predicted only
heading_change:
  assessment: Suspect
  description: yaw rate above 5 deg/s (or shortly after); heading-frame wind lags
translation:
  assessment: Bad
  description: ground speed above the envelope's max_ground_speed; the position-hold models
    read the aircraft's motion as wind
not_airborne:
  assessment: Bad
  description: on the ground or disarmed; no wind is sensed
forward_flight:
  assessment: Bad
  description: a VTOL or fixed wing estimated as a multirotor in wing-borne flight
translation_unchecked:
  assessment: Suspect
  description: tilt method without GPS velocity for more than one second; translation unchecked

# --- averages (windval.validation.averages, windval.validation.fuse)
insufficient_coverage:
  assessment: Bad
  description: valid samples cover less of the block than the minimum (or a bin or window has
    fewer valid samples than the minimum); the metrics do not use it
  thresholds:
    fail_coverage_min: minimum coverage of a block (fraction, block_average and fuse)
    fail_samples_min: fewest valid samples of a bin or window (profile_average, vector_mean)
