"""The world: layouts (pure) and the pybullet adapter (:mod:`.bullet`)."""
