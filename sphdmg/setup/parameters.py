"""The deck's settings of a run, read once: the step and the run loop read these,
never the deck."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RunParameters:
    end_time: float
    cfl: float
    dt_max: float | None  # the deck's fixed time step, still capped by the stability limits
    hourglass_coefficient: float
    viscosity_linear: float  # Monaghan's alpha and beta; 0 without a viscosity block
    viscosity_quadratic: float
    h_factor: float
    output_file: str
    output_every: float  # time between snapshots
    deck_json: str  # the resolved deck, as the result file keeps it
    dt_floor: float  # the run's guards (deck.models.Guards)
    step_factor: float
    max_steps: int
    energy_growth: float

    @classmethod
    def from_deck(cls, deck) -> "RunParameters":
        visc = deck.viscosity
        return cls(end_time=deck.time.end, cfl=deck.time.cfl, dt_max=deck.time.dt,
                   hourglass_coefficient=deck.hourglass.coefficient,
                   viscosity_linear=visc.linear if visc is not None else 0.0,
                   viscosity_quadratic=visc.quadratic if visc is not None else 0.0,
                   h_factor=deck.kernel.h_factor, output_file=deck.output.file,
                   output_every=deck.output.every or deck.time.end / 20.0,
                   deck_json=deck.model_dump_json(by_alias=True), dt_floor=deck.guards.dt_floor,
                   step_factor=deck.guards.step_factor, max_steps=deck.guards.max_steps,
                   energy_growth=deck.guards.energy_growth)
