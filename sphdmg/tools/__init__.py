"""Commands that drive simulations from outside the step loop: `sphdmg compare`
(variants of a deck side by side), `sphdmg sweep` (one deck at several
resolutions) and `sphdmg bench` (speed, and error against run time)."""
