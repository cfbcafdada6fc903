"""Built-in damage laws of sphdmg, shipped in the same wheel as `sphdmg_plugins`.

One module per law, each loaded through its own entry point of the group
``sphdmg``, exactly as a third-party plugin is: a built-in law has no privilege
a user's law lacks. The modules import `sphdmg.hookspecs` and nothing else of
the core.
"""
