# Proving ground: every surface of surfaces.yaml, a bump strip, a ramp, 15 % and
# 30 % slopes, rough ground, obstacles, a skidpad area and a 5.8 km straight.
# Frame: map/odom, x east, y north, z up; metres, radians.
name: proving_ground
description: Test track for the offline scenarios and the demo programme.
ground:            # the base: dry asphalt everywhere nothing else is
  surface: dry_asphalt
  size_m: [6000.0, 1000.0]
  center_m: [2500.0, 0.0]     # x from -500 to 5500, y from -500 to 500
patches:           # surface lanes, 450 m x 12 m, side by side north of the straight
  - {name: lane_dry_asphalt, surface: dry_asphalt, center_m: [225.0, 100.0], size_m: [450.0, 12.0]}
  - {name: lane_wet_asphalt, surface: wet_asphalt, center_m: [225.0, 115.0], size_m: [450.0, 12.0]}
  - {name: lane_gravel, surface: gravel, center_m: [225.0, 130.0], size_m: [450.0, 12.0]}
  - {name: lane_grass, surface: grass, center_m: [225.0, 145.0], size_m: [450.0, 12.0]}
  - {name: lane_sand, surface: sand, center_m: [225.0, 160.0], size_m: [450.0, 12.0]}
  - {name: lane_snow, surface: snow, center_m: [225.0, 175.0], size_m: [450.0, 12.0]}
  - {name: lane_ice, surface: ice, center_m: [225.0, 190.0], size_m: [450.0, 12.0]}
  - {name: lane_water, surface: water, center_m: [225.0, 205.0], size_m: [450.0, 12.0]}
slopes:
  - {name: slope_15, surface: dry_asphalt, start_m: [1000.0, -100.0], grade: 0.15, length_m: 60.0, width_m: 10.0, plateau_m: 20.0}
  - {name: slope_30, surface: dry_asphalt, start_m: [1000.0, -130.0], grade: 0.30, length_m: 40.0, width_m: 10.0, plateau_m: 20.0}
  - {name: ramp, surface: dry_asphalt, start_m: [1300.0, -40.0], grade: 0.15, length_m: 8.0, width_m: 6.0, plateau_m: 2.0}
boxes:
  # bump strip: 10 bumps 40 mm high, 0.4 m long, every 1.5 m
  - {name: bump_0, surface: dry_asphalt, center_m: [1200.0, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_1, surface: dry_asphalt, center_m: [1201.5, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_2, surface: dry_asphalt, center_m: [1203.0, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_3, surface: dry_asphalt, center_m: [1204.5, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_4, surface: dry_asphalt, center_m: [1206.0, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_5, surface: dry_asphalt, center_m: [1207.5, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_6, surface: dry_asphalt, center_m: [1209.0, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_7, surface: dry_asphalt, center_m: [1210.5, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_8, surface: dry_asphalt, center_m: [1212.0, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  - {name: bump_9, surface: dry_asphalt, center_m: [1213.5, -40.0, 0.02], size_m: [0.4, 8.0, 0.04]}
  # obstacles (1 m cubes and a wall) away from the straight
  - {name: cone_0, surface: dry_asphalt, center_m: [2000.0, -60.0, 0.5], size_m: [1.0, 1.0, 1.0], obstacle: true}
  - {name: cone_1, surface: dry_asphalt, center_m: [2004.0, -63.0, 0.5], size_m: [1.0, 1.0, 1.0], obstacle: true}
  - {name: cone_2, surface: dry_asphalt, center_m: [2008.0, -57.0, 0.5], size_m: [1.0, 1.0, 1.0], obstacle: true}
  - {name: wall, surface: dry_asphalt, center_m: [2050.0, -60.0, 1.0], size_m: [0.5, 20.0, 2.0], obstacle: true}
heightfields:
  - {name: rough, surface: gravel, center_m: [1500.0, -150.0], size_m: [60.0, 60.0], cell_m: 0.5, amplitude_m: 0.06, seed: 7}
spawns:
  straight: {xy_m: [-400.0, 0.0], yaw_rad: 0.0}     # 5.8 km of dry asphalt ahead
  lane_dry_asphalt: {xy_m: [8.0, 100.0], yaw_rad: 0.0}
  lane_wet_asphalt: {xy_m: [8.0, 115.0], yaw_rad: 0.0}
  lane_gravel: {xy_m: [8.0, 130.0], yaw_rad: 0.0}
  lane_grass: {xy_m: [8.0, 145.0], yaw_rad: 0.0}
  lane_sand: {xy_m: [8.0, 160.0], yaw_rad: 0.0}
  lane_snow: {xy_m: [8.0, 175.0], yaw_rad: 0.0}
  lane_ice: {xy_m: [8.0, 190.0], yaw_rad: 0.0}
  lane_water: {xy_m: [8.0, 205.0], yaw_rad: 0.0}
  skidpad: {xy_m: [600.0, -250.0], yaw_rad: 0.0}   # circle centre; open dry asphalt for R <= 200 m
  slope_15: {xy_m: [1030.0, -100.0], yaw_rad: 0.0} # half-way up the 15 % incline
  slope_15_foot: {xy_m: [985.0, -100.0], yaw_rad: 0.0}
  slope_30_foot: {xy_m: [985.0, -130.0], yaw_rad: 0.0}
  bumps: {xy_m: [1180.0, -40.0], yaw_rad: 0.0}
  rough: {xy_m: [1460.0, -150.0], yaw_rad: 0.0}
roughness_seed: 1
