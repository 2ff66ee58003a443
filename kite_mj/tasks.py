"""Tasks: what a flight is for, in one abstraction (in the spirit of dm_control's Task).

A task names its kite, its trial length, the policy's inputs and outputs,
the fitness, the champion choice and the stages its evolution runs in
(kite_mj.stages), and starts the per-flight hooks that kite_mj.rollout.fly calls
each step (inputs, actuate, wind, add_forces; kite_mj.pumping.PumpingRun).
Rollout, evolution, assessment, the environments and the CLI all take a task
by name from TASKS.

  figure8  the paper's: steer the rear lines, fitness the mean aero force
           along the lines ('line') or its magnitude ('total'), 42 s trials
  pumping  pumping-cycle power with winch, depower and elastic lines
           (kite_mj.pumping), fitness the mean net mechanical power, 180 s
"""

from __future__ import annotations

import numpy as np

from kite_mj.controllers import SENSOR_SCALE
from kite_mj.pumping import PumpingConfig, PumpingTask
from kite_mj.sensors import SENSOR_NAMES


class Figure8Task:
    """The paper's task: rollout.fly's own steering loop (start returns no hooks)."""

    name = "figure8"
    kite = "default"
    default_seconds = 42.0
    champion_traces = 10  # kite_mj.evolve: traces the final population is re-flown on
    further_stages = ()  # kite_mj.stages: one stage
    fitness_kinds = ("line", "total")
    input_names = SENSOR_NAMES
    input_scale = SENSOR_SCALE
    n_outputs = 1

    def start(self, kite, n, tendon_range):
        return None

    def fitness(self, flight, kind: str = "line") -> np.ndarray:
        return flight.fitness(kind)

    def champion_success(self, flight) -> None:
        """None: the champion is the final genome that crashes least (kite_mj.evolve)."""
        return None


TASK_NAMES = ("figure8", "pumping")


def make_task(name: str, options: dict | None = None):
    """The task `name`; options override PumpingConfig fields (pumping only)."""
    options = options or {}
    if name == "figure8":
        if options:
            raise ValueError(f"the figure8 task takes no options, got {', '.join(options)}")
        return Figure8Task()
    if name == "pumping":
        fields = set(PumpingConfig.__dataclass_fields__)
        unknown = sorted(set(options) - fields)
        if unknown:
            raise ValueError(f"unknown pumping option(s) {', '.join(unknown)}; allowed: {', '.join(sorted(fields))}")
        return PumpingTask(PumpingConfig(**options))
    raise ValueError(f"unknown task {name!r}; known: {', '.join(TASK_NAMES)}")
