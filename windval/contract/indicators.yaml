# The computations of windval.validation declared once (xclim's indicator pattern).
#
# Each entry names a function decorated with windval.contract.indicator.indicator:
#   inputs:        variable (or CF standard name) -> units it must be convertible to; checked
#                  with pint (windval.config.units) before the computation runs, wrong units
#                  are a one-line DataError
#   cell_methods:  the CF cell_methods written on the listed output variables (a template:
#                  {field}s are the call's arguments and the values the computation reports)
#   history:       the line appended to the output's history (the same template rules)
# units, standard_name and long_name of every output variable come from the CF catalogue
# (contract/variables/*.yaml) through cf_attrs.
vector_mean:
  inputs: &wind
    eastward_wind: m s-1
    northward_wind: m s-1
    wind_speed: m s-1
    wind_from_direction: degree
  cell_methods:
    variables: &mean_wind [eastward_wind, northward_wind, wind_speed, wind_from_direction]
    value: "{dim}: mean (comment: vector mean of the samples)"
  history: "vector_mean(dim={dim}, min_samples={min_samples}, exclude_flagged={exclude_flagged})"
block_average:
  inputs: *wind
  cell_methods:
    variables: *mean_wind
    value: "time: mean (interval: {interval} comment: vector mean of the samples in blocks
      [start, start + {period_s:g} s) aligned to 00:00 UTC)"
  history: "block_average(period={period_s:g} s, min_coverage={min_coverage:g},
    exclude_flagged={exclude_flagged})"
profile_average:
  inputs: *wind
  cell_methods:
    variables: *mean_wind
    value: "height: mean (comment: vector mean of the samples in the height bin)"
  history: "profile_average(bin_size={bin_size:g} m, origin={origin:g} m)"
speed_direction:
  inputs: *wind
  history: "speed_direction(): speed and from-direction of each sample's wind vector"
