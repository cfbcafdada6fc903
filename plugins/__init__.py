"""Built-in damage laws of sphdmg, shipped in the same wheel as `sphdmg_plugins`.

They are loaded through the entry-point group ``sphdmg``, exactly as a
third-party plugin is, so a built-in law has no privilege a user's law lacks.
The laws themselves (Cochran-Banner, max-stress, von Mises, Chang-Chang and the
visibility rules) land with the damage-plugin work; until then the group holds
this package only.
"""
