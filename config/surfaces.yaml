# Ground surfaces, SI units.  Friction is the tyre-road peak coefficient mu.
# Sources (ranges quoted in ../shared SPEC §6):
#   [N94]  Noon, "Engineering Analysis of Vehicular Accidents", 1994 (tyre-road mu)
#   [ETB]  EngineeringToolbox, "Rolling resistance" and "Friction coefficients"
#   [VPP]  Vehicle Physics Pro grip multipliers per ground type
#   [MF]   Pacejka Magic Formula dry-road shape B 10, C 1.9, D 1, E 0.97
#   [H63]  Horne & Dreher 1963, NASA TN D-2056: dynamic hydroplaning speed
#          V [knots] = 9 sqrt(p [psi]); p = 30 psi -> 49 kn = 25 m/s
# Values marked "est." are estimates chosen inside the sourced range or, where
# no source gives one (shape factors off dry asphalt, roughness, sink depth,
# wading drag), engineering estimates.
# Magic Formula: the force peak is D * mu * Fz; C in (1, 2) gives a peak;
# loose surfaces get a lower B and an earlier, flatter curve (est.).
surfaces:
  dry_asphalt:
    friction: 1.0              # [N94] 0.9-1.0
    rolling_resistance: 0.012  # [ETB] 0.010-0.015
    roughness_m: 0.0           # smooth
    sink_depth_m: 0.0
    mf_long: {B: 10.0, C: 1.9, D: 1.0, E: 0.97}   # [MF]
    mf_lat: {B: 10.0, C: 1.9, D: 1.0, E: 0.97}    # [MF] same shape assumed (est.)
    color_rgba: [0.25, 0.25, 0.27, 1.0]
  wet_asphalt:
    friction: 0.82             # [N94]/[VPP] ~0.82 of dry
    rolling_resistance: 0.013  # [ETB] asphalt range, slightly up for water film (est.)
    roughness_m: 0.0
    sink_depth_m: 0.0
    mf_long: {B: 10.0, C: 1.9, D: 1.0, E: 0.97}   # [MF] dry shape kept (est.)
    mf_lat: {B: 10.0, C: 1.9, D: 1.0, E: 0.97}
    aquaplaning_speed_m_s: 60.0  # thin film: grip halves only far above road speeds (est.)
    color_rgba: [0.15, 0.17, 0.22, 1.0]
  gravel:
    friction: 0.5              # [N94] 0.35-0.6
    rolling_resistance: 0.03   # [ETB] 0.02-0.08
    roughness_m: 0.01          # est.
    sink_depth_m: 0.01         # est.
    mf_long: {B: 5.0, C: 1.5, D: 1.0, E: 0.5}     # est.
    mf_lat: {B: 5.0, C: 1.5, D: 1.0, E: 0.5}      # est.
    color_rgba: [0.55, 0.5, 0.42, 1.0]
  grass:
    friction: 0.35             # [N94] 0.2-0.4
    rolling_resistance: 0.07   # [ETB] 0.05-0.10
    roughness_m: 0.015         # est.
    sink_depth_m: 0.01         # est.
    mf_long: {B: 6.0, C: 1.5, D: 1.0, E: 0.5}     # est.
    mf_lat: {B: 6.0, C: 1.5, D: 1.0, E: 0.5}      # est.
    color_rgba: [0.2, 0.5, 0.15, 1.0]
  sand:
    friction: 0.45             # [N94] 0.3-0.6
    rolling_resistance: 0.15   # [ETB] 0.04-0.3
    roughness_m: 0.01          # est.
    sink_depth_m: 0.04         # est.
    mf_long: {B: 4.0, C: 1.5, D: 1.0, E: 0.3}     # est.
    mf_lat: {B: 4.0, C: 1.5, D: 1.0, E: 0.3}      # est.
    color_rgba: [0.85, 0.75, 0.5, 1.0]
  snow:
    friction: 0.25             # [N94] packed snow 0.2-0.3
    rolling_resistance: 0.03   # [ETB] 0.025-0.04
    roughness_m: 0.005         # est.
    sink_depth_m: 0.02         # est.
    mf_long: {B: 14.0, C: 1.5, D: 1.0, E: 0.5}    # est. packed snow: peak near 0.16 slip, flat after
    mf_lat: {B: 14.0, C: 1.5, D: 1.0, E: 0.5}     # est.
    color_rgba: [0.93, 0.95, 0.98, 1.0]
  ice:
    friction: 0.1              # [N94] 0.05-0.15
    rolling_resistance: 0.01   # est. (hard, smooth)
    roughness_m: 0.0
    sink_depth_m: 0.0
    mf_long: {B: 20.0, C: 1.5, D: 1.0, E: 0.5}    # est. sharp peak at low slip (~0.12)
    mf_lat: {B: 20.0, C: 1.5, D: 1.0, E: 0.5}     # est.
    color_rgba: [0.7, 0.85, 0.95, 1.0]
  water:
    friction: 0.6              # est. flooded asphalt at walking pace, below wet
    rolling_resistance: 0.05   # est. (displacing water)
    roughness_m: 0.0
    sink_depth_m: 0.0
    mf_long: {B: 10.0, C: 1.9, D: 1.0, E: 0.97}   # [MF] asphalt underneath (est.)
    mf_lat: {B: 10.0, C: 1.9, D: 1.0, E: 0.97}
    wading_drag_n_s2_m2: 2.0   # est.: ~200 N per wheel at 10 m/s
    aquaplaning_speed_m_s: 25.0  # [H63] 30 psi tyre
    color_rgba: [0.2, 0.4, 0.8, 1.0]
