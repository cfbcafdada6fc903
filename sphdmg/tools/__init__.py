"""Commands that drive simulations from outside the step loop: `sphdmg compare`
(variants of a deck side by side) and `sphdmg sweep` (one deck at several
resolutions). `sphdmg bench` is its own package, `sphdmg.bench`."""
