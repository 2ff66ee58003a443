"""Tasks: what a flight is for (in the spirit of dm_control's Task).

A task is the one thing that varies between flights. It names its kite,
its trial length, the policy's inputs and outputs, the fitness, the champion
choice and the stages its evolution runs in (kite_mj.stages), and
`task.start(sim)` starts a run on a kite_mj.sim.SimState whose hooks each
step calls (kite_mj.rollout, kite_mj.gym, kite_mj.env):

  inputs(readings) -> (N, k)   what the policy sees (SI units)
  actuate(command, wind)       motors, winch: rest lengths into tendon_range
  wind(wind) -> (N, 3)         the wind at the kite (e.g. with shear)
  add_forces(wind)             forces of its own into qfrc_applied
  compile(policy)              sense .. add_forces in one compiled call, or None
  command_shape, motor_position, record_arrays, write_record, summary
and `task.fit_geometry(geometry)` is the kite geometry it flies (pumping: lines within the winch's range).

  figure8  the paper's (kite_mj.tasks.figure8): steer the rear lines for the
           aero force along the lines ('line') or its magnitude ('total'), 42 s
  pumping  pumping-cycle power with winch, depower and elastic lines
           (kite_mj.tasks.pumping): the mean net mechanical power, 180 s
"""

from __future__ import annotations

from kite_mj.tasks.figure8 import Figure8Task
from kite_mj.tasks.pumping import PumpingConfig, PumpingTask

TASK_NAMES = ("figure8", "pumping")


def make_task(name: str, options: dict | None = None):
    """The task `name`; options override PumpingConfig fields (pumping only)."""
    options = options or {}
    if name == "figure8":
        if options:
            raise ValueError(f"the figure8 task takes no options, got {', '.join(options)} (task options are the "
                             "pumping task's: add --task pumping)")
        return Figure8Task()
    if name == "pumping":
        fields = set(PumpingConfig.__dataclass_fields__)
        unknown = sorted(set(options) - fields)
        if unknown:
            raise ValueError(f"unknown pumping option(s) {', '.join(unknown)}; allowed: {', '.join(sorted(fields))}")
        defaults = PumpingConfig()
        for key, value in options.items():  # before the config's own checks compare them as numbers
            want = type(getattr(defaults, key))
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if want is float and number or want is not float and isinstance(value, want) and (
                    want is bool or not isinstance(value, bool)):
                continue
            raise ValueError(f"pumping option {key} must be a {want.__name__}, got {value!r}")
        return PumpingTask(PumpingConfig(**options))
    raise ValueError(f"unknown task {name!r}; known: {', '.join(TASK_NAMES)}")
