"""An example sphdmg plugin: the `max_strain` damage initiation criterion."""
