# Flat world: dry asphalt, 4 km x 4 km, nothing else.
name: flat
ground:
  surface: dry_asphalt
  size_m: [4000.0, 4000.0]
spawns:
  origin: {xy_m: [0.0, 0.0], yaw_rad: 0.0}
