"""sphdmg: Total-Lagrangian SPH for solids under impact, damage on bonds."""

__version__ = "0.1.0"
