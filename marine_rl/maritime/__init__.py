"""Maritime logic: COLREGs geometry and the collision scenario's encounter sampler."""
